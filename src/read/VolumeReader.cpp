// Format dispatch for dense volume inputs.
#include "ArrayDecode.h"
#include "Hdf5Plugin.h"

#include <splinevdb/read/Hdf5Reader.h>
#include <splinevdb/read/NpyReader.h>
#include <splinevdb/read/RawReader.h>
#include <splinevdb/read/VolumeReader.h>
#include <splinevdb/read/VtkImageReader.h>
#include <splinevdb/util/Error.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace splinevdb {

namespace {

std::string lowerExtension(const std::string& path)
{
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    return ext;
}

bool hasNpyMagic(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    char head[6] = {0};
    in.read(head, 6);
    return in.gcount() == 6 && std::memcmp(head, "\x93NUMPY", 6) == 0;
}

bool hasMagic(const std::string& path, const char* magic, std::size_t n)
{
    std::ifstream in(path, std::ios::binary);
    std::string head(n, '\0');
    in.read(&head[0], std::streamsize(n));
    return std::size_t(in.gcount()) == n && head.compare(0, n, magic, n) == 0;
}

/// "DICM" at byte 128: a DICOM Part 10 file.
bool hasDicomMagic(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    char head[132] = {0};
    in.read(head, 132);
    return in.gcount() == 132 && std::memcmp(head + 128, "DICM", 4) == 0;
}

/// The HDF5 signature at byte 0 (files with a user block have it at 512, 1024, ...: HDF5 finds
/// those itself).
bool hasHdf5Magic(const std::string& path) { return hasMagic(path, "\x89HDF\r\n\x1a\n", 8); }

/// A VTK XML file: "<VTKFile" within its first 1 KB (after an optional XML declaration and
/// comments).
bool hasVtkXmlMagic(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    std::string head(1024, '\0');
    in.read(&head[0], std::streamsize(head.size()));
    head.resize(std::size_t(in.gcount()));
    const std::size_t start = head.find_first_not_of(" \t\r\n");
    return start != std::string::npos && head[start] == '<'
           && head.find("<VTKFile") != std::string::npos;
}

/// The VtiOptions of @a opt.
VtiOptions vtiOptions(const ReadOptions& opt)
{
    VtiOptions v;
    v.array = opt.array;
    v.component = opt.select.channel;
    return v;
}

bool endsWith(const std::string& s, const std::string& suffix)
{
    if (s.size() < suffix.size()) return false;
    for (std::size_t n = 0; n < suffix.size(); ++n)
        if (std::tolower((unsigned char)s[s.size() - suffix.size() + n]) != suffix[n]) return false;
    return true;
}

/// Maps @a vol's geometry from its file's convention to @a world.
void applyWorld(DenseVolume& vol, WorldConvention world)
{
    vol.fileSpace = vol.space;
    if (world == WorldConvention::File || vol.space.size() != 3) return;
    const std::string target = world == WorldConvention::Ras ? "RAS" : "LPS";
    openvdb::Mat3d flip = openvdb::Mat3d::identity();
    for (int a = 0; a < 3; ++a)
        if (vol.space[std::size_t(a)] != target[std::size_t(a)]) flip(a, a) = -1.0;
    vol.geometry.origin = flip * vol.geometry.origin;
    vol.geometry.direction = flip * vol.geometry.direction;
    vol.space = target;
}

} // namespace

void detail::tiffGeometry(DenseVolume& vol, const ReadOptions& opt, const VolumeGeometry& given)
{
    if (opt.spacing) {
        vol.geometry = given;
        vol.units.clear();
        return;
    }
    if (vol.units.empty()) {
        std::ostringstream z;
        z << *opt.sliceSpacing;
        throw Error(vol.sourceFile,
                    "--spacing " + z.str()
                        + " gives the slice spacing only, and the pages have no resolution tags "
                          "(XResolution/YResolution in inch or cm): expected --spacing sx,sy,sz");
    }
    VolumeGeometry g = given;
    g.spacing = openvdb::Vec3d(vol.geometry.spacing[0], vol.geometry.spacing[1], *opt.sliceSpacing);
    try {
        makeTransform(g);
    } catch (const Error& e) {
        throw Error(vol.sourceFile, e.what());
    }
    vol.geometry = g;
}

