// NumPy arrays in and out of `splinevdb sample` (PointNpy.h).
#include "PointNpy.h"

#include <splinevdb/read/NpyReader.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/util/Heap.h>
#include <splinevdb/write/GridFile.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <ostream>

namespace splinevdb {
namespace pointnpy {

namespace {

constexpr std::size_t kGrain = 1 << 14; // rows per task of the conversions

std::string shapeText(const std::vector<std::uint64_t>& s)
{
    std::string t = "(";
    for (std::size_t n = 0; n < s.size(); ++n) t += (n ? ", " : "") + std::to_string(s[n]);
    return t + (s.size() == 1 ? ",)" : ")");
}

bool hostIsLittleEndian()
{
    const std::uint16_t one = 1;
    unsigned char b;
    std::memcpy(&b, &one, 1);
    return b == 1;
}

/// Element @a k of the raw array as a double: @a size bytes, swapped when @a swap.
template <typename T> double element(const unsigned char* raw, std::size_t k, bool swap)
{
    unsigned char b[sizeof(T)];
    std::memcpy(b, raw + k * sizeof(T), sizeof(T));
    if (swap) std::reverse(b, b + sizeof(T));
    T v;
    std::memcpy(&v, b, sizeof(T));
    return double(v);
}

template <typename T>
void convert(const unsigned char* raw, std::size_t n, bool fortran, bool swap, openvdb::Vec3d* out)
{
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, n, kGrain),
        [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i)
                for (int c = 0; c < 3; ++c)
                    out[i][c] = element<T>(
                        raw, fortran ? std::size_t(c) * n + i : 3 * i + std::size_t(c), swap);
        });
}

std::size_t elementBytes(ScalarType t)
{
    switch (t) {
    case ScalarType::U8:
    case ScalarType::I8:
        return 1;
    case ScalarType::U16:
    case ScalarType::I16:
        return 2;
    case ScalarType::U32:
    case ScalarType::I32:
    case ScalarType::F32:
        return 4;
    default:
        return 8;
    }
}

} // namespace

bool isNpyPath(const std::string& path)
{
    std::string ext = std::filesystem::path(path).extension().string();
    for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
    return ext == ".npy";
}

std::vector<openvdb::Vec3d> readPoints(const std::string& path)
{
    const NpyHeader h = readNpyHeader(path);
    const bool one = h.shape.size() == 1 && h.shape[0] == 3;
    if (!one && !(h.shape.size() == 2 && h.shape[1] == 3))
        throw Error(path, "array of shape " + shapeText(h.shape)
                              + ": expected points of shape (N, 3), rows x, y, z");
    const std::uint64_t n = one ? 1 : h.shape[0];
    const std::size_t size = elementBytes(h.type);
    std::error_code ec;
    const std::uint64_t fileBytes = std::filesystem::file_size(path, ec);
    if (ec) throw Error(path, "cannot read its size: " + ec.message());
    if (n > (fileBytes - h.dataOffset) / (3 * size))
        throw Error(path, "truncated: shape " + shapeText(h.shape) + " needs "
                              + std::to_string(n * 3 * size) + " bytes of data, the file holds "
                              + std::to_string(fileBytes - h.dataOffset));
    std::vector<openvdb::Vec3d> points(n);
    if (n == 0) return points;
    LargeBuffer raw(n * 3 * size);
    std::ifstream in(path, std::ios::binary);
    in.seekg(std::streamoff(h.dataOffset));
    in.read(raw.as<char>(), std::streamsize(n * 3 * size));
    if (!in) throw Error(path, std::string("cannot read the points: ") + std::strerror(errno));
    const bool swap = (h.endian == Endian::Little) != hostIsLittleEndian() && size > 1;
    const auto* b = raw.as<unsigned char>();
    openvdb::Vec3d* out = points.data();
    const bool f = h.fortranOrder && !one;
    switch (h.type) {
    case ScalarType::U8:
        convert<std::uint8_t>(b, n, f, swap, out);
        break;
    case ScalarType::I8:
        convert<std::int8_t>(b, n, f, swap, out);
        break;
    case ScalarType::U16:
        convert<std::uint16_t>(b, n, f, swap, out);
        break;
    case ScalarType::I16:
        convert<std::int16_t>(b, n, f, swap, out);
        break;
    case ScalarType::U32:
        convert<std::uint32_t>(b, n, f, swap, out);
        break;
    case ScalarType::I32:
        convert<std::int32_t>(b, n, f, swap, out);
        break;
    case ScalarType::F32:
        convert<float>(b, n, f, swap, out);
        break;
    default:
        convert<double>(b, n, f, swap, out);
        break;
    }
    return points;
}

void writeSamples(const std::string& path, const float* values, const float* gradients,
                  std::size_t n)
{
    std::string header = std::string("{'descr': '") + (hostIsLittleEndian() ? '<' : '>')
                         + "f4', 'fortran_order': False, 'shape': (" + std::to_string(n)
                         + ", 4), }";
    // Format 1.0: magic, version, a 2-byte length; the data starts at a multiple of 64 bytes.
    const std::size_t total = (10 + header.size() + 1 + 63) / 64 * 64;
    header.append(total - 10 - header.size() - 1, ' ');
    header += '\n';
    const std::size_t len = header.size();
    const char pre[10] = {'\x93', 'N', 'U', 'M', 'P', 'Y', 1, 0, char(len & 0xff), char(len >> 8)};
    LargeBuffer rows(std::max<std::size_t>(n, 1) * 4 * sizeof(float));
    float* r = rows.as<float>();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain),
                      [&](const tbb::blocked_range<std::size_t>& b) {
                          for (std::size_t i = b.begin(); i != b.end(); ++i) {
                              r[4 * i] = values[i];
                              for (int c = 0; c < 3; ++c)
                                  r[4 * i + 1 + std::size_t(c)] = gradients[3 * i + std::size_t(c)];
                          }
                      });
    writeFileAtomic(path, [&](std::ostream& os) {
        os.write(pre, sizeof pre);
        os.write(header.data(), std::streamsize(header.size()));
        os.write(rows.as<char>(), std::streamsize(n * 4 * sizeof(float)));
    });
}

} // namespace pointnpy
} // namespace splinevdb
