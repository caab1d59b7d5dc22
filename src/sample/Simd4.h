// Private to sample/: four floats as one vector (GCC/Clang vector extensions: SSE on x86-64,
// NEON on arm64), for the 4-tap cubic evaluations of the Sampler and the BatchSampler.
#pragma once

#include <cstring>

namespace splinevdb {
namespace detail {

typedef float v4sf __attribute__((vector_size(16)));

/// Four consecutive floats from @a p (any alignment).
inline v4sf load4(const float* p)
{
    v4sf v;
    std::memcpy(&v, p, sizeof(v));
    return v;
}

/// The sum of the four lanes, (v0 + v1) + (v2 + v3): the order both evaluations rely on.
inline float hsum(v4sf v) { return (v[0] + v[1]) + (v[2] + v[3]); }

} // namespace detail
} // namespace splinevdb
