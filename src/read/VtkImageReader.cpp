// VTK XML ImageData (.vti): the volume from what the XML says (VtiXml.cpp) and the array's data
// (VtiBlocks.cpp): extent, array and component choice, geometry, ascii or encoded values,
// streaming.
#include "ArrayDecode.h"
#include "VtiFormat.h"

#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/read/VtkImageReader.h>
#include <splinevdb/util/Error.h>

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

using namespace detail::vti;

/// The volume's extent from WholeExtent: @a n points along each axis from index @a lo.
void extentOf(const std::string& path, const Parse& p, std::array<u64, 3>& n,
              std::array<std::int64_t, 3>& lo)
{
    for (int a = 0; a < 3; ++a) {
        const double l = p.whole[std::size_t(2 * a)], h = p.whole[std::size_t(2 * a + 1)];
        const double lim = double(std::int64_t(1) << 31);
        if (l != std::floor(l) || h != std::floor(h) || !(l >= -lim && h < lim) || h < l) {
            std::ostringstream s;
            for (double v : p.whole) s << (s.tellp() ? " " : "") << v;
            throw Error(path, "WholeExtent=\"" + s.str()
                                  + "\": expected whole numbers x0 x1 y0 y1 z0 z1 with x0 <= x1, "
                                    "y0 <= y1, z0 <= z1 "
                                    "within 32-bit indices");
        }
        lo[std::size_t(a)] = std::int64_t(l);
        n[std::size_t(a)] = u64(h - l) + 1;
    }
    if (p.hasPieceExtent && p.pieceExtent != p.whole)
        throw Error(path, "the piece's Extent differs from WholeExtent: expected one piece "
                          "covering the whole extent");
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
                throw Error(path, "array " + opt.array
                                      + " is cell data (one value per cell between the grid "
                                        "points): expected a point "
                                        "data array, samples at the grid points"
                                      + (points.empty() ? std::string() : " (" + points + ")")
                                      + "; VTK's vtkCellDataToPointData (ParaView: Cell Data to "
                                        "Point Data) converts");
        throw Error(path, "has no point data array named " + opt.array + ": expected one of "
                              + (points.empty() ? std::string("(none)") : points));
    }
    if (!a) {
        if (!cells.empty())
            throw Error(
                path, "holds cell data only (" + cells
                          + "): expected point data, samples at the grid points; VTK's "
                            "vtkCellDataToPointData (ParaView: Cell Data to Point Data) converts");
        throw Error(path,
                    "holds no point data array: expected a <PointData> <DataArray> in the piece");
    }
    if (opt.array.empty()) {
        std::size_t count = 0;
        for (const ArrayDesc& c : p.arrays) count += c.info.pointData;
        if (count > 1)
            throw Error(path, "has " + std::to_string(count) + " point data arrays: " + points
                                  + ": expected --array NAME to pick one");
    }
    return *a;
}

/// The component of @a a that --channel picks (0 for a scalar array).
u64 chooseComponent(const std::string& path, const ArrayDesc& a, const VtiOptions& opt,
                    const std::string& what)
{
    const u64 ncomp = a.info.components;
    if (ncomp > 1) {
        if (!opt.component)
            throw Error(path,
                        what + " has " + std::to_string(ncomp)
                            + " components per point: expected --channel N to pick one, 0 <= N < "
                            + std::to_string(ncomp));
        if (*opt.component >= ncomp)
            throw Error(path, what + ": component " + std::to_string(*opt.component)
                                  + " is out of range: expected 0 <= N < " + std::to_string(ncomp));
        return *opt.component;
    }
    if (opt.component)
        throw Error(
            path,
            what
                + " has one component per point: --channel applies to multi-component arrays only");
    return 0;
}

/// Index (i,j,k) is VTK point (i,j,k) + lo, at Origin + Direction (row-major) * (Spacing .* point).
void geometryOf(const Parse& p, const std::array<std::int64_t, 3>& lo, VolumeGeometry& g)
{
    g.spacing = openvdb::Vec3d(p.spacing[0], p.spacing[1], p.spacing[2]);
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
            g.direction(r, c) = p.direction[std::size_t(3 * r + c)]; // VTK: row-major
    const openvdb::Vec3d first(double(lo[0]) * p.spacing[0], double(lo[1]) * p.spacing[1],
                               double(lo[2]) * p.spacing[2]);
    g.origin = openvdb::Vec3d(p.origin[0], p.origin[1], p.origin[2]) + g.direction * first;
}

