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
#include <cmath>
#include <fstream>
#include <vector>
#include <iostream>
#include <memory>
#include <sstream>

namespace splinevdb {
namespace cli {

namespace {

struct RenderArgs {
    std::string in, out, grid, mode, iso, filter = "bspline-interp", gradient, camera = "persp", eye, lookat, up = "0,1,0",
                res = "1024x1024", light, tf = "fog", aov, cameraPath;
    double band = 0.0, fov = 40.0, frame = 0.0, step = 0.5, coeffTolerance = 1e-4, ambient = 0.12;
    int threads = 0, orbit = 0;
    bool stats = false, countFull = false, fullCoeff = false, noSkip = false, quiet = false;
};

openvdb::Vec3d vec3(const std::string& text, const std::string& what)
{
    const auto t = parseDoubleTriple(text, what);
    return openvdb::Vec3d(t[0], t[1], t[2]);
}

/// One view of a camera path.
struct PathView {
    openvdb::Vec3d eye, lookat, up;
    double fov;
};

/// Reads a camera path: one view per line, ten numbers separated by spaces or commas (eye x y z,
/// look-at x y z, up x y z, vertical field of view in degrees); blank lines and lines starting
/// with # are skipped.
std::vector<PathView> readCameraPath(const std::string& path)
{
    std::ifstream f(path);
    if (!f) throw Error(path, "cannot open the camera path: expected a text file with one view per line");
    std::vector<PathView> views;
    std::string line;
    for (int n = 1; std::getline(f, line); ++n) {
        std::replace(line.begin(), line.end(), ',', ' ');
        const std::size_t first = line.find_first_not_of(" \t\r");
        if (first == std::string::npos || line[first] == '#') continue;
        std::istringstream in(line);
        std::vector<double> v;
        std::string word;
        while (in >> word) v.push_back(parseDouble(word, path + ": line " + std::to_string(n)));
        if (v.size() != 10)
            throw Error(path, "line " + std::to_string(n) + ": expected 10 numbers (eye x y z, look-at x y z, up x y z, "
                                  "field of view in degrees), got " + std::to_string(v.size()));
        PathView pv{{v[0], v[1], v[2]}, {v[3], v[4], v[5]}, {v[6], v[7], v[8]}, v[9]};
        if ((pv.eye - pv.lookat).length() == 0.0)
            throw Error(path, "line " + std::to_string(n) + ": the eye and the look-at point coincide");
        if (pv.up.length() == 0.0) throw Error(path, "line " + std::to_string(n) + ": the up vector is zero");
        if (!(pv.fov > 0.0 && pv.fov < 180.0))
            throw Error(path, "line " + std::to_string(n) + ": the field of view must be in (0, 180) degrees");
        views.push_back(pv);
    }
    if (views.empty()) throw Error(path, "holds no view: expected one line per frame");
    return views;
}

/// Renders every frame of an orbit or a camera path from one prepared scene.
int runAnimation(const RenderArgs& a, const RenderOptions& opt, const ImageWriteOptions& wo,
                 const std::vector<PathView>& path, const openvdb::GridPtrVec& grids)
{
    PhaseClock& clock = runClock();
    RenderStats sceneStats;
    const std::unique_ptr<RenderScene> scene = RenderScene::fromGrids(grids, opt, a.in, &sceneStats);
    {
        const double whole = clock.sinceLap();
        const double parts = sceneStats.bandSeconds + sceneStats.coefficientSeconds + sceneStats.skipBuildSeconds;
        if (sceneStats.bandSeconds > 0) clock.book("level set band", sceneStats.bandSeconds);
        if (sceneStats.coefficientsBuilt) clock.book("coefficients", sceneStats.coefficientSeconds);
        clock.book("skip mask", sceneStats.skipBuildSeconds);
        clock.lap("render set-up");
        clock.times().list.back().second = std::max(0.0, whole - parts);
    }
    for (const std::string& w : sceneStats.warnings) std::cerr << "splinevdb: warning: " << w << "\n";
    const int count = a.orbit > 0 ? a.orbit : int(path.size());
    const Camera first = scene->camera(opt.camera);
    if (a.orbit > 0) {
        openvdb::Vec3d v = first.eye() - first.lookat(), up = opt.camera.up;
        v.normalize();
        up.normalize();
        if (std::abs(v.dot(up)) > 1.0 - 1e-9)
            throw Error(a.out, "--orbit: the eye lies on the orbit's axis (the up direction through the look-at point), "
                               "so every frame would show the same view: give an --eye off that axis or another --up");
    }
    ConsoleProgress progress(showProgress(a.quiet));
    const std::string label = "render " + std::to_string(count) + " frames";
    progress.start(label.c_str());
    double raySeconds = 0.0, writeSeconds = 0.0;
    RayStats rays;
    for (int k = 0; k < count; ++k) {
        if (progress.wasInterrupted(int(100.0 * k / count)) || ConsoleProgress::interruptRequested()) {
            progress.end();
            throw Error(a.out, "interrupted after " + std::to_string(k) + " of " + std::to_string(count)
                                   + " frames: the frames written are complete, the others were not started");
        }
        CameraOptions cam = opt.camera;
        if (a.orbit > 0) {
            cam.eye = orbitEye(first, opt.camera.up, 2.0 * M_PI * double(k) / double(count));
            cam.lookat = first.lookat();
        } else {
            cam.eye = path[std::size_t(k)].eye;
            cam.lookat = path[std::size_t(k)].lookat;
            cam.up = path[std::size_t(k)].up;
            cam.fovY = path[std::size_t(k)].fov;
        }
        const auto t0 = std::chrono::steady_clock::now();
        RenderStats st;
        RenderImage img = scene->render(cam, &st);
        const auto t1 = std::chrono::steady_clock::now();
        if (k == 0) loadImageIO();
        writeImage(frameName(a.out, k, count), img, wo);
        raySeconds += std::chrono::duration<double>(t1 - t0).count();
        writeSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
        rays.add(st.rays);
        if (st.nonFinitePixels > 0)
            std::cerr << "splinevdb: warning: frame " << k << ": " << st.nonFinitePixels << " non-finite pixel channels zeroed\n";
    }
    progress.end();
    {
        const double whole = clock.sinceLap();
        clock.book("frames: rays", raySeconds);
        clock.book("frames: write", writeSeconds);
        clock.lap("frames: other");
        clock.times().list.back().second = std::max(0.0, whole - raySeconds - writeSeconds);
    }
    keepUntilExit(sceneStats.coefficients);
    if (a.stats) {
        std::cerr << "frames: " << count << ", " << (raySeconds + writeSeconds) / count << " s per frame (rays "
                  << raySeconds / count << " s, write " << writeSeconds / count << " s)\n";
        sceneStats.rays = rays; // the frames' rays, all together
        sceneStats.renderSeconds = raySeconds;
        std::cerr << sceneStats.summary();
        printPhases("render");
    }
    return 0;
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

    if (a.orbit < 0 || a.orbit > 100000) throw Error("--orbit must be in 1..100000 frames");
    if (a.orbit > 0 && !a.cameraPath.empty()) throw Error("--orbit and --camera-path exclude each other: give one");
    std::vector<PathView> path;
    if (!a.cameraPath.empty()) path = readCameraPath(a.cameraPath);

    PhaseClock& clock = runClock();
    clock.lap("options");
    openvdb::GridPtrVec grids = readGrids(a.in);
    clock.lap("read");
    if (a.orbit > 0 || !path.empty()) {
        const int rc = runAnimation(a, opt, wo, path, grids);
        keepUntilExit(std::move(grids));
        return rc;
    }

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
    c->add_option("--orbit", args->orbit,
                  "Render N frames turning the eye about the up axis through the look-at point (one turn); OUT gets "
                  "a frame number: turn.png -> turn_0000.png ...; the grid, coefficients and skip mask are built once");
    c->add_option("--camera-path", args->cameraPath,
                  "Render one frame per line of FILE: eye x y z, look-at x y z, up x y z, fov (10 numbers); OUT gets a "
                  "frame number as with --orbit");
    c->add_flag("--no-skip", args->noSkip, "Plain stepping over the whole field (no empty-space skipping)");
    c->add_flag("-q,--quiet", args->quiet, "No progress output");
    return [args] { return runRender(*args); };
}

} // namespace cli
} // namespace splinevdb
