// Batched reconstruction: points binned by the leaf their stencil starts in, evaluated leaf by leaf.
#include <splinevdb/sample/BatchSampler.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/util/Heap.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <sstream>
#include <utility>
#include <vector>

namespace splinevdb {

namespace {

constexpr int kLeafLog = int(openvdb::FloatTree::LeafNodeType::LOG2DIM);
// The Sampler's own bound on index coordinates (beyond it the stencil origin overflows int).
constexpr double kLimit = double(std::numeric_limits<int>::max() - 16);

std::string pointText(std::size_t n, const openvdb::Vec3d& p)
{
    std::ostringstream s;
    s.precision(9);
    s << "point " << n << " (" << p[0] << ", " << p[1] << ", " << p[2] << ")";
    return s.str();
}

struct LeafBox {
    openvdb::Coord lo{std::numeric_limits<int>::max()}, hi{std::numeric_limits<int>::min()};
    void expand(const openvdb::Coord& c) { lo.minComponent(c); hi.maxComponent(c); }
    void expand(const LeafBox& b) { lo.minComponent(b.lo); hi.maxComponent(b.hi); }
};

} // namespace

void BatchSampler::evaluate(const openvdb::Vec3d* points, std::size_t n, bool world, float* values, float* gradients,
                            float* hessians) const
{
    if (n == 0) return;
    const Sampler& proto = *mProto;
    const openvdb::math::Transform& xf = proto.dataGrid().transform();
    // The stencil the evaluation reads starts at floor(x) + first along each axis.
    const Gradient g = hessians ? Gradient::Analytic : gradients ? proto.gradient() : Gradient::None;
    const int first = stencilSupport(proto.filter(), g).first;

    // The scratch arrays live on huge pages (LargeBuffer): filling fresh 4 KiB pages one fault
    // at a time cost more than the evaluation. World points are mapped to index space once.
    std::unique_ptr<LargeBuffer> ijkBuf(world ? new LargeBuffer(n * sizeof(openvdb::Vec3d)) : nullptr);
    openvdb::Vec3d* ijk = world ? ijkBuf->as<openvdb::Vec3d>() : nullptr;
    const openvdb::Vec3d* pos = world ? ijk : points;
    auto indexOf = [pos](std::size_t i) { return pos[i]; };
    auto leafOf = [first](const openvdb::Vec3d& p) {
        return openvdb::Coord((int(std::floor(p[0])) + first) >> kLeafLog, (int(std::floor(p[1])) + first) >> kLeafLog,
                              (int(std::floor(p[2])) + first) >> kLeafLog);
    };

    // The first bad point in the caller's order, and the box of the leaves the stencils start in.
    using Reduced = std::pair<std::size_t, LeafBox>;
    const Reduced red = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, n, 4096), Reduced(n, LeafBox()),
        [&](const tbb::blocked_range<std::size_t>& r, Reduced acc) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                const openvdb::Vec3d p = world ? (ijk[i] = xf.worldToIndex(points[i])) : points[i];
                if (!(std::abs(p[0]) < kLimit && std::abs(p[1]) < kLimit && std::abs(p[2]) < kLimit)) {
                    acc.first = std::min(acc.first, i);
                    continue;
                }
                acc.second.expand(leafOf(p));
            }
            return acc;
        },
        [](Reduced a, const Reduced& b) {
            a.first = std::min(a.first, b.first);
            a.second.expand(b.second);
            return a;
        });
    if (red.first < n) {
        throw Error(pointText(red.first, points[red.first]) + ": " + (world ? "index position " : "")
                    + "not finite or outside the VDB index range");
    }

    // Order of evaluation: the points sorted by leaf, their index positions copied into that
    // order (read one after the other while evaluating, where reading them through the
    // permutation would miss the cache at nearly every point).
    LargeBuffer orderBuf(n * sizeof(std::size_t)), sortedBuf(n * sizeof(openvdb::Vec3d));
    std::size_t* order = orderBuf.as<std::size_t>();
    openvdb::Vec3d* sorted = sortedBuf.as<openvdb::Vec3d>();
    const openvdb::Coord lo = red.second.lo;
    const openvdb::Coord ext = red.second.hi - lo + openvdb::Coord(1);
    const double bins = double(ext[0]) * double(ext[1]) * double(ext[2]);
    if (bins <= double(std::max<std::size_t>(n, std::size_t(1) << 16)) && bins < 4294967295.0) {
        // Counting sort over the box of leaves the points touch.
        const std::size_t nb = std::size_t(bins);
        std::unique_ptr<std::atomic<std::size_t>[]> start(new std::atomic<std::size_t>[nb + 1]);
        for (std::size_t b = 0; b <= nb; ++b) start[b].store(0, std::memory_order_relaxed);
        LargeBuffer binBuf(n * sizeof(std::uint32_t));
        std::uint32_t* bin = binBuf.as<std::uint32_t>();
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                const openvdb::Coord c = leafOf(indexOf(i)) - lo;
                bin[i] = std::uint32_t((std::size_t(c[0]) * std::size_t(ext[1]) + std::size_t(c[1])) * std::size_t(ext[2])
                                       + std::size_t(c[2]));
                start[bin[i] + 1].fetch_add(1, std::memory_order_relaxed);
            }
        });
        for (std::size_t b = 0; b < nb; ++b)
            start[b + 1].store(start[b + 1].load(std::memory_order_relaxed) + start[b].load(std::memory_order_relaxed),
                               std::memory_order_relaxed);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                const std::size_t q = start[bin[i]].fetch_add(1, std::memory_order_relaxed);
                order[q] = i;
                sorted[q] = indexOf(i);
            }
        });
    } else {
        // Points spread over far more leaves than there are points: sort them by leaf.
        std::vector<openvdb::Coord> leaf(n);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                order[i] = i;
                leaf[i] = leafOf(indexOf(i));
            }
        });
        tbb::parallel_sort(order, order + n, [&](std::size_t a, std::size_t b) {
            return leaf[a] < leaf[b] || (leaf[a] == leaf[b] && a < b);
        });
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t q = r.begin(); q != r.end(); ++q) sorted[q] = indexOf(order[q]);
        });
    }

    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 2048), [&](const tbb::blocked_range<std::size_t>& r) {
        Sampler s(proto);
        for (std::size_t q = r.begin(); q != r.end(); ++q) {
            const std::size_t i = order[q];
            const openvdb::Vec3d& p = sorted[q];
            if (hessians) {
                SampleHessian h = s.sampleHessian(p);
                if (world) { // as Sampler::sampleHessianWorld
                    h.gradient = openvdb::Vec3f(s.gradientToWorld(openvdb::Vec3d(h.gradient)));
                    h.hessian = openvdb::math::Mat3f(s.hessianToWorld(openvdb::Mat3d(h.hessian)));
                }
                values[i] = h.value;
                if (gradients)
                    for (int c = 0; c < 3; ++c) gradients[3 * i + c] = h.gradient[c];
                for (int a = 0; a < 3; ++a)
                    for (int b = 0; b < 3; ++b) hessians[9 * i + 3 * a + b] = h.hessian(a, b);
            } else if (gradients) {
                Sample v = s.sample(p);
                if (world) v.gradient = openvdb::Vec3f(s.gradientToWorld(openvdb::Vec3d(v.gradient))); // as sampleWorld
                values[i] = v.value;
                for (int c = 0; c < 3; ++c) gradients[3 * i + c] = v.gradient[c];
            } else {
                values[i] = s.value(p);
            }
        }
    });
}

} // namespace splinevdb
