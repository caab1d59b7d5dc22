// Element type names and the decoding of file arrays into x-fastest floats.
#include "ArrayDecode.h"

#include <splinevdb/read/ArrayLayout.h>
#include <splinevdb/util/Error.h>

#include <tbb/blocked_range2d.h>
#include <tbb/parallel_for.h>

#include <cerrno>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <sstream>

namespace splinevdb {

namespace {
constexpr const char* kTypeNames[] = {"u8", "i8", "u16", "i16", "u32", "i32", "f32", "f64"};
constexpr std::size_t kTypeSizes[] = {1, 1, 2, 2, 4, 4, 4, 8};
} // namespace

const char* scalarTypeName(ScalarType t) { return kTypeNames[int(t)]; }
std::size_t scalarTypeSize(ScalarType t) { return kTypeSizes[int(t)]; }

ScalarType parseScalarType(const std::string& name)
{
    for (int n = 0; n < 8; ++n)
        if (name == kTypeNames[n]) return ScalarType(n);
    throw Error("unknown element type '" + name
                + "': expected one of u8, i8, u16, i16, u32, i32, f32, f64");
}

const char* endianName(Endian e) { return e == Endian::Little ? "little" : "big"; }

Endian parseEndian(const std::string& name)
{
    if (name == "little") return Endian::Little;
    if (name == "big") return Endian::Big;
    throw Error("unknown byte order '" + name + "': expected little or big");
}

const char* axesName(Axes a) { return a == Axes::ZYX ? "zyx" : "xyz"; }

Axes parseAxes(const std::string& name)
{
    if (name == "zyx") return Axes::ZYX;
    if (name == "xyz") return Axes::XYZ;
    throw Error("unknown axis order '" + name
                + "': expected zyx (shape (nz,ny,nx), x fastest) or xyz (array indexed [x][y][z])");
}

namespace detail {

std::string dimsText(const std::array<std::uint64_t, 3>& d)
{
    return std::to_string(d[0]) + " x " + std::to_string(d[1]) + " x " + std::to_string(d[2]);
}

std::uint64_t deflateExpansionBound(std::uint64_t packed)
{
    constexpr std::uint64_t kRatio = 1032, kAllowance = 4096;
    if (packed > (std::numeric_limits<std::uint64_t>::max() - kAllowance) / kRatio)
        return std::numeric_limits<std::uint64_t>::max();
    return packed * kRatio + kAllowance;
}

void checkDeflateCanHold(const std::string& path, std::uint64_t packed, std::uint64_t need,
                         const std::string& what, const std::string& header)
{
    if (need > deflateExpansionBound(packed))
        throw Error(path, what + " is " + std::to_string(packed)
                              + " bytes, which deflate can expand to at most "
                              + std::to_string(deflateExpansionBound(packed)) + " bytes, but "
                              + header + " needs " + std::to_string(need)
                              + ": the file is truncated or the header is wrong");
}

std::uint64_t fileSize(const std::string& path)
{
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (ec || !fs::exists(st)) throw Error(path, "no such file: expected an existing input file");
    if (fs::is_directory(st)) throw Error(path, "is a directory: expected a file");
    const std::uintmax_t size = fs::file_size(path, ec);
    if (ec) throw Error(path, "cannot read its size: " + ec.message());
    return std::uint64_t(size);
}

namespace {

template <typename T> T load(const unsigned char* p, bool swap)
{
    unsigned char b[sizeof(T)];
    if (swap) {
        for (std::size_t n = 0; n < sizeof(T); ++n) b[n] = p[sizeof(T) - 1 - n];
    } else {
        std::memcpy(b, p, sizeof(T));
    }
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
}

template <typename T> void convert(const unsigned char* src, std::size_t n, bool swap, float* dst)
{
    for (std::size_t m = 0; m < n; ++m)
        dst[m] = static_cast<float>(load<T>(src + m * sizeof(T), swap));
}

bool hostIsLittle()
{
    const std::uint16_t one = 1;
    unsigned char b;
    std::memcpy(&b, &one, 1);
    return b == 1;
}

/// Converts the @a n elements of @a type at @a src to floats at @a dst, swapping their bytes when
/// @a swap; an F64 value beyond the float range is an Error naming @a path and where(m), the place
/// of element m.
template <typename Where>
void decodeElements(const std::string& path, const unsigned char* src, std::size_t n,
                    ScalarType type, bool swap, float* dst, const Where& where)
{
    switch (type) {
    case ScalarType::U8:
        convert<std::uint8_t>(src, n, swap, dst);
        break;
    case ScalarType::I8:
        convert<std::int8_t>(src, n, swap, dst);
        break;
    case ScalarType::U16:
        convert<std::uint16_t>(src, n, swap, dst);
        break;
    case ScalarType::I16:
        convert<std::int16_t>(src, n, swap, dst);
        break;
    case ScalarType::U32:
        convert<std::uint32_t>(src, n, swap, dst);
        break;
    case ScalarType::I32:
        convert<std::int32_t>(src, n, swap, dst);
        break;
    case ScalarType::F32:
        convert<float>(src, n, swap, dst);
        break;
    case ScalarType::F64:
        for (std::size_t m = 0; m < n; ++m) {
            const double v = load<double>(src + m * 8, swap);
            if (std::isfinite(v) && std::abs(v) > double(FLT_MAX)) {
                std::ostringstream s;
                s.precision(17);
                s << "value " << v << " at " << where(m)
                  << " is beyond the float range: expected |value| <= " << double(FLT_MAX);
                throw Error(path, s.str());
            }
            dst[m] = static_cast<float>(v);
        }
        break;
    }
}

/// decodeElements() of the elements from number @a first on of the file's order (x fastest, or z
/// fastest with @a zFastest) of a @a dims volume, naming the voxel of a value out of range.
void decodeChunk(const std::string& path, const unsigned char* src, std::size_t n, ScalarType type,
                 bool swap, float* dst, std::size_t first, const std::array<std::uint64_t, 3>& dims,
                 bool zFastest)
{
    decodeElements(path, src, n, type, swap, dst, [&](std::size_t m) {
        const std::size_t f = first + m;
        std::size_t i, j, k;
        if (zFastest) {
            k = f % dims[2];
            j = (f / dims[2]) % dims[1];
            i = f / (dims[2] * dims[1]);
        } else {
            i = f % dims[0];
            j = (f / dims[0]) % dims[1];
            k = f / (dims[0] * dims[1]);
        }
        std::ostringstream s;
        s << "voxel (" << i << "," << j << "," << k << ")";
        return s.str();
    });
}

/// The @a dims volume @a fileOrder, indexed z + nz*(y + ny*x), as x + nx*(y + ny*z), transposed
/// in cache-friendly tiles.
std::vector<float> zFastestToXFastest(const std::vector<float>& fileOrder,
                                      const std::array<std::uint64_t, 3>& dims)
{
    const std::size_t nx = dims[0], ny = dims[1], nz = dims[2];
    std::vector<float> out(fileOrder.size());
    tbb::parallel_for(tbb::blocked_range2d<std::size_t>(0, nz, 32, 0, nx, 32),
                      [&](const tbb::blocked_range2d<std::size_t>& r) {
                          for (std::size_t y = 0; y < ny; ++y)
                              for (std::size_t z = r.rows().begin(); z != r.rows().end(); ++z)
                                  for (std::size_t x = r.cols().begin(); x != r.cols().end(); ++x)
                                      out[x + nx * (y + ny * z)] = fileOrder[z + nz * (y + ny * x)];
                      });
    return out;
}

} // namespace

std::vector<float> decodeArray(const std::string& path, std::uint64_t offset, ScalarType type,
                               Endian endian, const std::array<std::uint64_t, 3>& dims,
                               bool zFastest, openvdb::util::NullInterrupter* interrupter)
{
    const std::size_t count = std::size_t(dims[0] * dims[1] * dims[2]);
    const std::size_t esize = scalarTypeSize(type);
    const bool swap = esize > 1 && ((endian == Endian::Little) != hostIsLittle());

    std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"),
                                                         &std::fclose);
    if (!file) throw Error(path, std::string("cannot open for reading: ") + std::strerror(errno));
    if (::fseeko(file.get(), off_t(offset), SEEK_SET) != 0)
        throw Error(path,
                    "cannot seek to byte " + std::to_string(offset) + ": " + std::strerror(errno));

