// ValueTransform.h: value maps on a DenseVolume, and its finite range.
#include <splinevdb/grid/ValueTransform.h>
#include <splinevdb/util/Error.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace splinevdb {

namespace {

/// @a x for messages: 10 significant digits, "inf"/"-inf" for infinities.
std::string num(double x)
{
    if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
    std::ostringstream s;
    s.precision(10);
    s << x;
    return s.str();
}

} // namespace

namespace detail {

/// applyValueOptions(); with @a marks, the samples that become the background (those marked on
/// entry and those outside the threshold) are marked there instead of being set to @a background.
std::string applyValues(DenseVolume& vol, const ValueOptions& v, float background,
                        std::vector<std::uint8_t>* marks)
{
    std::string desc;
    auto add = [&](const std::string& d) { desc += (desc.empty() ? "" : "; ") + d; };
    float* p = vol.values.data();
    const std::size_t n = vol.values.size();
    if (v.window && !v.normalize)
        throw Error(vol.sourceFile, "--window needs --normalize: expected both");
    if (v.rescale) {
        const double a = v.rescale->first, b = v.rescale->second;
        if (!std::isfinite(a) || !std::isfinite(b) || a == 0.0)
            throw Error(vol.sourceFile,
                        "rescale " + num(a) + "," + num(b)
                            + ": expected a finite non-zero slope and a finite intercept");
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 16),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                              for (std::size_t m = r.begin(); m != r.end(); ++m)
                                  p[m] = float(double(p[m]) * a + b);
                          });
        add("rescale " + num(a) + "," + num(b));
    }
    std::vector<std::uint8_t> own;
    std::vector<std::uint8_t>& outside = marks ? *marks : own;
    if (v.threshold) {
        const double lo = v.threshold->first, hi = v.threshold->second;
        if (std::isnan(lo) || std::isnan(hi) || !(lo <= hi))
            throw Error(vol.sourceFile,
                        "threshold " + num(lo) + "," + num(hi) + ": expected LO <= HI");
        outside.resize(n, 0);
        for (std::size_t m = 0; m < n; ++m)
            outside[m] |= std::isfinite(p[m]) && (p[m] < lo || p[m] > hi);
        add("threshold " + num(lo) + "," + num(hi));
    }
    double lo = 0.0, hi = 0.0;
    if (v.normalize || v.invert) {
        if (v.window) {
            lo = v.window->first, hi = v.window->second;
            if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi))
                throw Error(vol.sourceFile,
                            "window " + num(lo) + "," + num(hi) + ": expected finite LO < HI");
        } else {
            lo = std::numeric_limits<double>::infinity(), hi = -lo;
            for (std::size_t m = 0; m < n; ++m)
                if (std::isfinite(p[m]) && (outside.empty() || !outside[m]))
                    lo = std::min(lo, double(p[m])), hi = std::max(hi, double(p[m]));
            if (!(lo <= hi)) throw Error(vol.sourceFile, "no finite sample to normalize or invert");
        }
    }
    if (v.normalize) {
        const double scale = hi > lo ? 1.0 / (hi - lo) : 0.0;
        for (std::size_t m = 0; m < n; ++m)
            if (std::isfinite(p[m]))
                p[m] = float(std::clamp((double(p[m]) - lo) * scale, 0.0, 1.0));
        add("normalize " + num(lo) + "," + num(hi));
    }
    if (v.invert) {
        const double sum = v.normalize ? 1.0 : lo + hi;
        for (std::size_t m = 0; m < n; ++m)
            if (std::isfinite(p[m])) p[m] = float(sum - double(p[m]));
        add(v.normalize ? "invert 1-v" : "invert " + num(sum) + "-v");
    }
    if (!marks)
        for (std::size_t m = 0; m < outside.size(); ++m)
            if (outside[m]) p[m] = background;
    return desc;
}

/// Smallest finite value of @a vol that is not marked in @a marks (empty: none marked); +inf if
/// none.
double unmarkedMin(const DenseVolume& vol, const std::vector<std::uint8_t>& marks)
{
    double lo = std::numeric_limits<double>::infinity();
    for (std::size_t m = 0; m < vol.values.size(); ++m)
        if (std::isfinite(vol.values[m]) && (marks.empty() || !marks[m]))
            lo = std::min(lo, double(vol.values[m]));
    return lo;
}

} // namespace detail

bool finiteRange(const DenseVolume& vol, double& minValue, double& maxValue)
{
    using Range = std::pair<float, float>;
    const float* v = vol.values.data();
    const Range r = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, vol.values.size(), 1 << 16),
        Range(std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity()),
        [v](const tbb::blocked_range<std::size_t>& b, Range a) {
            for (std::size_t n = b.begin(); n != b.end(); ++n) {
                if (!std::isfinite(v[n])) continue;
                a.first = std::min(a.first, v[n]);
                a.second = std::max(a.second, v[n]);
            }
            return a;
        },
        [](Range a, const Range& b) {
            return Range(std::min(a.first, b.first), std::max(a.second, b.second));
        });
    if (!(r.first <= r.second)) return false;
    minValue = r.first;
    maxValue = r.second;
    return true;
}

std::string applyValueOptions(DenseVolume& vol, const ValueOptions& v, float background)
{
    return detail::applyValues(vol, v, background, nullptr);
}

} // namespace splinevdb
