// splinevdb-mpi: sort-last distributed rendering over MPI.
//   mpirun -np N splinevdb-mpi render IN.vdb OUT.png [the flags of `splinevdb render`]
// Each rank reads one brick of the grid plus a halo (never the whole grid), builds its coefficients
// and skip mask, marches its part of every ray on the single process's lattice, and sends its
// partial image to rank 0, which composites (iso: nearest hit, MIP: maximum, DVR: "over" front to
// back per pixel) and writes the image. docs/distributed.md has the maths.
#include "../cli/RenderArgs.h"

#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/distrib/Bricks.h>
#include <splinevdb/distrib/Composite.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/march/Render.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/util/Progress.h>
#include <splinevdb/Version.h>
#include <splinevdb/write/ImageWriter.h>

#include <openvdb/tools/Statistics.h>

#include <mpi.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <cmath>
#include <cstdint>
#include <iomanip>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace splinevdb {
namespace {

int gRank = 0, gSize = 1;

/// Thrown on every rank after a phase in which some rank failed (that rank has printed why).
struct PhaseFailed {};

/// Runs @a fn on every rank, then agrees on the outcome: if any rank threw, the lowest such rank
/// prints its message and every rank throws PhaseFailed (so no rank waits in a later collective).
template <typename F> void collectively(F&& fn)
{
    std::string msg;
    int failed = 0;
    try {
        fn();
    } catch (const std::exception& e) {
        msg = e.what();
        failed = 1;
    }
    int lowest = failed ? gRank : gSize;
    MPI_Allreduce(MPI_IN_PLACE, &lowest, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    if (lowest == gSize) return;
    if (gRank == lowest) {
        std::cerr << "splinevdb-mpi: ";
        if (gSize > 1) std::cerr << "rank " << gRank << " of " << gSize << ": ";
        std::cerr << msg << "\n";
    }
    throw PhaseFailed{};
}

double since(std::chrono::steady_clock::time_point t0)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double peakRssMiB()
{
    struct rusage ru {};
    getrusage(RUSAGE_SELF, &ru);
    return double(ru.ru_maxrss) / 1024.0; // KiB on Linux
}

/// Union of index boxes over the ranks (empty boxes add nothing).
openvdb::CoordBBox allUnion(const openvdb::CoordBBox& box)
{
    const std::int64_t none = std::numeric_limits<std::int64_t>::min() / 2;
    std::int64_t v[6];
    for (int a = 0; a < 3; ++a) {
        v[a] = box.empty() ? none : -std::int64_t(box.min()[a]);
        v[3 + a] = box.empty() ? none : std::int64_t(box.max()[a]);
    }
    MPI_Allreduce(MPI_IN_PLACE, v, 6, MPI_INT64_T, MPI_MAX, MPI_COMM_WORLD);
    if (v[0] == none) return openvdb::CoordBBox();
    return openvdb::CoordBBox(openvdb::Coord(int(-v[0]), int(-v[1]), int(-v[2])),
                              openvdb::Coord(int(v[3]), int(v[4]), int(v[5])));
}

/// World box of the voxels of an inclusive index box (as the renderer frames it); (-1, 1) when
/// empty.
openvdb::BBoxd worldBoxOf(const openvdb::math::Transform& xf, const openvdb::CoordBBox& ib)
{
    if (ib.empty()) return openvdb::BBoxd(openvdb::Vec3d(-1.0), openvdb::Vec3d(1.0));
    openvdb::BBoxd wb;
    const openvdb::Vec3d lo = ib.min().asVec3d() - openvdb::Vec3d(0.5),
                         hi = ib.max().asVec3d() + openvdb::Vec3d(0.5);
    for (int c = 0; c < 8; ++c)
        wb.expand(xf.indexToWorld(openvdb::Vec3d((c & 1) ? hi[0] : lo[0], (c & 2) ? hi[1] : lo[1],
                                                 (c & 4) ? hi[2] : lo[2])));
    return wb;
}

/// What each rank reports for --stats.
struct RankStats {
    double countSeconds = 0, readSeconds = 0, coefficientSeconds = 0, skipSeconds = 0,
           raySeconds = 0, gatherSeconds = 0, compositeSeconds = 0, writeSeconds = 0,
           totalSeconds = 0, peakRssMiB = 0;
    double rays = 0, samples = 0, refineSamples = 0, visible = 0, quiet = 0, spans = 0,
           lengthInBounds = 0, lengthMarched = 0, localActiveVoxels = 0, coefficientVoxels = 0,
           maskLeaves = 0;
    static constexpr int kCount = 21;
    double* data() { return &countSeconds; }
};
static_assert(sizeof(RankStats) == RankStats::kCount * sizeof(double),
              "RankStats is a packed array of doubles");

/// The grid to render, read from the file's metadata alike on every rank.
struct FileChoice {
    std::string gridName;
    /// the grid's active index box (file statistics), empty without active voxels
    openvdb::CoordBBox activeBox;
    bool fileCoefficients = false;
    std::string coeffName;
};

FileChoice chooseGrid(const cli::RenderArgs& a, RenderOptions& opt, ImageWriteOptions& wo)
{
    FileChoice f;
    cli::renderOptionsFrom(a, opt, wo);
    if (a.orbit != 0 || !a.cameraPath.empty())
        throw Error(
            "--orbit and --camera-path are not supported by splinevdb-mpi: it renders one view");
    if (a.band > 0.0)
        throw Error("--band is not supported by splinevdb-mpi: the level-set rebuild needs the "
                    "whole band (render the widened grid, or use splinevdb render)");
    const VdbFileContents meta = readVdbMetadata(a.in);
    // The grid renderGrids would pick: the named one, or the first float grid that is not a
    // coefficient grid.
    for (const auto& g : meta.grids) {
        CoefficientInfo info;
        if (!opt.gridName.empty()
                ? g->getName() == opt.gridName
                : (g->isType<openvdb::FloatGrid>() && !coefficientInfo(*g, info))) {
            f.gridName = g->getName();
            if (!g->isType<openvdb::FloatGrid>())
                throw Error(a.in, "grid '" + f.gridName + "' holds " + g->valueType()
                                      + " values: expected a float grid");
            const auto lo =
                g->getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MIN);
            const auto hi =
                g->getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MAX);
            if (!lo || !hi)
                throw Error(
                    a.in,
                    "grid '" + f.gridName
                        + "' has no bounding box statistics (file_bbox_min/max): expected a file "
                          "written with grid statistics (splinevdb convert writes them)");
            f.activeBox =
                openvdb::CoordBBox(openvdb::Coord(lo->value()), openvdb::Coord(hi->value()));
            break;
        }
    }
    if (f.gridName.empty())
        throw Error(a.in, opt.gridName.empty()
                              ? "no float grid (other than coefficient grids) in the file"
                              : "no grid named '" + opt.gridName + "'");
    if (needsCoefficients(opt.filter))
        if (auto c = findCoefficients(meta.grids, f.gridName, opt.coefficientTolerance)) {
            f.fileCoefficients = true;
            f.coeffName = c->getName();
        }
    if (opt.mode && *opt.mode == RenderMode::Dvr && (wo.normal || wo.depth))
        throw Error(a.out, "--aov normal/depth are not composited for dvr by splinevdb-mpi: use "
                           "iso, or only alpha");
    if (f.activeBox.max().x() < f.activeBox.min().x())
        f.activeBox = openvdb::CoordBBox(); // no active voxels
    return f;
}

