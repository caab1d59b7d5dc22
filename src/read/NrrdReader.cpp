// NRRD (.nrrd, .nhdr + detached data) via teem.
#include "ArrayDecode.h"

#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/util/Error.h>

#include <teem/nrrd.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <unistd.h>
#include <vector>

namespace fs = std::filesystem;

namespace splinevdb {

void checkVolumeFitsMemory(const std::string& path, std::uint64_t count,
                           const std::string& dimsText)
{
    const long pages = ::sysconf(_SC_PHYS_PAGES), pageSize = ::sysconf(_SC_PAGE_SIZE);
    const double memory = pages > 0 && pageSize > 0 ? double(pages) * double(pageSize) : 0.0;
    if (memory > 0.0 && double(count) * 4.0 > memory)
        throw Error(path, "the header claims " + dimsText + " = " + std::to_string(count)
                              + " samples (" + std::to_string(double(count) * 4.0 / 1e9)
                              + " GB as float), more than this machine's "
                              + std::to_string(memory / 1e9)
                              + " GB of memory: expected a smaller volume or a correct header");
}

namespace {

std::string biffText()
{
    char* err = biffGetDone(NRRD);
    std::string s = err ? err : "unknown teem error";
    std::free(err);
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    for (char& c : s)
        if (c == '\n') c = ';';
    return s;
}

struct NrrdDeleter {
    void operator()(Nrrd* n) const { nrrdNuke(n); }
};
struct IoDeleter {
    void operator()(NrrdIoState* n) const { nrrdIoStateNix(n); }
};

std::string typeName(int t)
{
    switch (t) {
    case nrrdTypeChar:
        return "i8";
    case nrrdTypeUChar:
        return "u8";
    case nrrdTypeShort:
        return "i16";
    case nrrdTypeUShort:
        return "u16";
    case nrrdTypeInt:
        return "i32";
    case nrrdTypeUInt:
        return "u32";
    case nrrdTypeLLong:
        return "i64";
    case nrrdTypeULLong:
        return "u64";
    case nrrdTypeFloat:
        return "f32";
    case nrrdTypeDouble:
        return "f64";
    default:
        return "";
    }
}

std::string spaceName(int space)
{
    switch (space) {
    case nrrdSpaceRightAnteriorSuperior:
        return "RAS";
    case nrrdSpaceLeftAnteriorSuperior:
        return "LAS";
    case nrrdSpaceLeftPosteriorSuperior:
        return "LPS";
    default:
        return "";
    }
}

bool isTimeKind(int kind) { return kind == nrrdKindTime; }

/// Byte offset just past the blank line that ends an attached NRRD header.
std::uint64_t attachedDataStart(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line == "\r") return std::uint64_t(in.tellg());
        if (in.tellg() > std::streamoff(1) << 24) break;
    }
    throw Error(path, "the NRRD header has no blank line before the data");
}

/// Byte offset after @a lines lines from @a offset of @a path.
std::uint64_t skipLines(const std::string& path, std::uint64_t offset, int lines)
{
    std::ifstream in(path, std::ios::binary);
    in.seekg(std::streamoff(offset));
    std::string line;
    for (int n = 0; n < lines; ++n)
        if (!std::getline(in, line)) throw Error(path, "the data file ends within its 'line skip'");
    return std::uint64_t(in.tellg());
}

/// Detached data file @a i of the header @a path (relative names are relative to the header).
std::string dataFilePath(const std::string& path, const NrrdIoState& nio, unsigned i)
{
    fs::path f = nio.dataFN[i];
    if (f.is_relative()) f = fs::path(path).parent_path() / f;
    return f.string();
}

