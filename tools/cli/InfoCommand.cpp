// `splinevdb info FILE.vdb`: what a .vdb file holds.
#include "Commands.h"

#include <splinevdb/pipeline/GridInfo.h>

#include <iostream>
#include <memory>

namespace splinevdb {
namespace cli {

namespace {
struct InfoArgs {
    std::string file;
    bool quiet = false;
};
} // namespace

Action addInfo(CLI::App& app)
{
    auto args = std::make_shared<InfoArgs>();
    CLI::App* c =
        app.add_subcommand("info", "Describe the grids of a .vdb file (dims shown as x,y,z)");
    c->add_option("file", args->file, "A .vdb file")->required();
    c->add_flag("-q,--quiet", args->quiet, "No progress output (info prints none)");
    return [args] {
        std::cout << formatSummary(summarizeFile(args->file)) << std::flush;
        return std::cout ? 0 : 1;
    };
}

} // namespace cli
} // namespace splinevdb
