/// @file ImagePlugin.h
/// @brief (private) Image files through OpenImageIO, loaded on first use.
/// @details OpenImageIO links about 260 shared libraries, which cost 0.34 s at every process
/// start. The library therefore keeps its OpenImageIO code (ImageWriterOiio.cpp,
/// TiffStackReaderOiio.cpp) in a plugin, libsplinevdb_image.so next to libsplinevdb.so, that
/// imagePlugin() dlopens the first time an image is read or written. A static build links the
/// same code in directly (SPLINEVDB_IMAGE_BUILTIN).
#pragma once

#include <openvdb/util/NullInterrupter.h>

#include <cstddef>
#include <functional>
#include <string>

namespace splinevdb {

// Declared by the stages that use the plugin (read/MedicalReaders.h, grid/DenseVolume.h,
// march/RenderImage.h, write/ImageWriter.h): this table sits beneath all of them.
struct DenseVolume;
struct VolumeSelect;
struct RenderImage;
struct ImageWriteOptions;
struct ImageChannels;

namespace detail {

/// The OpenImageIO implementations (defined in the plugin).
void oiioWriteImage(const std::string& path, const RenderImage& img, const ImageWriteOptions& opt);
ImageChannels oiioReadImageChannels(const std::string& path);
RenderImage oiioReadImageRGBA(const std::string& path);
void oiioReadTiffSlices(const std::string& path, const VolumeSelect& sel,
                        openvdb::util::NullInterrupter* interrupter, DenseVolume& vol,
                        const std::function<void(const float*, std::size_t)>& slice);

/// The plugin's entry points.
struct ImagePlugin {
    int abi;
    void (*writeImage)(const std::string&, const RenderImage&, const ImageWriteOptions&);
    ImageChannels (*readImageChannels)(const std::string&);
    RenderImage (*readImageRGBA)(const std::string&);
    void (*readTiffSlices)(const std::string&, const VolumeSelect&, openvdb::util::NullInterrupter*,
                           DenseVolume&, const std::function<void(const float*, std::size_t)>&);
};

/// Version of ImagePlugin; a plugin of another version is refused.
constexpr int kImagePluginAbi = 1;

/// The plugin, loaded once (thread-safe); throws Error naming the plugin file when it cannot be
/// loaded.
const ImagePlugin& imagePlugin();

} // namespace detail
} // namespace splinevdb

extern "C" const splinevdb::detail::ImagePlugin* splinevdb_image_plugin();
