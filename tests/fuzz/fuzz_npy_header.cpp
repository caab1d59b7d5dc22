// libFuzzer target: the .npy header parser (readNpyHeader) and, when it accepts, the whole reader.
#include "FuzzSupport.h"
#include <splinevdb/read/NpyReader.h>
#include <exception>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = fuzzsupport::writeTemp(data, size, ".npy");
    try {
        splinevdb::readNpyHeader(path);
        splinevdb::readNpy(path);
    } catch (const std::exception&) {}
    return 0;
}
