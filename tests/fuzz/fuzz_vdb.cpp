// libFuzzer target: the .vdb loading path of `info` and `render` (readVdbFile, summarizeFile, selectFloatGrid).
#include "FuzzSupport.h"
#include <splinevdb/write/GridFile.h>
#include <splinevdb/write/GridInfo.h>
#include <exception>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    splinevdb::initialize();
    const std::string path = fuzzsupport::writeTemp(data, size, ".vdb");
    try {
        const auto s = splinevdb::summarizeFile(path);
        (void)splinevdb::formatSummary(s);
    } catch (const std::exception&) {
    }
    try {
        auto contents = splinevdb::readVdbFile(path);
        (void)splinevdb::selectFloatGrid(contents.grids, "", path);
    } catch (const std::exception&) {
    }
    return 0;
}