/// Decomposition: slabs of the active box give each rank its blocks' active voxels, all ranks
/// gather them and cut the same k-d tree.
std::vector<openvdb::CoordBBox> decompose(const std::string& path, const FileChoice& f)
{
    std::vector<std::int64_t> mine;
    const openvdb::CoordBBox all = blockAligned(f.activeBox);
    if (!all.empty()) {
        int axis = 0;
        for (int ax = 1; ax < 3; ++ax)
            if (all.dim()[ax] > all.dim()[axis]) axis = ax;
        const int blocks = all.dim()[axis] / 8;
        openvdb::CoordBBox slab = all;
        slab.min()[axis] = all.min()[axis] + 8 * int(std::int64_t(blocks) * gRank / gSize);
        slab.max()[axis] =
            all.min()[axis] + 8 * int(std::int64_t(blocks) * (gRank + 1) / gSize) - 1;
        if (slab.max()[axis] >= slab.min()[axis]) {
            const openvdb::FloatGrid::Ptr part = readFloatGridClipped(path, f.gridName, slab);
            for (const BlockCount& b : activeBlockCounts(*part, slab)) {
                mine.insert(mine.end(),
                            {b.origin.x(), b.origin.y(), b.origin.z(), std::int64_t(b.voxels)});
            }
        }
    }
    int count = int(mine.size());
    std::vector<int> counts(static_cast<std::size_t>(gSize)),
        offsets(static_cast<std::size_t>(gSize), 0);
    MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
    for (int r = 1; r < gSize; ++r)
        offsets[std::size_t(r)] = offsets[std::size_t(r - 1)] + counts[std::size_t(r - 1)];
    std::vector<std::int64_t> every(std::size_t(offsets.back() + counts.back()));
    MPI_Allgatherv(mine.data(), count, MPI_INT64_T, every.data(), counts.data(), offsets.data(),
                   MPI_INT64_T, MPI_COMM_WORLD);
    std::vector<BlockCount> blocks;
    for (std::size_t i = 0; i + 3 < every.size(); i += 4)
        blocks.push_back({openvdb::Coord(int(every[i]), int(every[i + 1]), int(every[i + 2])),
                          std::uint64_t(every[i + 3])});
    return splitBricks(blocks, f.activeBox, gSize);
}

