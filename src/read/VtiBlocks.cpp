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

namespace {

/// An uncompressed array: its byte count header (it must state @a expected bytes), then the bytes.
std::string readPlainBytes(Reader& r, const std::string& what, u64 expected,
                           const std::string& sizeText)
{
    const std::string& path = r.path;
    ByteSource& src = r.src;
    const u64 n = r.readWord("byte count header");
    if (n != expected)
        throw Error(path, what + ": the header says " + std::to_string(n) + " bytes, expected "
                              + std::to_string(expected) + " for " + sizeText);
    if (src.remaining() < n)
        throw Error(path, what + ": " + std::to_string(n)
                              + " bytes are stated, the file holds at most "
                              + std::to_string(src.remaining()) + ": the file is truncated");
    std::string out(std::size_t(n), '\0');
    if (!src.read(reinterpret_cast<unsigned char*>(&out[0]), n))
        throw Error(path, what + ": the data end before its " + std::to_string(n)
                              + " bytes: the file is truncated");
    return out;
}

/// vtkZLibDataCompressor's header: [block count][block size][last block size][compressed size of
/// each block], checked against the @a expected uncompressed bytes and the bytes left in the file.
struct ZlibHeader {
    u64 blocks = 0, blockSize = 0, last = 0; ///< last: the uncompressed size of the last block
    std::vector<u64> sizes;                  ///< the compressed size of each block
    std::string text;                        ///< the header for messages
};

ZlibHeader readZlibHeader(Reader& r, const std::string& what, u64 expected,
                          const std::string& sizeText)
{
    const std::string& path = r.path;
    ByteSource& src = r.src;
    ZlibHeader z;
    z.blocks = r.readWord("compression header");
    z.blockSize = r.readWord("compression header");
    const u64 lastSize = r.readWord("compression header");
    const u64 blocks = z.blocks, blockSize = z.blockSize;
    z.last = lastSize == 0 ? blockSize : lastSize;
    z.text = "the compression header (" + std::to_string(blocks) + " blocks of "
             + std::to_string(blockSize) + " bytes, the last " + std::to_string(lastSize) + ")";
    bool consistent = lastSize <= blockSize;
    if (blocks == 0)
        consistent = consistent && expected == 0;
    else if (consistent) {
        consistent = blockSize > 0 && blocks - 1 <= expected / blockSize;
        consistent = consistent && (blocks - 1) * blockSize <= expected
                     && expected - (blocks - 1) * blockSize == z.last;
    }
    if (!consistent)
        throw Error(path, what + ": " + z.text + " does not add up to the "
                              + std::to_string(expected) + " bytes of " + sizeText
                              + ": expected (blocks - 1) x block size + last = "
                              + std::to_string(expected));
    if (blocks > src.remaining() / r.word)
        throw Error(path, what + ": " + z.text
                              + " lists more block sizes than the file holds: the file is "
                                "truncated or the header is wrong");
    z.sizes.resize(static_cast<std::size_t>(blocks));
    u64 total = 0;
    for (u64& s : z.sizes) {
        s = r.readWord("compressed block sizes");
        if (s > src.remaining() || total > src.remaining() - s)
            throw Error(path,
                        what + ": the compressed blocks take more than the "
                            + std::to_string(src.remaining())
                            + " bytes left in the file: it is truncated or the header is wrong");
        total += s;
    }
    detail::checkDeflateCanHold(path, total, expected, what + ": its compressed data", z.text);
    return z;
}

/// The blocks of @a z inflated into @a expected bytes.
std::string inflateBlocks(Reader& r, const std::string& what, const ZlibHeader& z, u64 expected)
{
    const std::string& path = r.path;
    std::string out(std::size_t(expected), '\0');
    std::vector<unsigned char> packed;
    u64 at = 0;
    for (u64 b = 0; b < z.blocks; ++b) {
        packed.resize(std::size_t(z.sizes[std::size_t(b)]));
        if (!r.src.read(packed.data(), packed.size()))
            throw Error(path, what + ": the data end inside compressed block " + std::to_string(b)
                                  + ": the file is truncated");
        const u64 want = b + 1 == z.blocks ? z.last : z.blockSize;
        uLongf got = uLongf(want);
        const int rc = uncompress(reinterpret_cast<Bytef*>(&out[std::size_t(at)]), &got,
                                  packed.data(), uLong(packed.size()));
        if (rc != Z_OK || got != want)
            throw Error(path, what + ": compressed block " + std::to_string(b) + " of "
                                  + std::to_string(z.blocks) + " is corrupt (zlib: "
                                  + (rc == Z_OK           ? std::to_string(got) + " bytes"
                                     : rc == Z_BUF_ERROR  ? "more data than the block size"
                                     : rc == Z_DATA_ERROR ? "not zlib data"
                                                          : std::to_string(rc))
                                  + "): expected " + std::to_string(want) + " bytes");
        at += want;
    }
    return out;
}

} // namespace

/// The @a expected bytes of the array, uncompressed.
std::string readArrayBytes(const std::string& path, ByteSource& src, const Parse& p,
                           const ArrayDesc& a, u64 expected, const std::string& sizeText)
{
    Reader r{path, src, p.headerType == "UInt64" ? std::size_t(8) : std::size_t(4),
             (p.byteOrder == "BigEndian") == hostLittle(), a.info.name};
    const std::string what = "array " + a.info.name;
    if (p.compressor.empty()) return readPlainBytes(r, what, expected, sizeText);
    const ZlibHeader z = readZlibHeader(r, what, expected, sizeText);
    return inflateBlocks(r, what, z, expected);
}

/// Converts component @a comp of @a n tuples of @a ncomp elements of type @a t to floats.
void decodeComponent(const std::string& path, const unsigned char* src, u64 n, u64 ncomp, u64 comp,
                     const VtkType& t, bool big, float* dst)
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
