/// @file DicomPlugin.h
/// @brief (private) DICOM series through GDCM, loaded on first use.
/// @details GDCM links OpenSSL, CharLS and OpenJPEG, and builds its dictionaries when it is
/// loaded: about 30 ms at every process start, for every command. The library therefore keeps
/// its GDCM code (DicomReaderGdcm.cpp) in a plugin, libsplinevdb_dicom.so next to
/// libsplinevdb.so, that dicomPlugin() dlopens the first time a DICOM directory is read. A
/// static build links the same code in directly (SPLINEVDB_DICOM_BUILTIN).
#pragma once

#include <splinevdb/grid/DenseVolume.h>

#include <openvdb/util/NullInterrupter.h>

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace splinevdb {
namespace detail {

/// The GDCM implementations (defined in the plugin).
std::vector<std::pair<std::string, std::size_t>>
gdcmListDicomSeries(const std::string& dir,
                    std::vector<std::pair<std::string, std::string>>* skipped);
DenseVolume gdcmReadDicomSeries(const std::string& dir, const std::string& seriesUid,
                                openvdb::util::NullInterrupter* interrupter);

/// The plugin's entry points.
struct DicomPlugin {
    int abi;
    std::vector<std::pair<std::string, std::size_t>> (*listSeries)(
        const std::string&, std::vector<std::pair<std::string, std::string>>*);
    DenseVolume (*readSeries)(const std::string&, const std::string&,
                              openvdb::util::NullInterrupter*);
};

/// Version of DicomPlugin; a plugin of another version is refused.
constexpr int kDicomPluginAbi = 2;

/// The plugin, loaded once (thread-safe); throws Error naming the plugin file when it cannot be
/// loaded.
const DicomPlugin& dicomPlugin();

} // namespace detail
} // namespace splinevdb

extern "C" const splinevdb::detail::DicomPlugin* splinevdb_dicom_plugin();