/// Checks the array's format; for appended data returns where the data begin: after the '_'
/// that follows the <AppendedData ...> tag (0 otherwise).
u64 dataStartOf(const std::string& path, const Parse& p, const ArrayDesc& a, std::FILE* file,
                u64 size, const std::string& what)
{
    const std::string& format = a.info.format;
    if (format != "ascii" && format != "binary" && format != "appended")
        throw Error(path, what + ": format=\"" + format.substr(0, 40)
                              + "\": expected ascii, binary or appended");
    if (format != "appended") return 0;
    if (!p.appended)
        throw Error(path, what
                              + " is format=\"appended\" but the file has no <AppendedData>: the "
                                "file is truncated");
    if (!a.hasOffset)
        throw Error(path,
                    what + " is format=\"appended\" without an offset: expected offset=\"N\"");
    if (p.appendedEncoding != "raw" && p.appendedEncoding != "base64")
        throw Error(path, "<AppendedData encoding=\"" + p.appendedEncoding.substr(0, 40)
                              + "\">: expected raw or base64");
    if (::fseeko(file, off_t(p.appendedTagAt), SEEK_SET) != 0)
        throw Error(path, "cannot seek to <AppendedData>");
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
            throw Error(path, "<AppendedData> is followed by '" + std::string(1, char(c))
                                  + "': expected '_' before the data");
    }
    if (c != '_')
        throw Error(path,
                    "<AppendedData> has no '_' marker before its data: the file is truncated");
    if (a.offset > size - pos)
        throw Error(path, what + ": offset " + std::to_string(a.offset)
                              + " lies beyond the end of the appended data ("
                              + std::to_string(size - pos)
                              + " bytes): the file is truncated or the header is wrong");
    return pos;
}

/// The ascii data's component @a comp of each of @a count points into @a values.
void readAsciiValues(const std::string& path, const Parse& p, const ArrayDesc& a, u64 count,
                     u64 ncomp, u64 comp, const std::string& what, const std::string& sizeText,
                     std::vector<float>& values)
{
    const u64 elements = count * ncomp;
    // Each number takes at least one character and a separator.
    if (elements > p.text.size() / 2 + 1)
        throw Error(path, what + ": its " + std::to_string(p.text.size())
                              + " characters of ascii data cannot hold the "
                              + std::to_string(elements) + " numbers of " + sizeText
                              + ": the file is truncated or the extent is wrong");
    values.resize(std::size_t(count));
    const char* s = p.text.c_str();
    const char* e = s + p.text.size();
    for (u64 m = 0; m < elements; ++m) {
        while (s < e && std::isspace(static_cast<unsigned char>(*s))) ++s;
        if (s == e)
            throw Error(path, what + ": the ascii data hold " + std::to_string(m)
                                  + " numbers, expected " + std::to_string(elements) + " for "
                                  + sizeText);
        char* stop = nullptr;
        const double v = std::strtod(s, &stop);
        if (stop == s || (stop < e && !std::isspace(static_cast<unsigned char>(*stop))))
            throw Error(path, what + ": ascii value " + std::to_string(m) + " '"
                                  + std::string(s, std::min<std::size_t>(20, std::size_t(e - s)))
                                  + "' is not a number: expected " + a.info.type + " values");
        if (std::isfinite(v) && std::fabs(v) > double(std::numeric_limits<float>::max()))
            throw Error(path, what + ": ascii value " + std::to_string(m) + " = "
                                  + std::string(s, std::size_t(stop - s))
                                  + " is beyond the float range");
        if (m % ncomp == comp) values[std::size_t(m / ncomp)] = float(v);
        s = stop;
    }
    while (s < e && std::isspace(static_cast<unsigned char>(*s))) ++s;
    if (s != e)
        throw Error(path, what + ": the ascii data hold more than the " + std::to_string(elements)
                              + " numbers of " + sizeText);
}

/// The bytes of a binary (base64 inline) or appended (raw or base64) array.
std::string encodedBytes(const std::string& path, const Parse& p, const ArrayDesc& a,
                         std::FILE* file, u64 size, u64 dataStart, u64 expected,
                         const std::string& what, const std::string& sizeText)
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
    if (::fseeko(file, off_t(at), SEEK_SET) != 0
        || std::fread(&text[0], 1, text.size(), file) != text.size())
        throw Error(path, what + ": cannot read the appended data");
    const std::size_t stop = text.find('<'); // </AppendedData>
    Base64Source src(text.data(), stop == std::string::npos ? text.size() : stop, path);
    return readArrayBytes(path, src, p, a, expected, sizeText);
}

/// The type of array @a a; throws Error unless it is one of VTK's scalar types.
const VtkType& arrayType(const std::string& path, const ArrayDesc& a, const std::string& what)
{
    const VtkType* t = findType(a.info.type);
    if (!t)
        throw Error(path, what + " (line " + std::to_string(a.line) + "): type \""
                              + a.info.type.substr(0, 40)
                              + "\" is not supported: expected Int8, UInt8, Int16, UInt16, Int32, "
                                "UInt32, Int64, UInt64, Float32 or Float64");
    return *t;
}

/// The number of tuples of the extent @a n (@a sizes as text); throws Error when it, or its bytes
/// (@a ncomp components of @a typeSize bytes), overflow 64 bits.
u64 tupleCount(const std::string& path, const std::array<u64, 3>& n, const std::string& sizes,
               u64 ncomp, u64 typeSize)
{
    u64 count = 1;
    for (u64 d : n) {
        if (count > (u64(1) << 60) / d)
            throw Error(path, "WholeExtent " + sizes
                                  + " overflows 64 bits: expected an extent that fits in memory");
        count *= d;
    }
    if (ncomp > (u64(1) << 62) / count / typeSize)
        throw Error(path,
                    "WholeExtent " + sizes + " x " + std::to_string(ncomp)
                        + " components overflows 64 bits: expected an extent that fits in memory");
    return count;
}