/// The whole field's value range (every active voxel lies in some rank's brick) into
/// opt.valueRange.
void globalValueRange(const openvdb::FloatGrid& local, RenderOptions& opt)
{
    float range[2] = {std::numeric_limits<float>::infinity(),
                      std::numeric_limits<float>::infinity()};
    if (local.activeVoxelCount() > 0) {
        const auto ex = openvdb::tools::minMax(local.tree());
        range[0] = ex.min();
        range[1] = -ex.max();
    }
    MPI_Allreduce(MPI_IN_PLACE, range, 2, MPI_FLOAT, MPI_MIN, MPI_COMM_WORLD);
    if (range[0] <= -range[1]) opt.valueRange = std::make_pair(range[0], -range[1]);
}

/// The single process's framing: its skip mask's candidate blocks clipped to the active box; a
/// mask without sub-cell bounds holds all of them, each rank contributes those it owns.
openvdb::BBoxd globalFrameBox(const RenderScene& scene, const openvdb::FloatGrid& stencil,
                              const RenderOptions& opt, RenderMode mode, const OwnedRegion& owned,
                              const openvdb::CoordBBox& activeBox,
                              const openvdb::math::Transform& xform)
{
    openvdb::CoordBBox visible;
    if (mode != RenderMode::Mip && opt.frameVisible) {
        const MarchOptions& mo = scene.marcher().options();
        const SkipMask plain(stencil, opt.filter, interestingValues(mode, mo.iso, mo.tf, mo.mipLo));
        if (!plain.backgroundInteresting())
            visible = allUnion(candidateBoxWithin(plain, owned.voxels));
        else
            allUnion(openvdb::CoordBBox());
        visible.intersect(activeBox);
    }
    return worldBoxOf(xform, mode != RenderMode::Mip && !visible.empty() ? visible : activeBox);
}

void copyRayStats(const RenderStats& st, RankStats& rs)
{
    rs.raySeconds = st.renderSeconds;
    rs.rays = double(st.rays.rays);
    rs.samples = double(st.rays.samples);
    rs.refineSamples = double(st.rays.refineSamples);
    rs.visible = double(st.rays.visible);
    rs.quiet = double(st.rays.quiet);
    rs.spans = double(st.rays.spans);
    rs.lengthInBounds = st.rays.lengthInBounds;
    rs.lengthMarched = st.rays.lengthMarched;
}

