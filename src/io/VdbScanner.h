/// @file VdbScanner.h
/// @brief Internal to io/: the bounded reader of a memory-mapped .vdb file and the byte-level
/// helpers the structure check (VdbStructure.cpp) and the tree walk (VdbTree.cpp) share.
#pragma once

#include <splinevdb/util/Error.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>

namespace splinevdb {
namespace detail {

/// The little-endian uint32 at @a p.
inline std::uint32_t le32(const unsigned char* p)
{
    return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16
           | std::uint32_t(p[3]) << 24;
}

/// The sizes in a blosc frame's 16-byte header (version, versionlz, flags, typesize, then
/// nbytes, blocksize and cbytes): blosc trusts them, so callers compare them with the block.
struct BloscSizes {
    std::uint32_t nbytes; ///< uncompressed bytes
    std::uint32_t cbytes; ///< compressed bytes, header included
};
inline BloscSizes bloscSizes(const unsigned char* header)
{
    return {le32(header + 4), le32(header + 12)};
}

/// Reads little-endian integers, byte runs and length-prefixed strings from a mapped file,
/// bounded by the current section's end (at most the file size).
class Scanner
{
public:
    Scanner(const std::string& path, const unsigned char* data, std::uint64_t size)
        : mPath(path), mData(data), mSize(size), mEnd(size)
    {}
    template <typename T> T read(const std::string& what)
    {
        const unsigned char* b = bytes(sizeof(T), what);
        std::uint64_t v = 0;
        for (std::size_t n = 0; n < sizeof(T); ++n) v |= std::uint64_t(b[n]) << (8 * n);
        return static_cast<T>(v);
    }
    /// @a n bytes at the current position, which moves past them.
    const unsigned char* bytes(std::uint64_t n, const std::string& what)
    {
        need(n, what);
        const unsigned char* p = mData + mPos;
        mPos += n;
        return p;
    }
    void skip(std::uint64_t n, const std::string& what)
    {
        need(n, what);
        mPos += n;
    }
    /// Fails unless @a n more bytes lie within the section; the position stays.
    void require(std::uint64_t n, const std::string& what) const { need(n, what); }
    /// A length-prefixed string of at most @a maxLen bytes (longer ones are skipped and read as
    /// "").
    std::string readString(const std::string& what, std::uint32_t maxLen)
    {
        const std::uint32_t n = read<std::uint32_t>(what);
        const unsigned char* p = bytes(n, what);
        if (n > maxLen) return std::string();
        return std::string(reinterpret_cast<const char*>(p), n);
    }
    void seek(std::uint64_t pos, const std::string& what)
    {
        if (pos > mSize) truncated(what);
        mPos = pos;
    }
    [[noreturn]] void truncated(const std::string& what) const
    {
        if (mEnd < mSize)
            throw Error(mPath, "corrupt VDB file: " + what
                                   + " extends past its section's end (byte " + std::to_string(mEnd)
                                   + " of the " + std::to_string(mSize) + "-byte file)");
        throw Error(mPath, "truncated or corrupt VDB file: " + what
                               + " extends past the end of the " + std::to_string(mSize)
                               + "-byte file");
    }
    [[noreturn]] void corrupt(const std::string& what) const
    {
        throw Error(mPath, "corrupt VDB file: " + what + " (at byte " + std::to_string(mPos) + ")");
    }
    /// Reads may not pass byte @a end (at most the file size) until the next limit().
    void limit(std::uint64_t end) { mEnd = std::min(end, mSize); }
    std::uint64_t pos() const { return mPos; }
    std::uint64_t size() const { return mSize; }
    const std::string& path() const { return mPath; }

private:
    void need(std::uint64_t n, const std::string& what) const
    {
        if (n > mEnd || mPos > mEnd - n) truncated(what);
    }
    const std::string& mPath;
    const unsigned char* mData;
    std::uint64_t mSize;
    std::uint64_t mPos = 0;
    std::uint64_t mEnd;
};

/// Set bits in @a n bytes of a node mask.
inline std::uint32_t popcount(const unsigned char* p, std::size_t n)
{
    std::uint32_t c = 0;
    for (std::size_t i = 0; i + 8 <= n; i += 8) {
        std::uint64_t w;
        std::memcpy(&w, p + i, 8);
        c += std::uint32_t(__builtin_popcountll(w));
    }
    return c;
}

/// Fails unless each of @a n bytes is 0 or 1: OpenVDB reads them into bools (any other byte is
/// undefined behaviour, found by fuzz_vdb under UBSan).
inline void checkBools(Scanner& in, const unsigned char* p, std::uint64_t n,
                       const std::string& what)
{
    for (std::uint64_t i = 0; i < n; ++i)
        if (p[i] > 1)
            in.corrupt(what + " holds byte " + std::to_string(p[i])
                       + " where a bool (0 or 1) is stored");
}

} // namespace detail
} // namespace splinevdb
