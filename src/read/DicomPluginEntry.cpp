// The DICOM plugin's entry point (compiled into libsplinevdb_dicom.so, or into the library itself
// in a static build).
#include "DicomPlugin.h"

extern "C" const splinevdb::detail::DicomPlugin* splinevdb_dicom_plugin()
{
    using namespace splinevdb::detail;
    static const DicomPlugin plugin{kDicomPluginAbi, &gdcmListDicomSeries, &gdcmReadDicomSeries};
    return &plugin;
}
