#include <splinevdb/march/Render.h>
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/shade/TransferFunction.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/write/GridFile.h>

#include <openvdb/tools/Count.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <mutex>
#include <sstream>

namespace splinevdb {

namespace {

double since(std::chrono::steady_clock::time_point t0)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// World AABB of the active voxels (voxel extents, not only centres).
openvdb::BBoxd activeWorldBox(const openvdb::FloatGrid& grid)
{
    const openvdb::CoordBBox ib = grid.evalActiveVoxelBoundingBox();
    openvdb::BBoxd wb;
    if (ib.empty()) return openvdb::BBoxd(openvdb::Vec3d(-1.0), openvdb::Vec3d(1.0));
    const openvdb::Vec3d lo = ib.min().asVec3d() - openvdb::Vec3d(0.5), hi = ib.max().asVec3d() + openvdb::Vec3d(0.5);
    for (int c = 0; c < 8; ++c) {
        const openvdb::Vec3d p((c & 1) ? hi[0] : lo[0], (c & 2) ? hi[1] : lo[1], (c & 4) ? hi[2] : lo[2]);
        wb.expand(grid.indexToWorld(p));
    }
    return wb;
}

} // namespace

std::string RenderStats::summary() const
{
    std::ostringstream s;
    s << std::fixed << std::setprecision(3);
    s << "grid: " << gridName << "  mode: " << renderModeName(mode);
    if (mode == RenderMode::Iso) s << "  iso: " << iso;
    s << "\n";
    if (coefficientsFromFile) s << "coefficients: from the file (" << coefficientVoxels << " active voxels)\n";
    else if (coefficientsBuilt)
        s << "coefficients: built in memory in " << coefficientSeconds << " s (" << coefficientVoxels << " active voxels)\n";
    else s << "coefficients: not needed by the filter\n";
    s << "skip mask: " << maskLeaves << " blocks of 8^3 + " << maskTiles << " node tiles, built in " << skipBuildSeconds
      << " s\n";
    const double r = double(std::max<std::uint64_t>(rays.rays, 1));
    s << "rays: " << rays.rays << " in " << renderSeconds << " s = " << std::setprecision(0)
      << (renderSeconds > 0 ? double(rays.rays) / renderSeconds : 0.0) << " rays/s" << std::setprecision(2)
      << ", samples/ray " << double(rays.samples) / r << " (+" << double(rays.refineSamples) / r << " refinement)"
      << ", spans/ray " << double(rays.spans) / r << ", iso samples proven sign-constant and skipped/ray "
      << double(rays.jumped) / r << "\n";
    const double skipped = rays.lengthInBounds > 0 ? 1.0 - rays.lengthMarched / rays.lengthInBounds : 0.0;
    s << "ray length skipped: " << std::setprecision(1) << 100.0 * skipped << "% of the length inside the field's bounds\n";
    if (nonFinitePixels) s << "WARNING: " << nonFinitePixels << " non-finite pixels were zeroed\n";
    s << std::setprecision(3) << "total: " << totalSeconds << " s\n";
    return s.str();
}

RenderImage render(const openvdb::FloatGrid& grid, const openvdb::FloatGrid* coefficients, const RenderOptions& opt,
                   RenderStats* statsOut)
{
    const auto tStart = std::chrono::steady_clock::now();
    RenderStats st;
    st.gridName = grid.getName();
    if (!isValidPair(opt.filter, opt.gradient))
        throw Error(std::string("--gradient ") + gradientName(opt.gradient) + " is not defined for --filter "
                    + filterName(opt.filter));
    if (!grid.hasUniformVoxels() && opt.skip) {
        // The hierarchical DDA runs in index space, so anisotropic voxels are fine; nothing to do.
    }
    const bool levelSet = grid.getGridClass() == openvdb::GRID_LEVEL_SET;
    st.mode = opt.mode ? *opt.mode : (levelSet ? RenderMode::Iso : RenderMode::Dvr);

    const auto mm = openvdb::tools::minMax(grid.tree());
    const float vmin = grid.activeVoxelCount() ? mm.min() : grid.background();
    const float vmax = grid.activeVoxelCount() ? mm.max() : grid.background();
    st.iso = opt.iso ? *opt.iso : (levelSet ? 0.0f : 0.5f * (vmin + vmax));

    openvdb::FloatGrid::Ptr built;
    const openvdb::FloatGrid* coeff = needsCoefficients(opt.filter) ? coefficients : nullptr;
    if (needsCoefficients(opt.filter)) {
        if (!coeff) {
            const auto t0 = std::chrono::steady_clock::now();
            CoefficientOptions co;
            co.relTolerance = opt.coefficientTolerance;
            built = buildCoefficients(grid, co);
            coeff = built.get();
            st.coefficientSeconds = since(t0);
            st.coefficientsBuilt = true;
        } else {
            st.coefficientsFromFile = true;
        }
        st.coefficientVoxels = std::size_t(coeff->activeVoxelCount());
    }

    Sampler sampler(grid, coeff, opt.filter, opt.gradient);
    MarchOptions mo;
    mo.mode = st.mode;
    mo.iso = st.iso;
    mo.stepVoxels = opt.step;
    mo.skip = opt.skip;
    mo.normals = levelSet ? NormalConvention::Gradient : NormalConvention::NegativeGradient;
    mo.twoSided = !levelSet;
    mo.shading = opt.shading;
    mo.wantNormal = opt.aovNormal;
    if (st.mode == RenderMode::Dvr) mo.tf = TransferFunction::load(opt.tf).rescaled(vmin, vmax);
    mo.mipLo = vmin;
    mo.mipHi = vmax > vmin ? vmax : vmin + 1.0f;

    RayMarcher marcher(sampler, mo);
    if (const SkipMask* sm = marcher.skipMask()) {
        st.skipBuildSeconds = sm->buildSeconds();
        st.maskLeaves = sm->leafCount();
        st.maskTiles = sm->tileCount();
    }

    const Camera cam(opt.camera, activeWorldBox(grid));
    RenderImage img;
    img.resize(cam.width(), cam.height(), opt.aovNormal, opt.aovDepth);

    const int ts = std::max(1, opt.tileSize);
    const int tx = (cam.width() + ts - 1) / ts, ty = (cam.height() + ts - 1) / ts;
    const int ntiles = tx * ty;
    std::atomic<int> tilesDone{0};
    std::mutex statsMutex, progressMutex;
    std::atomic<std::size_t> nonFinite{0};

    const auto tRender = std::chrono::steady_clock::now();
    tbb::task_arena arena(opt.threads > 0 ? opt.threads : tbb::task_arena::automatic);
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<int>(0, ntiles, 1), [&](const tbb::blocked_range<int>& r) {
            RayMarcher local(marcher); // own Sampler and intersector
            RayStats ls;
            for (int t = r.begin(); t != r.end(); ++t) {
                const int x0 = (t % tx) * ts, y0 = (t / tx) * ts;
                const int x1 = std::min(x0 + ts, cam.width()), y1 = std::min(y0 + ts, cam.height());
                for (int y = y0; y < y1; ++y)
                    for (int x = x0; x < x1; ++x) {
                        openvdb::Vec3d o, d;
                        cam.pixelRay(x, y, o, d);
                        const RayResult rr = local.trace(o, d, &ls);
                        const std::size_t i = img.pixel(x, y);
                        for (int c = 0; c < 4; ++c) {
                            float v = rr.rgba[c];
                            if (!std::isfinite(v)) { v = 0.0f; ++nonFinite; }
                            img.rgba[4 * i + c] = v;
                        }
                        if (opt.aovNormal)
                            for (int c = 0; c < 3; ++c) img.normal[3 * i + c] = std::isfinite(rr.normal[c]) ? rr.normal[c] : 0.0f;
                        if (opt.aovDepth) img.depth[i] = std::isnan(rr.depth) ? std::numeric_limits<float>::infinity() : rr.depth;
                    }
                const int done = ++tilesDone;
                if (opt.progress) {
                    std::unique_lock<std::mutex> lock(progressMutex, std::try_to_lock);
                    if (lock.owns_lock()) opt.progress(double(done) / double(ntiles));
                }
            }
            std::lock_guard<std::mutex> lock(statsMutex);
            st.rays.add(ls);
        });
    });
    st.renderSeconds = since(tRender);
    st.nonFinitePixels = nonFinite;
    if (opt.progress) opt.progress(1.0);
    st.totalSeconds = since(tStart);
    if (statsOut) *statsOut = st;
    return img;
}

RenderImage renderGrids(const openvdb::GridPtrVec& grids, const RenderOptions& opt, const std::string& path,
                        RenderStats* stats)
{
    openvdb::FloatGrid::Ptr grid;
    if (opt.gridName.empty()) {
        // The first float grid that is not a coefficient grid.
        for (const auto& g : grids) {
            CoefficientInfo info;
            if (auto fg = openvdb::gridPtrCast<openvdb::FloatGrid>(g))
                if (!coefficientInfo(*fg, info)) { grid = fg; break; }
        }
    }
    if (!grid) grid = selectFloatGrid(grids, opt.gridName, path);
    openvdb::FloatGrid::Ptr coeff;
    if (needsCoefficients(opt.filter)) coeff = findCoefficients(grids, grid->getName(), opt.coefficientTolerance);
    return render(*grid, coeff.get(), opt, stats);
}

} // namespace splinevdb
