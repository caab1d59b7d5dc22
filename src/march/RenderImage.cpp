// RenderImage.h: the renderer's framebuffer.
#include <splinevdb/march/RenderImage.h>

#include <algorithm>
#include <limits>

namespace splinevdb {

void RenderImage::resize(int w, int h, bool withNormal, bool withDepth)
{
    width = w;
    height = h;
    const std::size_t n = std::size_t(std::max(w, 0)) * std::size_t(std::max(h, 0));
    rgba.assign(4 * n, 0.0f);
    normal.assign(withNormal ? 3 * n : 0, 0.0f);
    depth.assign(withDepth ? n : 0, std::numeric_limits<float>::infinity());
}

} // namespace splinevdb
