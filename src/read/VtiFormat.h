// Private to read/: the parts of the VTK ImageData (.vti) reader shared by its XML walk
// (VtiXml.cpp), its data blocks (VtiBlocks.cpp) and the reader itself (VtkImageReader.cpp):
// element types, what the XML says, byte sources for base64 text and raw appended data, the
// block-size header of compressed data (docs/formats.md).
#pragma once

#include "ArrayDecode.h"

#include <splinevdb/read/VtkImageReader.h>
#include <splinevdb/util/Error.h>

#include <expat.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace splinevdb {
namespace detail {
namespace vti {

using u64 = std::uint64_t;

/// A VTK element type: its name, size, and the ScalarType that decodes it (none for 64-bit
/// integers).
struct VtkType {
    const char* vtk;
    const char* name; // splinevdb's short name
    std::size_t size;
    std::optional<ScalarType> scalar;
    bool isSigned;
};

/// The element type named @a name (VTK's type attribute), or null.
const VtkType* findType(const std::string& name);

struct ArrayDesc {
    VtiArrayInfo info;
    u64 offset = 0; // appended: offset after the '_' marker
    bool hasOffset = false;
    int line = 0;
};

/// What the XML part of the file says; filled by the expat handlers.
struct Parse {
    std::string path;
    std::string error;  // first problem found by a handler (handlers cannot throw through expat)
    std::string wanted; // --array, "" = the first point array
    std::vector<std::string> stack;
    bool sawVtkFile = false, sawImageData = false;
    std::string byteOrder = "LittleEndian", headerType = "UInt32", compressor;
    std::array<double, 6> whole{};
    std::array<double, 3> origin{{0, 0, 0}}, spacing{{1, 1, 1}};
    std::array<double, 9> direction{{1, 0, 0, 0, 1, 0, 0, 0, 1}};
    bool hasWhole = false;
    int pieces = 0;
    std::array<double, 6> pieceExtent{};
    bool hasPieceExtent = false;
    std::vector<ArrayDesc> arrays;
    int section = 0;      // 1 in PointData, 2 in CellData of the (first) piece
    long collecting = -1; // index into arrays whose character data is kept
    long selected = -1;
    std::string text;      // the kept character data
    bool appended = false; // reached <AppendedData>
    std::string appendedEncoding;
    u64 appendedTagAt = 0; // byte index of "<AppendedData"
    XML_Parser parser = nullptr;