/// Where the @a expected bytes of raw appended array @a a, one component of @a type, lie after its
/// byte count header at byte @a at of @a file; throws Error when the header states another count
/// or the file is short.
detail::RawPayload rawPayload(const std::string& path, const Parse& p, const ArrayDesc& a,
                              ScalarType type, std::FILE* file, u64 size, u64 at, u64 expected,
                              const std::string& sizeText)
{
    const std::string what = "array " + a.info.name;
    const bool big = p.byteOrder == "BigEndian";
    FileSource src(file, at, size);
    Reader r{path, src, p.headerType == "UInt64" ? std::size_t(8) : std::size_t(4),
             big == hostLittle(), a.info.name};
    const u64 stated = r.readWord("byte count header");
    if (stated != expected)
        throw Error(path, what + ": the header says " + std::to_string(stated) + " bytes, expected "
                              + std::to_string(expected) + " for " + sizeText);
    if (src.remaining() < expected)
        throw Error(path, what + ": " + std::to_string(expected)
                              + " bytes are stated, the file holds at most "
                              + std::to_string(src.remaining()) + ": the file is truncated");
    return detail::RawPayload{path, src.position(), type, big ? Endian::Big : Endian::Little};
}

DenseVolume readVtiImpl(const std::string& path, const VtiOptions& opt,
                        openvdb::util::NullInterrupter* interrupter,
                        std::optional<detail::RawPayload>* payload)
{
    Parse p;
    p.wanted = opt.array;
    u64 size = 0;
    auto file = openAndParse(path, p, size);
    if (p.pieces == 0)
        throw Error(path, "<ImageData> has no <Piece>: expected one piece holding the data arrays");
    if (p.pieces > 1)
        throw Error(path,
                    "has " + std::to_string(p.pieces)
                        + " pieces: expected one (as vtkXMLImageDataWriter writes by default; "
                          "combine the pieces in VTK or ParaView first)");
    std::array<u64, 3> n{};
    std::array<std::int64_t, 3> lo{};
    extentOf(path, p, n, lo);
    const std::string sizes = detail::dimsText(n);
    const ArrayDesc* a = &chooseArray(path, p, opt);
    const std::string what = "array " + a->info.name;
    const VtkType* t = &arrayType(path, *a, what);
    const u64 ncomp = a->info.components;
    const u64 comp = chooseComponent(path, *a, opt, what);
    const u64 count = tupleCount(path, n, sizes, ncomp, t->size);
    const u64 expected = count * ncomp * t->size;
    const std::string sizeText =
        "WholeExtent " + sizes + " x " + std::to_string(ncomp) + " " + a->info.type;
    const bool big = p.byteOrder == "BigEndian";

    DenseVolume vol;
    vol.sourceFile = path;
    vol.sourceFormat = "vti";
    vol.sourceType = t->name;
    vol.dims = {{std::size_t(n[0]), std::size_t(n[1]), std::size_t(n[2])}};
    geometryOf(p, lo, vol.geometry);
    const std::string& format = a->info.format;
    const u64 dataStart = dataStartOf(path, p, *a, file.get(), size, what);

    // Streaming: uncompressed raw appended scalars of a type decodeBuffer knows; other layouts are
    // read by readVti().
    if (payload) {
        *payload = std::nullopt;
        if (format == "appended" && p.appendedEncoding == "raw" && p.compressor.empty()
            && ncomp == 1 && t->scalar)
            *payload = rawPayload(path, p, *a, *t->scalar, file.get(), size, dataStart + a->offset,
                                  expected, sizeText);
        return vol;
    }
    checkVolumeFitsMemory(path, count, sizes);

    if (interrupter) interrupter->start(("reading " + path).c_str());
    struct End {
        openvdb::util::NullInterrupter* i;
        ~End()
        {
            if (i) i->end();
        }
    } end{interrupter};
    if (format == "ascii") {
        readAsciiValues(path, p, *a, count, ncomp, comp, what, sizeText, vol.values);
        return vol;
    }
    const std::string bytes =
        encodedBytes(path, p, *a, file.get(), size, dataStart, expected, what, sizeText);
    vol.values.resize(std::size_t(count));
    decodeComponent(path, reinterpret_cast<const unsigned char*>(bytes.data()), count, ncomp, comp,
                    *t, big, vol.values.data());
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

DenseVolume readVti(const std::string& path, const VtiOptions& opt,
                    openvdb::util::NullInterrupter* interrupter)
{
    return readVtiImpl(path, opt, interrupter, nullptr);
}

DenseVolume detail::readVtiHeader(const std::string& path, const VtiOptions& opt,
                                  std::optional<detail::RawPayload>& payload)
{
    return readVtiImpl(path, opt, nullptr, &payload);
}

} // namespace splinevdb
