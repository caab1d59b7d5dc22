// VTK XML ImageData (.vti): the XML part parsed by expat, the data decoded here (base64, zlib blocks).
#include "ArrayDecode.h"

#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/read/VtkImageReader.h>
#include <splinevdb/util/Error.h>

#include <expat.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <sstream>

namespace splinevdb {

namespace {

using u64 = std::uint64_t;

/// A VTK element type: its name, size, and the ScalarType that decodes it (none for 64-bit integers).
struct VtkType {
    const char* vtk;
    const char* name; // splinevdb's short name
    std::size_t size;
    std::optional<ScalarType> scalar;
    bool isSigned;
};

const VtkType kTypes[] = {
    {"Int8", "i8", 1, ScalarType::I8, true},       {"UInt8", "u8", 1, ScalarType::U8, false},
    {"Int16", "i16", 2, ScalarType::I16, true},    {"UInt16", "u16", 2, ScalarType::U16, false},
    {"Int32", "i32", 4, ScalarType::I32, true},    {"UInt32", "u32", 4, ScalarType::U32, false},
    {"Int64", "i64", 8, std::nullopt, true},       {"UInt64", "u64", 8, std::nullopt, false},
    {"Float32", "f32", 4, ScalarType::F32, true},  {"Float64", "f64", 8, ScalarType::F64, true},
    // names of older files
    {"Char", "i8", 1, ScalarType::I8, true},       {"UnsignedChar", "u8", 1, ScalarType::U8, false},
};

const VtkType* findType(const std::string& name)
{
    for (const VtkType& t : kTypes)
        if (name == t.vtk) return &t;
    return nullptr;
}

struct ArrayDesc {
    VtiArrayInfo info;
    u64 offset = 0;        // appended: offset after the '_' marker
    bool hasOffset = false;
    int line = 0;
};

/// What the XML part of the file says; filled by the expat handlers.
struct Parse {
    std::string path;
    std::string error;        // first problem found by a handler (handlers cannot throw through expat)
    std::string wanted;       // --array, "" = the first point array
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
    int section = 0;          // 1 in PointData, 2 in CellData of the (first) piece
    long collecting = -1;     // index into arrays whose character data is kept
    long selected = -1;
    std::string text;         // the kept character data
    bool appended = false;    // reached <AppendedData>
    std::string appendedEncoding;
    u64 appendedTagAt = 0;    // byte index of "<AppendedData"
    XML_Parser parser = nullptr;

