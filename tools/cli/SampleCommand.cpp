// `splinevdb sample FILE.vdb`: value and gradient at points read from stdin or --points (text or
// .npy), written to stdout or --output (text or .npy).
#include "Commands.h"

#include <splinevdb/probe/PointProbe.h>
#include <splinevdb/util/Error.h>

#include <cstdio>
#include <iostream>
#include <memory>

namespace splinevdb {
namespace cli {

namespace {

struct SampleArgs {
    std::string file, grid, filter = "bspline-interp", gradient, space = "index", points, output,
                            precision = "float";
    double coeffTolerance = 1e-6;
    bool quiet = false, stats = false;
};

/// --stats: the wall time of each phase, on stderr.
void printStats(const ProbeReport& r)
{
    std::fprintf(stderr,
                 "splinevdb sample: %zu points: read grid + coefficients %.3f s, parse %.3f s, "
                 "sample %.3f s, print %.3f s\n",
                 r.points, r.readSeconds, r.parseSeconds, r.sampleSeconds, r.printSeconds);
}

int runSample(const SampleArgs& a)
{
    ProbeOptions opt;
    opt.grid = a.grid;
    opt.filter = parseFilter(a.filter);
    // Default gradient: analytic, or central for nearest (which has no analytic derivative).
    opt.gradient = !a.gradient.empty()
                       ? parseGradient(a.gradient)
                       : (opt.filter == Filter::Nearest ? Gradient::Central : Gradient::Analytic);
    opt.space = parseSpace(a.space);
    if (a.precision == "float")
        opt.precision = Precision::Float;
    else if (a.precision == "double")
        opt.precision = Precision::Double;
    else
        throw Error("--precision: unknown precision '" + a.precision
                    + "': expected float or double");
    opt.coeffTolerance = a.coeffTolerance;

    const ProbeReport r = probeFiles(a.file, a.points, a.output, opt, std::cin, std::cout);
    if (a.stats) printStats(r);
    return 0;
}

} // namespace

Action addSample(CLI::App& app)
{
    auto args = std::make_shared<SampleArgs>();
    CLI::App* c = app.add_subcommand(
        "sample", "Print 'x y z value gx gy gz' at points (three numbers per line)");
    c->add_option("file", args->file, "A .vdb file")->required();
    c->add_option("--grid", args->grid,
                  "Grid name (default: the first float grid that is not a coefficient grid)");
    c->add_option("--filter", args->filter,
                  "nearest|trilinear|catmull-rom|mitchell|bspline-approx|bspline-interp (default "
                  "bspline-interp)");
    c->add_option("--gradient", args->gradient,
                  "none|central|improved-central|analytic (default analytic; central for nearest)");
    c->add_option("--space", args->space,
                  "Space of the points and gradients: index|world (default index)");
    c->add_option("--points", args->points,
                  "File of points: text, or an (N, 3) array if it ends in .npy (default: text on "
                  "standard input)");
    c->add_option(
        "--output", args->output,
        "Write the samples to this file (atomically): text lines, or an (N, 4) float32 array of "
        "value, gx, gy, gz if it ends in .npy (default: text on standard output)");
    c->add_option("--precision", args->precision,
                  "Evaluation precision float|double (default float)");
    c->add_option("--coeff-tolerance", args->coeffTolerance,
                  "bspline-interp: reuse stored coefficients built with at most this relative "
                  "tolerance, else build them with it (default 1e-6)");
    c->add_flag("-q,--quiet", args->quiet, "No progress output");
    c->add_flag("--stats", args->stats,
                "Print the wall time of reading, parsing, sampling and printing on stderr");
    return [args] { return runSample(*args); };
}

} // namespace cli
} // namespace splinevdb
