// DICOM series: the GDCM code lives in a plugin loaded on first use (src/detail/DicomPlugin.h).
#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/util/Error.h>

#include "../detail/DicomPlugin.h"
#include "../detail/PluginLoader.h"

#include <mutex>

namespace splinevdb {

namespace detail {

const DicomPlugin& dicomPlugin()
{
#ifdef SPLINEVDB_DICOM_BUILTIN
    return *splinevdb_dicom_plugin();
#else
    static std::mutex m;
    static const DicomPlugin* loaded = nullptr;
    std::lock_guard<std::mutex> lock(m);
    if (loaded) return *loaded;
    const auto* p = static_cast<const DicomPlugin*>(
        loadPluginEntry("libsplinevdb_dicom.so", "splinevdb_dicom_plugin", "DICOM plugin (GDCM)"));
    if (p->abi != kDicomPluginAbi)
        throw Error("libsplinevdb_dicom.so", "is not a splinevdb DICOM plugin of this version (expected ABI "
                                                 + std::to_string(kDicomPluginAbi) + ")");
    loaded = p;
    return *loaded;
#endif
}

} // namespace detail

std::vector<std::pair<std::string, std::size_t>> listDicomSeries(const std::string& dir)
{
    return detail::dicomPlugin().listSeries(dir);
}

DenseVolume readDicomSeries(const std::string& dir, const std::string& seriesUid, openvdb::util::NullInterrupter* interrupter)
{
    return detail::dicomPlugin().readSeries(dir, seriesUid, interrupter);
}

} // namespace splinevdb
