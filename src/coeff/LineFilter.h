// Private: the recursive direct B-spline transform of m parallel lines
// (docs/bspline.md §2), shared by the dense prefilter and the sparse coefficients.
#pragma once

#include <splinevdb/coeff/Prefilter.h>

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace splinevdb {
namespace detail {

/// Filters m parallel lines of length n. Element k of line l is base[l + k*s].
/// run and prev are scratch arrays of m doubles. Only elements k >= @a lo are needed: the
/// anticausal pass, which runs from n-1 down, stops there (elements below keep their causal
/// values).
template <typename T>
inline void filterLines(T* base, std::size_t n, std::ptrdiff_t s, std::size_t m,
                        const PrefilterOptions& opt, double* run, double* prev, std::size_t lo = 0)
{
    const double z = kBSplinePole;
    const int H = causalHorizon(opt.tolerance);
    auto at = [&](std::size_t k) { return base + std::ptrdiff_t(k) * s; };

    if (opt.boundary != Boundary::Constant && n == 1) return; // a constant line is its own spline
    const double b = opt.boundary == Boundary::Constant ? opt.background : 0.0;

    // ---- causal initial value c+[0]
    if (opt.boundary == Boundary::Mirror) {
        if (std::size_t(H) < n) {
            for (std::size_t l = 0; l < m; ++l) run[l] = double(base[l]);
            double zk = z;
            for (int k = 1; k < H; ++k, zk *= z) {
                const T* p = at(k);
                for (std::size_t l = 0; l < m; ++l) run[l] += zk * double(p[l]);
            }
        } else {
            // exact closed form [c0 + z^(N-1) c[N-1] + sum (z^k + z^(2N-2-k)) c[k]] / (1 -
            // z^(2N-2))
            const double zn1 = std::pow(z, double(n - 1)), z2n2 = zn1 * zn1;
            const T* last = at(n - 1);
            for (std::size_t l = 0; l < m; ++l) run[l] = double(base[l]) + zn1 * double(last[l]);
            for (std::size_t k = 1; k + 1 < n; ++k) {
                const double w = std::pow(z, double(k)) + std::pow(z, double(2 * n - 2 - k));
                const T* p = at(k);
                for (std::size_t l = 0; l < m; ++l) run[l] += w * double(p[l]);
            }
            for (std::size_t l = 0; l < m; ++l) run[l] /= (1.0 - z2n2);
        }
    } else if (opt.boundary == Boundary::Constant) {
        // zero-extended g = f - b: nothing precedes sample 0
        for (std::size_t l = 0; l < m; ++l) run[l] = double(base[l]) - b;
    } else { // periodic: c+[0] = sum_k z^k f[-k mod n] / (1 - z^n)
        const std::size_t K = std::min<std::size_t>(n, std::size_t(H));
        for (std::size_t l = 0; l < m; ++l) run[l] = double(base[l]);
        double zk = z;
        for (std::size_t k = 1; k < K; ++k, zk *= z) {
            const T* p = at(n - k);
            for (std::size_t l = 0; l < m; ++l) run[l] += zk * double(p[l]);
        }
        if (K == n) {
            const double scale = 1.0 / (1.0 - std::pow(z, double(n)));
            for (std::size_t l = 0; l < m; ++l) run[l] *= scale;
        }
    }

    // ---- causal pass: c+[k] = g[k] + z c+[k-1]; stored (ungained) in place
    for (std::size_t l = 0; l < m; ++l) {
        prev[l] = run[l];
        base[l] = T(run[l]);
    }
    for (std::size_t k = 1; k < n; ++k) {
        T* p = at(k);
        for (std::size_t l = 0; l < m; ++l) {
            prev[l] = run[l];
            run[l] = (double(p[l]) - b) + z * run[l];
            p[l] = T(run[l]);
        }
    }
    // now run = c+[n-1], prev = c+[n-2] (or c+[0] when n == 1), both unrounded

    // ---- anticausal initial value c[n-1]
    if (opt.boundary == Boundary::Mirror) {
        const double f = z / (z * z - 1.0);
        for (std::size_t l = 0; l < m; ++l) run[l] = f * (z * prev[l] + run[l]);
    } else if (opt.boundary == Boundary::Constant) {
        const double f = z / (z * z - 1.0);
        for (std::size_t l = 0; l < m; ++l) run[l] = f * run[l];
    } else { // periodic: c[n-1] = -z/(1-z^n) sum_k z^k c+[(n-1+k) mod n]
        const std::size_t K = std::min<std::size_t>(n, std::size_t(H));
        for (std::size_t l = 0; l < m; ++l) prev[l] = run[l]; // k = 0 term, unrounded
        double zk = z;
        for (std::size_t k = 1; k < K; ++k, zk *= z) {
            const T* p = at(k - 1); // (n-1+k) mod n = k-1
            for (std::size_t l = 0; l < m; ++l) prev[l] += zk * double(p[l]);
        }
        const double scale = (K == n) ? -z / (1.0 - std::pow(z, double(n))) : -z;
        for (std::size_t l = 0; l < m; ++l) run[l] = scale * prev[l];
    }

    // ---- anticausal pass: c[k] = z (c[k+1] - c+[k]); store b + 6 c
    {
        T* p = at(n - 1);
        for (std::size_t l = 0; l < m; ++l) p[l] = T(b + 6.0 * run[l]);
    }
    for (std::size_t k = n - 1; k-- > lo;) {
        T* p = at(k);
        for (std::size_t l = 0; l < m; ++l) {
            run[l] = z * (run[l] - double(p[l]));
            p[l] = T(b + 6.0 * run[l]);
        }
    }
}

} // namespace detail
} // namespace splinevdb
