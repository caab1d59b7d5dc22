// `splinevdb render IN.vdb OUT.{png,exr,tif}`: ray-marched pictures (iso, dvr, mip) with
// empty-space skipping.
#include "Commands.h"
#include "RenderArgs.h"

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
    if (!f)
        throw Error(path,
                    "cannot open the camera path: expected a text file with one view per line");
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
            throw Error(path, "line " + std::to_string(n)
                                  + ": expected 10 numbers (eye x y z, look-at x y z, up x y z, "
                                    "field of view in degrees), got "
                                  + std::to_string(v.size()));
        PathView pv{{v[0], v[1], v[2]}, {v[3], v[4], v[5]}, {v[6], v[7], v[8]}, v[9]};
        if ((pv.eye - pv.lookat).length() == 0.0)
            throw Error(path,
                        "line " + std::to_string(n) + ": the eye and the look-at point coincide");
        if (pv.up.length() == 0.0)
            throw Error(path, "line " + std::to_string(n) + ": the up vector is zero");
        if (!(pv.fov > 0.0 && pv.fov < 180.0))
            throw Error(path, "line " + std::to_string(n)
                                  + ": the field of view must be in (0, 180) degrees");
        views.push_back(pv);
    }
    if (views.empty()) throw Error(path, "holds no view: expected one line per frame");
    return views;
}

/// Books the scene's set-up phases (level set band, coefficients, skip mask) on @a clock, and
/// the rest of the wall time since its last lap as "render set-up".
void bookSceneSetUp(PhaseClock& clock, const RenderStats& sceneStats)
{
    const double whole = clock.sinceLap();
    const double parts =
        sceneStats.bandSeconds + sceneStats.coefficientSeconds + sceneStats.skipBuildSeconds;
    if (sceneStats.bandSeconds > 0) clock.book("level set band", sceneStats.bandSeconds);
    if (sceneStats.coefficientsBuilt) clock.book("coefficients", sceneStats.coefficientSeconds);
    clock.book("skip mask", sceneStats.skipBuildSeconds);
    clock.lap("render set-up");
    clock.times().list.back().second = std::max(0.0, whole - parts);
}

/// Throws Error unless the first camera's eye lies off the orbit's axis (the up direction
/// through the look-at point): on it, every frame would show the same view.
void checkOrbitAxis(const RenderArgs& a, const RenderOptions& opt, const Camera& first)
{
    openvdb::Vec3d v = first.eye() - first.lookat(), up = opt.camera.up;
    v.normalize();
    up.normalize();
    if (std::abs(v.dot(up)) > 1.0 - 1e-9)
        throw Error(a.out, "--orbit: the eye lies on the orbit's axis (the up direction through "
                           "the look-at point), so every frame would show the same view: give an "
                           "--eye off that axis or another --up");
}

/// The camera of frame @a k of @a count: on the orbit around the first camera's look-at point
/// with --orbit, else view @a k of the camera path.
CameraOptions frameCamera(const RenderArgs& a, const RenderOptions& opt, const Camera& first,
                          const std::vector<PathView>& path, int k, int count)
{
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
    return cam;
}

/// Books the frames' ray and write seconds on @a clock, and the rest of the wall time since its
/// last lap as "frames: other".
void bookFrames(PhaseClock& clock, double raySeconds, double writeSeconds)
{
    const double whole = clock.sinceLap();
    clock.book("frames: rays", raySeconds);
    clock.book("frames: write", writeSeconds);
    clock.lap("frames: other");
    clock.times().list.back().second = std::max(0.0, whole - raySeconds - writeSeconds);
}

/// Renders every frame of an orbit or a camera path from one prepared scene.
int runAnimation(const RenderArgs& a, const RenderOptions& opt, const ImageWriteOptions& wo,
                 const std::vector<PathView>& path, const openvdb::GridPtrVec& grids)
{
    PhaseClock& clock = runClock();
    RenderStats sceneStats;
    const std::unique_ptr<RenderScene> scene =
        RenderScene::fromGrids(grids, opt, a.in, &sceneStats);
    bookSceneSetUp(clock, sceneStats);
    for (const std::string& w : sceneStats.warnings)
        std::cerr << "splinevdb: warning: " << w << "\n";
    const int count = a.orbit > 0 ? a.orbit : int(path.size());
    const Camera first = scene->camera(opt.camera);
    if (a.orbit > 0) checkOrbitAxis(a, opt, first);
    ConsoleProgress progress(showProgress(a.quiet));
    const std::string label = "render " + std::to_string(count) + " frames";
    progress.start(label.c_str());
    double raySeconds = 0.0, writeSeconds = 0.0;
    RayStats rays;
    for (int k = 0; k < count; ++k) {
        if (progress.wasInterrupted(int(100.0 * k / count))
            || ConsoleProgress::interruptRequested()) {
            progress.end();
            throw Error(
                a.out,
                "interrupted after " + std::to_string(k) + " of " + std::to_string(count)
                    + " frames: the frames written are complete, the others were not started");
        }
        const CameraOptions cam = frameCamera(a, opt, first, path, k, count);
        const auto t0 = std::chrono::steady_clock::now();
        RenderStats st;
        RenderImage img = scene->render(cam, &st);
        const auto t1 = std::chrono::steady_clock::now();
        if (k == 0) loadImageIO();
        writeImage(frameName(a.out, k, count), img, wo);
        raySeconds += std::chrono::duration<double>(t1 - t0).count();
        writeSeconds +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
        rays.add(st.rays);
        if (st.nonFinitePixels > 0)
            std::cerr << "splinevdb: warning: frame " << k << ": " << st.nonFinitePixels
                      << " non-finite pixel channels zeroed\n";
    }
    progress.end();
    bookFrames(clock, raySeconds, writeSeconds);
    keepUntilExit(sceneStats.coefficients);
    if (a.stats) {
        std::cerr << "frames: " << count << ", " << (raySeconds + writeSeconds) / count
                  << " s per frame (rays " << raySeconds / count << " s, write "
                  << writeSeconds / count << " s)\n";
        sceneStats.rays = rays; // the frames' rays, all together
        sceneStats.renderSeconds = raySeconds;
        std::cerr << sceneStats.summary();
        printPhases("render");
    }
    return 0;
}

int runRender(const RenderArgs& a)
{
    // OpenImageIO loads on another thread while the grid is read and traced; the write waits for
    // it.
    preloadImageIO();
    RenderOptions opt;
    ImageWriteOptions wo;
    renderOptionsFrom(a, opt, wo);

    if (a.orbit < 0 || a.orbit > 100000) throw Error("--orbit must be in 1..100000 frames");
    if (a.orbit > 0 && !a.cameraPath.empty())
        throw Error("--orbit and --camera-path exclude each other: give one");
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
        if (std::find(stats.warnings.begin(), stats.warnings.begin() + long(w), stats.warnings[w])
            == stats.warnings.begin() + long(w))
            std::cerr << "splinevdb: warning: " << stats.warnings[w] << "\n";
    {
        // render()'s own phases, and what is left of its wall time (framing, set-up, its frees)
        const double whole = clock.sinceLap();
        const double parts = stats.bandSeconds + stats.coefficientSeconds + stats.skipBuildSeconds
                             + stats.renderSeconds;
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
    CLI::App* c = app.add_subcommand(
        "render", "Ray-march a float grid into an image (iso surface, DVR or MIP)");
    addRenderArgs(*c, *args);
    return [args] { return runRender(*args); };
}

} // namespace cli
} // namespace splinevdb
