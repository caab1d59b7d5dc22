// DICOM series: the GDCM code lives in a plugin loaded on first use (src/read/DicomPlugin.h).
#include <splinevdb/read/MedicalReaders.h>

#include "DicomPlugin.h"
#include "../plugin/PluginLoader.h"

namespace splinevdb {

namespace detail {

const DicomPlugin& dicomPlugin()
{
#ifdef SPLINEVDB_DICOM_BUILTIN
    return *splinevdb_dicom_plugin();
#else
    return plugin<DicomPlugin>("libsplinevdb_dicom.so", "splinevdb_dicom_plugin",
                               "DICOM plugin (GDCM)", kDicomPluginAbi);
#endif
}

} // namespace detail

std::vector<std::pair<std::string, std::size_t>>
listDicomSeries(const std::string& dir, std::vector<std::pair<std::string, std::string>>* skipped)
{
    return detail::dicomPlugin().listSeries(dir, skipped);
}

DenseVolume readDicomSeries(const std::string& path, const std::string& seriesUid,
                            openvdb::util::NullInterrupter* interrupter)
{
    return detail::dicomPlugin().readSeries(path, seriesUid, interrupter);
}

} // namespace splinevdb