/// The streamable block of a raw-encoded NRRD, or nullopt.
std::optional<detail::RawPayload> rawPayload(const std::string& path, const Nrrd& hdr,
                                             const NrrdIoState& nio, const std::string& tname)
{
    if (nio.encoding != nrrdEncodingRaw || nio.dataFNFormat || nio.dataFNArr->len > 1)
        return std::nullopt;
    if (tname == "i64" || tname == "u64" || tname == "f64")
        return std::nullopt; // f64 overflow maps to NaN in readNrrd
    detail::RawPayload p;
    p.type = parseScalarType(tname);
    const std::size_t esize = scalarTypeSize(p.type);
    if (esize > 1 && nio.endian != airEndianLittle && nio.endian != airEndianBig)
        return std::nullopt;
    p.endian = nio.endian == airEndianBig ? Endian::Big : Endian::Little;
    std::uint64_t base = 0;
    if (nio.dataFNArr->len == 1) {
        p.file = dataFilePath(path, nio, 0);
    } else {
        p.file = path;
        base = attachedDataStart(path);
    }
    base = skipLines(p.file, base, nio.lineSkip);
    std::uint64_t bytes = esize;
    for (unsigned a = 0; a < hdr.dim; ++a) bytes *= hdr.axis[a].size;
    if (nio.byteSkip == -1) {
        const std::uint64_t size = detail::fileSize(p.file);
        if (size < bytes) return std::nullopt; // readNrrd reports it
        p.offset = size - bytes;
    } else if (nio.byteSkip >= 0) {
        p.offset = base + std::uint64_t(nio.byteSkip);
    } else {
        return std::nullopt;
    }
    return p;
}

/// Before teem allocates the voxels: the data must be able to hold them (raw, hex and ascii need a
/// least number of bytes, gzip expands at most 1032:1). bzip2 and file-name patterns are not
/// bounded.
void checkNrrdDataSize(const std::string& path, const NrrdIoState& nio, std::uint64_t total,
                       std::size_t esize, const std::string& sizes)
{
    if (nio.dataFNFormat) return;
    std::uint64_t avail = 0;
    std::string where;
    if (nio.dataFNArr->len >= 1) {
        for (unsigned i = 0; i < nio.dataFNArr->len; ++i) {
            const fs::path f = dataFilePath(path, nio, i);
            std::error_code ec;
            if (!fs::is_regular_file(f, ec))
                throw Error(path, "data file " + f.string()
                                      + " does not exist: expected the file the header names");
            avail += std::uint64_t(fs::file_size(f, ec));
        }
        where = nio.dataFNArr->len == 1 ? "the data file" : "the data files";
    } else {
        const std::uint64_t start = attachedDataStart(path);
        const std::uint64_t size = detail::fileSize(path);
        avail = size > start ? size - start : 0;
        where = "the data after the header";
    }
    const std::uint64_t need = total * esize; // total <= 2^62 / ... checked by the caller
    auto fail = [&](const std::string& why) {
        throw Error(path, where + " holds " + std::to_string(avail) + " bytes: " + why + " (sizes "
                              + sizes + "): the file is truncated or the header is wrong");
    };
    if (nio.encoding == nrrdEncodingRaw && avail < need)
        fail("expected at least " + std::to_string(need) + " bytes of raw voxels");
    if (nio.encoding == nrrdEncodingHex && avail / 2 < need)
        fail("expected at least " + std::to_string(2 * need) + " hex digits");
    if (nio.encoding == nrrdEncodingAscii && avail < total)
        fail("expected at least one character per value, " + std::to_string(total) + " values");
    if (nio.encoding == nrrdEncodingGzip
        && avail < (need - std::min<std::uint64_t>(need, 4096)) / 1032)
        fail(std::to_string(need)
             + " bytes of voxels cannot come from so little gzip data (deflate expands at most "
               "1032:1)");
}

/// Which axes of the array are spatial, which one (at most) holds frames or channels.
struct NrrdAxes {
    std::vector<unsigned> spatial, extra;
    std::string sizes; ///< "n0 x n1 x ..." for messages
};

