// `splinevdb bench [--quick] [--out DIR] [--data FILE.vdb ...]`: the speed/accuracy trade of every
// filter x gradient.
#include "Commands.h"

#include <splinevdb/bench/Bench.h>
#include <splinevdb/util/Progress.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

namespace splinevdb {
namespace cli {

namespace {

struct BenchArgs {
    bool quick = false, quiet = false, noCt = false, noPlots = false;
    std::string out = "bench-out", ct, python = "/usr/bin/python3";
    std::vector<std::string> data;
    double ctIso = 600.0;
};

std::string shellQuote(const std::string& s)
{
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

/// The stent CT of Debian's python3-imageio (int16 256x128x128), read by the library's .npz reader;
/// empty if absent.
std::string defaultCt()
{
    const char* p = "/usr/lib/python3/dist-packages/imageio/resources/images/stent.npz";
    std::error_code ec;
    return std::filesystem::exists(p, ec) ? std::string(p) : std::string();
}

/// tools/plot_bench.py: $SPLINEVDB_PLOT_SCRIPT, else the installed copy (bin/../share/splinevdb/),
/// else the source tree's when this is the build tree's executable (build/../tools/), beside this
/// source file or under the working directory.
std::string plotScript()
{
    namespace fs = std::filesystem;
    std::vector<fs::path> candidates;
    if (const char* env = std::getenv("SPLINEVDB_PLOT_SCRIPT")) candidates.emplace_back(env);
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) {
        candidates.push_back(exe.parent_path() / ".." / "share" / "splinevdb" / "plot_bench.py");
        candidates.push_back(exe.parent_path() / ".." / "tools" / "plot_bench.py");
    }
    candidates.push_back(fs::path(__FILE__).parent_path().parent_path() / "plot_bench.py");
    candidates.emplace_back("tools/plot_bench.py");
    for (const fs::path& p : candidates)
        if (fs::exists(p, ec)) return p.lexically_normal().string();
    return {};
}

int runBench(const BenchArgs& a)
{
    const bool progress = showProgress(a.quiet);
    ConsoleProgress pr(progress);
    ConsoleProgress::installInterruptHandler();
    std::filesystem::create_directories(a.out);

    bench::BenchOptions opt;
    opt.quick = a.quick;
    opt.outDir = a.out;
    opt.dataFiles = a.data;
    opt.ctIso = float(a.ctIso);
    opt.progress = &pr;
    if (!a.ct.empty())
        opt.ctFile = a.ct;
    else if (!a.noCt)
        opt.ctFile = defaultCt();
    if (opt.ctFile.empty() && !a.noCt)
        std::cerr << "splinevdb bench: no CT (python3-imageio's stent.npz not found; see --ct): "
                     "Fig. 5 skipped\n";

    const bench::BenchResults r = bench::runBench(opt);
    bench::writeCsv(r, a.out);
    std::cout << bench::markdownReport(r) << std::flush;

    if (a.noPlots) return 0;
    const std::string script = plotScript();
    const std::string check = shellQuote(a.python) + " -c 'import matplotlib' >/dev/null 2>&1";
    if (script.empty()) {
        std::cerr << "splinevdb bench: plot_bench.py not found (looked in $SPLINEVDB_PLOT_SCRIPT, "
                     "the executable's ../share/splinevdb/ and ../tools/): no plots (CSV files in "
                  << a.out << ")\n";
    } else if (std::system(check.c_str()) != 0) {
        std::cerr << "splinevdb bench: " << a.python
                  << " with matplotlib not found: no plots (CSV files in " << a.out
                  << "; install python3-matplotlib)\n";
    } else {
        const std::string cmd = shellQuote(a.python) + " " + shellQuote(script) + " "
                                + shellQuote(a.out) + (progress ? "" : " >/dev/null");
        if (std::system(cmd.c_str()) != 0) {
            std::cerr << "splinevdb bench: plotting failed (" << cmd << ")\n";
            return 1;
        }
    }
    return 0;
}

} // namespace

Action addBench(CLI::App& app)
{
    auto args = std::make_shared<BenchArgs>();
    CLI::App* c =
        app.add_subcommand("bench", "Measure accuracy and speed of every filter x gradient pair: "
                                    "Markdown table on stdout, CSV files and PNG plots in --out");
    c->add_flag("--quick", args->quick, "Fewer points, smaller images (under a minute)");
    c->add_option("--out", args->out, "Output directory for CSV files and plots")
        ->capture_default_str();
    c->add_option("--data", args->data,
                  "Extra .vdb files measured for speed, memory and build time")
        ->check(CLI::ExistingFile);
    c->add_option("--ct", args->ct,
                  "Dense CT (npz, npy, nrrd, nifti, mha) for the Fig. 5 comparison (default: "
                  "python3-imageio's stent.npz)")
        ->check(CLI::ExistingFile);
    c->add_option("--ct-iso", args->ctIso, "Iso value of the CT surface")->capture_default_str();
    c->add_flag("--no-ct", args->noCt, "Skip the CT (Fig. 5 and its speed rows)");
    c->add_flag("--no-plots", args->noPlots, "Write CSV files only");
    c->add_option("--python", args->python, "Python with matplotlib for the plots")
        ->capture_default_str();
    c->add_flag("-q,--quiet", args->quiet, "No progress output");
    return [args] { return runBench(*args); };
}

} // namespace cli
} // namespace splinevdb
