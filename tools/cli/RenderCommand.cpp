// `splinevdb render IN.vdb OUT.{png,exr,tif}`: ray-marched pictures (iso, dvr, mip) with empty-space skipping.
#include "Commands.h"

#include <splinevdb/march/Render.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/util/Parse.h>
#include <splinevdb/util/Progress.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/write/ImageWriter.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <memory>
#include <sstream>

namespace splinevdb {
namespace cli {

namespace {

struct RenderArgs {
    std::string in, out, grid, mode, iso, filter = "bspline-interp", gradient, camera = "persp", eye, lookat, up = "0,1,0",
                res = "1024x1024", light, tf = "fog", aov;
    double band = 0.0, fov = 40.0, frame = 0.0, step = 0.5, coeffTolerance = 1e-4, ambient = 0.12;
    int threads = 0;
    bool stats = false, countFull = false, fullCoeff = false, noSkip = false, quiet = false;
};

openvdb::Vec3d vec3(const std::string& text, const std::string& what)
{
    const auto t = parseDoubleTriple(text, what);
    return openvdb::Vec3d(t[0], t[1], t[2]);
}

int runRender(const RenderArgs& a)
{
    // OpenImageIO loads on another thread while the grid is read and traced; the write waits for it.
    preloadImageIO();
    RenderOptions opt;
    opt.gridName = a.grid;
    if (!a.mode.empty()) opt.mode = parseRenderMode(a.mode);
    if (!a.iso.empty()) opt.iso = float(parseDouble(a.iso, "--iso"));
    opt.filter = parseFilter(a.filter);
    opt.gradient = !a.gradient.empty() ? parseGradient(a.gradient)
                                       : (opt.filter == Filter::Nearest ? Gradient::Central : Gradient::Analytic);
    if (a.camera == "persp" || a.camera == "perspective") opt.camera.projection = Projection::Perspective;
    else if (a.camera == "ortho" || a.camera == "orthographic") opt.camera.projection = Projection::Orthographic;
    else throw Error("--camera: unknown projection '" + a.camera + "': expected persp or ortho");
    if (!a.eye.empty()) opt.camera.eye = vec3(a.eye, "--eye");
    if (!a.lookat.empty()) opt.camera.lookat = vec3(a.lookat, "--lookat");
    opt.camera.up = vec3(a.up, "--up");
    opt.camera.fovY = a.fov;
    opt.camera.frameWidth = a.frame;
    {
        const auto x = a.res.find_first_of("xX");
        if (x == std::string::npos) throw Error("--res: expected WxH, e.g. 1024x768, got '" + a.res + "'");
        const auto w = parseUnsigned(a.res.substr(0, x), "--res width");
        const auto h = parseUnsigned(a.res.substr(x + 1), "--res height");
        if (w == 0 || h == 0 || w > 32768 || h > 32768) throw Error("--res: width and height must be in 1..32768");
        opt.camera.width = int(w);
        opt.camera.height = int(h);
    }
    if (!a.light.empty()) {
        opt.shading.headlight = false;
        opt.shading.lightDir = vec3(a.light, "--light");
        if (opt.shading.lightDir.length() == 0.0) throw Error("--light: the direction must not be zero");
    }
    if (!(a.ambient >= 0.0 && a.ambient <= 1.0)) throw Error("--ambient must be in [0,1]");
    opt.shading.ambient = float(a.ambient);
    opt.tf = a.tf;
    opt.step = a.step;
    opt.threads = a.threads;
    opt.skip = !a.noSkip;
    opt.coefficientTolerance = a.coeffTolerance;
    opt.coefficientRegion = !a.fullCoeff;
    opt.countFullBuild = a.countFull;
    if (!(a.band >= 0.0 && a.band <= 64.0)) throw Error("--band must be in [0,64] voxels");
    opt.levelSetHalfWidth = a.band;

    ImageWriteOptions wo;
    {
        std::stringstream ss(a.aov);
        std::string item;
        while (std::getline(ss, item, ',')) {
            if (item.empty()) continue;
            if (item == "normal") wo.normal = opt.aovNormal = true;
            else if (item == "depth") wo.depth = opt.aovDepth = true;
            else if (item == "alpha") wo.alpha = true;
            else throw Error("--aov: unknown AOV '" + item + "': expected normal, depth or alpha");
        }
    }
    const std::string ext = imageExtension(a.out);
    if (ext != "png" && ext != "exr" && ext != "tif" && ext != "tiff")
        throw Error(a.out, "unsupported output format: expected .png, .exr or .tif");
    if ((wo.normal || wo.depth) && ext != "exr")
        throw Error(a.out, "--aov normal/depth need an EXR output");

    PhaseClock& clock = runClock();
    clock.lap("options");
    openvdb::GridPtrVec grids = readGrids(a.in);
    clock.lap("read");

    ConsoleProgress progress(showProgress(a.quiet));
    progress.start("render");
    opt.progress = [&progress](double f) { progress.wasInterrupted(int(100.0 * f)); };
    RenderStats stats;
    RenderImage img;
    try {
        img = renderGrids(grids, opt, a.in, &stats);
    } catch (...) {
        progress.end();
        throw;
    }
    progress.end();
    for (std::size_t w = 0; w < stats.warnings.size(); ++w)
        if (std::find(stats.warnings.begin(), stats.warnings.begin() + long(w), stats.warnings[w]) == stats.warnings.begin() + long(w))
            std::cerr << "splinevdb: warning: " << stats.warnings[w] << "\n";
    {
        // render()'s own phases, and what is left of its wall time (framing, set-up, its frees)
        const double whole = clock.sinceLap();
        const double parts = stats.bandSeconds + stats.coefficientSeconds + stats.skipBuildSeconds + stats.renderSeconds;
        if (stats.bandSeconds > 0) clock.book("level set band", stats.bandSeconds);
        if (stats.coefficientsBuilt) clock.book("coefficients", stats.coefficientSeconds);
        clock.book("skip mask", stats.skipBuildSeconds);
        clock.book("rays", stats.renderSeconds);
        clock.lap("render set-up");
        clock.times().list.back().second = std::max(0.0, whole - parts);
    }
    loadImageIO();
    clock.lap("image library (wait)");
    writeImage(a.out, img, wo);
    clock.lap("write");
    keepUntilExit(std::move(grids));
    keepUntilExit(std::move(img));
    keepUntilExit(stats.coefficients);
    if (a.stats) {
        std::cerr << stats.summary();
        printPhases("render");
    }
    return 0;
}

} // namespace

Action addRender(CLI::App& app)
{
    auto args = std::make_shared<RenderArgs>();
    CLI::App* c = app.add_subcommand("render", "Ray-march a float grid into an image (iso surface, DVR or MIP)");
    c->add_option("input", args->in, "A .vdb file")->required();
    c->add_option("output", args->out, "Image to write: .png, .exr or .tif")->required();
    c->add_option("--grid", args->grid, "Grid name (default: the first float grid that is not a coefficient grid)");
    c->add_option("--mode", args->mode, "iso|dvr|mip (default: iso for level sets, dvr otherwise)");
    c->add_option("--iso", args->iso, "Iso value (default: 0 for level sets, the middle of the value range otherwise)");
    c->add_option("--filter", args->filter,
                  "nearest|trilinear|catmull-rom|mitchell|bspline-approx|bspline-interp (default bspline-interp)");
    c->add_option("--gradient", args->gradient,
                  "none|central|improved-central|analytic (default analytic; central for nearest)");
    c->add_option("--camera", args->camera, "persp|ortho (default persp)");
    c->add_option("--eye", args->eye, "Eye position X,Y,Z in world units (default: in front of the box along +Z)");
    c->add_option("--lookat", args->lookat, "Point looked at X,Y,Z (default: centre of the active bounding box)");
    c->add_option("--up", args->up, "Up direction X,Y,Z (default 0,1,0)");
    c->add_option("--fov", args->fov, "Vertical field of view in degrees, perspective (default 40)");
    c->add_option("--frame", args->frame, "Orthographic view width in world units (default: frames the box)");
    c->add_option("--res", args->res, "Image size WxH (default 1024x1024)");
    c->add_option("--light", args->light,
                  "Directional light: direction X,Y,Z from the surface toward the light (default: headlight)");
    c->add_option("--ambient", args->ambient, "Ambient term in [0,1] (default 0.12)");
    c->add_option("--tf", args->tf,
                  "Transfer function for dvr: a preset (fog, grey, ct-soft, ct-bone, ct-skin-bone, fire; on the data "
                  "range) or a file: CSV lines value,r,g,b,a or a ParaView JSON colour map (absolute values)");
    c->add_option("--step", args->step, "March step in voxels (default 0.5)");
    c->add_option("--aov", args->aov, "Extra channels, comma-separated: normal,depth (EXR only), alpha");
    c->add_option("--threads", args->threads, "Worker threads (default: all cores)");
    c->add_option("--coeff-tolerance", args->coeffTolerance,
                  "bspline-interp: reuse stored coefficients built with at most this relative tolerance, "
                  "else build them with it (default 1e-4: image differences below 8-bit steps)");
    c->add_option("--band", args->band,
                  "Level sets: rebuild a narrower band to this half-width in voxels before rendering, so the B-spline "
                  "sees a true distance field (default 0 = as stored)");
    c->add_flag("--full-coefficients", args->fullCoeff,
                "Build coefficients everywhere instead of only near the blocks the mode can see");
    c->add_flag("--stats", args->stats,
                "Print rays/s, samples per ray, fraction skipped and the wall time of every phase of the process on "
                "stderr (they sum to its wall time; measuring them costs nothing)");
    c->add_flag("--count-full-build", args->countFull,
                "With --stats: also count the leaves a coefficient build without region of interest would compute "
                "(an extra topology dilation, not timed in the phases)");
    c->add_flag("--no-skip", args->noSkip, "Plain stepping over the whole field (no empty-space skipping)");
    c->add_flag("-q,--quiet", args->quiet, "No progress output");
    return [args] { return runRender(*args); };
}

} // namespace cli
} // namespace splinevdb