/// Checks the header's dimension, type and sizes before teem allocates; returns the type name.
std::string checkNrrdHeader(const std::string& path, const Nrrd& nrrd, const NrrdIoState& nio,
                            NrrdAxes& axes)
{
    const unsigned dim = nrrd.dim;
    if (dim < 2 || dim > 4)
        throw Error(path, "NRRD dimension " + std::to_string(dim)
                              + " is not supported: expected a 2-D, 3-D or 4-D array");
    const std::string tname = typeName(nrrd.type);
    if (tname.empty())
        throw Error(path,
                    std::string("NRRD type '") + airEnumStr(nrrdType, nrrd.type)
                        + "' is not supported: expected an integer or floating-point scalar type");
    std::uint64_t total = 1;
    for (unsigned a = 0; a < dim; ++a) {
        const std::uint64_t n = nrrd.axis[a].size;
        if (n == 0)
            throw Error(path, "NRRD axis " + std::to_string(a) + " has size 0: expected sizes > 0");
        if (total > (std::uint64_t(1) << 62) / n)
            throw Error(path, "NRRD sizes overflow 64 bits: the header is corrupt");
        total *= n;
        axes.sizes += (a ? " x " : "") + std::to_string(n);
    }
    checkVolumeFitsMemory(path, total, axes.sizes);
    checkNrrdDataSize(path, nio, total, scalarTypeSize(parseScalarType(tname)), axes.sizes);
    return tname;
}

/// Sorts the axes into spatial ones and one extra (frame or channel) axis.
void classifyAxes(const std::string& path, const Nrrd& nrrd, NrrdAxes& axes)
{
    const unsigned dim = nrrd.dim, sdim = nrrd.spaceDim;
    for (unsigned a = 0; a < dim; ++a) {
        bool isSpace;
        if (sdim > 0)
            isSpace = nrrdSpaceVecExists(sdim, nrrd.axis[a].spaceDirection);
        else
            isSpace =
                dim < 4
                || !(nrrd.axis[a].kind != nrrdKindUnknown && nrrd.axis[a].kind != nrrdKindDomain
                     && nrrd.axis[a].kind != nrrdKindSpace);
        (isSpace ? axes.spatial : axes.extra).push_back(a);
    }
    if (dim == 4 && axes.extra.empty()) axes.extra.push_back(3), axes.spatial.pop_back();
    if (axes.spatial.size() + (dim == 2 ? 1 : 0) != 3 || axes.extra.size() > 1)
        throw Error(path, "NRRD with " + std::to_string(axes.spatial.size())
                              + " spatial axes (sizes " + axes.sizes
                              + "): expected 3 spatial axes and at most one frame or channel axis");
    if (sdim != 0 && sdim != 3 && !(sdim == 2 && axes.spatial.size() == 2))
        throw Error(
            path, "NRRD space dimension " + std::to_string(sdim)
                      + " is not supported: expected a 3-D space (or a 2-D space for a 2-D image)");
}

/// The index along the extra axis that @a sel picks (0 without one).
std::uint64_t pickAlongExtra(const std::string& path, const Nrrd& nrrd, const NrrdAxes& axes,
                             const VolumeSelect& sel)
{
    if (axes.extra.empty()) {
        if (sel.frame || sel.channel)
            throw Error(path, "is a 3-D volume (sizes " + axes.sizes
                                  + "): --frame and --channel apply to 4-D inputs only");
        return 0;
    }
    const auto& ax = nrrd.axis[axes.extra[0]];
    const bool time = isTimeKind(ax.kind);
    const char* what = time ? "frame" : "channel";
    const std::optional<std::uint64_t> chosen = sel.frame ? sel.frame : sel.channel;
    if (!chosen)
        throw Error(path, "is 4-D: axis " + std::to_string(axes.extra[0]) + " (kind '"
                              + airEnumStr(nrrdKind, ax.kind) + "') holds "
                              + std::to_string(ax.size) + " " + what + "s (sizes " + axes.sizes
                              + "): expected --" + what + " N to pick one, 0 <= N < "
                              + std::to_string(ax.size));
    if (sel.frame && sel.channel)
        throw Error(path, "has one extra axis: expected only one of --frame and --channel");
    if (*chosen >= ax.size)
        throw Error(path, std::string(what) + " " + std::to_string(*chosen)
                              + " is out of range: expected 0 <= N < " + std::to_string(ax.size));
    return *chosen;
}

