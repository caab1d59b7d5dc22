// Timing helpers of the alternated-run benchmark programs in tests/bench.
#pragma once

#include <algorithm>
#include <chrono>
#include <vector>

namespace benchsupport {

/// The median of @a v (the upper middle one for an even count).
inline double median(std::vector<double> v)
{
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

/// Wall-clock seconds that @a f takes.
template <typename F> double seconds(F&& f)
{
    const auto t0 = std::chrono::steady_clock::now();
    f();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

} // namespace benchsupport
