// DICOM series: the GDCM code lives in a plugin loaded on first use (src/detail/DicomPlugin.h).
#include <splinevdb/read/MedicalReaders.h>

#include "../detail/DicomPlugin.h"
#include "../detail/PluginLoader.h"

namespace splinevdb {

namespace detail {

const DicomPlugin& dicomPlugin()
{
#ifdef SPLINEVDB_DICOM_BUILTIN
    return *splinevdb_dicom_plugin();
#else
    return plugin<DicomPlugin>("libsplinevdb_dicom.so", "splinevdb_dicom_plugin", "DICOM plugin (GDCM)", kDicomPluginAbi);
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
