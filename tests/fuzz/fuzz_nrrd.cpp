// libFuzzer target: the NRRD reader (teem header parsing plus the library's checks) on a temp .nrrd
// file.
#include "FuzzSupport.h"
#include <splinevdb/read/MedicalReaders.h>
#include <exception>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = fuzzsupport::writeTemp(data, size, ".nrrd");
    try {
        splinevdb::readNrrd(path);
    } catch (const std::exception&) {}
    return 0;
}