    std::vector<float> fileOrder(count);
    constexpr std::size_t chunk = std::size_t(1) << 20; // elements per read
    std::vector<unsigned char> buf(chunk * esize);
    if (interrupter) interrupter->start(("reading " + path).c_str());
    for (std::size_t done = 0; done < count;) {
        if (interrupter && interrupter->wasInterrupted(int(100.0 * double(done) / double(count)))) {
            interrupter->end();
            throw Error(path, "interrupted while reading");
        }
        const std::size_t n = std::min(chunk, count - done);
        const std::size_t got = std::fread(buf.data(), esize, n, file.get());
        if (got != n) {
            const std::string why =
                std::ferror(file.get()) ? std::strerror(errno) : "the file ended early";
            throw Error(path, "read failed after " + std::to_string(offset + (done + got) * esize)
                                  + " bytes: " + why);
        }
        decodeChunk(path, buf.data(), n, type, swap, fileOrder.data() + done, done, dims, zFastest);
        done += n;
    }
    if (interrupter) {
        interrupter->wasInterrupted(100);
        interrupter->end();
    }
    if (!zFastest) return fileOrder;
    return zFastestToXFastest(fileOrder, dims);
}

void decodeBuffer(const std::string& path, const unsigned char* src, std::size_t n, ScalarType type,
                  Endian endian, float* dst)
{
    const bool swap = scalarTypeSize(type) > 1 && ((endian == Endian::Little) != hostIsLittle());
    decodeElements(path, src, n, type, swap, dst,
                   [](std::size_t m) { return "element " + std::to_string(m); });
}

} // namespace detail
} // namespace splinevdb
