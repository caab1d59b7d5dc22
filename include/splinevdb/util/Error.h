/// @file Error.h
/// @brief The exception type every splinevdb failure is reported with.
/// @par Example
/// @code
/// try {
///     splinevdb::DenseVolume v = splinevdb::readVolume("scan.nii.gz", {});
/// } catch (const splinevdb::Error& e) {
///     std::cerr << e.what() << "\n"; // "scan.nii.gz: what was wrong: what was expected"
///     return 1;                       // e.file() names the file
/// }
/// @endcode
#pragma once

#include <stdexcept>
#include <string>

namespace splinevdb {

/// @brief A user-facing error: the message names the file (when there is one), what was wrong and
/// what was expected.
class Error : public std::runtime_error
{
public:
    /// @brief An error not tied to a file.
    explicit Error(const std::string& what) : std::runtime_error(what) {}
    /// @brief An error about @a file: the message reads "file: what".
    Error(const std::string& file, const std::string& what)
        : std::runtime_error(file.empty() ? what : file + ": " + what), mFile(file)
    {}
    /// @brief The file the error is about, empty if none.
    const std::string& file() const { return mFile; }

private:
    std::string mFile;
};

} // namespace splinevdb
