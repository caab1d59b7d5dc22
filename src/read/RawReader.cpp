// Headerless binary volumes.
#include <splinevdb/read/RawReader.h>
#include <splinevdb/util/Error.h>

#include "ArrayDecode.h"

#include <limits>

namespace splinevdb {

std::uint64_t checkedSampleCount(const std::string& path, const std::array<std::uint64_t, 3>& dims,
                                 std::size_t elementSize)
{
    const std::string text = detail::dimsText(dims);
    if (dims[0] == 0 || dims[1] == 0 || dims[2] == 0)
        throw Error(path, "dims " + text + ": expected every dimension to be at least 1");
    constexpr std::uint64_t maxU64 = std::numeric_limits<std::uint64_t>::max();
    std::uint64_t count = dims[0];
    if (dims[1] > maxU64 / count)
        throw Error(path, "dims " + text + " overflow 64 bits: expected fewer than 2^64 samples");
    count *= dims[1];
    if (dims[2] > maxU64 / count)
        throw Error(path, "dims " + text + " overflow 64 bits: expected fewer than 2^64 samples");
    count *= dims[2];
    if (elementSize > 0 && count > maxU64 / elementSize)
        throw Error(path, "dims " + text + " of " + std::to_string(elementSize)
                              + "-byte elements overflow 64 bits: expected fewer than 2^64 bytes");
    if (count > std::uint64_t(std::numeric_limits<std::size_t>::max() / sizeof(float)))
        throw Error(path, "dims " + text + " are too large for this machine's memory");
    return count;
}

DenseVolume readRaw(const std::string& path, const RawOptions& opt,
                    openvdb::util::NullInterrupter* interrupter)
{
    const std::size_t esize = scalarTypeSize(opt.type);
    const std::uint64_t count = checkedSampleCount(path, opt.dims, esize);
    const std::uint64_t bytes = count * esize;
    const std::uint64_t size = detail::fileSize(path);
    if (opt.offset > size || size - opt.offset < bytes) {
        const std::string samples =
            detail::dimsText(opt.dims) + " " + scalarTypeName(opt.type) + " samples";
        std::string need;
        if (opt.offset == 0)
            need = std::to_string(bytes) + " bytes (" + samples + ")";
        else if (bytes > std::numeric_limits<std::uint64_t>::max() - opt.offset)
            need = "more than 2^64 bytes (an offset of " + std::to_string(opt.offset) + " + "
                   + samples + ")";
        else
            need = std::to_string(opt.offset + bytes) + " bytes (an offset of "
                   + std::to_string(opt.offset) + " + " + std::to_string(bytes) + " bytes of "
                   + samples + ")";
        throw Error(path, "file too small: expected at least " + need + ", found "
                              + std::to_string(size) + " bytes");
    }
    DenseVolume vol;
    vol.values = detail::decodeArray(path, opt.offset, opt.type, opt.endian, opt.dims,
                                     opt.axes == Axes::XYZ, interrupter);
    vol.dims = {{std::size_t(opt.dims[0]), std::size_t(opt.dims[1]), std::size_t(opt.dims[2])}};
    vol.sourceFile = path;
    vol.sourceFormat = "raw";
    vol.sourceType = scalarTypeName(opt.type);
    return vol;
}

} // namespace splinevdb
