// Sparse interpolating B-spline coefficients (docs/bspline.md §3).
//
// The coefficient field c of a grid's field f (background b) on the infinite
// lattice is c = b + T(f - b), T the separable direct B-spline transform. Its
// impulse response decays as sqrt(3)|z|^k, so a coefficient depends on the
// data within H voxels only, to within the tolerance. The transform runs as
// three line passes (x, y, z) over runs of consecutive leaves: each line is
// filtered by the exact constant-extension recursion through its run and H
// voxels of field beyond either end, so every output reads at least H voxels
// of the field on each side along each axis (the truncation the tolerance
// allows), and nothing is filtered twice. A full build's lines run through all
// of the data, so there the result is the global transform up to float rounding.
// The topology is made in CoefficientTopology.cpp, the passes run in RunPasses.cpp.
#include <splinevdb/coeff/Prefilter.h>
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/util/Error.h>

#include "CoefficientTopology.h"
#include "RunPasses.h"

#include <openvdb/tree/LeafManager.h>

#include <tbb/parallel_reduce.h>

#include <algorithm>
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
                        if (acc.finite) {
                            acc.finite = false;
                            acc.firstBad = leaf->offsetToGlobalCoord(i);
                        }
                        continue;
                    }
                    acc.maxDev = std::max(acc.maxDev, std::abs(double(v[i]) - b));
                }
            }
            return acc;
        },
        [](RangeScan a, const RangeScan& c) {
            a.maxDev = std::max(a.maxDev, c.maxDev);
            if (a.finite && !c.finite) {
                a.finite = false;
                a.firstBad = c.firstBad;
            }
            return a;
        });
    // tiles (root and internal nodes), active or not
    auto it = grid.tree().cbeginValueAll();
    it.setMaxDepth(openvdb::FloatTree::ValueAllCIter::LEAF_DEPTH - 1);
    for (; it; ++it) {
        const float v = *it;
        if (!std::isfinite(v)) {
            if (r.finite) {
                r.finite = false;
                r.firstBad = it.getCoord();
            }
            continue;
        }
        r.maxDev = std::max(r.maxDev, std::abs(double(v) - b));
    }
    if (!std::isfinite(b)) {
        r.finite = false;
    }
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

openvdb::FloatGrid::Ptr buildCoefficients(const openvdb::FloatGrid& data,
                                          const CoefficientOptions& opt,
                                          openvdb::util::NullInterrupter* interrupter)
{
    const RangeScan scan = scanValues(data);
    if (!scan.finite)
        throw Error("grid '" + data.getName() + "' holds a non-finite value (first at voxel "
                    + coordString(scan.firstBad)
                    + ", or a non-finite background): B-spline coefficients "
                      "need finite data; convert with --nan zero|background");
    if (!(opt.relTolerance > 0.0) && opt.halo <= 0)
        throw Error("coefficient tolerance must be > 0 (got " + std::to_string(opt.relTolerance)
                    + ")");
    const int H = opt.halo > 0 ? opt.halo : coefficientHalo(opt.relTolerance);

    if (interrupter) interrupter->start("B-spline coefficients");
    // Topology: the data's, with its active voxels dilated by H (box distance). With a region of
    // interest only the region's leaves that have data within H are made (all voxels active): the
    // coefficients elsewhere are never read, so the whole data is not dilated.
    openvdb::FloatGrid::Ptr out = opt.region ? detail::regionTopology(data, *opt.region, H)
                                             : detail::dilatedTopology(data, H);
    out->setName(coefficientGridName(data.getName()));
    out->setGridClass(openvdb::GRID_UNKNOWN);
    const detail::PassOutcome passes = detail::filterByRuns(data, *out, H, interrupter);
    if (interrupter) interrupter->end();
    if (!passes.completed) throw Error("B-spline coefficient computation was cancelled");
    if (!passes.finite)
        throw Error("B-spline coefficients of grid '" + data.getName()
                    + "' overflowed float (|f - background| "
                      "must stay below about FLT_MAX/27)");

    out->insertMeta(coeffmeta::kSource, openvdb::StringMetadata(data.getName()));
    out->insertMeta(coeffmeta::kKind, openvdb::StringMetadata("bspline-interp"));
    out->insertMeta(coeffmeta::kTolerance,
                    openvdb::DoubleMetadata(opt.halo > 0 ? 0.0 : opt.relTolerance));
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
    if (auto t = grid.getMetadata<openvdb::DoubleMetadata>(coeffmeta::kTolerance))
        info.relTolerance = t->value();
    if (auto h = grid.getMetadata<openvdb::Int32Metadata>(coeffmeta::kHalo)) info.halo = h->value();
    if (auto r = grid.getMetadata<openvdb::DoubleMetadata>(coeffmeta::kRange))
        info.dataRange = r->value();
    if (auto q = grid.getMetadata<openvdb::BoolMetadata>(coeffmeta::kPartial))
        info.partial = q->value();
    return true;
}

openvdb::FloatGrid::Ptr findCoefficients(const openvdb::GridPtrVec& grids,
                                         const std::string& sourceName, double maxRelTolerance)
{
    for (const auto& g : grids) {
        CoefficientInfo info;
        if (!g || !coefficientInfo(*g, info)) continue;
        if (info.sourceGrid != sourceName || info.kind != "bspline-interp" || info.partial)
            continue;
        const double achieved =
            info.relTolerance > 0.0 ? info.relTolerance : 21.3 * std::pow(-kBSplinePole, info.halo);
        if (achieved > maxRelTolerance * (1.0 + 1e-12)) continue;
        if (auto fg = openvdb::gridPtrCast<openvdb::FloatGrid>(g)) return fg;
    }
    return nullptr;
}

} // namespace splinevdb
