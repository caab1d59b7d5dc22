// Sparse interpolating B-spline coefficients (REFERENCE.md §4).
//
// The coefficient field c of a grid's field f (background b) on the infinite
// lattice is c = b + T(f - b), T the separable direct B-spline transform. Its
// impulse response decays as sqrt(3)|z|^k, so a coefficient depends on the
// data within H voxels only, to within the tolerance. Each output leaf is
// computed from the field on its box grown by H on every side, by the exact
// constant-extension recursion on that block (x, then y on the x-centre, then
// z on the xy-centre), so the cost per leaf is (8+2H)^3 + 8(8+2H)^2 + 64(8+2H).
#include <splinevdb/coeff/Prefilter.h>
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/util/Error.h>

#include "../detail/Gather.h"
#include "../detail/LineFilter.h"

#include <openvdb/tools/Morphology.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <atomic>
#include <cmath>
#include <sstream>
#include <vector>

namespace splinevdb {

std::string coefficientGridName(const std::string& source) { return source + "_bspline_coeff"; }

namespace {

struct RangeScan {
    double maxDev = 0.0;
    bool finite = true;
    openvdb::Coord firstBad{0};
};

RangeScan scanValues(const openvdb::FloatGrid& grid)
{
    const float b = grid.background();
    openvdb::tree::LeafManager<const openvdb::FloatTree> leaves(grid.tree());
    RangeScan r = tbb::parallel_reduce(
        leaves.leafRange(), RangeScan(),
        [&](const auto& range, RangeScan acc) {
            for (auto leaf = range.begin(); leaf; ++leaf) {
                const float* v = leaf->buffer().data();
                for (openvdb::Index i = 0; i < openvdb::FloatTree::LeafNodeType::SIZE; ++i) {
                    if (!std::isfinite(v[i])) {
                        if (acc.finite) { acc.finite = false; acc.firstBad = leaf->offsetToGlobalCoord(i); }
                        continue;
                    }
                    acc.maxDev = std::max(acc.maxDev, std::abs(double(v[i]) - b));
                }
            }
            return acc;
        },
        [](RangeScan a, const RangeScan& c) {
            a.maxDev = std::max(a.maxDev, c.maxDev);
            if (a.finite && !c.finite) { a.finite = false; a.firstBad = c.firstBad; }
            return a;
        });
    // tiles (root and internal nodes), active or not
    auto it = grid.tree().cbeginValueAll();
    it.setMaxDepth(openvdb::FloatTree::ValueAllCIter::LEAF_DEPTH - 1);
    for (; it; ++it) {
        const float v = *it;
        if (!std::isfinite(v)) {
            if (r.finite) { r.finite = false; r.firstBad = it.getCoord(); }
            continue;
        }
        r.maxDev = std::max(r.maxDev, std::abs(double(v) - b));
    }
    if (!std::isfinite(b)) { r.finite = false; }
    return r;
}

std::string coordString(const openvdb::Coord& c)
{
    std::ostringstream s;
    s << "(" << c.x() << ", " << c.y() << ", " << c.z() << ")";
    return s.str();
}

} // namespace

double dataRange(const openvdb::FloatGrid& grid) { return scanValues(grid).maxDev; }

openvdb::FloatGrid::Ptr buildCoefficients(const openvdb::FloatGrid& data, const CoefficientOptions& opt,
                                          openvdb::util::NullInterrupter* interrupter)
{
    const RangeScan scan = scanValues(data);
    if (!scan.finite)
        throw Error("grid '" + data.getName() + "' holds a non-finite value (first at voxel "
                    + coordString(scan.firstBad) + ", or a non-finite background): B-spline coefficients "
                    "need finite data; convert with --nan zero|background");
    if (!(opt.relTolerance > 0.0) && opt.halo <= 0)
        throw Error("coefficient tolerance must be > 0 (got " + std::to_string(opt.relTolerance) + ")");
    const int H = opt.halo > 0 ? opt.halo : coefficientHalo(opt.relTolerance);
    const float b = data.background();

    if (interrupter) interrupter->start("B-spline coefficients");
    // Topology: the data's, with its active voxels dilated by H (box distance). With a region of
    // interest only the region's leaves that have data within H are made (all voxels active): the
    // coefficients elsewhere are never read, so the whole data is not dilated.
    openvdb::FloatGrid::Ptr out = data.deepCopy();
    out->setName(coefficientGridName(data.getName()));
    out->setGridClass(openvdb::GRID_UNKNOWN);
    if (!opt.region) {
        openvdb::tools::dilateActiveValues(out->tree(), H, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                           openvdb::tools::EXPAND_TILES);
    } else {
        constexpr int kLeaf = int(openvdb::FloatTree::LeafNodeType::DIM);
        const int R = (H + kLeaf - 1) / kLeaf; // neighbour leaves within reach of the halo
        std::vector<openvdb::Coord> want;
        for (auto l = opt.region->tree().cbeginLeaf(); l; ++l) want.push_back(l->origin());
        for (auto t = opt.region->tree().cbeginValueOn(); t; ++t) {
            if (t.isVoxelValue()) continue;
            openvdb::CoordBBox bb;
            t.getBoundingBox(bb);
            for (int x = bb.min().x(); x <= bb.max().x(); x += kLeaf)
                for (int y = bb.min().y(); y <= bb.max().y(); y += kLeaf)
                    for (int z = bb.min().z(); z <= bb.max().z(); z += kLeaf) want.emplace_back(x, y, z);
        }
        std::vector<char> near(want.size(), 0);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, want.size(), 256), [&](const tbb::blocked_range<std::size_t>& r) {
            auto acc = data.getConstAccessor();
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                bool any = false;
                for (int a = -R; a <= R && !any; ++a)
                    for (int c = -R; c <= R && !any; ++c)
                        for (int e = -R; e <= R && !any; ++e) {
                            const openvdb::Coord q = want[i].offsetBy(a * kLeaf, c * kLeaf, e * kLeaf);
                            any = acc.probeConstLeaf(q) != nullptr || acc.getValue(q) != b;
                        }
                near[i] = any ? 1 : 0;
            }
        });
        openvdb::tree::ValueAccessor<openvdb::FloatTree> oacc(out->tree());
        for (std::size_t i = 0; i < want.size(); ++i)
            if (near[i]) oacc.touchLeaf(want[i])->setValuesOn();
    }

    constexpr int kDim = int(openvdb::FloatTree::LeafNodeType::DIM);
    const int B = kDim + 2 * H; // block edge
    PrefilterOptions lineOpt;
    lineOpt.boundary = Boundary::Constant;
    lineOpt.background = b;

    struct Scratch {
        std::vector<float> block, zlines;
        std::vector<double> run, prev;
    };
    tbb::enumerable_thread_specific<Scratch> scratch([&] {
        Scratch s;
        s.block.resize(std::size_t(B) * B * B);
        s.zlines.resize(std::size_t(B) * 64);
        s.run.resize(std::size_t(std::max(B, 64)));
        s.prev.resize(std::size_t(std::max(B, 64)));
        return s;
    });
    tbb::enumerable_thread_specific<openvdb::FloatGrid::ConstAccessor> accessors(
        [&] { return data.getConstAccessor(); });

    // Region of interest: drop the leaves it does not touch before computing anything.
    if (opt.region) {
        auto racc = opt.region->getConstAccessor();
        std::vector<openvdb::Coord> drop;
        for (auto leaf = out->tree().cbeginLeaf(); leaf; ++leaf) {
            const openvdb::Coord org = leaf->origin();
            const auto* rl = racc.probeConstLeaf(org);
            const bool keep = rl ? !rl->isEmpty() : racc.isValueOn(org);
            if (!keep) drop.push_back(org);
        }
        for (const auto& org : drop) out->tree().addTile(1, org, b, false);
    }

    openvdb::tree::LeafManager<openvdb::FloatTree> leaves(out->tree());
    const std::size_t leafCount = leaves.leafCount();
    std::atomic<std::size_t> done{0};
    std::atomic<bool> cancelled{false}, finite{true};
    leaves.foreach ([&](openvdb::FloatTree::LeafNodeType& leaf, std::size_t) {
        if (cancelled) return;
        Scratch& s = scratch.local();
        auto& acc = accessors.local();
        float* blk = s.block.data();
        const openvdb::Coord o = leaf.origin().offsetBy(-H);
        detail::gatherBox(acc, o, B, B, B, blk); // blk[(x*B + y)*B + z]
        const std::ptrdiff_t sx = std::ptrdiff_t(B) * B, sy = B;
        // Each pass needs its output only from the centre on (index H): the anticausal recursion
        // stops there (about a sixth of the filter's work).
        const std::size_t lo = std::size_t(H);
        // x: every (y, z) line; B lines at once (z contiguous)
        for (int y = 0; y < B; ++y)
            detail::filterLines(blk + y * sy, std::size_t(B), sx, std::size_t(B), lineOpt, s.run.data(), s.prev.data(), lo);
        // y: only the centre 8 x-slabs are needed
        for (int x = H; x < H + kDim; ++x)
            detail::filterLines(blk + x * sx, std::size_t(B), sy, std::size_t(B), lineOpt, s.run.data(), s.prev.data(), lo);
        // z: only the centre 8x8 lines, transposed so that the 64 lines run side by side
        // (zt[z*64 + x*8 + y]) instead of one at a time
        float* zt = s.zlines.data();
        for (int x = 0; x < kDim; ++x)
            for (int y = 0; y < kDim; ++y) {
                const float* line = blk + (x + H) * sx + (y + H) * sy;
                for (int z = 0; z < B; ++z) zt[z * 64 + x * 8 + y] = line[z];
            }
        detail::filterLines(zt, std::size_t(B), 64, 64, lineOpt, s.run.data(), s.prev.data(), lo);
        bool ok = true;
        float* dst = leaf.buffer().data();
        for (int x = 0; x < kDim; ++x)
            for (int y = 0; y < kDim; ++y)
                for (int z = 0; z < kDim; ++z) {
                    const float v = zt[(z + H) * 64 + x * 8 + y];
                    ok &= std::isfinite(v);
                    dst[(x << 6) | (y << 3) | z] = v;
                }
        if (!ok) finite = false;
        const std::size_t n = ++done;
        if (interrupter && (n % 64 == 0) && interrupter->wasInterrupted(int(100 * n / std::max<std::size_t>(1, leafCount))))
            cancelled = true;
    });
    if (interrupter) interrupter->end();
    if (cancelled) throw Error("B-spline coefficient computation was cancelled");
    if (!finite)
        throw Error("B-spline coefficients of grid '" + data.getName() + "' overflowed float (|f - background| "
                    "must stay below about FLT_MAX/27)");

    out->insertMeta(coeffmeta::kSource, openvdb::StringMetadata(data.getName()));
    out->insertMeta(coeffmeta::kKind, openvdb::StringMetadata("bspline-interp"));
    out->insertMeta(coeffmeta::kTolerance, openvdb::DoubleMetadata(opt.halo > 0 ? 0.0 : opt.relTolerance));
    out->insertMeta(coeffmeta::kHalo, openvdb::Int32Metadata(H));
    out->insertMeta(coeffmeta::kRange, openvdb::DoubleMetadata(scan.maxDev));
    if (opt.region) out->insertMeta(coeffmeta::kPartial, openvdb::BoolMetadata(true));
    return out;
}

