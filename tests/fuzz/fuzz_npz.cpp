// libFuzzer target: the .npz (zip) reader: member listing and reading the only array.
#include "FuzzSupport.h"
#include <splinevdb/read/NpyReader.h>
#include <exception>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = fuzzsupport::writeTemp(data, size, ".npz");
    try {
        splinevdb::listNpz(path);
    } catch (const std::exception&) {}
    try {
        splinevdb::readNpz(path, "");
    } catch (const std::exception&) {}
    return 0;
}
