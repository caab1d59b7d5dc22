// libFuzzer target: the DICOM plugin's header walk and checks (and GDCM's parse and decode of what
// passes them) on a temp .dcm file read as a multi-frame volume.
#include "FuzzSupport.h"
#include <splinevdb/read/MedicalReaders.h>
#include <exception>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = fuzzsupport::writeTemp(data, size, ".dcm");
    try {
        splinevdb::readDicomSeries(path);
    } catch (const std::exception&) {}
    return 0;
}
