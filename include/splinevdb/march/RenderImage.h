/// @file RenderImage.h
/// @brief The renderer's framebuffer: premultiplied RGBA with optional normal and depth AOVs.
/// @details render() fills it; write/ImageWriter.h writes it to image files.
/// @code
/// #include <splinevdb/march/RenderImage.h>
///
/// splinevdb::RenderImage img;
/// img.resize(640, 480, /*withNormal=*/true, /*withDepth=*/false);
/// float* px = &img.rgba[4 * img.pixel(10, 20)]; // R G B A of pixel (10, 20), row 0 at the top
/// @endcode
#pragma once

#include <cstddef>
#include <vector>

namespace splinevdb {

/// @brief A float image: premultiplied RGBA plus optional normal and depth AOVs, row 0 at the top.
struct RenderImage {
    int width = 0;             ///< pixels per row
    int height = 0;            ///< rows
    std::vector<float> rgba;   ///< 4 floats per pixel, premultiplied colour and alpha
    std::vector<float> normal; ///< 3 floats per pixel: world unit normal at the first hit, 0 where
                               ///< none (empty if not requested)
    std::vector<float> depth;  ///< 1 float per pixel: world distance from the eye to the first hit,
                               ///< +inf where none (empty if not requested)

    /// @brief Allocates @a w x @a h pixels (transparent black), with the requested AOVs.
    void resize(int w, int h, bool withNormal, bool withDepth);
    /// @brief Index of pixel (@a x, @a y).
    std::size_t pixel(int x, int y) const
    {
        return std::size_t(y) * std::size_t(width) + std::size_t(x);
    }
};

} // namespace splinevdb