    void fail(const std::string& what)
    {
        if (error.empty()) error = what;
        XML_StopParser(parser, XML_FALSE);
    }
};

const char* attr(const XML_Char** atts, const char* name)
{
    for (int n = 0; atts[n]; n += 2)
        if (std::strcmp(atts[n], name) == 0) return atts[n + 1];
    return nullptr;
}

/// Exactly @a n finite numbers in @a text, else "" and @a why set.
template <std::size_t N>
bool numbersOf(const char* text, std::array<double, N>& out, std::string& why)
{
    std::istringstream in(text);
    std::string tok;
    std::size_t n = 0;
    while (in >> tok) {
        char* end = nullptr;
        const double v = std::strtod(tok.c_str(), &end);
        if (end == tok.c_str() || *end != '\0' || !std::isfinite(v)) {
            why = "'" + tok.substr(0, 40) + "' is not a finite number";
            return false;
        }
        if (n == N) {
            why = "more than " + std::to_string(N) + " numbers";
            return false;
        }
        out[n++] = v;
    }
    if (n != N) {
        why = std::to_string(n) + " numbers";
        return false;
    }
    return true;
}

void XMLCALL onStart(void* user, const XML_Char* name, const XML_Char** atts)
{
    Parse& p = *static_cast<Parse*>(user);
    const std::string el = name;
    const int line = int(XML_GetCurrentLineNumber(p.parser));
    const std::string at = "line " + std::to_string(line) + ": ";
    auto numbers = [&](const char* key, auto& out, bool required) {
        const char* v = attr(atts, key);
        if (!v) {
            if (required) p.fail(at + "<" + el + "> has no " + key + ": expected one");
            return false;
        }
        std::string why;
        if (!numbersOf(v, out, why)) {
            p.fail(at + "<" + el + " " + key + "=\"" + std::string(v).substr(0, 80) + "\">: " + why + ": expected "
                   + std::to_string(out.size()) + " finite numbers");
            return false;
        }
        return true;
    };
    const std::string parent = p.stack.empty() ? "" : p.stack.back();
    p.stack.push_back(el);
    if (p.stack.size() == 1) {
        if (el != "VTKFile") return p.fail(at + "the root element is <" + el.substr(0, 40) + ">: expected <VTKFile>");
        p.sawVtkFile = true;
        const char* type = attr(atts, "type");
        if (!type || std::strcmp(type, "ImageData") != 0)
            return p.fail(std::string("is a VTK XML file of type ") + (type ? std::string(type).substr(0, 40) : "(none)")
                          + ": expected type=\"ImageData\" (.vti); unstructured, polygonal and parallel (P...) files are not volumes");
        if (const char* b = attr(atts, "byte_order")) p.byteOrder = b;
        if (p.byteOrder != "LittleEndian" && p.byteOrder != "BigEndian")
            return p.fail(at + "byte_order=\"" + p.byteOrder.substr(0, 40) + "\": expected LittleEndian or BigEndian");
        if (const char* h = attr(atts, "header_type")) p.headerType = h;
        if (p.headerType != "UInt32" && p.headerType != "UInt64")
            return p.fail(at + "header_type=\"" + p.headerType.substr(0, 40) + "\": expected UInt32 or UInt64");
        if (const char* c = attr(atts, "compressor")) p.compressor = c;
        if (!p.compressor.empty() && p.compressor != "vtkZLibDataCompressor")
            return p.fail(at + "compressor=\"" + p.compressor.substr(0, 60)
                          + "\" is not supported: expected vtkZLibDataCompressor or none (vtkXMLWriter::SetCompressorTypeToZLib)");
        return;
    }
    if (el == "ImageData" && parent == "VTKFile") {
        p.sawImageData = true;
        p.hasWhole = numbers("WholeExtent", p.whole, true);
        if (!p.error.empty()) return;
        numbers("Origin", p.origin, false);
        numbers("Spacing", p.spacing, false);
        numbers("Direction", p.direction, false);
        return;
    }
    if (el == "Piece" && parent == "ImageData") {
        if (++p.pieces == 1) p.hasPieceExtent = numbers("Extent", p.pieceExtent, true);
        return;
    }
    if ((el == "PointData" || el == "CellData") && parent == "Piece") {
        if (p.pieces == 1) p.section = el == "PointData" ? 1 : 2;
        return;
    }
    if (el == "DataArray" && (parent == "PointData" || parent == "CellData") && p.pieces == 1) {
        ArrayDesc a;
        a.line = line;
        const char* n = attr(atts, "Name");
        a.info.name = n ? n : "";
        a.info.pointData = p.section == 1;
        const char* t = attr(atts, "type");
        a.info.type = t ? t : "";
        const char* c = attr(atts, "NumberOfComponents");
        if (c) {
            char* end = nullptr;
            errno = 0;
            const unsigned long long v = std::strtoull(c, &end, 10);
            if (end == c || *end != '\0' || errno || v < 1 || v > 65536 || c[0] == '-')
                return p.fail(at + "DataArray " + a.info.name.substr(0, 60) + ": NumberOfComponents=\"" + std::string(c).substr(0, 40)
                              + "\": expected a whole number from 1 to 65536");
            a.info.components = v;
        }
        const char* f = attr(atts, "format");
        a.info.format = f ? f : "";
        const char* o = attr(atts, "offset");
        if (o) {
            char* end = nullptr;
            errno = 0;
            const unsigned long long v = std::strtoull(o, &end, 10);
            while (end && *end == ' ') ++end;
            if (end == o || *end != '\0' || errno || o[0] == '-')
                return p.fail(at + "DataArray " + a.info.name.substr(0, 60) + ": offset=\"" + std::string(o).substr(0, 40)
                              + "\": expected a byte offset into the appended data");
            a.offset = v;
            a.hasOffset = true;
        }
        p.arrays.push_back(a);
        const bool mine = a.info.pointData && (p.wanted.empty() ? p.selected < 0 : a.info.name == p.wanted);
        if (mine && p.selected < 0) p.selected = long(p.arrays.size()) - 1;
        if (long(p.arrays.size()) - 1 == p.selected && a.info.format != "appended") p.collecting = p.selected;
        return;
    }
    if (el == "AppendedData" && parent == "VTKFile") {
        const char* e = attr(atts, "encoding");
        p.appendedEncoding = e ? e : "";
        p.appended = true;
        p.appendedTagAt = u64(XML_GetCurrentByteIndex(p.parser));
        XML_StopParser(p.parser, XML_FALSE); // binary data follows: not XML
        return;
    }
}

void XMLCALL onEnd(void* user, const XML_Char*)
{
    Parse& p = *static_cast<Parse*>(user);
    if (!p.stack.empty()) {
        const std::string el = p.stack.back();
        p.stack.pop_back();
        if (el == "DataArray") p.collecting = -1;
        if (el == "PointData" || el == "CellData") p.section = 0;
    }
}

void XMLCALL onText(void* user, const XML_Char* s, int len)
{
    Parse& p = *static_cast<Parse*>(user);
    if (p.collecting >= 0 && len > 0) p.text.append(s, std::size_t(len));
}

/// Parses the XML part of @a path (up to <AppendedData>).
void parseXml(Parse& p, std::FILE* file, u64 fileSize)
{
    std::unique_ptr<XML_ParserStruct, void (*)(XML_Parser)> parser(XML_ParserCreate(nullptr), &XML_ParserFree);
    if (!parser) throw Error(p.path, "cannot create an XML parser (out of memory)");
    p.parser = parser.get();
    XML_SetUserData(p.parser, &p);
    XML_SetElementHandler(p.parser, &onStart, &onEnd);
    XML_SetCharacterDataHandler(p.parser, &onText);
    std::vector<char> buf(1 << 16);
    u64 done = 0;
    for (;;) {
        const std::size_t got = std::fread(buf.data(), 1, buf.size(), file);
        done += got;
        const bool last = got < buf.size() || done >= fileSize;
        if (XML_Parse(p.parser, buf.data(), int(got), last ? XML_TRUE : XML_FALSE) != XML_STATUS_OK) {
            if (!p.error.empty()) throw Error(p.path, p.error);
            if (p.appended) return;
            throw Error(p.path, "not well-formed XML at line " + std::to_string(XML_GetCurrentLineNumber(p.parser)) + ": "
                                    + XML_ErrorString(XML_GetErrorCode(p.parser)) + ": expected a VTK XML ImageData (.vti) file");
        }
        if (!p.error.empty()) throw Error(p.path, p.error);
        if (p.appended) return;
        if (last) break;
    }
    if (!p.sawVtkFile) throw Error(p.path, "holds no XML element: expected a VTK XML ImageData (.vti) file");
}

/// The bytes of one array, read in order: from memory (base64 text) or the file (raw appended).
class ByteSource {
public:
    virtual ~ByteSource() = default;
    /// Fills @a n bytes at @a dst; false when the data end first.
    virtual bool read(unsigned char* dst, u64 n) = 0;
    /// The most bytes that can still be read.
    virtual u64 remaining() const = 0;
};

/// Base64 text decoded quad by quad: VTK encodes a header and its data as separate streams, each
/// padded with '=', so a padded quad may sit in the middle. Whitespace is skipped.
class Base64Source : public ByteSource {
public:
    Base64Source(const char* text, std::size_t size, std::string path) : mText(text), mSize(size), mPath(std::move(path)) {}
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
                if (got < 2) throw Error(mPath, "base64 data: '=' at character " + std::to_string(mPos - 1) + " cuts a group short: expected base64 text");
                v[got++] = 0;
                ++pad;
                continue;
            }
            if (pad) throw Error(mPath, "base64 data: text after the '=' padding inside a group at character " + std::to_string(mPos - 1));
            const int x = value(c);
            if (x < 0)
                throw Error(mPath, std::string("base64 data: character '") + (std::isprint(c) ? std::string(1, char(c)) : "\\x" + std::to_string(int(c)))
                                       + "' at character " + std::to_string(mPos - 1) + " of the array's data: expected base64 text (A-Z a-z 0-9 + / =)");
            v[got++] = x;
        }
        if (got == 0) return false;
        if (got < 4) throw Error(mPath, "base64 data end inside a group of four characters: the data are cut short");
        const std::uint32_t bits = std::uint32_t(v[0]) << 18 | std::uint32_t(v[1]) << 12 | std::uint32_t(v[2]) << 6 | std::uint32_t(v[3]);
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
class FileSource : public ByteSource {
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

bool hostLittle()
{
    const std::uint16_t one = 1;
    unsigned char b;
    std::memcpy(&b, &one, 1);
    return b == 1;
}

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
            throw Error(path, "array " + arrayName + ": the data end inside the " + what + ": the file is truncated");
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

std::string arrayList(const std::vector<ArrayDesc>& arrays, bool point)
{
    std::string s;
    for (const ArrayDesc& a : arrays) {
        if (a.info.pointData != point) continue;
        s += (s.empty() ? "" : ", ") + (a.info.name.empty() ? std::string("(unnamed)") : a.info.name) + " (" + a.info.type
             + (a.info.components > 1 ? ", " + std::to_string(a.info.components) + " components" : std::string()) + ")";
    }
    return s;
}

struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
};

/// Opens and parses @a path; leaves the file open for the data.
std::unique_ptr<std::FILE, FileCloser> openAndParse(const std::string& path, Parse& p, u64& size)
{
    size = detail::fileSize(path);
    std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
    if (!file) throw Error(path, std::string("cannot open for reading: ") + std::strerror(errno));
    p.path = path;
    parseXml(p, file.get(), size);
    if (!p.sawImageData) throw Error(path, "has no <ImageData> element inside <VTKFile>: expected a VTK XML ImageData file");
    return file;
}

/// The volume's extent from WholeExtent: @a n points along each axis from index @a lo.
void extentOf(const std::string& path, const Parse& p, std::array<u64, 3>& n, std::array<std::int64_t, 3>& lo)
{
    for (int a = 0; a < 3; ++a) {
        const double l = p.whole[std::size_t(2 * a)], h = p.whole[std::size_t(2 * a + 1)];
        const double lim = double(std::int64_t(1) << 31);
        if (l != std::floor(l) || h != std::floor(h) || !(l >= -lim && h < lim) || h < l) {
            std::ostringstream s;
            for (double v : p.whole) s << (s.tellp() ? " " : "") << v;
            throw Error(path, "WholeExtent=\"" + s.str() + "\": expected whole numbers x0 x1 y0 y1 z0 z1 with x0 <= x1, y0 <= y1, z0 <= z1 "
                                                           "within 32-bit indices");
        }
        lo[std::size_t(a)] = std::int64_t(l);
        n[std::size_t(a)] = u64(h - l) + 1;
    }
    if (p.hasPieceExtent && p.pieceExtent != p.whole)
        throw Error(path, "the piece's Extent differs from WholeExtent: expected one piece covering the whole extent");
}

/// The point data array the options pick (the only one, or --array NAME), checked.
const ArrayDesc& chooseArray(const std::string& path, const Parse& p, const VtiOptions& opt)
{
    const ArrayDesc* a = nullptr;
    if (p.selected >= 0) a = &p.arrays[std::size_t(p.selected)];
    const std::string points = arrayList(p.arrays, true), cells = arrayList(p.arrays, false);
    if (!opt.array.empty() && !a) {
        for (const ArrayDesc& c : p.arrays)
            if (!c.info.pointData && c.info.name == opt.array)
                throw Error(path, "array " + opt.array + " is cell data (one value per cell between the grid points): expected a point "
                                  "data array, samples at the grid points" + (points.empty() ? std::string() : " (" + points + ")")
                                  + "; VTK's vtkCellDataToPointData (ParaView: Cell Data to Point Data) converts");
        throw Error(path, "has no point data array named " + opt.array + ": expected one of "
                              + (points.empty() ? std::string("(none)") : points));
    }
    if (!a) {
        if (!cells.empty())
            throw Error(path, "holds cell data only (" + cells + "): expected point data, samples at the grid points; VTK's "
                              "vtkCellDataToPointData (ParaView: Cell Data to Point Data) converts");
        throw Error(path, "holds no point data array: expected a <PointData> <DataArray> in the piece");
    }
    if (opt.array.empty()) {
        std::size_t count = 0;
        for (const ArrayDesc& c : p.arrays) count += c.info.pointData;
        if (count > 1)
            throw Error(path, "has " + std::to_string(count) + " point data arrays: " + points + ": expected --array NAME to pick one");
    }
    return *a;
}

/// The component of @a a that --channel picks (0 for a scalar array).
u64 chooseComponent(const std::string& path, const ArrayDesc& a, const VtiOptions& opt, const std::string& what)
{
    const u64 ncomp = a.info.components;
    if (ncomp > 1) {
        if (!opt.component)
            throw Error(path, what + " has " + std::to_string(ncomp) + " components per point: expected --channel N to pick one, 0 <= N < "
                                  + std::to_string(ncomp));
        if (*opt.component >= ncomp)
            throw Error(path, what + ": component " + std::to_string(*opt.component) + " is out of range: expected 0 <= N < "
                                  + std::to_string(ncomp));
        return *opt.component;
    }
    if (opt.component)
        throw Error(path, what + " has one component per point: --channel applies to multi-component arrays only");
    return 0;
}

/// Index (i,j,k) is VTK point (i,j,k) + lo, at Origin + Direction (row-major) * (Spacing .* point).
void geometryOf(const Parse& p, const std::array<std::int64_t, 3>& lo, VolumeGeometry& g)
{
    g.spacing = openvdb::Vec3d(p.spacing[0], p.spacing[1], p.spacing[2]);
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) g.direction(r, c) = p.direction[std::size_t(3 * r + c)]; // VTK: row-major
    const openvdb::Vec3d first(double(lo[0]) * p.spacing[0], double(lo[1]) * p.spacing[1], double(lo[2]) * p.spacing[2]);
    g.origin = openvdb::Vec3d(p.origin[0], p.origin[1], p.origin[2]) + g.direction * first;
}