bool coefficientInfo(const openvdb::GridBase& grid, CoefficientInfo& info)
{
    const auto src = grid.getMetadata<openvdb::StringMetadata>(coeffmeta::kSource);
    const auto kind = grid.getMetadata<openvdb::StringMetadata>(coeffmeta::kKind);
    if (!src || !kind) return false;
    info.sourceGrid = src->value();
    info.kind = kind->value();
    if (auto t = grid.getMetadata<openvdb::DoubleMetadata>(coeffmeta::kTolerance)) info.relTolerance = t->value();
    if (auto h = grid.getMetadata<openvdb::Int32Metadata>(coeffmeta::kHalo)) info.halo = h->value();
    if (auto r = grid.getMetadata<openvdb::DoubleMetadata>(coeffmeta::kRange)) info.dataRange = r->value();
    if (auto q = grid.getMetadata<openvdb::BoolMetadata>(coeffmeta::kPartial)) info.partial = q->value();
    return true;
}

openvdb::FloatGrid::Ptr findCoefficients(const openvdb::GridPtrVec& grids, const std::string& sourceName,
                                         double maxRelTolerance)
{
    for (const auto& g : grids) {
        CoefficientInfo info;
        if (!g || !coefficientInfo(*g, info)) continue;
        if (info.sourceGrid != sourceName || info.kind != "bspline-interp" || info.partial) continue;
        const double achieved = info.relTolerance > 0.0 ? info.relTolerance : 21.3 * std::pow(-kBSplinePole, info.halo);
        if (achieved > maxRelTolerance * (1.0 + 1e-12)) continue;
        if (auto fg = openvdb::gridPtrCast<openvdb::FloatGrid>(g)) return fg;
    }
    return nullptr;
}

} // namespace splinevdb