/// Loads the data and copies the picked 3-D part into @a vol (x fastest).
void loadNrrdValues(const std::string& path, const NrrdAxes& axes, std::uint64_t pick,
                    DenseVolume& vol, openvdb::util::NullInterrupter* interrupter)
{
    if (interrupter) interrupter->start(("reading " + path).c_str());
    std::unique_ptr<Nrrd, NrrdDeleter> data(nrrdNew());
    if (nrrdLoad(data.get(), path.c_str(), nullptr)) {
        if (interrupter) interrupter->end();
        throw Error(path, "cannot read the NRRD data: " + biffText());
    }
    if (interrupter) interrupter->end();

    const unsigned dim = data->dim;
    std::array<std::uint64_t, 3> n{{1, 1, 1}}, stride{{0, 0, 0}};
    std::vector<std::uint64_t> axisStride(dim);
    std::uint64_t s = 1;
    for (unsigned a = 0; a < dim; ++a) axisStride[a] = s, s *= data->axis[a].size;
    for (std::size_t c = 0; c < axes.spatial.size(); ++c)
        n[c] = data->axis[axes.spatial[c]].size, stride[c] = axisStride[axes.spatial[c]];
    const std::uint64_t base = axes.extra.empty() ? 0 : pick * axisStride[axes.extra[0]];
    for (int c = 0; c < 3; ++c) vol.dims[c] = std::size_t(n[c]);
    vol.values.resize(vol.size());

    double (*lookup)(const void*, size_t) = nrrdDLookup[data->type];
    const void* ptr = data->data;
    const bool isF64 = data->type == nrrdTypeDouble;
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, vol.dims[2]),
        [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t k = r.begin(); k != r.end(); ++k)
                for (std::size_t j = 0; j < vol.dims[1]; ++j)
                    for (std::size_t i = 0; i < vol.dims[0]; ++i) {
                        const double v = lookup(
                            ptr, size_t(base + i * stride[0] + j * stride[1] + k * stride[2]));
                        vol.at(i, j, k) =
                            (isF64 && std::isfinite(v) && std::abs(v) > 3.4e38) ? NAN : float(v);
                    }
        });
}

/// A 2-D image in a 2-D space: the plane z = 0, unit normal +z.
void planeGeometry(const std::string& path, const Nrrd& hdr, const NrrdAxes& axes, DenseVolume& vol)
{
    VolumeGeometry& g = vol.geometry;
    for (std::size_t c = 0; c < 2; ++c) {
        const double* d = hdr.axis[axes.spatial[c]].spaceDirection;
        const double len = std::hypot(d[0], d[1]);
        if (!std::isfinite(len) || len == 0.0)
            throw Error(path, "NRRD space direction of axis " + std::to_string(axes.spatial[c])
                                  + " is zero or not finite");
        g.spacing[c] = len;
        for (int r = 0; r < 2; ++r) g.direction(r, int(c)) = d[r] / len;
        g.direction(2, int(c)) = 0.0;
    }
    for (int r = 0; r < 2; ++r)
        g.origin[r] = std::isfinite(hdr.spaceOrigin[r]) ? hdr.spaceOrigin[r] : 0.0;
    if (hdr.spaceUnits[0] && hdr.spaceUnits[0][0]) vol.units = hdr.spaceUnits[0];
}

/// A 3-D space: the axes' space directions (a 2-D image gets a unit normal to its slice).
void spaceGeometry(const std::string& path, const Nrrd& hdr, const NrrdAxes& axes, DenseVolume& vol)
{
    VolumeGeometry& g = vol.geometry;
    for (std::size_t c = 0; c < 3; ++c) {
        if (c >= axes.spatial.size()) {
            openvdb::Vec3d a(g.direction(0, 0), g.direction(1, 0), g.direction(2, 0));
            openvdb::Vec3d b(g.direction(0, 1), g.direction(1, 1), g.direction(2, 1));
            openvdb::Vec3d nrm = a.cross(b);
            nrm.normalize();
            for (int r = 0; r < 3; ++r) g.direction(r, 2) = nrm[r];
            g.spacing[2] = 1.0;
            continue;
        }
        const double* d = hdr.axis[axes.spatial[c]].spaceDirection;
        const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        if (!(len > 0.0) || !std::isfinite(len))
            throw Error(path, "NRRD space direction of axis " + std::to_string(axes.spatial[c])
                                  + " is zero or not finite: expected a non-zero vector");
        g.spacing[c] = len;
        for (int r = 0; r < 3; ++r) g.direction(r, c) = d[r] / len;
    }
    for (int r = 0; r < 3; ++r)
        g.origin[r] = std::isfinite(hdr.spaceOrigin[r]) ? hdr.spaceOrigin[r] : 0.0;
    vol.space = spaceName(hdr.space);
    if (hdr.spaceUnits[0] && hdr.spaceUnits[0][0]) vol.units = hdr.spaceUnits[0];
}

