// Format dispatch for dense volume inputs.
#include <splinevdb/read/NpyReader.h>
#include <splinevdb/read/RawReader.h>
#include <splinevdb/read/VolumeReader.h>
#include <splinevdb/util/Error.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace splinevdb {

namespace {

std::string lowerExtension(const std::string& path)
{
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return ext;
}

bool hasNpyMagic(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    char head[6] = {0};
    in.read(head, 6);
    return in.gcount() == 6 && std::memcmp(head, "\x93NUMPY", 6) == 0;
}

} // namespace

std::string volumeFormat(const std::string& path, const std::string& format, bool rawHint)
{
    if (!format.empty()) {
        if (format == "raw" || format == "npy") return format;
        throw Error(path, "unknown input format '" + format + "': expected raw or npy");
    }
    const std::string ext = lowerExtension(path);
    if (ext == ".npy") return "npy";
    if (ext == ".raw" || ext == ".bin" || ext == ".dat" || ext == ".img") return "raw";
    if (hasNpyMagic(path)) return "npy";
    if (rawHint) return "raw";
    if (ext == ".npz")
        throw Error(path, ".npz archives are not supported: expected a .npy file; extract one array, "
                          "e.g. np.save('a.npy', np.load(f)['name'])");
    if (ext == ".vdb") throw Error(path, "is already a VDB file: expected a raw or .npy input");
    throw Error(path, "cannot tell the input format from the name: expected a .npy file, or a raw file "
                      "(.raw, .bin, .dat, .img, or any name when its dims and type are given)");
}

DenseVolume readVolume(const std::string& path, const ReadOptions& opt, openvdb::util::NullInterrupter* interrupter)
{
    const bool rawGiven = opt.dims || opt.type || opt.endian || opt.offset;
    const std::string format = volumeFormat(path, opt.format, rawGiven);
    VolumeGeometry geometry;
    if (opt.spacing) geometry.spacing = *opt.spacing;
    if (opt.origin) geometry.origin = *opt.origin;
    try {
        makeTransform(geometry); // validate the geometry before reading a possibly large file
    } catch (const Error& e) {
        throw Error(path, e.what());
    }
    DenseVolume vol;
    if (format == "npy") {
        if (rawGiven)
            throw Error(path, "dims, type, endian and offset describe raw files only: a .npy file carries its own "
                              "shape and dtype (leave them out)");
        NpyOptions n;
        n.axes = opt.axes;
        vol = readNpy(path, n, interrupter);
    } else {
        if (!opt.dims || !opt.type) {
            const std::string what = !opt.dims && !opt.type ? "its dims and element type" : !opt.dims ? "its dims" : "its element type";
            const std::string flags = std::string(!opt.dims ? "--dims X,Y,Z" : "") + (!opt.dims && !opt.type ? " and " : "")
                                      + (!opt.type ? "--type u8|i8|u16|i16|u32|i32|f32|f64" : "");
            throw Error(path, "a raw file needs " + what + ": expected " + flags);
        }
        RawOptions r;
        r.dims = *opt.dims;
        r.type = *opt.type;
        r.endian = opt.endian.value_or(Endian::Little);
        r.offset = opt.offset.value_or(0);
        r.axes = opt.axes;
        vol = readRaw(path, r, interrupter);
    }
    vol.geometry = geometry;
    return vol;
}

} // namespace splinevdb
