#include <splinevdb/march/Render.h>
#include <splinevdb/coeff/CoefficientRegion.h>
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/grid/LevelSet.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/shade/TransferFunction.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/io/VdbFile.h>

#include <splinevdb/coeff/Prefilter.h>

#include <openvdb/tools/Count.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <memory>
#include <mutex>
#include <sstream>
#include <unordered_map>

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
    const openvdb::Vec3d lo = ib.min().asVec3d() - openvdb::Vec3d(0.5),
                         hi = ib.max().asVec3d() + openvdb::Vec3d(0.5);
    for (int c = 0; c < 8; ++c) {
        const openvdb::Vec3d p((c & 1) ? hi[0] : lo[0], (c & 2) ? hi[1] : lo[1],
                               (c & 4) ? hi[2] : lo[2]);
        wb.expand(grid.indexToWorld(p));
    }
    return wb;
}

/// The range of the active values (voxels and tiles); false when there are none.
/// @details One parallel pass over the leaf buffers (a few milliseconds for the 8M active
/// voxels of a 256^3 sphere; tools::minMax takes 0.18 s there).
bool activeRange(const openvdb::FloatGrid& grid, float& lo, float& hi)
{
    struct Range {
        float lo = std::numeric_limits<float>::infinity(),
              hi = -std::numeric_limits<float>::infinity();
        void add(float v)
        {
            lo = std::min(lo, v);
            hi = std::max(hi, v);
        }
    };
    openvdb::tree::LeafManager<const openvdb::FloatTree> leaves(grid.tree());
    Range r = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, leaves.leafCount(), 64), Range(),
        [&](const tbb::blocked_range<std::size_t>& b, Range acc) {
            for (std::size_t i = b.begin(); i != b.end(); ++i) {
                const auto& leaf = leaves.leaf(i);
                const float* v = leaf.buffer().data();
                if (leaf.getValueMask().isOn()) {
                    for (int n = 0; n < 512; ++n) acc.add(v[n]);
                } else {
                    for (auto it = leaf.getValueMask().beginOn(); it; ++it) acc.add(v[it.pos()]);
                }
            }
            return acc;
        },
        [](Range a, const Range& b) {
            a.add(b.lo);
            a.add(b.hi);
            return a;
        });
    auto it = grid.tree().cbeginValueOn();
    it.setMaxDepth(openvdb::FloatTree::ValueOnCIter::LEAF_DEPTH - 1);
    for (; it; ++it) r.add(*it);
    lo = r.lo;
    hi = r.hi;
    return lo <= hi;
}