    void fail(const std::string& what)
    {
        if (error.empty()) error = what;
        XML_StopParser(parser, XML_FALSE);
    }
};

/// Parses the XML of @a file up to <AppendedData> (or its end) into @a p.
/// @throws splinevdb::Error naming p.path.
void parseXml(Parse& p, std::FILE* file, u64 fileSize);

/// "name (type[, N components])" of the point (or cell) arrays, comma-separated.
std::string arrayList(const std::vector<ArrayDesc>& arrays, bool point);

struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
};

/// Opens and parses @a path (its size into @a size); leaves the file open for the data.
std::unique_ptr<std::FILE, FileCloser> openAndParse(const std::string& path, Parse& p, u64& size);

/// The bytes of one array, read in order: from memory (base64 text) or the file (raw appended).
class ByteSource
{
public:
    virtual ~ByteSource() = default;
    /// Fills @a n bytes at @a dst; false when the data end first.
    virtual bool read(unsigned char* dst, u64 n) = 0;
    /// The most bytes that can still be read.
    virtual u64 remaining() const = 0;
};

/// Base64 text decoded quad by quad: VTK encodes a header and its data as separate streams, each
/// padded with '=', so a padded quad may sit in the middle. Whitespace is skipped.
class Base64Source : public ByteSource
{
public:
    Base64Source(const char* text, std::size_t size, std::string path)
        : mText(text), mSize(size), mPath(std::move(path))
    {}
    bool read(unsigned char* dst, u64 n) override
    {
        while (n > 0) {
            if (mHave == mUsed && !next()) return false;
            const u64 take = std::min<u64>(n, mHave - mUsed);
            std::memcpy(dst, mQuad + mUsed, std::size_t(take));
            mUsed += unsigned(take);
            dst += take;
            n -= take;
        }
        return true;
    }
    u64 remaining() const override { return (u64(mSize - mPos) / 4 + 1) * 3 + (mHave - mUsed); }

private:
    static int value(unsigned char c)
    {
        if (c >= 'A' && c <= 'Z') return c - 'A';
        if (c >= 'a' && c <= 'z') return c - 'a' + 26;
        if (c >= '0' && c <= '9') return c - '0' + 52;
        if (c == '+') return 62;
        if (c == '/') return 63;
        return -1;
    }
    bool next()
    {
        int v[4];
        int got = 0, pad = 0;
        while (got < 4 && mPos < mSize) {
            const unsigned char c = static_cast<unsigned char>(mText[mPos++]);
            if (std::isspace(c)) continue;
            if (c == '=') {
                if (got < 2)
                    throw Error(mPath, "base64 data: '=' at character " + std::to_string(mPos - 1)
                                           + " cuts a group short: expected base64 text");
                v[got++] = 0;
                ++pad;
                continue;
            }
            if (pad)
                throw Error(mPath,
                            "base64 data: text after the '=' padding inside a group at character "
                                + std::to_string(mPos - 1));
            const int x = value(c);
            if (x < 0)
                throw Error(mPath,
                            std::string("base64 data: character '")
                                + (std::isprint(c) ? std::string(1, char(c))
                                                   : "\\x" + std::to_string(int(c)))
                                + "' at character " + std::to_string(mPos - 1)
                                + " of the array's data: expected base64 text (A-Z a-z 0-9 + / =)");
            v[got++] = x;
        }
        if (got == 0) return false;
        if (got < 4)
            throw Error(
                mPath, "base64 data end inside a group of four characters: the data are cut short");
        const std::uint32_t bits = std::uint32_t(v[0]) << 18 | std::uint32_t(v[1]) << 12
                                   | std::uint32_t(v[2]) << 6 | std::uint32_t(v[3]);
        mQuad[0] = static_cast<unsigned char>(bits >> 16);
        mQuad[1] = static_cast<unsigned char>(bits >> 8);
        mQuad[2] = static_cast<unsigned char>(bits);
        mHave = unsigned(3 - pad);
        mUsed = 0;
        return true;
    }
    const char* mText;
    std::size_t mSize, mPos = 0;
    std::string mPath;
    unsigned char mQuad[3] = {0, 0, 0};
    unsigned mHave = 0, mUsed = 0;
};

/// Raw appended bytes straight from the file.
class FileSource : public ByteSource
{
public:
    FileSource(std::FILE* f, u64 pos, u64 end) : mFile(f), mPos(pos), mEnd(end) {}
    bool read(unsigned char* dst, u64 n) override
    {
        if (n > remaining()) return false;
        if (::fseeko(mFile, off_t(mPos), SEEK_SET) != 0) return false;
        if (std::fread(dst, 1, std::size_t(n), mFile) != std::size_t(n)) return false;
        mPos += n;
        return true;
    }
    u64 remaining() const override { return mEnd > mPos ? mEnd - mPos : 0; }
    u64 position() const { return mPos; }

private:
    std::FILE* mFile;
    u64 mPos, mEnd;
};

/// True on a little-endian host.
bool hostLittle();

/// The block sizes header of compressed data or the byte count of uncompressed data.
struct Reader {
    const std::string& path;
    ByteSource& src;
    std::size_t word; // 4 or 8
    bool swap;
    std::string arrayName;

    u64 readWord(const std::string& what)
    {
        unsigned char b[8];
        if (!src.read(b, word))
            throw Error(path, "array " + arrayName + ": the data end inside the " + what
                                  + ": the file is truncated");
        if (swap) std::reverse(b, b + word);
        if (word == 4) {
            std::uint32_t v;
            std::memcpy(&v, b, 4);
            return v;
        }
        u64 v;
        std::memcpy(&v, b, 8);
        return v;
    }
};

/// The @a expected bytes of the array, uncompressed (zlib blocks inflated, bounds checked).
std::string readArrayBytes(const std::string& path, ByteSource& src, const Parse& p,
                           const ArrayDesc& a, u64 expected, const std::string& sizeText);

/// Converts component @a comp of @a n tuples of @a ncomp elements of type @a t to floats.
void decodeComponent(const std::string& path, const unsigned char* src, u64 n, u64 ncomp, u64 comp,
                     const VtkType& t, bool big, float* dst);

} // namespace vti
} // namespace detail
} // namespace splinevdb
