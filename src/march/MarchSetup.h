// Private to src/march/: what every ray of a RayMarcher shares (built once per marcher), and the
// per-ray state the lattice walker (LatticeWalker.h) and the integrators (Integrators.h) share.
#pragma once

#include <splinevdb/march/RayMarcher.h>

#include "SkipMaskLayout.h"

#include <cstdint>
#include <memory>

/// Per-sample helpers the compiler would otherwise call out of line (a call per lattice point costs
/// several per cent of a DVR render with skipping).
#define SPLINEVDB_MARCH_INLINE inline __attribute__((always_inline))

namespace splinevdb {
namespace march {

/// Per-marcher constants: options, the lattice step and the shading set-up.
struct Setup {
    MarchOptions opt;
    openvdb::math::Transform::ConstPtr xform;
    openvdb::math::MapBase::ConstPtr map; // xform's map, held once (baseMap() copies a shared_ptr)
    double voxel = 1.0;                   // smallest voxel side, world units
    double dt = 0.5;                      // lattice step, world units
    double refineTol = 1e-4;
    float gradRef = 1.0f; // DVR |grad| per voxel for full shading
    float stepVoxels = 0.5f;
    bool shaded = false; // the sampler has a gradient (DVR shading, iso normals)
    // shaded, and sample().value is value() (Sampler::sampleValueIsValue)
    bool valueFromSample = false;
    // the grid's map is linear: DVR shades with a GradientShader of gradientMatrix
    bool gradientLinear = false;
    openvdb::Mat3d gradientMatrix = openvdb::Mat3d::identity();
};

/// One ray's lattice (docs/bspline.md §9): index-space ray oi + di t with t the world distance
/// along the unit direction d, lattice points t_k = t0 + k dt for k = 0..K.
struct RayLattice {
    openvdb::Vec3d d;      // unit world direction
    openvdb::Vec3d oi, di; // index-space origin and direction (no component exactly 0)
    openvdb::Vec3d inv;    // 1 / di
    double t0 = 0.0, t1 = 0.0, dt = 0.5, invDt = 2.0;
    std::int64_t K = 0; // last lattice index: floor((t1 - t0) / dt)
    double tAt(std::int64_t k) const { return t0 + double(k) * dt; }
    openvdb::Vec3d posAt(double t) const { return oi + di * t; }
};

/// What an integrator works with for one ray.
struct RayContext {
    const Setup& S;
    Sampler& smp;
    const RayLattice& ray;
    RayStats& st;
    RayResult& res;
};

} // namespace march
} // namespace splinevdb