/// Checks the array's format; for appended data returns where the data begin: after the '_'
/// that follows the <AppendedData ...> tag (0 otherwise).
u64 dataStartOf(const std::string& path, const Parse& p, const ArrayDesc& a, std::FILE* file, u64 size,
                const std::string& what)
{
    const std::string& format = a.info.format;
    if (format != "ascii" && format != "binary" && format != "appended")
        throw Error(path, what + ": format=\"" + format.substr(0, 40) + "\": expected ascii, binary or appended");
    if (format != "appended") return 0;
    if (!p.appended) throw Error(path, what + " is format=\"appended\" but the file has no <AppendedData>: the file is truncated");
    if (!a.hasOffset) throw Error(path, what + " is format=\"appended\" without an offset: expected offset=\"N\"");
    if (p.appendedEncoding != "raw" && p.appendedEncoding != "base64")
        throw Error(path, "<AppendedData encoding=\"" + p.appendedEncoding.substr(0, 40) + "\">: expected raw or base64");
    if (::fseeko(file, off_t(p.appendedTagAt), SEEK_SET) != 0) throw Error(path, "cannot seek to <AppendedData>");
    int c = 0;
    u64 pos = p.appendedTagAt;
    bool inTag = true;
    while ((c = std::fgetc(file)) != EOF) {
        ++pos;
        if (inTag) {
            if (c == '>') inTag = false;
            continue;
        }
        if (c == '_') break;
        if (!std::isspace(c))
            throw Error(path, "<AppendedData> is followed by '" + std::string(1, char(c)) + "': expected '_' before the data");
    }
    if (c != '_') throw Error(path, "<AppendedData> has no '_' marker before its data: the file is truncated");
    if (a.offset > size - pos)
        throw Error(path, what + ": offset " + std::to_string(a.offset) + " lies beyond the end of the appended data ("
                              + std::to_string(size - pos) + " bytes): the file is truncated or the header is wrong");
    return pos;
}