/// World AABB of an inclusive index box (voxel extents).
openvdb::BBoxd indexToWorldBox(const openvdb::FloatGrid& grid, const openvdb::CoordBBox& ib)
{
    openvdb::BBoxd wb;
    const openvdb::Vec3d lo = ib.min().asVec3d() - openvdb::Vec3d(0.5),
                         hi = ib.max().asVec3d() + openvdb::Vec3d(0.5);
    for (int c = 0; c < 8; ++c) {
        const openvdb::Vec3d p((c & 1) ? hi[0] : lo[0], (c & 2) ? hi[1] : lo[1],
                               (c & 4) ? hi[2] : lo[2]);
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
    if (coefficientsFromFile)
        s << "coefficients: from the file (" << coefficientVoxels << " active voxels)\n";
    else if (coefficientsBuilt) {
        s << "coefficients: built in memory in " << coefficientSeconds << " s ("
          << coefficientVoxels << " active voxels), " << coefficientLeaves << " leaves computed";
        if (coefficientLeavesTotal)
            s << " of " << coefficientLeavesTotal << " a full build computes";
        if (coefficientRegion)
            s << " (region: " << regionBlocks << " data blocks the mode can see, dilated)";
        s << "\n";
    } else
        s << "coefficients: not needed by the filter\n";
    s << "skip mask: " << maskLeaves << " blocks of 8^3 + " << maskTiles << " node tiles ("
      << maskQuietSubCells << " of their 2^3 sub-cells quiet";
    if (maskQuietVoxels) s << ", and " << maskQuietVoxels << " single positions in the others";
    s << "), built in " << skipBuildSeconds << " s\n";
    const double r = double(std::max<std::uint64_t>(rays.rays, 1));
    s << "rays: " << rays.rays << " in " << renderSeconds << " s = " << std::setprecision(0)
      << (renderSeconds > 0 ? double(rays.rays) / renderSeconds : 0.0) << " rays/s"
      << std::setprecision(2) << ", samples/ray " << double(rays.samples) / r << " (+"
      << double(rays.refineSamples) / r << " refinement; " << double(rays.visible) / r
      << " visible)"
      << ", spans/ray " << double(rays.spans) / r
      << "; not evaluated/ray: " << double(rays.quiet) / r << " in quiet sub-cells or positions\n";
    const double skipped =
        rays.lengthInBounds > 0 ? 1.0 - rays.lengthMarched / rays.lengthInBounds : 0.0;
    s << "ray length skipped: " << std::setprecision(1) << 100.0 * skipped
      << "% of the length inside the field's bounds\n";
    if (bandWidenedTo > 0)
        s << "level set band widened from " << bandWidenedFrom << " to " << bandWidenedTo
          << " voxels (LevelSetTracker::resize) in " << bandSeconds << " s\n";
    if (nonFinitePixels) s << "WARNING: " << nonFinitePixels << " non-finite pixels were zeroed\n";
    s << std::setprecision(3) << "total: " << totalSeconds << " s\n";
    return s.str();
}

namespace {

/// The state a scene keeps between frames: the grids it renders, the marcher (its sampler and
/// skip mask) and the framing box.
struct SceneState {
    RenderOptions opt;
    openvdb::FloatGrid::Ptr widened; // the level set rebuilt wider, if it was
    openvdb::FloatGrid::Ptr built;   // coefficients built here, if they were
    const openvdb::FloatGrid* grid = nullptr;
    std::unique_ptr<Sampler> sampler;
    std::unique_ptr<RayMarcher> marcher;
    openvdb::BBoxd frameBox;
    // the visible blocks' index box frameBox came from (empty: the active box)
    openvdb::CoordBBox visibleBox;
    RenderStats stats; // the scene's part of every frame's statistics
};

/// A narrow-band level set is a distance field only within its band: rebuilds it wider (into
/// @a m.widened) so the prefilter and the stencil see true distances near the surface. True when
/// it did (coefficients given for the narrow band then no longer apply).
bool widenBand(const openvdb::FloatGrid& gridIn, const RenderOptions& opt, SceneState& m)
{
    if (!(opt.levelSetHalfWidth > 0.0 && gridIn.getGridClass() == openvdb::GRID_LEVEL_SET
          && gridIn.hasUniformVoxels()))
        return false;
    const double vox = gridIn.voxelSize()[0];
    const double have = std::abs(double(gridIn.background())) / vox;
    if (!(have < opt.levelSetHalfWidth - 1e-6)) return false;
    const auto t0 = std::chrono::steady_clock::now();
    // Dilate and renormalise: the zero crossing is kept as stored, the new layers solve
    // |grad| = 1 (a mesh rebuild would facet the surface instead).
    m.widened = widenLevelSet(gridIn, openvdb::Index(std::ceil(opt.levelSetHalfWidth)));
    m.stats.bandWidenedFrom = have;
    m.stats.bandWidenedTo = opt.levelSetHalfWidth;
    m.stats.bandSeconds = since(t0);
    return true;
}

/// Warnings about values that make an image empty or misleading (background inside the range,
/// an iso value outside it, no active voxels, one value only).
void valueWarnings(const openvdb::FloatGrid& grid, bool levelSet, bool haveActive, float vmin,
                   float vmax, RenderStats& st)
{
    const float bg = grid.background();
    auto text = [](double v) {
        std::ostringstream s;
        s << v;
        return s.str();
    };
    if (!levelSet && haveActive && bg > vmin && bg < vmax)
        st.warnings.push_back(
            "grid '" + st.gridName + "': its background " + text(bg)
            + " lies inside its values' range [" + text(vmin) + ", " + text(vmax)
            + "]: MIP cannot show values below it, DVR and iso see the inactive region as "
            + text(bg)
            + " (convert with --background set to the value of the empty region, "
              "e.g. air)");
    float lo = std::min(vmin, bg), hi = std::max(vmax, bg);
    // inside holds -|background|
    if (levelSet) lo = std::min(lo, -std::abs(bg)), hi = std::max(hi, std::abs(bg));
    if (st.mode == RenderMode::Iso && !(st.iso >= lo && st.iso <= hi))
        st.warnings.push_back("grid '" + st.gridName + "': the iso value " + text(st.iso)
                              + " lies outside the values the grid holds [" + text(lo) + ", "
                              + text(hi) + "]: no surface, the image is empty");
    else if (st.mode == RenderMode::Iso && (st.iso == lo || st.iso == hi) && lo < hi)
        st.warnings.push_back("grid '" + st.gridName + "': the iso value " + text(st.iso)
                              + " is the grid's " + (st.iso == lo ? "smallest" : "largest")
                              + " value: the surface is degenerate and may not show");
    if (!haveActive)
        st.warnings.push_back("grid '" + st.gridName + "': no active voxels: the image is empty");
    else if (st.mode != RenderMode::Iso && vmin == vmax)
        st.warnings.push_back("grid '" + st.gridName + "': every active value is " + text(vmin)
                              + ": " + renderModeName(st.mode) + " maps the range [" + text(vmin)
                              + ", " + text(vmax)
                              + "] and shows nothing but the filter's overshoot around the voxels "
                                "(render --mode iso, or give the grid more than one value)");
}

/// The coefficients the filter samples: @a given (read from a file), or built here for the
/// region the mode can see (into @a m.built); null when the filter needs none.
const openvdb::FloatGrid* sceneCoefficients(const openvdb::FloatGrid& grid,
                                            const openvdb::FloatGrid* given,
                                            const RenderOptions& opt, const TransferFunction& tf,
                                            SceneState& m)
{
    if (!needsCoefficients(opt.filter)) return nullptr;
    RenderStats& st = m.stats;
    const openvdb::FloatGrid* coeff = given;
    if (!coeff) {
        const auto t0 = std::chrono::steady_clock::now();
        double countSeconds = 0.0;
        CoefficientOptions co;
        co.relTolerance = opt.coefficientTolerance;
        // Model only what the scene requires: coefficients near the iso value / where the TF is not
        // transparent.
        SkipMask::Predicate pred;
        if (st.mode != RenderMode::Mip) pred = interestingValues(st.mode, st.iso, tf, 0.0f);
        openvdb::MaskGrid::Ptr region;
        if (pred && opt.coefficientRegion) region = coefficientRegion(grid, pred, st.regionBlocks);
        co.region = region.get();
        m.built = buildCoefficients(grid, co);
        st.coefficientLeaves = m.built->tree().leafCount();
        if (region) {
            fillDroppedLeaves(*m.built, grid);
            st.coefficientRegion = true;
            if (opt.countFullBuild) { // statistics only: not part of the build time
                const auto tc = std::chrono::steady_clock::now();
                st.coefficientLeavesTotal = fullBuildLeaves(grid, coefficientHalo(co.relTolerance));
                countSeconds = since(tc);
            }
        } else {
            st.coefficientLeavesTotal = st.coefficientLeaves;
        }
        coeff = m.built.get();
        st.coefficientSeconds = since(t0) - countSeconds;
        st.coefficientsBuilt = true;
    } else {
        st.coefficientsFromFile = true;
    }
    st.coefficientVoxels = std::size_t(coeff->activeVoxelCount());
    return coeff;
}

MarchOptions marchOptionsOf(const RenderOptions& opt, const RenderStats& st, bool levelSet,
                            const TransferFunction& tf, float vmin, float vmax)
{
    MarchOptions mo;
    mo.mode = st.mode;
    mo.iso = st.iso;
    mo.stepVoxels = opt.step;
    mo.skip = opt.skip;
    mo.normals = levelSet ? NormalConvention::Gradient : NormalConvention::NegativeGradient;
    mo.twoSided = !levelSet;
    mo.shading = opt.shading;
    mo.earlyAlpha = opt.earlyAlpha;
    if (st.mode == RenderMode::Dvr) mo.tf = tf;
    mo.mipLo = vmin;
    mo.mipHi = vmax > vmin ? vmax : vmin + 1.0f;
    return mo;
}

/// Framing: the blocks the mode can see (the skip predicate's mask), else the active bounding box.
void frameScene(const openvdb::FloatGrid& grid, const RenderOptions& opt, const MarchOptions& mo,
                SceneState& m)
{
    m.frameBox = activeWorldBox(grid);
    if (!opt.frameVisible || m.stats.mode == RenderMode::Mip) return;
    std::unique_ptr<SkipMask> own;
    const SkipMask* sm = m.marcher->skipMask();
    if (!sm) {
        own.reset(new SkipMask(m.sampler->stencilGrid(), opt.filter,
                               interestingValues(m.stats.mode, m.stats.iso, mo.tf, mo.mipLo)));
        sm = own.get();
    }
    if (sm->backgroundInteresting()) return;
    // The candidate blocks are whole, dilated blocks: clip them to the active box, as MIP frames
    // it.
    openvdb::CoordBBox ib = sm->candidateBox();
    const openvdb::CoordBBox active = grid.evalActiveVoxelBoundingBox();
    if (!active.empty()) ib.intersect(active);
    if (!ib.empty()) {
        m.frameBox = indexToWorldBox(grid, ib);
        m.visibleBox = ib;
    }
}

} // namespace

struct RenderScene::Impl : SceneState {};

RenderScene::RenderScene(const openvdb::FloatGrid& gridIn, const openvdb::FloatGrid* coefficients,
                         const RenderOptions& opt, RenderStats* statsOut)
    : mImpl(new Impl)
{
    const auto tStart = std::chrono::steady_clock::now();
    Impl& m = *mImpl;
    m.opt = opt;
    RenderStats& st = m.stats;
    if (widenBand(gridIn, opt, m)) coefficients = nullptr; // they belong to the narrow band
    const openvdb::FloatGrid& grid = m.widened ? *m.widened : gridIn;
    m.grid = &grid;
    st.gridName = grid.getName();
    if (!isValidPair(opt.filter, opt.gradient))
        throw Error(std::string("--gradient ") + gradientName(opt.gradient)
                    + " is not defined for --filter " + filterName(opt.filter));
    // Anisotropic voxels need nothing here: the hierarchical DDA runs in index space.
    const bool levelSet = grid.getGridClass() == openvdb::GRID_LEVEL_SET;
    st.mode = opt.mode ? *opt.mode : (levelSet ? RenderMode::Iso : RenderMode::Dvr);
    // The data range (for the default iso value, the transfer function and MIP), only when needed.
    float vmin = grid.background(), vmax = grid.background();
    bool haveActive = activeRange(grid, vmin, vmax);
    if (opt.valueRange) {
        vmin = opt.valueRange->first;
        vmax = opt.valueRange->second;
        haveActive = vmin <= vmax;
    }
    if (!haveActive) vmin = vmax = grid.background();
    st.iso = opt.iso ? *opt.iso : (levelSet ? 0.0f : 0.5f * (vmin + vmax));
    valueWarnings(grid, levelSet, haveActive, vmin, vmax, st);

    TransferFunction tf;
    if (st.mode == RenderMode::Dvr) tf = TransferFunction::load(opt.tf).rescaled(vmin, vmax);
    const openvdb::FloatGrid* coeff = sceneCoefficients(grid, coefficients, opt, tf, m);
    m.sampler.reset(new Sampler(grid, coeff, opt.filter, opt.gradient));
    const MarchOptions mo = marchOptionsOf(opt, st, levelSet, tf, vmin, vmax);
    m.marcher.reset(new RayMarcher(*m.sampler, mo));
    if (const SkipMask* sm = m.marcher->skipMask()) {
        st.skipBuildSeconds = sm->buildSeconds();
        st.maskLeaves = sm->leafCount();
        st.maskTiles = sm->tileCount();
        st.maskQuietSubCells = sm->quietSubCells();
        st.maskQuietVoxels = sm->quietVoxels();
    }
    frameScene(grid, opt, mo, m);
    st.coefficients = m.built;
    st.totalSeconds = since(tStart);
    if (statsOut) *statsOut = st;
}

RenderScene::~RenderScene() = default;

const openvdb::BBoxd& RenderScene::frameBox() const { return mImpl->frameBox; }

const openvdb::CoordBBox& RenderScene::visibleIndexBox() const { return mImpl->visibleBox; }

const RayMarcher& RenderScene::marcher() const { return *mImpl->marcher; }

Camera RenderScene::camera(const CameraOptions& camera) const
{
    return Camera(camera, mImpl->frameBox);
}

RenderImage RenderScene::render(const CameraOptions& camera, RenderStats* statsOut) const
{
    return renderPart(camera, nullptr, mImpl->frameBox, statsOut);
}

RenderImage RenderScene::render(const CameraOptions& camera, const RaySegment& segment,
                                const openvdb::BBoxd& frameBox, RenderStats* statsOut) const
{
    return renderPart(camera, &segment, frameBox, statsOut);
}

RenderImage RenderScene::renderPart(const CameraOptions& camera, const RaySegment* segment,
                                    const openvdb::BBoxd& frameBox, RenderStats* statsOut) const
{
    const auto tStart = std::chrono::steady_clock::now();
    const Impl& m = *mImpl;
    const RenderOptions& opt = m.opt;
    RenderStats st = m.stats;
    const RayMarcher& marcher = *m.marcher;
    const Camera cam(camera, frameBox);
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
        tbb::parallel_for(
            tbb::blocked_range<int>(0, ntiles, 1), [&](const tbb::blocked_range<int>& r) {
                RayMarcher local(marcher); // own Sampler and intersector
                RayStats ls;
                for (int t = r.begin(); t != r.end(); ++t) {
                    const int x0 = (t % tx) * ts, y0 = (t / tx) * ts;
                    const int x1 = std::min(x0 + ts, cam.width()),
                              y1 = std::min(y0 + ts, cam.height());
                    for (int y = y0; y < y1; ++y)
                        for (int x = x0; x < x1; ++x) {
                            openvdb::Vec3d o, d;
                            cam.pixelRay(x, y, o, d);
                            const RayResult rr =
                                segment ? local.trace(o, d, *segment, &ls) : local.trace(o, d, &ls);
                            const std::size_t i = img.pixel(x, y);
                            for (int c = 0; c < 4; ++c) {
                                float v = rr.rgba[c];
                                if (!std::isfinite(v)) {
                                    v = 0.0f;
                                    ++nonFinite;
                                }
                                img.rgba[4 * i + c] = v;
                            }
                            if (opt.aovNormal)
                                for (int c = 0; c < 3; ++c)
                                    img.normal[3 * i + c] =
                                        std::isfinite(rr.normal[c]) ? rr.normal[c] : 0.0f;
                            if (opt.aovDepth)
                                img.depth[i] = std::isnan(rr.depth)
                                                   ? std::numeric_limits<float>::infinity()
                                                   : rr.depth;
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

RenderImage render(const openvdb::FloatGrid& grid, const openvdb::FloatGrid* coefficients,
                   const RenderOptions& opt, RenderStats* statsOut)
{
    const auto tStart = std::chrono::steady_clock::now();
    const RenderScene scene(grid, coefficients, opt);
    RenderStats st;
    RenderImage img = scene.render(opt.camera, &st);
    st.totalSeconds = since(tStart);
    if (statsOut) *statsOut = st;
    return img;
}

openvdb::Vec3d orbitEye(const Camera& camera, const openvdb::Vec3d& up, double radians)
{
    openvdb::Vec3d axis = up;
    if (!(axis.length() > 0.0)) throw Error("orbit: the up vector must not be zero");
    axis.normalize();
    const openvdb::Vec3d v = camera.eye() - camera.lookat();
    // Rodrigues' rotation of v about the unit axis.
    const double c = std::cos(radians), s = std::sin(radians);
    const openvdb::Vec3d r = v * c + axis.cross(v) * s + axis * (axis.dot(v) * (1.0 - c));
    return camera.lookat() + r;
}

std::string frameName(const std::string& path, int index, int count)
{
    int digits = 4;
    for (int n = count - 1; n >= 10000; n /= 10) ++digits;
    std::ostringstream number;
    number << std::setw(digits) << std::setfill('0') << index;
    const std::size_t slash = path.find_last_of('/');
    const std::size_t dot = path.find_last_of('.');
    const std::size_t nameStart = slash == std::string::npos ? 0 : slash + 1;
    // a leading dot starts a hidden name
    const bool hasExt = dot != std::string::npos && dot > nameStart;
    if (!hasExt) return path + "_" + number.str();
    return path.substr(0, dot) + "_" + number.str() + path.substr(dot);
}

std::unique_ptr<RenderScene> RenderScene::fromGrids(const openvdb::GridPtrVec& grids,
                                                    const RenderOptions& opt,
                                                    const std::string& path, RenderStats* stats)
{
    openvdb::FloatGrid::Ptr grid;
    if (opt.gridName.empty()) {
        // The first float grid that is not a coefficient grid.
        for (const auto& g : grids) {
            CoefficientInfo info;
            if (auto fg = openvdb::gridPtrCast<openvdb::FloatGrid>(g))
                if (!coefficientInfo(*fg, info)) {
                    grid = fg;
                    break;
                }
        }
    }
    if (!grid) grid = selectFloatGrid(grids, opt.gridName, path);
    openvdb::FloatGrid::Ptr coeff;
    if (needsCoefficients(opt.filter))
        coeff = findCoefficients(grids, grid->getName(), opt.coefficientTolerance);
    return std::make_unique<RenderScene>(*grid, coeff.get(), opt, stats);
}

RenderImage renderGrids(const openvdb::GridPtrVec& grids, const RenderOptions& opt,
                        const std::string& path, RenderStats* stats)
{
    const auto tStart = std::chrono::steady_clock::now();
    const std::unique_ptr<RenderScene> scene = RenderScene::fromGrids(grids, opt, path);
    RenderStats st;
    RenderImage img = scene->render(opt.camera, &st);
    st.totalSeconds = since(tStart);
    if (stats) *stats = st;
    return img;
}

} // namespace splinevdb
