/// @file ValueRange.h
/// @brief A closed interval of float values (empty until a value is added).
/// @details
/// @code
/// #include <splinevdb/util/ValueRange.h>
///
/// splinevdb::ValueRange r;                          // empty: lo = +inf, hi = -inf
/// for (float v : values) r.lo = std::min(r.lo, v), r.hi = std::max(r.hi, v);
/// if (!r.empty() && r.lo <= iso && iso <= r.hi) { /* the interval holds iso */ }
/// @endcode
#pragma once

#include <limits>

namespace splinevdb {

/// @brief A closed interval of values.
struct ValueRange {
    float lo = std::numeric_limits<float>::infinity();  ///< lower end
    float hi = -std::numeric_limits<float>::infinity(); ///< upper end
    /// @brief True when no value was added.
    bool empty() const { return lo > hi; }
};

} // namespace splinevdb
