// The XML part of a .vti file, walked with expat: the VTKFile, ImageData, Piece, PointData,
// CellData, DataArray and AppendedData elements and their attributes.
#include "VtiFormat.h"

#include <expat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <sstream>

namespace splinevdb {
namespace detail {
namespace vti {

namespace {

const VtkType kTypes[] = {
    {"Int8", "i8", 1, ScalarType::I8, true},
    {"UInt8", "u8", 1, ScalarType::U8, false},
    {"Int16", "i16", 2, ScalarType::I16, true},
    {"UInt16", "u16", 2, ScalarType::U16, false},
    {"Int32", "i32", 4, ScalarType::I32, true},
    {"UInt32", "u32", 4, ScalarType::U32, false},
    {"Int64", "i64", 8, std::nullopt, true},
    {"UInt64", "u64", 8, std::nullopt, false},
    {"Float32", "f32", 4, ScalarType::F32, true},
    {"Float64", "f64", 8, ScalarType::F64, true},
    // names of older files
    {"Char", "i8", 1, ScalarType::I8, true},
    {"UnsignedChar", "u8", 1, ScalarType::U8, false},
};

} // namespace

const VtkType* findType(const std::string& name)
{
    for (const VtkType& t : kTypes)
        if (name == t.vtk) return &t;
    return nullptr;
}

namespace {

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

/// <VTKFile>: an ImageData file, its byte order, header type and compressor.
void onVtkFile(Parse& p, const XML_Char** atts, const std::string& at)
{
    p.sawVtkFile = true;
    const char* type = attr(atts, "type");
    if (!type || std::strcmp(type, "ImageData") != 0)
        return p.fail(std::string("is a VTK XML file of type ")
                      + (type ? std::string(type).substr(0, 40) : "(none)")
                      + ": expected type=\"ImageData\" (.vti); unstructured, polygonal and "
                        "parallel (P...) files are not volumes");
    if (const char* b = attr(atts, "byte_order")) p.byteOrder = b;
    if (p.byteOrder != "LittleEndian" && p.byteOrder != "BigEndian")
        return p.fail(at + "byte_order=\"" + p.byteOrder.substr(0, 40)
                      + "\": expected LittleEndian or BigEndian");
    if (const char* h = attr(atts, "header_type")) p.headerType = h;
    if (p.headerType != "UInt32" && p.headerType != "UInt64")
        return p.fail(at + "header_type=\"" + p.headerType.substr(0, 40)
                      + "\": expected UInt32 or UInt64");
    if (const char* c = attr(atts, "compressor")) p.compressor = c;
    if (!p.compressor.empty() && p.compressor != "vtkZLibDataCompressor")
        return p.fail(at + "compressor=\"" + p.compressor.substr(0, 60)
                      + "\" is not supported: expected vtkZLibDataCompressor or none "
                        "(vtkXMLWriter::SetCompressorTypeToZLib)");
}

/// <DataArray> of the first piece: its name, type, components, format and offset; the array the
/// options want is selected (and its inline text collected).
void onDataArray(Parse& p, const XML_Char** atts, int line, const std::string& at)
{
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
            return p.fail(at + "DataArray " + a.info.name.substr(0, 60) + ": NumberOfComponents=\""
                          + std::string(c).substr(0, 40)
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
            return p.fail(at + "DataArray " + a.info.name.substr(0, 60) + ": offset=\""
                          + std::string(o).substr(0, 40)
                          + "\": expected a byte offset into the appended data");
        a.offset = v;
        a.hasOffset = true;
    }
    p.arrays.push_back(a);
    const bool mine =
        a.info.pointData && (p.wanted.empty() ? p.selected < 0 : a.info.name == p.wanted);
    if (mine && p.selected < 0) p.selected = long(p.arrays.size()) - 1;
    if (long(p.arrays.size()) - 1 == p.selected && a.info.format != "appended")
        p.collecting = p.selected;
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
            p.fail(at + "<" + el + " " + key + "=\"" + std::string(v).substr(0, 80) + "\">: " + why
                   + ": expected " + std::to_string(out.size()) + " finite numbers");
            return false;
        }
        return true;
    };
    const std::string parent = p.stack.empty() ? "" : p.stack.back();
    p.stack.push_back(el);
    if (p.stack.size() == 1) {
        if (el != "VTKFile")
            return p.fail(at + "the root element is <" + el.substr(0, 40)
                          + ">: expected <VTKFile>");
        return onVtkFile(p, atts, at);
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
        return onDataArray(p, atts, line, at);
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
} // namespace

void parseXml(Parse& p, std::FILE* file, u64 fileSize)
{
    std::unique_ptr<XML_ParserStruct, void (*)(XML_Parser)> parser(XML_ParserCreate(nullptr),
                                                                   &XML_ParserFree);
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
        if (XML_Parse(p.parser, buf.data(), int(got), last ? XML_TRUE : XML_FALSE)
            != XML_STATUS_OK) {
            if (!p.error.empty()) throw Error(p.path, p.error);
            if (p.appended) return;
            throw Error(p.path, "not well-formed XML at line "
                                    + std::to_string(XML_GetCurrentLineNumber(p.parser)) + ": "
                                    + XML_ErrorString(XML_GetErrorCode(p.parser))
                                    + ": expected a VTK XML ImageData (.vti) file");
        }
        if (!p.error.empty()) throw Error(p.path, p.error);
        if (p.appended) return;
        if (last) break;
    }
    if (!p.sawVtkFile)
        throw Error(p.path, "holds no XML element: expected a VTK XML ImageData (.vti) file");
}

std::string arrayList(const std::vector<ArrayDesc>& arrays, bool point)
{
    std::string s;
    for (const ArrayDesc& a : arrays) {
        if (a.info.pointData != point) continue;
        s += (s.empty() ? "" : ", ")
             + (a.info.name.empty() ? std::string("(unnamed)") : a.info.name) + " (" + a.info.type
             + (a.info.components > 1 ? ", " + std::to_string(a.info.components) + " components"
                                      : std::string())
             + ")";
    }
    return s;
}

/// Opens and parses @a path; leaves the file open for the data.
std::unique_ptr<std::FILE, FileCloser> openAndParse(const std::string& path, Parse& p, u64& size)
{
    size = detail::fileSize(path);
    std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
    if (!file) throw Error(path, std::string("cannot open for reading: ") + std::strerror(errno));
    p.path = path;
    parseXml(p, file.get(), size);
    if (!p.sawImageData)
        throw Error(
            path, "has no <ImageData> element inside <VTKFile>: expected a VTK XML ImageData file");
    return file;
}

} // namespace vti
} // namespace detail
} // namespace splinevdb
