/// @file PluginLoader.h
/// @brief (private) dlopen of a plugin module that sits next to libsplinevdb.so.
#pragma once

#include <string>

namespace splinevdb {
namespace detail {

/// Calls the entry function at @a symbol as the `const T* entry()` it is (calling it through
/// another function type is undefined behaviour).
template <typename T> const void* callPluginEntry(void* symbol)
{
    return reinterpret_cast<const T* (*)()>(symbol)();
}

/// The address returned by calling (through @a call) the entry function @a entry of the module
/// @a file, looked for next to libsplinevdb.so, then on the loader's search path. T's
/// first member is its `int abi`, which must equal @a abi. Throws Error naming the file, with
/// @a what (e.g. "image plugin (OpenImageIO)"), when it cannot be loaded or has another ABI.
const void* loadPluginEntry(const char* file, const char* entry, const std::string& what, int abi,
                            const void* (*call)(void*));

/// The plugin table T of module @a file, loaded on the first call and kept (thread-safe; a
/// failed load throws and is tried again by the next call).
template <typename T>
const T& plugin(const char* file, const char* entry, const char* what, int abi)
{
    static const T& loaded =
        *static_cast<const T*>(loadPluginEntry(file, entry, what, abi, &callPluginEntry<T>));
    return loaded;
}

} // namespace detail
} // namespace splinevdb