/// Compositing by a reduction along the k-d tree (the ranks of a node are [r0, r1), its lower
/// child holds [r0, r0 + (r1 - r0) / 2) as splitBricks assigns them): the upper child's first
/// rank sends its subtree's composite to the lower child's first rank, which combines them.
/// Sibling regions are adjacent along every ray, so DVR's "over" is in the ray's order; rank 0
/// receives log2(N) images, not N. On return rank 0's @a mine holds the whole image.
void reduceParts(RenderMode mode, std::size_t n, PartialBuffers& mine, RankStats& rs)
{
    auto exchange = [&](int peer, bool send) {
        auto move = [&](void* data, std::size_t count, MPI_Datatype type) {
            if (count == 0) return;
            if (send)
                MPI_Send(data, int(count), type, peer, 0, MPI_COMM_WORLD);
            else
                MPI_Recv(data, int(count), type, peer, 0, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        };
        PartialBuffers other;
        PartialBuffers& buf = send ? mine : other;
        if (!send) {
            other.rgba.resize(4 * n);
            other.depth.resize(mine.depth.size());
            other.normal.resize(mine.normal.size());
            other.order.resize(mine.order.size());
        }
        move(buf.rgba.data(), buf.rgba.size(), MPI_FLOAT);
        move(buf.depth.data(), buf.depth.size(), MPI_FLOAT);
        move(buf.normal.data(), buf.normal.size(), MPI_FLOAT);
        move(buf.order.data(), 2 * buf.order.size(), MPI_FLOAT);
        if (!send) {
            const auto tc = std::chrono::steady_clock::now();
            combineParts(mode, mine, other);
            rs.compositeSeconds += since(tc);
        }
    };
    std::function<void(int, int)> reduce = [&](int r0, int r1) {
        if (r1 - r0 < 2) return;
        const int mid = r0 + (r1 - r0) / 2;
        reduce(r0, mid);
        reduce(mid, r1);
        if (gRank == mid)
            exchange(r0, true);
        else if (gRank == r0)
            exchange(mid, false);
    };
    reduce(0, gSize);
}

/// Rank 0 prints every rank's phases, the sum and the slowest rank (--stats).
void printRankStats(const RankStats& rs, const std::vector<openvdb::CoordBBox>& bricks,
                    const std::string& gridName, RenderMode mode, int halo)
{
    std::vector<double> every(std::size_t(RankStats::kCount) * static_cast<std::size_t>(gSize));
    MPI_Gather(const_cast<RankStats&>(rs).data(), RankStats::kCount, MPI_DOUBLE, every.data(),
               RankStats::kCount, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    if (gRank != 0) return;
    std::ostringstream s;
    s << std::fixed << std::setprecision(3);
    s << "splinevdb-mpi: " << gSize << " ranks, grid '" << gridName << "', mode "
      << renderModeName(mode) << ", halo " << halo << " voxels\n";
    s << "rank  brick (inclusive index box)          read active  count  read   coeff  skip   rays "
         "  send   total  peakRSS MiB  samples\n";
    RankStats sum, slow;
    int slowest = 0;
    for (int r = 0; r < gSize; ++r) {
        RankStats q;
        std::copy(every.begin() + r * RankStats::kCount,
                  every.begin() + (r + 1) * RankStats::kCount, q.data());
        for (int k = 0; k < RankStats::kCount; ++k) sum.data()[k] += q.data()[k];
        if (q.totalSeconds > slow.totalSeconds) {
            slow = q;
            slowest = r;
        }
        std::ostringstream b;
        b << bricks[std::size_t(r)];
        s << std::setw(4) << r << "  " << std::left << std::setw(40) << b.str() << std::right
          << std::setw(8) << std::size_t(q.localActiveVoxels) << " " << std::setw(6)
          << q.countSeconds << " " << std::setw(6) << q.readSeconds << " " << std::setw(6)
          << q.coefficientSeconds << " " << std::setw(6) << q.skipSeconds << " " << std::setw(6)
          << q.raySeconds << " " << std::setw(6) << q.gatherSeconds << " " << std::setw(6)
          << q.totalSeconds << " " << std::setw(10) << q.peakRssMiB << "  "
          << std::size_t(q.samples) << "\n";
    }
    s << " sum  rays " << std::size_t(sum.rays) << " (one per pixel per rank), samples "
      << std::size_t(sum.samples) << " (+" << std::size_t(sum.refineSamples) << " refinement, "
      << std::size_t(sum.visible) << " visible, " << std::size_t(sum.quiet) << " quiet), spans "
      << std::size_t(sum.spans) << ", peak RSS " << sum.peakRssMiB << " MiB\n";
    s << " slowest rank " << slowest << ": " << slow.totalSeconds << " s (rays " << slow.raySeconds
      << " s), "
      << "composite " << rs.compositeSeconds << " s and write " << rs.writeSeconds
      << " s on rank 0\n";
    std::cerr << s.str();
}

/// Rank 0 writes the composited image (with the requested AOVs) through the image library.
void writeOnRankZero(const cli::RenderArgs& a, const ImageWriteOptions& wo, RenderMode mode, int w,
                     int h, bool wantDepth, bool wantNormal, PartialBuffers& mine, RankStats& rs)
{
    if (gRank != 0) return;
    const std::size_t n = std::size_t(w) * std::size_t(h);
    RenderImage img;
    img.resize(w, h, false, false);
    img.rgba = std::move(mine.rgba);
    if (wantDepth)
        img.depth = mode == RenderMode::Iso
                        ? std::move(mine.depth)
                        : std::vector<float>(n, std::numeric_limits<float>::infinity());
    if (wantNormal)
        img.normal =
            mode == RenderMode::Iso ? std::move(mine.normal) : std::vector<float>(3 * n, 0.0f);
    const auto tw = std::chrono::steady_clock::now();
    loadImageIO();
    writeImage(a.out, img, wo);
    rs.writeSeconds = since(tw);
}

/// A rank's brick, its grids and the scene built on them.
struct RankScene {
    openvdb::FloatGrid::Ptr local, localCoeff;
    std::unique_ptr<RenderScene> scene;
    RenderStats stats;
};

/// Reads the brick plus its halo (and its stored coefficients) and prepares its scene.
void prepareBrick(const cli::RenderArgs& a, const FileChoice& f, const openvdb::CoordBBox& brick,
                  int halo, RenderOptions& opt, RankScene& rsc, RankStats& rs)
{
    collectively([&] {
        const auto t0 = std::chrono::steady_clock::now();
        const openvdb::CoordBBox readBox = haloBox(brick, halo);
        rsc.local = readFloatGridClipped(a.in, f.gridName, readBox);
        if (f.fileCoefficients) rsc.localCoeff = readFloatGridClipped(a.in, f.coeffName, readBox);
        rs.readSeconds = since(t0);
        rs.localActiveVoxels = double(rsc.local->activeVoxelCount());
    });
    globalValueRange(*rsc.local, opt);
    opt.aovDepth = true; // iso composites by depth
    collectively([&] {
        rsc.scene.reset(new RenderScene(*rsc.local, rsc.localCoeff.get(), opt, &rsc.stats));
        rs.coefficientSeconds = rsc.stats.coefficientSeconds;
        rs.skipSeconds = rsc.stats.skipBuildSeconds;
        rs.coefficientVoxels = double(rsc.stats.coefficientVoxels);
        rs.maskLeaves = double(rsc.stats.maskLeaves);
    });
    if (gRank == 0)
        for (const std::string& w : rsc.stats.warnings)
            std::cerr << "splinevdb-mpi: warning: " << w << "\n";
}

int runRender(const cli::RenderArgs& a)
{
    const auto tStart = std::chrono::steady_clock::now();
    RankStats rs;
    RenderOptions opt;
    ImageWriteOptions wo;
    FileChoice f;
    collectively([&] { f = chooseGrid(a, opt, wo); });
    std::vector<openvdb::CoordBBox> bricks;
    collectively([&] {
        const auto t0 = std::chrono::steady_clock::now();
        bricks = decompose(a.in, f);
        rs.countSeconds = since(t0);
    });
    const openvdb::CoordBBox brick = bricks[std::size_t(gRank)];
    const OwnedRegion owned = ownedRegion(brick, f.activeBox);
    const int halo = brickHalo(opt.coefficientTolerance, opt.filter, opt.gradient);
    const bool wantDepth = opt.aovDepth, wantNormal = opt.aovNormal;
    RankScene rsc;
    prepareBrick(a, f, brick, halo, opt, rsc, rs);

    // The single process's lattice box and framing, from every brick's part.
    const openvdb::FloatGrid& stencil =
        needsCoefficients(opt.filter) ? (rsc.localCoeff ? *rsc.localCoeff : *rsc.stats.coefficients)
                                      : *rsc.local;
    RaySegment seg;
    seg.latticeBox =
        latticeBoxFromNodes(allUnion(stencilNodeBox(stencil, owned.voxels)), opt.filter);
    seg.ownedMin = owned.min;
    seg.ownedMax = owned.max;
    if (seg.latticeBox.empty())
        seg.ownedMin = seg.ownedMax = openvdb::Vec3d(0.0); // nothing to march anywhere
    const RenderMode mode = rsc.stats.mode;
    const openvdb::BBoxd frameBox =
        globalFrameBox(*rsc.scene, stencil, opt, mode, owned, f.activeBox, rsc.local->transform());

    RenderImage part;
    collectively([&] {
        ConsoleProgress progress(gRank == 0 && !a.quiet && ConsoleProgress::stderrIsTerminal());
        progress.start(gSize > 1 ? "render (rank 0's part)" : "render");
        RenderStats st;
        part = rsc.scene->render(opt.camera, seg, frameBox, &st);
        progress.end();
        copyRayStats(st, rs);
    });

    const auto tg = std::chrono::steady_clock::now();
    const int w = part.width, h = part.height;
    const std::size_t n = std::size_t(w) * std::size_t(h);
    PartialBuffers mine;
    mine.rgba = std::move(part.rgba);
    if (mode == RenderMode::Iso) mine.depth = std::move(part.depth);
    if (mode == RenderMode::Iso && wantNormal) mine.normal = std::move(part.normal);
    const openvdb::math::Transform::Ptr xform = rsc.local->transform().copy();
    const Camera cam(opt.camera, frameBox);
    if (mode == RenderMode::Dvr) mine.order = rayOrderKeys(cam, *xform, owned);
    // The brick's grids are not needed any more: free them before the images arrive and rank 0
    // loads the image library (its peak memory is then the larger of the two, not their sum).
    rsc.scene.reset(); // first: its sampler's accessors are registered with the grids
    rsc.stats.coefficients.reset();
    rsc.local.reset();
    rsc.localCoeff.reset();
    part = RenderImage();
    reduceParts(mode, n, mine, rs);
    rs.gatherSeconds = since(tg) - rs.compositeSeconds;

    collectively([&] { writeOnRankZero(a, wo, mode, w, h, wantDepth, wantNormal, mine, rs); });
    rs.totalSeconds = since(tStart);
    rs.peakRssMiB = peakRssMiB();
    if (a.stats) printRankStats(rs, bricks, f.gridName, mode, halo);
    return 0;
}

} // namespace
} // namespace splinevdb