WorldConvention parseWorldConvention(const std::string& name)
{
    if (name == "ras") return WorldConvention::Ras;
    if (name == "lps") return WorldConvention::Lps;
    if (name == "file") return WorldConvention::File;
    throw Error("unknown world convention '" + name + "': expected ras, lps or file");
}

const char* worldConventionName(WorldConvention w)
{
    return w == WorldConvention::Ras ? "ras" : w == WorldConvention::Lps ? "lps" : "file";
}

std::string volumeFormat(const std::string& path, const std::string& format, bool rawHint)
{
    if (!format.empty()) {
        if (format == "raw" || format == "npy" || format == "npz" || format == "nrrd"
            || format == "nifti" || format == "metaimage" || format == "tiff" || format == "dicom"
            || format == "hdf5" || format == "vti")
            return format;
        if (format == "mha" || format == "mhd") return "metaimage";
        if (format == "nii") return "nifti";
        throw Error(
            path,
            "unknown input format '" + format
                + "': expected raw, npy, npz, nrrd, nifti, metaimage, tiff, dicom, hdf5 or vti");
    }
    const std::string ext = lowerExtension(path);
    if (ext == ".npy") return "npy";
    if (ext == ".npz") return "npz";
    if (ext == ".tif" || ext == ".tiff" || path.find_first_of("*?[") != std::string::npos)
        return "tiff";
    {
        std::error_code ec;
        if (std::filesystem::is_directory(path, ec)) {
            for (const auto& e : std::filesystem::directory_iterator(path, ec))
                if (e.is_regular_file()
                    && (lowerExtension(e.path().string()) == ".tif"
                        || lowerExtension(e.path().string()) == ".tiff"))
                    return "tiff";
            return "dicom";
        }
    }
    if (ext == ".dcm" || ext == ".dicom" || hasDicomMagic(path)) return "dicom";
    if (ext == ".nrrd" || ext == ".nhdr") return "nrrd";
    if (ext == ".nii" || endsWith(path, ".nii.gz") || ext == ".hdr") return "nifti";
    if (ext == ".mha" || ext == ".mhd") return "metaimage";
    if (ext == ".vti") return "vti";
    if (ext == ".h5" || ext == ".hdf5" || ext == ".hdf" || ext == ".he5" || ext == ".nc"
        || ext == ".nc4" || hasHdf5Magic(path))
        return "hdf5";
    if (ext == ".img" && !rawHint) {
        std::error_code ec;
        if (std::filesystem::exists(std::filesystem::path(path).replace_extension(".hdr"), ec))
            return "nifti";
    }
    if (hasMagic(path, "NRRD000", 7)) return "nrrd";
    if (hasVtkXmlMagic(path)) return "vti";
    if (ext == ".raw" || ext == ".bin" || ext == ".dat" || ext == ".img") return "raw";
    if (hasNpyMagic(path)) return "npy";
    if (rawHint) return "raw";
    if (ext == ".vdb") throw Error(path, "is already a VDB file: expected a raw or .npy input");
    throw Error(path,
                "cannot tell the input format from the name: expected .npy, .npz, .nrrd/.nhdr, "
                ".nii/.nii.gz/.hdr/.img (NIfTI or Analyze), .mha/.mhd, .vti (VTK ImageData), "
                ".h5/.hdf5/.nc (HDF5, NetCDF-4), .tif/.tiff (a stack: a directory or glob "
                "of slices), a DICOM series directory (or a multi-frame .dcm file), or a raw file "
                "(.raw, .bin, .dat, .img, or any name when its dims and type are given); --format "
                "names it");
}

