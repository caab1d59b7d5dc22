/// @file ImageWriter.h
/// @brief Image files through OpenImageIO (png, exr, tif, ...): a RenderImage written atomically,
/// and images read back for tests and tools.
/// @details
/// @code
/// #include <splinevdb/write/ImageWriter.h>
///
/// splinevdb::RenderImage img = splinevdb::render(*grid, coefficients.get(), options);
/// // the file is written completely or left untouched
/// splinevdb::writeImage("out.exr", img, {/*alpha=*/true, /*normal=*/true});
/// @endcode
#pragma once

#include <splinevdb/march/RenderImage.h>

#include <string>
#include <vector>

namespace splinevdb {

/// @brief What to write.
struct ImageWriteOptions {
    bool alpha = false;  ///< write the A channel (png/tif: RGBA instead of RGB)
    bool normal = false; ///< write N.X N.Y N.Z (EXR only)
    bool depth = false;  ///< write Z (EXR only)
};

/// @brief Lower-case extension of @a path without the dot ("" if none).
std::string imageExtension(const std::string& path);

/// @brief Writes @a img to @a path with OpenImageIO through a temporary file renamed at the end.
/// @details EXR: half RGB(A) plus float AOV channels N.X N.Y N.Z Z; png: 8 bit; tif: 16 bit.
/// Colour is written as is (premultiplied; over black when there is no alpha channel).
/// @throws splinevdb::Error naming the file for an unknown format, AOVs on a non-EXR file, or any
/// write failure; an existing file at @a path is left untouched on failure.
void writeImage(const std::string& path, const RenderImage& img, const ImageWriteOptions& opt = {});

/// @brief All channels of an image file as floats, interleaved.
struct ImageChannels {
    int width = 0;                  ///< pixels per row
    int height = 0;                 ///< rows
    std::vector<std::string> names; ///< channel names in file order, e.g. R G B A N.X N.Y N.Z Z
    std::vector<float> data;        ///< width * height * names.size() floats, row 0 at the top
};

/// @brief Reads every channel of an image with OpenImageIO (for tests and tools).
/// @throws splinevdb::Error naming the file.
ImageChannels readImageChannels(const std::string& path);

/// @brief Reads an image back with OpenImageIO as float RGBA (missing channels 0, alpha 1); for
/// tests and tools.
/// @throws splinevdb::Error naming the file.
RenderImage readImageRGBA(const std::string& path);

/// @brief Starts loading the image back end (OpenImageIO, a plugin of about 260 shared libraries)
/// on a background thread, so that a later writeImage() of a long job does not wait for it.
/// @details Returns at once; optional (image functions load it on first use in any case).
void preloadImageIO();

/// @brief Loads the image back end now, in the calling thread (a no-op once loaded).
/// @details For measurements: its 0.3 s of CPU then does not share the cores with the work
/// being timed. @throws splinevdb::Error when the plugin cannot be loaded.
void loadImageIO();

} // namespace splinevdb