/// The ascii data's component @a comp of each of @a count points into @a values.
void readAsciiValues(const std::string& path, const Parse& p, const ArrayDesc& a, u64 count, u64 ncomp, u64 comp,
                     const std::string& what, const std::string& sizeText, std::vector<float>& values)
{
    const u64 elements = count * ncomp;
    // Each number takes at least one character and a separator.
    if (elements > p.text.size() / 2 + 1)
        throw Error(path, what + ": its " + std::to_string(p.text.size()) + " characters of ascii data cannot hold the "
                              + std::to_string(elements) + " numbers of " + sizeText + ": the file is truncated or the extent is wrong");
    values.resize(std::size_t(count));
    const char* s = p.text.c_str();
    const char* e = s + p.text.size();
    for (u64 m = 0; m < elements; ++m) {
        while (s < e && std::isspace(static_cast<unsigned char>(*s))) ++s;
        if (s == e)
            throw Error(path, what + ": the ascii data hold " + std::to_string(m) + " numbers, expected " + std::to_string(elements)
                                  + " for " + sizeText);
        char* stop = nullptr;
        const double v = std::strtod(s, &stop);
        if (stop == s || (stop < e && !std::isspace(static_cast<unsigned char>(*stop))))
            throw Error(path, what + ": ascii value " + std::to_string(m) + " '" + std::string(s, std::min<std::size_t>(20, std::size_t(e - s)))
                                  + "' is not a number: expected " + a.info.type + " values");
        if (std::isfinite(v) && std::fabs(v) > double(std::numeric_limits<float>::max()))
            throw Error(path, what + ": ascii value " + std::to_string(m) + " = " + std::string(s, std::size_t(stop - s)) + " is beyond the float range");
        if (m % ncomp == comp) values[std::size_t(m / ncomp)] = float(v);
        s = stop;
    }
    while (s < e && std::isspace(static_cast<unsigned char>(*s))) ++s;
    if (s != e)
        throw Error(path, what + ": the ascii data hold more than the " + std::to_string(elements) + " numbers of " + sizeText);
}

