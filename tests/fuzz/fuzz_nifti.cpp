// libFuzzer target: the NIfTI-1/2 reader (libnifti2 header parsing plus the library's checks) on a
// temp .nii file.
#include "FuzzSupport.h"
#include <splinevdb/read/MedicalReaders.h>
#include <exception>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = fuzzsupport::writeTemp(data, size, ".nii");
    try {
        splinevdb::readNifti(path);
    } catch (const std::exception&) {}
    return 0;
}
