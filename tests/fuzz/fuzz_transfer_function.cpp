// libFuzzer target: the transfer-function parsers (CSV and ParaView JSON), then evaluating the
// result.
#include "FuzzSupport.h"
#include <splinevdb/shade/TransferFunction.h>
#include <exception>

namespace {
void exercise(const splinevdb::TransferFunction& tf)
{
    for (float v : {-1e30f, -1.0f, 0.0f, 0.5f, 1.0f, 1e30f}) (void)tf(v);
    (void)tf.maxOpacity(-1e30f, 1e30f);
    (void)tf.rescaled(-3.0, 7.0);
}
} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string text(reinterpret_cast<const char*>(data), size);
    try {
        exercise(splinevdb::TransferFunction::parseCsv(text, "fuzz.csv"));
    } catch (const std::exception&) {}
    try {
        exercise(splinevdb::TransferFunction::parseParaViewJson(text, "fuzz.json"));
    } catch (const std::exception&) {}
    return 0;
}
