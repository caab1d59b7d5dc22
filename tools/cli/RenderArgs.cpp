// The options of `render`: registration and translation into RenderOptions (see RenderArgs.h).
#include "RenderArgs.h"

#include <splinevdb/util/Error.h>
#include <splinevdb/util/Parse.h>

#include <cmath>
#include <sstream>

namespace splinevdb {
namespace cli {

openvdb::Vec3d vec3(const std::string& text, const std::string& what)
{
    const auto t = parseDoubleTriple(text, what);
    return openvdb::Vec3d(t[0], t[1], t[2]);
}

void addRenderArgs(CLI::App& c, RenderArgs& a)
{
    c.add_option("input", a.in, "A .vdb file")->required();
    c.add_option("output", a.out, "Image to write: .png, .exr or .tif")->required();
    c.add_option("--grid", a.grid,
                 "Grid name (default: the first float grid that is not a coefficient grid)");
    c.add_option("--mode", a.mode, "iso|dvr|mip (default: iso for level sets, dvr otherwise)");
    c.add_option("--iso", a.iso,
                 "Iso value (default: 0 for level sets, the middle of the value range otherwise)");
    c.add_option("--filter", a.filter,
                 "nearest|trilinear|catmull-rom|mitchell|bspline-approx|bspline-interp (default "
                 "bspline-interp)");
    c.add_option("--gradient", a.gradient,
                 "none|central|improved-central|analytic (default analytic; central for nearest)");
    c.add_option("--camera", a.camera, "persp|ortho (default persp)");
    c.add_option("--eye", a.eye,
                 "Eye position X,Y,Z in world units (default: in front of the box along +Z)");
    c.add_option("--lookat", a.lookat,
                 "Point looked at X,Y,Z (default: centre of the active bounding box)");
    c.add_option("--up", a.up, "Up direction X,Y,Z (default 0,1,0)");
    c.add_option("--fov", a.fov, "Vertical field of view in degrees, perspective (default 40)");
    c.add_option("--frame", a.frame,
                 "Orthographic view width in world units (default: frames the box)");
    c.add_option("--res", a.res, "Image size WxH (default 1024x1024)");
    c.add_option("--light", a.light,
                 "Directional light: direction X,Y,Z from the surface toward the light (default: "
                 "headlight)");
    c.add_option("--ambient", a.ambient, "Ambient term in [0,1] (default 0.12)");
    c.add_option("--tf", a.tf,
                 "Transfer function for dvr: a preset (fog, grey, ct-soft, ct-bone, ct-skin-bone, "
                 "fire; on the data range) or a file: CSV lines value,r,g,b,a or a ParaView JSON "
                 "colour map (absolute values)");
    c.add_option("--step", a.step, "March step in voxels (default 0.5)");
    c.add_option("--early-alpha", a.earlyAlpha,
                 "DVR: a ray stops once its opacity reaches this (default 0.995; above 1: never "
                 "stops early)");
    c.add_option("--aov", a.aov, "Extra channels, comma-separated: normal,depth (EXR only), alpha");
    c.add_option("--threads", a.threads, "Worker threads (default: all cores)");
    c.add_option(
        "--coeff-tolerance", a.coeffTolerance,
        "bspline-interp: reuse stored coefficients built with at most this relative tolerance, "
        "else build them with it (default 1e-4: image differences below 8-bit steps)");
    c.add_option("--band", a.band,
                 "Level sets: rebuild a narrower band to this half-width in voxels before "
                 "rendering, so the B-spline sees a true distance field (default 0 = as stored)");
    c.add_flag("--full-coefficients", a.fullCoeff,
               "Build coefficients everywhere instead of only near the blocks the mode can see");
    c.add_flag(
        "--stats", a.stats,
        "Print rays/s, samples per ray, fraction skipped and the wall time of every phase of the "
        "process on stderr (they sum to its wall time; measuring them costs nothing)");
    c.add_flag("--count-full-build", a.countFull,
               "With --stats: also count the leaves a coefficient build without region of interest "
               "would compute (an extra topology dilation, not timed in the phases)");
    c.add_option("--orbit", a.orbit,
                 "Render N frames turning the eye about the up axis through the look-at point (one "
                 "turn); OUT gets a frame number: turn.png -> turn_0000.png ...; the grid, "
                 "coefficients and skip mask are built once");
    c.add_option("--camera-path", a.cameraPath,
                 "Render one frame per line of FILE: eye x y z, look-at x y z, up x y z, fov (10 "
                 "numbers); OUT gets a frame number as with --orbit");
    c.add_flag("--no-skip", a.noSkip,
               "Plain stepping over the whole field (no empty-space skipping)");
    c.add_flag("-q,--quiet", a.quiet, "No progress output");
}

void renderOptionsFrom(const RenderArgs& a, RenderOptions& opt, ImageWriteOptions& wo)
{
    opt.gridName = a.grid;
    if (!a.mode.empty()) opt.mode = parseRenderMode(a.mode);
    if (!a.iso.empty()) opt.iso = float(parseDouble(a.iso, "--iso"));
    opt.filter = parseFilter(a.filter);
    opt.gradient = !a.gradient.empty()
                       ? parseGradient(a.gradient)
                       : (opt.filter == Filter::Nearest ? Gradient::Central : Gradient::Analytic);
    if (a.camera == "persp" || a.camera == "perspective")
        opt.camera.projection = Projection::Perspective;
    else if (a.camera == "ortho" || a.camera == "orthographic")
        opt.camera.projection = Projection::Orthographic;
    else
        throw Error("--camera: unknown projection '" + a.camera + "': expected persp or ortho");
    if (!a.eye.empty()) opt.camera.eye = vec3(a.eye, "--eye");
    if (!a.lookat.empty()) opt.camera.lookat = vec3(a.lookat, "--lookat");
    opt.camera.up = vec3(a.up, "--up");
    opt.camera.fovY = a.fov;
    opt.camera.frameWidth = a.frame;
    {
        const auto x = a.res.find_first_of("xX");
        if (x == std::string::npos)
            throw Error("--res: expected WxH, e.g. 1024x768, got '" + a.res + "'");
        const auto w = parseUnsigned(a.res.substr(0, x), "--res width");
        const auto h = parseUnsigned(a.res.substr(x + 1), "--res height");
        if (w == 0 || h == 0 || w > 32768 || h > 32768)
            throw Error("--res: width and height must be in 1..32768");
        opt.camera.width = int(w);
        opt.camera.height = int(h);
    }
    if (!a.light.empty()) {
        opt.shading.headlight = false;
        opt.shading.lightDir = vec3(a.light, "--light");
        if (opt.shading.lightDir.length() == 0.0)
            throw Error("--light: the direction must not be zero");
    }
    if (!(a.ambient >= 0.0 && a.ambient <= 1.0)) throw Error("--ambient must be in [0,1]");
    opt.shading.ambient = float(a.ambient);
    opt.tf = a.tf;
    opt.step = a.step;
    if (!(a.earlyAlpha > 0.0) || !std::isfinite(a.earlyAlpha))
        throw Error("--early-alpha must be a positive number");
    opt.earlyAlpha = a.earlyAlpha;
    opt.threads = a.threads;
    opt.skip = !a.noSkip;
    opt.coefficientTolerance = a.coeffTolerance;
    opt.coefficientRegion = !a.fullCoeff;
    opt.countFullBuild = a.countFull;
    if (!(a.band >= 0.0 && a.band <= 64.0)) throw Error("--band must be in [0,64] voxels");
    opt.levelSetHalfWidth = a.band;

    {
        std::stringstream ss(a.aov);
        std::string item;
        while (std::getline(ss, item, ',')) {
            if (item.empty()) continue;
            if (item == "normal")
                wo.normal = opt.aovNormal = true;
            else if (item == "depth")
                wo.depth = opt.aovDepth = true;
            else if (item == "alpha")
                wo.alpha = true;
            else
                throw Error("--aov: unknown AOV '" + item + "': expected normal, depth or alpha");
        }
    }
    const std::string ext = imageExtension(a.out);
    if (ext != "png" && ext != "exr" && ext != "tif" && ext != "tiff")
        throw Error(a.out, "unsupported output format: expected .png, .exr or .tif");
    if ((wo.normal || wo.depth) && ext != "exr")
        throw Error(a.out, "--aov normal/depth need an EXR output");
}

} // namespace cli
} // namespace splinevdb
