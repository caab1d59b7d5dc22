// libFuzzer target: the VTK ImageData reader (expat's parse, the header checks, base64 and the
// vtkZLibDataCompressor blocks) on a temp .vti file; the array list and the first point array.
#include "FuzzSupport.h"
#include <splinevdb/read/VtkImageReader.h>
#include <exception>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = fuzzsupport::writeTemp(data, size, ".vti");
    try {
        splinevdb::listVtiArrays(path);
    } catch (const std::exception&) {}
    try {
        splinevdb::VtiOptions o;
        // multi-component arrays are read too (one-component ones then refuse it early)
        o.component = 0;
        splinevdb::readVti(path, o);
    } catch (const std::exception&) {}
    try {
        splinevdb::readVti(path);
    } catch (const std::exception&) {}
    return 0;
}
