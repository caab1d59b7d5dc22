// Loads plugin modules next to the library (see PluginLoader.h).
#include "PluginLoader.h"

#include <splinevdb/util/Error.h>

#include <dlfcn.h>

#include <filesystem>

namespace splinevdb {
namespace detail {

const void* loadPluginEntry(const char* file, const char* entry, const std::string& what, int abi,
                            const void* (*call)(void*))
{
    // Next to this library (build tree and install tree alike), else the loader's search path.
    std::string path = file;
    Dl_info info;
    if (dladdr(reinterpret_cast<void*>(&loadPluginEntry), &info) && info.dli_fname)
        path = (std::filesystem::path(info.dli_fname).parent_path() / file).string();
    // Lazy binding: OpenImageIO pulls in some 260 libraries, and binding all their functions up
    // front costs about 45 ms of CPU that a render does not need (a missing library still fails
    // here).
    void* h = dlopen(path.c_str(), RTLD_LAZY | RTLD_LOCAL);
    if (!h) h = dlopen(file, RTLD_LAZY | RTLD_LOCAL);
    if (!h) {
        const char* e = dlerror();
        throw Error(path, "cannot load splinevdb's " + what + ": " + (e ? e : "unknown error")
                              + ": expected it next to libsplinevdb.so");
    }
    void* fn = dlsym(h, entry);
    const void* p = fn ? call(fn) : nullptr;
    if (!p) throw Error(path, std::string("is not a splinevdb plugin: it has no ") + entry + "()");
    if (*static_cast<const int*>(p) != abi) // the table's first member
        throw Error(path, "is not a splinevdb " + what + " of this version (expected ABI "
                              + std::to_string(abi) + ")");
    return p;
}

} // namespace detail
} // namespace splinevdb