/// A self-describing file (NRRD, NIfTI, MetaImage, VTK ImageData, DICOM): its reader, then the
/// geometry flags over the header's, then the world convention.
static DenseVolume readHeaderFormat(const std::string& path, const std::string& format,
                                    const ReadOptions& opt, bool rawGiven,
                                    openvdb::util::NullInterrupter* interrupter)
{
    DenseVolume vol;
    if (rawGiven)
        throw Error(path, "dims, type, endian and offset describe raw files only: a " + format
                              + " file carries its own (leave them out)");
    if (format == "nrrd")
        vol = readNrrd(path, opt.select, interrupter);
    else if (format == "nifti")
        vol = readNifti(path, opt.select, interrupter);
    else if (format == "vti") {
        if (opt.select.frame)
            throw Error(path, "--frame does not apply to .vti files (one time step per file)");
        vol = readVti(path, vtiOptions(opt), interrupter);
    } else if (format == "dicom") {
        if (opt.select.frame || opt.select.channel)
            throw Error(path, "--frame and --channel do not apply to DICOM series");
        vol = readDicomSeries(path, opt.series, interrupter);
    } else
        vol = readMetaImage(path, opt.select, interrupter);
    if (opt.spacing) vol.geometry.spacing = *opt.spacing;
    if (opt.origin) vol.geometry.origin = *opt.origin;
    try {
        makeTransform(vol.geometry);
    } catch (const Error& e) {
        throw Error(path, std::string("invalid geometry in the header: ") + e.what());
    }
    applyWorld(vol, opt.world);
    return vol;
}

/// The geometry --spacing, --origin and a single --spacing value (TIFF only) give, checked before
/// a possibly large file is read; throws Error naming @a path when it is invalid.
static VolumeGeometry givenGeometry(const std::string& path, const std::string& format,
                                    const ReadOptions& opt)
{
    VolumeGeometry geometry;
    if (opt.spacing) geometry.spacing = *opt.spacing;
    if (opt.origin) geometry.origin = *opt.origin;
    if (opt.sliceSpacing && (format != "tiff" || opt.spacing))
        throw Error(path, "a single --spacing value applies to TIFF stacks with resolution tags "
                          "only: expected --spacing sx,sy,sz");
    if (opt.sliceSpacing) geometry.spacing[2] = *opt.sliceSpacing;
    try {
        makeTransform(geometry);
    } catch (const Error& e) {
        throw Error(path, e.what());
    }
    return geometry;
}

/// The raw reader's options from @a opt; throws Error naming @a path unless it has dims and a type.
static RawOptions rawOptions(const std::string& path, const ReadOptions& opt)
{
    if (!opt.dims || !opt.type) {
        const std::string what = !opt.dims && !opt.type ? "its dims and element type"
                                 : !opt.dims            ? "its dims"
                                                        : "its element type";
        const std::string flags = std::string(!opt.dims ? "--dims X,Y,Z" : "")
                                  + (!opt.dims && !opt.type ? " and " : "")
                                  + (!opt.type ? "--type u8|i8|u16|i16|u32|i32|f32|f64" : "");
        throw Error(path, "a raw file needs " + what + ": expected " + flags);
    }
    RawOptions r;
    r.dims = *opt.dims;
    r.type = *opt.type;
    r.endian = opt.endian.value_or(Endian::Little);
    r.offset = opt.offset.value_or(0);
    r.axes = opt.axes;
    return r;
}