int main(int argc, char** argv)
{
    int provided = 0;
    MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_rank(MPI_COMM_WORLD, &splinevdb::gRank);
    MPI_Comm_size(MPI_COMM_WORLD, &splinevdb::gSize);
    CLI::App app{"splinevdb-mpi " SPLINEVDB_VERSION
                 ": sort-last distributed rendering of a .vdb grid over MPI"};
    app.name("splinevdb-mpi");
    app.set_version_flag("--version", SPLINEVDB_VERSION);
    app.require_subcommand(1);
    splinevdb::cli::RenderArgs args;
    CLI::App* c = app.add_subcommand(
        "render", "Ray-march a float grid into an image, one brick per rank (the flags of "
                  "`splinevdb render`; not --orbit, --camera-path, --band)");
    splinevdb::cli::addRenderArgs(*c, args);
    int rc = 0;
    try {
        app.parse(argc, argv);
    } catch (const CLI::Success& e) {
        rc = splinevdb::gRank == 0 ? app.exit(e) : 0;
        MPI_Finalize();
        return rc;
    } catch (const CLI::ParseError& e) {
        if (splinevdb::gRank == 0)
            std::cerr << "splinevdb-mpi: " << e.what()
                      << " (run 'splinevdb-mpi --help' for usage)\n";
        MPI_Finalize();
        return 2;
    }
    try {
        rc = splinevdb::runRender(args);
    } catch (const splinevdb::PhaseFailed&) {
        rc = 1;
    }
    MPI_Finalize();
    return rc;
}
