// Loads the image plugin (see ImagePlugin.h).
#include "ImagePlugin.h"

#include <splinevdb/util/Error.h>

#include <dlfcn.h>

#include <filesystem>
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
    // Next to this library (build tree and install tree alike), else the loader's search path.
    std::string path = "libsplinevdb_image.so";
    Dl_info info;
    if (dladdr(reinterpret_cast<void*>(&imagePlugin), &info) && info.dli_fname)
        path = (std::filesystem::path(info.dli_fname).parent_path() / "libsplinevdb_image.so").string();
    void* h = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h) h = dlopen("libsplinevdb_image.so", RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        const char* e = dlerror();
        throw Error(path, std::string("cannot load splinevdb's image plugin (OpenImageIO): ") + (e ? e : "unknown error")
                              + ": expected it next to libsplinevdb.so");
    }
    using Entry = const ImagePlugin* (*)();
    auto entry = reinterpret_cast<Entry>(dlsym(h, "splinevdb_image_plugin"));
    const ImagePlugin* p = entry ? entry() : nullptr;
    if (!p || p->abi != kImagePluginAbi)
        throw Error(path, "is not a splinevdb image plugin of this version (expected ABI "
                              + std::to_string(kImagePluginAbi) + ")");
    loaded = p;
    return *loaded;
#endif
}

} // namespace detail
} // namespace splinevdb
