// Loads the image plugin (see ImagePlugin.h).
#include "ImagePlugin.h"
#include "PluginLoader.h"

namespace splinevdb {
namespace detail {

const ImagePlugin& imagePlugin()
{
#ifdef SPLINEVDB_IMAGE_BUILTIN
    return *splinevdb_image_plugin();
#else
    return plugin<ImagePlugin>("libsplinevdb_image.so", "splinevdb_image_plugin",
                               "image plugin (OpenImageIO)", kImagePluginAbi);
#endif
}

} // namespace detail
} // namespace splinevdb
