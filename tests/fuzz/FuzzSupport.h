/// @file FuzzSupport.h
/// @brief Shared helpers of the libFuzzer targets: the input written to a per-process temp file.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <unistd.h>

namespace fuzzsupport {

/// @brief Writes @a data to a temp file ending in @a ext (the same path per process) and returns
/// its path.
inline std::string writeTemp(const std::uint8_t* data, std::size_t size, const std::string& ext)
{
    const char* dir = std::getenv("TMPDIR");
    std::string path = std::string(dir && *dir ? dir : "/tmp") + "/splinevdb-fuzz-"
                       + std::to_string(::getpid()) + ext;
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    return path;
}

} // namespace fuzzsupport
