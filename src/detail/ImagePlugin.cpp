// Loads the image plugin (see ImagePlugin.h).
#include "ImagePlugin.h"
#include "PluginLoader.h"

#include <splinevdb/util/Error.h>

#include <mutex>

namespace splinevdb {
namespace detail {

const ImagePlugin& imagePlugin()
{
#ifdef SPLINEVDB_IMAGE_BUILTIN
    return *splinevdb_image_plugin();
#else
    static std::mutex m;
    static const ImagePlugin* loaded = nullptr;
    std::lock_guard<std::mutex> lock(m);
    if (loaded) return *loaded;
    const auto* p = static_cast<const ImagePlugin*>(
        loadPluginEntry("libsplinevdb_image.so", "splinevdb_image_plugin", "image plugin (OpenImageIO)"));
    if (p->abi != kImagePluginAbi)
        throw Error("libsplinevdb_image.so", "is not a splinevdb image plugin of this version (expected ABI "
                                                 + std::to_string(kImagePluginAbi) + ")");
    loaded = p;
    return *loaded;
#endif
}

} // namespace detail
} // namespace splinevdb
