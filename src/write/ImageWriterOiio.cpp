// The OpenImageIO side of ImageWriter.h, built into the image plugin (see
// src/plugin/ImagePlugin.h).
#include <splinevdb/write/ImageWriter.h>
#include <splinevdb/util/Error.h>

#include "../plugin/ImagePlugin.h"

#include <OpenImageIO/imageio.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <type_traits>
#include <unistd.h>

namespace splinevdb {

namespace fs = std::filesystem;

namespace {

void checkImage(const std::string& path, const std::string& ext, const RenderImage& img,
                const ImageWriteOptions& opt)
{
    if ((opt.normal || opt.depth) && ext != "exr")
        throw Error(path, "normal and depth AOVs need an EXR output (got '." + ext + "')");
    if (opt.normal && img.normal.size() != img.rgba.size() / 4 * 3)
        throw Error(path, "normal AOV requested but the image has no normals");
    if (opt.depth && img.depth.size() != img.rgba.size() / 4)
        throw Error(path, "depth AOV requested but the image has no depth");
    if (img.width <= 0 || img.height <= 0
        || img.rgba.size() != std::size_t(img.width) * img.height * 4)
        throw Error(path, "empty or inconsistent image");
}

/// The file's channels and their types: R, G, B (A) in half (EXR), 16-bit (TIFF) or 8-bit
/// integers; the normal and depth AOVs in float (EXR only).
OIIO::ImageSpec imageSpec(const std::string& ext, const RenderImage& img,
                          const ImageWriteOptions& opt)
{
    const bool exr = ext == "exr";
    std::vector<std::string> names = {"R", "G", "B"};
    if (opt.alpha) names.push_back("A");
    if (opt.normal) {
        names.push_back("N.X");
        names.push_back("N.Y");
        names.push_back("N.Z");
    }
    if (opt.depth) names.push_back("Z");
    const int nch = int(names.size());
    const OIIO::TypeDesc base = exr                               ? OIIO::TypeDesc::HALF
                                : (ext == "tif" || ext == "tiff") ? OIIO::TypeDesc::UINT16
                                                                  : OIIO::TypeDesc::UINT8;
    OIIO::ImageSpec spec(img.width, img.height, nch, base);
    spec.channelnames = names;
    spec.alpha_channel = opt.alpha ? 3 : -1;
    spec.z_channel = opt.depth ? nch - 1 : -1;
    if (exr) {
        spec.channelformats.assign(nch, OIIO::TypeDesc::HALF);
        for (int c = opt.alpha ? 4 : 3; c < nch; ++c)
            spec.channelformats[c] = OIIO::TypeDesc::FLOAT;
        spec.attribute("compression", "zip");
    }
    if (ext == "png") {
        // zlib level 3: 6 (the default) took 2.5x longer for a 2% smaller file. One row filter
        // (Sub) instead of libpng's per-row choice among all five: 1.4-2.4x faster to write for
        // files 6-10% larger (1024^2 renders of a sphere, smoke and a CT head).
        spec.attribute("png:compressionLevel", 3);
        spec.attribute("png:filter", 16); // PNG_FILTER_SUB
    }
    spec.attribute("Software", "splinevdb render");
    return spec;
}

/// The pixels in the file's own type, converted in parallel (OpenImageIO would convert floats on
/// one thread): an integer channel is round(255 or 65535 times the value clamped to [0, 1]),
/// OpenImageIO's own float-to-integer conversion; EXR stays float (halved by OpenImageIO).
struct Pixels {
    std::vector<float> f;
    std::vector<unsigned char> b;
    std::vector<unsigned short> s;
    const void* data = nullptr;
    OIIO::TypeDesc type;
};

template <typename D>
void fillPixels(D* buf, float scale, int nch, const RenderImage& img, const ImageWriteOptions& opt)
{
    const std::size_t n = std::size_t(img.width) * img.height;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              D* d = buf + i * nch;
                              int c = 0;
                              for (int k = 0; k < (opt.alpha ? 4 : 3); ++k) {
                                  float v = img.rgba[4 * i + k];
                                  if (!std::isfinite(v)) v = 0.0f;
                                  if constexpr (std::is_same<D, float>::value)
                                      d[c++] = v;
                                  else
                                      d[c++] = D(std::min(std::max(v, 0.0f), 1.0f) * scale + 0.5f);
                              }
                              if constexpr (std::is_same<D, float>::value) {
                                  if (opt.normal)
                                      for (int k = 0; k < 3; ++k) d[c++] = img.normal[3 * i + k];
                                  if (opt.depth) d[c++] = img.depth[i];
                              }
                          }
                      });
}

