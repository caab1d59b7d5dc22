// The data of a .vti array: uncompressed or vtkZLibDataCompressor blocks, and the conversion of
// one component to floats.
#include "VtiFormat.h"

#include <zlib.h>

#include <algorithm>

namespace splinevdb {
namespace detail {
namespace vti {

bool hostLittle()
{
    const std::uint16_t one = 1;
    unsigned char b;
    std::memcpy(&b, &one, 1);
    return b == 1;
}

/// The @a expected bytes of the array, uncompressed.
std::string readArrayBytes(const std::string& path, ByteSource& src, const Parse& p, const ArrayDesc& a, u64 expected,
                           const std::string& sizeText)
{
    Reader r{path, src, p.headerType == "UInt64" ? std::size_t(8) : std::size_t(4),
             (p.byteOrder == "BigEndian") == hostLittle(), a.info.name};
    const std::string what = "array " + a.info.name;
    std::string out;
    if (p.compressor.empty()) {
        const u64 n = r.readWord("byte count header");
        if (n != expected)
            throw Error(path, what + ": the header says " + std::to_string(n) + " bytes, expected " + std::to_string(expected)
                                  + " for " + sizeText);
        if (src.remaining() < n)
            throw Error(path, what + ": " + std::to_string(n) + " bytes are stated, the file holds at most "
                                  + std::to_string(src.remaining()) + ": the file is truncated");
        out.resize(std::size_t(n));
        if (!src.read(reinterpret_cast<unsigned char*>(&out[0]), n))
            throw Error(path, what + ": the data end before its " + std::to_string(n) + " bytes: the file is truncated");
        return out;
    }
    // vtkZLibDataCompressor: [block count][block size][last block size][compressed size of each block], then the blocks.
    const u64 blocks = r.readWord("compression header"), blockSize = r.readWord("compression header"),
              lastSize = r.readWord("compression header");
    const u64 last = lastSize == 0 ? blockSize : lastSize;
    const std::string header = "the compression header (" + std::to_string(blocks) + " blocks of " + std::to_string(blockSize)
                               + " bytes, the last " + std::to_string(lastSize) + ")";
    bool consistent = lastSize <= blockSize;
    if (blocks == 0) consistent = consistent && expected == 0;
    else if (consistent) {
        consistent = blockSize > 0 && blocks - 1 <= expected / blockSize;
        consistent = consistent && (blocks - 1) * blockSize <= expected && expected - (blocks - 1) * blockSize == last;
    }
    if (!consistent)
        throw Error(path, what + ": " + header + " does not add up to the " + std::to_string(expected) + " bytes of " + sizeText
                              + ": expected (blocks - 1) x block size + last = " + std::to_string(expected));
    if (blocks > src.remaining() / r.word)
        throw Error(path, what + ": " + header + " lists more block sizes than the file holds: the file is truncated or the header is wrong");
    std::vector<u64> sizes(static_cast<std::size_t>(blocks));
    u64 total = 0;
    for (u64& s : sizes) {
        s = r.readWord("compressed block sizes");
        if (s > src.remaining() || total > src.remaining() - s)
            throw Error(path, what + ": the compressed blocks take more than the " + std::to_string(src.remaining())
                                  + " bytes left in the file: it is truncated or the header is wrong");
        total += s;
    }
    detail::checkDeflateCanHold(path, total, expected, what + ": its compressed data", header);
    out.resize(std::size_t(expected));
    std::vector<unsigned char> packed;
    u64 at = 0;
    for (u64 b = 0; b < blocks; ++b) {
        packed.resize(std::size_t(sizes[std::size_t(b)]));
        if (!src.read(packed.data(), packed.size()))
            throw Error(path, what + ": the data end inside compressed block " + std::to_string(b) + ": the file is truncated");
        const u64 want = b + 1 == blocks ? last : blockSize;
        uLongf got = uLongf(want);
        const int rc = uncompress(reinterpret_cast<Bytef*>(&out[std::size_t(at)]), &got, packed.data(), uLong(packed.size()));
        if (rc != Z_OK || got != want)
            throw Error(path, what + ": compressed block " + std::to_string(b) + " of " + std::to_string(blocks) + " is corrupt (zlib: "
                                  + (rc == Z_OK ? std::to_string(got) + " bytes" : rc == Z_BUF_ERROR ? "more data than the block size"
                                     : rc == Z_DATA_ERROR ? "not zlib data" : std::to_string(rc)) + "): expected " + std::to_string(want) + " bytes");
        at += want;
    }
    return out;
}

/// Converts component @a comp of @a n tuples of @a ncomp elements of type @a t to floats.
void decodeComponent(const std::string& path, const unsigned char* src, u64 n, u64 ncomp, u64 comp, const VtkType& t,
                     bool big, float* dst)
{
    const Endian endian = big ? Endian::Big : Endian::Little;
    if (t.scalar && ncomp == 1) {
        detail::decodeBuffer(path, src, std::size_t(n), *t.scalar, endian, dst);
        return;
    }
    const bool swap = big == hostLittle();
    for (u64 v = 0; v < n; ++v) {
        const unsigned char* e = src + (v * ncomp + comp) * t.size;
        if (t.scalar) {
            detail::decodeBuffer(path, e, 1, *t.scalar, endian, dst + v);
            continue;
        }
        unsigned char b[8];
        std::memcpy(b, e, 8);
        if (swap) std::reverse(b, b + 8);
        if (t.isSigned) {
            std::int64_t x;
            std::memcpy(&x, b, 8);
            dst[v] = float(x);
        } else {
            u64 x;
            std::memcpy(&x, b, 8);
            dst[v] = float(x);
        }
    }
}

} // namespace vti
} // namespace detail
} // namespace splinevdb
