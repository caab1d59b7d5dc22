/// @file ValueTransform.h
/// @brief Value maps on a DenseVolume after reading: rescale, threshold, normalize, invert; and
/// the range of its finite values.
/// @details
/// @code
/// #include <splinevdb/grid/ValueTransform.h>
///
/// splinevdb::ValueOptions v;
/// v.normalize = true; // the data range onto [0, 1]
/// // what was applied, e.g. "normalize 0,255"
/// std::string applied = splinevdb::applyValueOptions(volume, v, /*background=*/0.0f);
/// @endcode
#pragma once

#include <splinevdb/grid/DenseVolume.h>

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace splinevdb {

/// @brief Value transforms applied after reading, in this order: rescale, threshold, normalize,
/// invert.
struct ValueOptions {
    std::optional<std::pair<double, double>>
        rescale; ///< value = value * first + second (after the file's own scaling)
    std::optional<std::pair<double, double>>
        threshold;          ///< keep [first, second] (second may be +inf); outside becomes inactive
                            ///< background
    bool normalize = false; ///< map [lo, hi] (the window, or the data range) to [0, 1], clamped
    std::optional<std::pair<double, double>>
        window;          ///< the [lo, hi] of normalize (requires normalize)
    bool invert = false; ///< value = 1 - value when normalized, else min + max - value
};

/// @brief Applies @a v to @a vol in place; returns a description for the metadata ("" when nothing
/// applied).
/// @details Samples outside the threshold window become @a background (inactive in the grid).
/// @throws splinevdb::Error naming @a vol's file for invalid windows or an option without its data
/// range.
std::string applyValueOptions(DenseVolume& vol, const ValueOptions& v, float background);

/// @brief Smallest and largest finite value of @a vol (TBB-parallel); false when there is none.
bool finiteRange(const DenseVolume& vol, double& minValue, double& maxValue);

namespace detail {

/// applyValueOptions(); with @a marks, the samples that become the background (those marked on
/// entry and those outside the threshold) are marked there instead of being set to @a background.
std::string applyValues(DenseVolume& vol, const ValueOptions& v, float background,
                        std::vector<std::uint8_t>* marks);

/// Smallest finite value of @a vol that is not marked in @a marks (empty: none marked); +inf if
/// none.
double unmarkedMin(const DenseVolume& vol, const std::vector<std::uint8_t>& marks);

} // namespace detail

} // namespace splinevdb
