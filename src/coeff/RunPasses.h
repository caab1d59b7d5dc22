// Private to coeff/: the separable direct B-spline transform of a sparse grid as three line
// passes over runs of leaves (docs/bspline.md §3).
#pragma once

#include <openvdb/openvdb.h>
#include <openvdb/util/NullInterrupter.h>

namespace splinevdb {
namespace detail {

/// @brief Fills the leaves of @a out (its topology made, values at the background) with the
/// coefficients of @a data, truncated at @a H voxels: x, then y, then z line passes through
/// runs of consecutive leaves, each line filtered by the constant-extension recursion through
/// its run and H voxels of field beyond either end.
/// Reports progress to @a interrupter (started and ended by the caller) and stops early when it
/// cancels.
struct PassOutcome {
    bool completed = true; ///< false: cancelled
    bool finite = true;    ///< every coefficient written is finite
};
PassOutcome filterByRuns(const openvdb::FloatGrid& data, openvdb::FloatGrid& out, int H,
                         openvdb::util::NullInterrupter* interrupter);

} // namespace detail
} // namespace splinevdb
