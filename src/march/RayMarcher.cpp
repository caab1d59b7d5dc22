// The ray marcher (include/splinevdb/march/RayMarcher.h): per-marcher set-up, the ray's lattice
// (docs/bspline.md §9), and the dispatch of each ray to its integrator (Integrators.h) through the
// lattice walker (LatticeWalker.h), once per ray.
#include <splinevdb/march/RayMarcher.h>
#include <splinevdb/util/Error.h>

#include "Integrators.h"
#include "LatticeWalker.h"
#include "MarchSetup.h"
#include "ValueBounds.h"

#include <algorithm>
#include <cmath>

namespace splinevdb {

void RayStats::add(const RayStats& o)
{
    rays += o.rays;
    samples += o.samples;
    refineSamples += o.refineSamples;
    visible += o.visible;
    spans += o.spans;
    quiet += o.quiet;
    lengthInBounds += o.lengthInBounds;
    lengthMarched += o.lengthMarched;
}

using march::Intersector;

namespace {

/// What the copies of a marcher share.
struct Shared : march::Setup {
    std::unique_ptr<SkipMask> skip;
    std::unique_ptr<Intersector> master; // null when skipping is off or nothing is interesting
    openvdb::CoordBBox bounds;           // (min, min + dim) of the marched region
};

/// Sets up the lattice of the world ray origin + t dir in the index box @a box (continuous
/// [min, max]); false when the ray misses it (or is not finite).
bool rayLattice(const Shared& S, const openvdb::Vec3d& origin, const openvdb::Vec3d& dirIn,
                const openvdb::CoordBBox& box, march::RayLattice& R)
{
    const double dl = dirIn.length();
    if (!(dl > 0.0) || !std::isfinite(dl) || box.empty()) return false;
    R.d = dirIn / dl;
    if (!std::isfinite(origin[0]) || !std::isfinite(origin[1]) || !std::isfinite(origin[2]))
        return false;

    // Index-space ray whose parameter is the world distance along d.
    R.oi = S.xform->worldToIndex(origin);
    R.di = S.map->applyInverseJacobian(R.d);
    for (int a = 0; a < 3;
         ++a) // axis-parallel rays: a vanishing component keeps every division finite
        if (std::abs(R.di[a]) < 1e-15) R.di[a] = std::signbit(R.di[a]) ? -1e-15 : 1e-15;

    // Clip to the box.
    double t0 = 0.0, t1 = std::numeric_limits<double>::max();
    for (int a = 0; a < 3; ++a) {
        const double inv = 1.0 / R.di[a];
        double ta = (double(box.min()[a]) - R.oi[a]) * inv;
        double tb = (double(box.max()[a]) - R.oi[a]) * inv;
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
    }
    if (!(t0 <= t1) || !std::isfinite(t1)) return false;
    R.t0 = t0;
    R.t1 = t1;
    R.dt = S.dt;
    R.K = std::int64_t(std::floor((t1 - t0) / R.dt));
    R.inv = openvdb::Vec3d(1.0 / R.di[0], 1.0 / R.di[1], 1.0 / R.di[2]);
    R.invDt = 1.0 / R.dt;
    return true;
}

/// The lattice points a segment owns: [kLo, kHi] (empty when kLo > kHi), and the ray parameters
/// [tLo, tHi] of the ray inside the owned box. Membership is decided on the points' own index
/// positions (posAt), which are monotonic in k per axis, so the owned points are contiguous; the
/// box's parameters only give the first guess.
void ownedRange(const march::RayLattice& R, const RaySegment& seg, std::int64_t& kLo,
                std::int64_t& kHi, double& tLo, double& tHi)
{
    auto owns = [&](std::int64_t k) {
        const openvdb::Vec3d p = R.posAt(R.tAt(k));
        for (int a = 0; a < 3; ++a)
            if (!(seg.ownedMin[a] <= p[a] && p[a] < seg.ownedMax[a])) return false;
        return true;
    };
    tLo = R.t0;
    tHi = R.t1;
    for (int a = 0; a < 3; ++a) {
        double ta = (seg.ownedMin[a] - R.oi[a]) * R.inv[a],
               tb = (seg.ownedMax[a] - R.oi[a]) * R.inv[a];
        if (ta > tb) std::swap(ta, tb);
        if (ta > tLo) tLo = ta; // (a NaN leaves the guess alone)
        if (tb < tHi) tHi = tb;
    }
    const double K = double(R.K);
    const double lo = std::min(std::max((tLo - R.t0) * R.invDt, 0.0), K);
    const double hi = std::min(std::max((tHi - R.t0) * R.invDt, -1.0), K);
    kLo = std::int64_t(std::ceil(lo));
    kHi = std::int64_t(std::floor(hi));
    while (kLo > 0 && owns(kLo - 1)) --kLo;
    while (kHi < R.K && owns(kHi + 1)) ++kHi;
    while (kLo <= kHi && !owns(kLo)) ++kLo;
    while (kHi >= kLo && !owns(kHi)) --kHi;
}

/// Marches the owned points [kLo, kHi] of one ray with integrator I.
template <typename I>
void marchRay(const Shared& S, Sampler& smp, Intersector* inter,
              openvdb::Int32Grid::ConstAccessor* cellAcc, const march::RayLattice& R,
              std::int64_t kLo, std::int64_t kHi, double tLo, double tHi, RayStats& st,
              RayResult& res)
{
    I integrator(march::RayContext{S, smp, R, st, res});
    const march::QuietCursor cursor(S.skip ? S.skip->cells() : nullptr, cellAcc);
    // Iso owns the intervals [k, k + 1] of its points: it reads the point after its last.
    const std::int64_t kEnd = I::kQuietHasSide ? std::min(kHi + 1, R.K) : kHi;
    march::LatticeWalker<I> walker(R, cursor, integrator, st, kLo, kEnd);
    if (!S.opt.skip) {
        st.lengthMarched = st.lengthInBounds;
        walker.all();
    } else if (inter) {
        walker.spans(*inter, R.t0, R.t1, tLo, tHi);
    }
    integrator.finish();
}

} // namespace

struct RayMarcher::Impl {
    Impl(std::shared_ptr<const Shared> s, const Sampler& smp) : shared(std::move(s)), sampler(smp)
    {
        if (shared->master) inter.reset(new Intersector(*shared->master));
        if (shared->skip && shared->skip->cells())
            cellAcc.reset(new openvdb::Int32Grid::ConstAccessor(
                shared->skip->cells()->index->getConstAccessor()));
    }
    std::shared_ptr<const Shared> shared;
    Sampler sampler;
    std::unique_ptr<Intersector> inter;
    std::unique_ptr<openvdb::Int32Grid::ConstAccessor>
        cellAcc; // per-block bounds inside the mask's blocks
};

RayMarcher::RayMarcher(const Sampler& sampler, const MarchOptions& opt)
{
    if (!(opt.stepVoxels > 0.0) || !std::isfinite(opt.stepVoxels))
        throw Error("--step must be a positive number of voxels");
    if (opt.mode == RenderMode::Dvr && opt.tf.empty())
        throw Error("dvr mode needs a non-empty transfer function");
    if (opt.mode == RenderMode::Mip && !(opt.mipHi > opt.mipLo))
        throw Error("mip window must have hi > lo");
    auto s = std::make_shared<Shared>();
    s->opt = opt;
    const openvdb::FloatGrid& sg = sampler.stencilGrid();
    s->xform = sampler.dataGrid().transformPtr();
    s->map = s->xform->baseMap();
    const openvdb::Vec3d vs = s->xform->voxelSize();
    s->voxel = std::min({vs[0], vs[1], vs[2]});
    s->dt = opt.stepVoxels * s->voxel;
    s->stepVoxels = float(opt.stepVoxels);
    s->refineTol = opt.refineVoxels * s->voxel;
    s->shaded = sampler.gradient() != Gradient::None;
    s->valueFromSample = s->shaded && sampler.sampleValueIsValue();
    s->gradientLinear = sampler.gradientMatrix(s->gradientMatrix);
    if (opt.mode == RenderMode::Dvr) {
        const auto& p = opt.tf.points();
        const float span = p.back().value - p.front().value;
        s->gradRef = opt.gradientShadingScale > 0.0f ? opt.gradientShadingScale
                                                     : std::max(0.05f * span, 1e-20f);
    }

    const SkipMask::Predicate pred = interestingValues(opt.mode, opt.iso, s->opt.tf, opt.mipLo);
    if (opt.skip) {
        // Per-position bounds: a DVR or MIP sample in a quiet position adds nothing, an iso
        // sample's sign is its bound's side. (No derivative bounds: with the positions' bounds a
        // walk over them proved 0.1 lattice points per ray on the d=256 sphere and cost more than
        // it saved.)
        s->skip.reset(new SkipMask(sg, sampler.filter(), pred,
                                   opt.mode == RenderMode::Iso ? opt.iso : 0.0f, true));
        s->bounds = s->skip->bounds();
        if (!s->skip->mask()->tree().empty() && !s->bounds.empty()) {
            // Rays are clipped to the marked blocks' box (every span lies in it), so that a ray
            // that passes the field's bounds but no marked block costs one box test, not a walk.
            openvdb::CoordBBox box = s->skip->mask()->evalActiveVoxelBoundingBox();
            box.max().offset(1); // (min, min + dim), as the intersector takes it
            box.intersect(s->bounds);
            if (!box.empty()) s->master.reset(new Intersector(*s->skip->mask(), box));
        }
    } else {
        const openvdb::CoordBBox fb = bounds::floorBounds(sg, sampler.filter());
        if (!fb.empty()) s->bounds = openvdb::CoordBBox(fb.min(), fb.max().offsetBy(1));
    }
    mImpl.reset(new Impl(std::move(s), sampler));
}

RayMarcher::RayMarcher(const RayMarcher& other)
    : mImpl(new Impl(other.mImpl->shared, other.mImpl->sampler))
{}

RayMarcher::~RayMarcher() = default;

const SkipMask* RayMarcher::skipMask() const { return mImpl->shared->skip.get(); }
const openvdb::CoordBBox& RayMarcher::bounds() const { return mImpl->shared->bounds; }
const MarchOptions& RayMarcher::options() const { return mImpl->shared->opt; }

RayResult RayMarcher::trace(const openvdb::Vec3d& origin, const openvdb::Vec3d& dir,
                            RayStats* stats)
{
    return traceLattice(origin, dir, nullptr, stats);
}

RayResult RayMarcher::trace(const openvdb::Vec3d& origin, const openvdb::Vec3d& dir,
                            const RaySegment& segment, RayStats* stats)
{
    return traceLattice(origin, dir, &segment, stats);
}

RayResult RayMarcher::traceLattice(const openvdb::Vec3d& origin, const openvdb::Vec3d& dir,
                                   const RaySegment* segment, RayStats* statsOut)
{
    const Shared& S = *mImpl->shared;
    RayStats st;
    st.rays = 1;
    RayResult res;
    auto finish = [&]() {
        if (statsOut) statsOut->add(st);
        for (int i = 0; i < 4; ++i)
            if (!std::isfinite(res.rgba[i])) res.rgba[i] = 0.0f;
        return res;
    };
    const bool ownBox = segment && !segment->latticeBox.empty();
    march::RayLattice R;
    if (S.bounds.empty() || !rayLattice(S, origin, dir, ownBox ? segment->latticeBox : S.bounds, R))
        return finish();
    std::int64_t kLo = 0, kHi = R.K;
    double tLo = R.t0, tHi = R.t1;
    if (segment) {
        ownedRange(R, *segment, kLo, kHi, tLo, tHi);
        if (kLo > kHi) return finish();
    }
    st.lengthInBounds = std::max(0.0, tHi - tLo);

    Sampler& smp = mImpl->sampler;
    Intersector* in = mImpl->inter.get();
    openvdb::Int32Grid::ConstAccessor* acc = mImpl->cellAcc.get();
    switch (S.opt.mode) {
    case RenderMode::Iso:
        marchRay<march::IsoIntegrator>(S, smp, in, acc, R, kLo, kHi, tLo, tHi, st, res);
        break;
    case RenderMode::Dvr:
        marchRay<march::DvrIntegrator>(S, smp, in, acc, R, kLo, kHi, tLo, tHi, st, res);
        break;
    case RenderMode::Mip:
        marchRay<march::MipIntegrator>(S, smp, in, acc, R, kLo, kHi, tLo, tHi, st, res);
        break;
    }
    return finish();
}

} // namespace splinevdb
