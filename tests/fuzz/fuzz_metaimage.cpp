// libFuzzer target: the MetaImage (.mha, data LOCAL) header parser and reader.
#include "FuzzSupport.h"
#include <splinevdb/read/MedicalReaders.h>
#include <exception>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = fuzzsupport::writeTemp(data, size, ".mha");
    try {
        splinevdb::readMetaImage(path);
    } catch (const std::exception&) {}
    return 0;
}
