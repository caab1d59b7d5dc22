// Direct cubic B-spline transform (docs/bspline.md §2): gain 6, causal and
// anticausal first-order recursions with pole z = sqrt(3) - 2, exact boundary
// initialisation for mirror, constant-background and periodic lines.
//
// Precision: the running value of each recursion is kept in double; only the
// stored intermediate (causal) values are rounded to the storage type, once
// each, so the error of float storage does not accumulate along a line
// (tests/coeff/test_prefilter.cpp measures it against an all-double run).
// The gain is applied when the final value is stored, so inputs up to
// FLT_MAX/27 (3D worst case, docs/bspline.md §4) do not overflow on the way.
#include <splinevdb/coeff/Prefilter.h>
#include <splinevdb/util/Error.h>

#include "LineFilter.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <vector>

namespace splinevdb {

int causalHorizon(double tolerance)
{
    if (!(tolerance > 0.0) || tolerance >= 1.0) tolerance = std::numeric_limits<double>::epsilon();
    return std::max(1, int(std::ceil(std::log(tolerance) / std::log(std::abs(kBSplinePole)))));
}

int coefficientHalo(double relTolerance)
{
    // docs/bspline.md §3: |c - b| at box distance d <= ~21.3 |z|^d max|f - b| in 3D.
    if (!(relTolerance > 0.0)) relTolerance = std::numeric_limits<double>::epsilon();
    const double d = std::log(relTolerance / 21.3) / std::log(std::abs(kBSplinePole));
    return std::max(1, int(std::ceil(d)));
}

namespace {

using detail::filterLines;

template <typename T> bool allFinite(const T* data, std::size_t count, std::ptrdiff_t stride)
{
    bool ok = true;
    for (std::size_t k = 0; k < count; ++k) ok &= std::isfinite(data[std::ptrdiff_t(k) * stride]);
    return ok;
}

template <typename T>
void prefilterVolumeT(T* data, std::size_t nx, std::size_t ny, std::size_t nz,
                      const PrefilterOptions& opt)
{
    if (nx == 0 || ny == 0 || nz == 0) return;
    const std::size_t nxy = nx * ny;
    // x: one serial recursion per row, rows in parallel
    if (nx > 1 || opt.boundary == Boundary::Constant) {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, ny * nz, 16), [&](const auto& r) {
            double run, prev;
            for (std::size_t row = r.begin(); row != r.end(); ++row)
                filterLines(data + row * nx, nx, 1, 1, opt, &run, &prev);
        });
    }
    // y: per z slice, all nx lines at once (contiguous rows, vectorisable)
    if (ny > 1 || opt.boundary == Boundary::Constant) {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nz, 1), [&](const auto& r) {
            std::vector<double> run(nx), prev(nx);
            for (std::size_t k = r.begin(); k != r.end(); ++k)
                filterLines(data + k * nxy, ny, std::ptrdiff_t(nx), nx, opt, run.data(),
                            prev.data());
        });
    }
    // z: per y, all nx lines at once
    if (nz > 1 || opt.boundary == Boundary::Constant) {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, ny, 1), [&](const auto& r) {
            std::vector<double> run(nx), prev(nx);
            for (std::size_t j = r.begin(); j != r.end(); ++j)
                filterLines(data + j * nx, nz, std::ptrdiff_t(nxy), nx, opt, run.data(),
                            prev.data());
        });
    }
    std::atomic<bool> ok{true};
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nxy * nz, 1 << 16), [&](const auto& r) {
        if (!allFinite(data + r.begin(), r.size(), 1)) ok = false;
    });
    if (!ok)
        throw Error(
            "B-spline prefilter produced non-finite coefficients: the input holds NaN/Inf or "
            "values "
            "too large for the coefficient type (|f| must stay below FLT_MAX/27 for float)");
}

} // namespace

template <typename T, typename Acc>
void prefilterLine(T* data, std::size_t n, std::ptrdiff_t stride, const PrefilterOptions& opt)
{
    static_assert(std::is_same<Acc, double>::value, "the recursion accumulates in double");
    if (n == 0) return;
    double run, prev;
    filterLines(data, n, stride, 1, opt, &run, &prev);
    if (!allFinite(data, n, stride))
        throw Error("B-spline prefilter produced non-finite coefficients (NaN/Inf in the input or "
                    "overflow)");
}

template void prefilterLine<float, double>(float*, std::size_t, std::ptrdiff_t,
                                           const PrefilterOptions&);
template void prefilterLine<double, double>(double*, std::size_t, std::ptrdiff_t,
                                            const PrefilterOptions&);

void prefilterVolume(float* data, std::size_t nx, std::size_t ny, std::size_t nz,
                     const PrefilterOptions& opt)
{
    prefilterVolumeT(data, nx, ny, nz, opt);
}

void prefilterVolume(double* data, std::size_t nx, std::size_t ny, std::size_t nz,
                     const PrefilterOptions& opt)
{
    prefilterVolumeT(data, nx, ny, nz, opt);
}

} // namespace splinevdb