/// The bytes of a binary (base64 inline) or appended (raw or base64) array.
std::string encodedBytes(const std::string& path, const Parse& p, const ArrayDesc& a, std::FILE* file, u64 size,
                         u64 dataStart, u64 expected, const std::string& what, const std::string& sizeText)
{
    if (a.info.format == "binary") {
        Base64Source src(p.text.data(), p.text.size(), path);
        return readArrayBytes(path, src, p, a, expected, sizeText);
    }
    if (p.appendedEncoding == "raw") {
        FileSource src(file, dataStart + a.offset, size);
        return readArrayBytes(path, src, p, a, expected, sizeText);
    }
    // base64 appended: the offset counts characters after '_'; read the rest (bounded by the file).
    const u64 at = dataStart + a.offset;
    std::string text(std::size_t(size - at), '\0');
    if (::fseeko(file, off_t(at), SEEK_SET) != 0 || std::fread(&text[0], 1, text.size(), file) != text.size())
        throw Error(path, what + ": cannot read the appended data");
    const std::size_t stop = text.find('<'); // </AppendedData>
    Base64Source src(text.data(), stop == std::string::npos ? text.size() : stop, path);
    return readArrayBytes(path, src, p, a, expected, sizeText);
}

DenseVolume readVtiImpl(const std::string& path, const VtiOptions& opt, openvdb::util::NullInterrupter* interrupter,
                        std::optional<detail::RawPayload>* payload)
{
    Parse p;
    p.wanted = opt.array;
    u64 size = 0;
    auto file = openAndParse(path, p, size);
    if (p.pieces == 0) throw Error(path, "<ImageData> has no <Piece>: expected one piece holding the data arrays");
    if (p.pieces > 1)
        throw Error(path, "has " + std::to_string(p.pieces) + " pieces: expected one (as vtkXMLImageDataWriter writes by default; "
                                                              "combine the pieces in VTK or ParaView first)");
    std::array<u64, 3> n{};
    std::array<std::int64_t, 3> lo{};
    extentOf(path, p, n, lo);
    const std::string sizes = detail::dimsText(n);
    const ArrayDesc* a = &chooseArray(path, p, opt);
    const std::string what = "array " + a->info.name;
    const VtkType* t = findType(a->info.type);
    if (!t)
        throw Error(path, what + " (line " + std::to_string(a->line) + "): type \"" + a->info.type.substr(0, 40)
                              + "\" is not supported: expected Int8, UInt8, Int16, UInt16, Int32, UInt32, Int64, UInt64, Float32 or Float64");
    const u64 ncomp = a->info.components;
    const u64 comp = chooseComponent(path, *a, opt, what);
    u64 count = 1;
    for (u64 d : n) {
        if (count > (u64(1) << 60) / d) throw Error(path, "WholeExtent " + sizes + " overflows 64 bits: expected an extent that fits in memory");
        count *= d;
    }
    if (ncomp > (u64(1) << 62) / count / t->size) throw Error(path, "WholeExtent " + sizes + " x " + std::to_string(ncomp) + " components overflows 64 bits: expected an extent that fits in memory");
    const u64 expected = count * ncomp * t->size;
    const std::string sizeText = "WholeExtent " + sizes + " x " + std::to_string(ncomp) + " " + a->info.type;
    const bool big = p.byteOrder == "BigEndian";

    DenseVolume vol;
    vol.sourceFile = path;
    vol.sourceFormat = "vti";
    vol.sourceType = t->name;
    vol.dims = {{std::size_t(n[0]), std::size_t(n[1]), std::size_t(n[2])}};
    geometryOf(p, lo, vol.geometry);
    const std::string& format = a->info.format;
    const u64 dataStart = dataStartOf(path, p, *a, file.get(), size, what);

    // Streaming: uncompressed raw appended scalars of a type decodeBuffer knows; other layouts are read by readVti().
    if (payload) {
        *payload = std::nullopt;
        if (format == "appended" && p.appendedEncoding == "raw" && p.compressor.empty() && ncomp == 1 && t->scalar) {
            FileSource src(file.get(), dataStart + a->offset, size);
            Reader r{path, src, p.headerType == "UInt64" ? std::size_t(8) : std::size_t(4), big == hostLittle(), a->info.name};
            const u64 stated = r.readWord("byte count header");
            if (stated != expected)
                throw Error(path, what + ": the header says " + std::to_string(stated) + " bytes, expected " + std::to_string(expected)
                                      + " for " + sizeText);
            if (src.remaining() < expected)
                throw Error(path, what + ": " + std::to_string(expected) + " bytes are stated, the file holds at most "
                                      + std::to_string(src.remaining()) + ": the file is truncated");
            *payload = detail::RawPayload{path, src.position(), *t->scalar, big ? Endian::Big : Endian::Little};
        }
        return vol;
    }
    checkVolumeFitsMemory(path, count, sizes);

    if (interrupter) interrupter->start(("reading " + path).c_str());
    struct End { openvdb::util::NullInterrupter* i; ~End() { if (i) i->end(); } } end{interrupter};
    if (format == "ascii") {
        readAsciiValues(path, p, *a, count, ncomp, comp, what, sizeText, vol.values);
        return vol;
    }
    const std::string bytes = encodedBytes(path, p, *a, file.get(), size, dataStart, expected, what, sizeText);
    vol.values.resize(std::size_t(count));
    decodeComponent(path, reinterpret_cast<const unsigned char*>(bytes.data()), count, ncomp, comp, *t, big, vol.values.data());
    return vol;
}

} // namespace

std::vector<VtiArrayInfo> listVtiArrays(const std::string& path)
{
    Parse p;
    p.wanted = std::string(1, '\0'); // keep no array text
    u64 size = 0;
    openAndParse(path, p, size);
    std::vector<VtiArrayInfo> out;
    for (const ArrayDesc& a : p.arrays)
        if (a.info.pointData) out.push_back(a.info);
    for (const ArrayDesc& a : p.arrays)
        if (!a.info.pointData) out.push_back(a.info);
    return out;
}

DenseVolume readVti(const std::string& path, const VtiOptions& opt, openvdb::util::NullInterrupter* interrupter)
{
    return readVtiImpl(path, opt, interrupter, nullptr);
}

DenseVolume detail::readVtiHeader(const std::string& path, const VtiOptions& opt, std::optional<detail::RawPayload>& payload)
{
    return readVtiImpl(path, opt, nullptr, &payload);
}

} // namespace splinevdb