void convertPixels(const OIIO::ImageSpec& spec, bool exr, const RenderImage& img,
                   const ImageWriteOptions& opt, Pixels& px)
{
    const std::size_t n = std::size_t(img.width) * img.height;
    const int nch = spec.nchannels;
    px.type = spec.format;
    if (exr) {
        px.f.resize(n * nch);
        fillPixels(px.f.data(), 1.0f, nch, img, opt);
        px.data = px.f.data();
        px.type = OIIO::TypeDesc::FLOAT;
    } else if (spec.format == OIIO::TypeDesc::UINT16) {
        px.s.resize(n * nch);
        fillPixels(px.s.data(), 65535.0f, nch, img, opt);
        px.data = px.s.data();
    } else {
        px.b.resize(n * nch);
        fillPixels(px.b.data(), 255.0f, nch, img, opt);
        px.data = px.b.data();
    }
}

} // namespace

void detail::oiioWriteImage(const std::string& path, const RenderImage& img,
                            const ImageWriteOptions& opt)
{
    const std::string ext = imageExtension(path);
    checkImage(path, ext, img, opt);
    auto out = OIIO::ImageOutput::create(path);
    if (!out)
        throw Error(path, "unsupported image format '." + ext
                              + "' (OpenImageIO: " + OIIO::geterror() + ")");
    const OIIO::ImageSpec spec = imageSpec(ext, img, opt);
    Pixels px;
    convertPixels(spec, ext == "exr", img, opt, px);

    const fs::path target(path);
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    const fs::path tmp =
        dir / ("." + target.stem().string() + ".tmp" + std::to_string(::getpid()) + "." + ext);
    bool ok = out->open(tmp.string(), spec) && out->write_image(px.type, px.data);
    std::string err = ok ? "" : out->geterror();
    ok = out->close() && ok;
    if (!ok) {
        std::error_code ec;
        fs::remove(tmp, ec);
        throw Error(path, "cannot write image: " + (err.empty() ? out->geterror() : err));
    }
    std::error_code ec;
    fs::rename(tmp, target, ec);
    if (ec) {
        fs::remove(tmp, ec);
        throw Error(path, "cannot rename the temporary image into place: " + ec.message());
    }
}

ImageChannels detail::oiioReadImageChannels(const std::string& path)
{
    auto in = OIIO::ImageInput::open(path);
    if (!in) throw Error(path, "cannot read image: " + OIIO::geterror());
    const OIIO::ImageSpec& spec = in->spec();
    ImageChannels ch;
    ch.width = spec.width;
    ch.height = spec.height;
    ch.names = spec.channelnames;
    ch.data.resize(std::size_t(spec.width) * spec.height * spec.nchannels);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, ch.data.data()))
        throw Error(path, "cannot read image: " + in->geterror());
    in->close();
    return ch;
}

RenderImage detail::oiioReadImageRGBA(const std::string& path)
{
    const ImageChannels ch = detail::oiioReadImageChannels(path);
    const std::size_t nch = ch.names.size();
    RenderImage img;
    img.resize(ch.width, ch.height, false, false);
    int idx[4] = {-1, -1, -1, -1};
    for (std::size_t c = 0; c < nch; ++c) {
        const std::string& nm = ch.names[c];
        if (nm == "R")
            idx[0] = int(c);
        else if (nm == "G")
            idx[1] = int(c);
        else if (nm == "B")
            idx[2] = int(c);
        else if (nm == "A")
            idx[3] = int(c);
    }
    for (std::size_t i = 0; i < std::size_t(ch.width) * ch.height; ++i)
        for (int k = 0; k < 4; ++k)
            img.rgba[4 * i + k] = idx[k] >= 0 ? ch.data[i * nch + idx[k]] : (k == 3 ? 1.0f : 0.0f);
    return img;
}

} // namespace splinevdb
