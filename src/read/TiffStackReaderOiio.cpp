// TIFF stacks via OpenImageIO (built into the image plugin, see src/plugin/ImagePlugin.h): one
// multi-page file, or a directory / glob of slices in natural order.
#include "ArrayDecode.h"
#include "../plugin/ImagePlugin.h"

#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/util/Error.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>

namespace fs = std::filesystem;

namespace splinevdb {

namespace {

std::string typeName(const OIIO::TypeDesc& t)
{
    switch (t.basetype) {
    case OIIO::TypeDesc::UINT8:
        return "u8";
    case OIIO::TypeDesc::INT8:
        return "i8";
    case OIIO::TypeDesc::UINT16:
        return "u16";
    case OIIO::TypeDesc::INT16:
        return "i16";
    case OIIO::TypeDesc::UINT32:
        return "u32";
    case OIIO::TypeDesc::INT32:
        return "i32";
    case OIIO::TypeDesc::HALF:
        return "f16";
    case OIIO::TypeDesc::FLOAT:
        return "f32";
    case OIIO::TypeDesc::DOUBLE:
        return "f64";
    default:
        return t.c_str();
    }
}

/// Takes the stack's size, spacing (XResolution/YResolution in inch or cm), type and channel
/// count from its first page @a spec, in @a file; throws Error unless @a sel picks one channel.
void startStack(const OIIO::ImageSpec& spec, const std::string& file, const VolumeSelect& sel,
                DenseVolume& vol)
{
    const int channels = spec.nchannels;
    vol.dims = {{std::size_t(spec.width), std::size_t(spec.height), 0}};
    // XResolution/YResolution are pixels per ResolutionUnit: a spacing only for inch or cm.
    const float xr = spec.get_float_attribute("XResolution", 0.0f);
    const float yr = spec.get_float_attribute("YResolution", 0.0f);
    const std::string unit = spec.get_string_attribute("ResolutionUnit");
    const double mm = unit == "in" || unit == "inch" ? 25.4 : unit == "cm" ? 10.0 : 0.0;
    if (mm > 0.0 && xr > 0.0f && yr > 0.0f && std::isfinite(xr) && std::isfinite(yr)) {
        vol.geometry.spacing[0] = mm / double(xr);
        vol.geometry.spacing[1] = mm / double(yr);
        vol.units = "mm";
    }
    vol.sourceType = typeName(spec.format);
    if (channels > 1 && !sel.channel)
        throw Error(file, "has " + std::to_string(channels)
                              + " channels per pixel: expected --channel N to pick one, 0 <= N < "
                              + std::to_string(channels));
    if (sel.channel && *sel.channel >= std::uint64_t(channels))
        throw Error(file, "channel " + std::to_string(*sel.channel)
                              + " is out of range: expected 0 <= N < " + std::to_string(channels));
}

/// Replaces the @a n floats at @a dst, which convert_pixel_values normalised from the integers
/// of type @a native at @a raw, by the integers' values (a plain cast).
void castIntegers(const OIIO::TypeDesc& native, const unsigned char* raw, std::size_t n,
                  const std::string& file, float* dst)
{
    for (std::size_t k = 0; k < n; ++k) {
        const unsigned char* p = raw + k * native.size();
        switch (native.basetype) {
        case OIIO::TypeDesc::UINT8:
            dst[k] = float(*p);
            break;
        case OIIO::TypeDesc::INT8:
            dst[k] = float(*reinterpret_cast<const std::int8_t*>(p));
            break;
        case OIIO::TypeDesc::UINT16: {
            std::uint16_t v;
            std::memcpy(&v, p, 2);
            dst[k] = float(v);
            break;
        }
        case OIIO::TypeDesc::INT16: {
            std::int16_t v;
            std::memcpy(&v, p, 2);
            dst[k] = float(v);
            break;
        }
        case OIIO::TypeDesc::UINT32: {
            std::uint32_t v;
            std::memcpy(&v, p, 4);
            dst[k] = float(v);
            break;
        }
        case OIIO::TypeDesc::INT32: {
            std::int32_t v;
            std::memcpy(&v, p, 4);
            dst[k] = float(v);
            break;
        }
        default:
            throw Error(file, std::string("pixel type ") + native.c_str() + " is not supported");
        }
    }
}

/// Reads channel @a c of page @a sub of @a in (in @a file) into @a values as floats, through
/// @a raw in the file's own type (OIIO would normalise integers to [0,1] when asked for float).
void readPage(OIIO::ImageInput& in, int sub, int c, const std::string& file,
              std::vector<unsigned char>& raw, std::vector<float>& values)
{
    const OIIO::ImageSpec& spec = in.spec();
    const std::size_t n = std::size_t(spec.width) * std::size_t(spec.height);
    const OIIO::TypeDesc native = spec.format;
    raw.resize(n * native.size());
    if (!in.read_image(sub, 0, c, c + 1, native, raw.data()))
        throw Error(file, "cannot read page " + std::to_string(sub) + ": " + in.geterror());
    values.resize(n);
    float* dst = values.data();
    if (!OIIO::convert_pixel_values(native, raw.data(), OIIO::TypeDesc::FLOAT, dst, int(n)))
        throw Error(file, std::string("cannot convert pixel type ") + native.c_str() + " to float");
    if (native.basetype != OIIO::TypeDesc::FLOAT && native.basetype != OIIO::TypeDesc::HALF
        && native.basetype != OIIO::TypeDesc::DOUBLE)
        castIntegers(native, raw.data(), n, file, dst);
}

} // namespace

void detail::oiioReadTiffSlices(const std::string& path, const VolumeSelect& sel,
                                openvdb::util::NullInterrupter* interrupter, DenseVolume& vol,
                                const std::function<void(const float*, std::size_t)>& slice)
{
    if (sel.frame) throw Error(path, "--frame does not apply to TIFF stacks");
    const std::vector<std::string> files = tiffStackFiles(path);
    vol.sourceFile = path;
    vol.sourceFormat = "tiff";
    std::size_t nx = 0, ny = 0, nz = 0;
    int channels = 0;
    std::vector<unsigned char> raw;
    std::vector<float> values;
    if (interrupter) interrupter->start(("reading " + path).c_str());
    struct End {
        openvdb::util::NullInterrupter* i;
        ~End()
        {
            if (i) i->end();
        }
    } end{interrupter};
    for (std::size_t f = 0; f < files.size(); ++f) {
        const std::string& file = files[f];
        auto in = OIIO::ImageInput::open(file);
        if (!in) throw Error(file, "cannot read as an image: " + OIIO::geterror());
        for (int sub = 0; in->seek_subimage(sub, 0); ++sub) {
            if (interrupter && interrupter->wasInterrupted(int(100 * f / files.size())))
                throw Error(path, "interrupted while reading");
            const OIIO::ImageSpec& spec = in->spec();
            if (spec.depth > 1)
                throw Error(file, "is a volume TIFF (depth > 1): expected 2-D pages");
            if (nz == 0) {
                nx = std::size_t(spec.width), ny = std::size_t(spec.height),
                channels = spec.nchannels;
                startStack(spec, file, sel, vol);
            } else if (std::size_t(spec.width) != nx || std::size_t(spec.height) != ny
                       || spec.nchannels != channels) {
                throw Error(file, "slice " + std::to_string(nz) + " is "
                                      + std::to_string(spec.width) + " x "
                                      + std::to_string(spec.height) + " with "
                                      + std::to_string(spec.nchannels) + " channel(s): expected "
                                      + std::to_string(nx) + " x " + std::to_string(ny) + " with "
                                      + std::to_string(channels) + " like the first slice");
            }
            readPage(*in, sub, int(sel.channel.value_or(0)), file, raw, values);
            slice(values.data(), nz);
            ++nz;
        }
    }
    vol.dims = {{nx, ny, nz}};
}

} // namespace splinevdb
