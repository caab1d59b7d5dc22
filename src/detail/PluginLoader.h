/// @file PluginLoader.h
/// @brief (private) dlopen of a plugin module that sits next to libsplinevdb.so.
#pragma once

#include <string>

namespace splinevdb {
namespace detail {

/// The address returned by calling the entry function @a entry (a `const T* entry()`) of the
/// module @a file, looked for next to libsplinevdb.so, then on the loader's search path.
/// Throws Error naming the file, with @a what (e.g. "image plugin (OpenImageIO)"), when it cannot be loaded.
const void* loadPluginEntry(const char* file, const char* entry, const std::string& what);

} // namespace detail
} // namespace splinevdb