DenseVolume readVolume(const std::string& path, const ReadOptions& opt,
                       openvdb::util::NullInterrupter* interrupter)
{
    const bool rawGiven = opt.dims || opt.type || opt.endian || opt.offset;
    const std::string format = volumeFormat(path, opt.format, rawGiven);
    const VolumeGeometry geometry = givenGeometry(path, format, opt);
    DenseVolume vol;
    if (!opt.series.empty() && format != "dicom")
        throw Error(path, "--series applies to DICOM directories only");
    if (!opt.dataset.empty() && format != "hdf5")
        throw Error(path, "--dataset applies to HDF5 files only");
    const bool header = format == "nrrd" || format == "nifti" || format == "metaimage"
                        || format == "dicom" || format == "vti";
    if (!opt.array.empty() && format != "npz" && format != "vti")
        throw Error(path, "--array applies to .npz archives and .vti files only");
    if (header) return readHeaderFormat(path, format, opt, rawGiven, interrupter);
    if (format == "tiff") {
        if (rawGiven)
            throw Error(
                path,
                "dims, type, endian and offset describe raw files only: leave them out for TIFF");
        if (!opt.spacing && !opt.sliceSpacing)
            throw Error(path, "a TIFF stack states no slice spacing: expected --spacing sx,sy,sz "
                              "(or --spacing SZ when its pages carry resolution tags)");
        vol = readTiffStack(path, opt.select, interrupter);
        detail::tiffGeometry(vol, opt, geometry);
        return vol;
    }
    if (opt.select.frame || opt.select.channel)
        throw Error(path,
                    "--frame and --channel apply to 4-D NRRD, NIfTI and MetaImage inputs only");
    if (format == "hdf5") {
        if (rawGiven)
            throw Error(path, "dims, type, endian and offset describe raw files only: an HDF5 "
                              "dataset carries its own "
                              "shape and type (leave them out)");
        Hdf5Options h;
        h.dataset = opt.dataset;
        h.axes = opt.axes;
        vol = readHdf5(path, h, interrupter);
        detail::applyHdf5Geometry(path, h.dataset.empty() ? "(the file's only 3-D one)" : h.dataset,
                                  opt, vol);
        return vol;
    }
    if (format == "npy" || format == "npz") {
        if (rawGiven)
            throw Error(path, "dims, type, endian and offset describe raw files only: a .npy file "
                              "carries its own "
                              "shape and dtype (leave them out)");
        NpyOptions n;
        n.axes = opt.axes;
        vol = format == "npz" ? readNpz(path, opt.array, n, interrupter)
                              : readNpy(path, n, interrupter);
    } else {
        vol = readRaw(path, rawOptions(path, opt), interrupter);
    }
    vol.geometry = geometry;
    return vol;
}

std::optional<detail::RawPayload>
detail::streamableVolume(const std::string& path, const ReadOptions& opt, DenseVolume& meta)
{
    const bool rawGiven = opt.dims || opt.type || opt.endian || opt.offset;
    std::string format;
    try {
        format = volumeFormat(path, opt.format, rawGiven);
    } catch (const Error&) {
        return std::nullopt; // readVolume reports it
    }
    if (!opt.series.empty() || (!opt.array.empty() && format != "vti") || !opt.dataset.empty())
        return std::nullopt;
    VolumeGeometry geometry;
    if (opt.spacing) geometry.spacing = *opt.spacing;
    if (opt.origin) geometry.origin = *opt.origin;
    try {
        makeTransform(geometry);
    } catch (const Error&) {
        return std::nullopt;
    }
    DenseVolume vol;
    std::optional<RawPayload> payload;
    if (format == "raw") {
        if (!opt.dims || !opt.type || opt.axes != Axes::ZYX || opt.select.frame
            || opt.select.channel)
            return std::nullopt;
        const std::array<std::uint64_t, 3> d = *opt.dims;
        checkedSampleCount(path, d, scalarTypeSize(*opt.type));
        vol.sourceFile = path;
        vol.sourceFormat = "raw";
        vol.sourceType = scalarTypeName(*opt.type);
        vol.dims = {{std::size_t(d[0]), std::size_t(d[1]), std::size_t(d[2])}};
        vol.geometry = geometry;
        payload = RawPayload{path, opt.offset.value_or(0), *opt.type,
                             opt.endian.value_or(Endian::Little)};
    } else if (format == "nrrd" || format == "metaimage" || format == "vti") {
        if (rawGiven) return std::nullopt;
        if (format == "vti") {
            if (opt.select.frame) return std::nullopt;
            vol = readVtiHeader(path, vtiOptions(opt), payload);
        } else {
            vol = format == "nrrd" ? readNrrdHeader(path, opt.select, payload)
                                   : readMetaImageHeader(path, opt.select, payload);
        }
        if (!payload) return std::nullopt;
        // As readVolume does for header formats.
        if (opt.spacing) vol.geometry.spacing = *opt.spacing;
        if (opt.origin) vol.geometry.origin = *opt.origin;
        try {
            makeTransform(vol.geometry);
        } catch (const Error&) {
            return std::nullopt;
        }
        applyWorld(vol, opt.world);
    } else {
        return std::nullopt;
    }
    meta = std::move(vol);
    return payload;
}

} // namespace splinevdb