/// No space: per-axis spacing and min.
void axisGeometry(const Nrrd& hdr, const NrrdAxes& axes, DenseVolume& vol)
{
    VolumeGeometry& g = vol.geometry;
    for (std::size_t c = 0; c < axes.spatial.size(); ++c) {
        const auto& ax = hdr.axis[axes.spatial[c]];
        g.spacing[c] = std::isfinite(ax.spacing) && ax.spacing != 0.0 ? std::abs(ax.spacing) : 1.0;
        if (std::isfinite(ax.spacing) && ax.spacing < 0.0) g.direction(c, c) = -1.0;
        g.origin[c] = std::isfinite(ax.min) ? ax.min : 0.0;
        if (ax.units && ax.units[0]) vol.units = ax.units;
    }
}

DenseVolume readNrrdImpl(const std::string& path, const VolumeSelect& sel,
                         openvdb::util::NullInterrupter* interrupter,
                         std::optional<detail::RawPayload>* payload)
{
    detail::fileSize(path); // exists, is a file
    std::unique_ptr<Nrrd, NrrdDeleter> nrrd(nrrdNew());
    std::unique_ptr<NrrdIoState, IoDeleter> nio(nrrdIoStateNew());

    // Header first: check the sizes before teem allocates.
    nrrdIoStateSet(nio.get(), nrrdIoStateSkipData, AIR_TRUE);
    if (nrrdLoad(nrrd.get(), path.c_str(), nio.get()))
        throw Error(path, "cannot read the NRRD header: " + biffText());
    NrrdAxes axes;
    const std::string tname = checkNrrdHeader(path, *nrrd, *nio, axes);
    classifyAxes(path, *nrrd, axes);
    const std::uint64_t pick = pickAlongExtra(path, *nrrd, axes, sel);

    DenseVolume vol;
    vol.sourceFile = path;
    vol.sourceFormat = "nrrd";
    vol.sourceType = tname;
    const Nrrd* hdr = nrrd.get();
    if (payload) {
        *payload = std::nullopt;
        bool inOrder = axes.extra.empty();
        for (std::size_t c = 0; c < axes.spatial.size(); ++c)
            inOrder = inOrder && axes.spatial[c] == c;
        if (inOrder) *payload = rawPayload(path, *hdr, *nio, tname);
        for (std::size_t c = 0; c < axes.spatial.size(); ++c)
            vol.dims[c] = std::size_t(hdr->axis[axes.spatial[c]].size);
        for (std::size_t c = axes.spatial.size(); c < 3; ++c) vol.dims[c] = 1;
    } else {
        loadNrrdValues(path, axes, pick, vol, interrupter);
    }

    // Geometry: world = origin + sum_c dir_c * index_c.
    if (hdr->spaceDim == 2)
        planeGeometry(path, *hdr, axes, vol);
    else if (hdr->spaceDim == 3)
        spaceGeometry(path, *hdr, axes, vol);
    else
        axisGeometry(*hdr, axes, vol);
    return vol;
}

} // namespace

DenseVolume readNrrd(const std::string& path, const VolumeSelect& sel,
                     openvdb::util::NullInterrupter* interrupter)
{
    return readNrrdImpl(path, sel, interrupter, nullptr);
}

DenseVolume detail::readNrrdHeader(const std::string& path, const VolumeSelect& sel,
                                   std::optional<detail::RawPayload>& payload)
{
    return readNrrdImpl(path, sel, nullptr, &payload);
}

} // namespace splinevdb
