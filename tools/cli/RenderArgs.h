// The options of `render` (shared by `splinevdb render` and `splinevdb-mpi render`): their
// registration on a CLI11 subcommand and their translation into RenderOptions.
#pragma once

#include <splinevdb/march/Render.h>
#include <splinevdb/write/ImageWriter.h>

#include <CLI/CLI.hpp>

#include <string>

namespace splinevdb {
namespace cli {

/// @brief The command line of `render`, as parsed.
struct RenderArgs {
    std::string in, out, grid, mode, iso, filter = "bspline-interp", gradient, camera = "persp",
                                          eye, lookat, up = "0,1,0", res = "1024x1024", light,
                                          tf = "fog", aov, cameraPath;
    double band = 0.0, fov = 40.0, frame = 0.0, step = 0.5, coeffTolerance = 1e-4, ambient = 0.12,
           earlyAlpha = 0.995;
    int threads = 0, orbit = 0;
    bool stats = false, countFull = false, fullCoeff = false, noSkip = false, quiet = false;
};

/// @brief Registers the options of `render` on the subcommand @a c, parsed into @a a (which must
/// outlive @a c).
void addRenderArgs(CLI::App& c, RenderArgs& a);

/// @brief Checks @a a and fills the render and image-write options from it (not the animation's).
/// @throws splinevdb::Error naming the option that is wrong.
void renderOptionsFrom(const RenderArgs& a, RenderOptions& opt, ImageWriteOptions& wo);

/// @brief Parses "X,Y,Z" for option @a what.
openvdb::Vec3d vec3(const std::string& text, const std::string& what);

} // namespace cli
} // namespace splinevdb
