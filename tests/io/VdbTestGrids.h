// Test grids for the .vdb structure walk's tests (test_vdb_structure*.cpp).
#pragma once

#include <openvdb/openvdb.h>

#include <cstdint>
#include <random>
#include <string>
#include <type_traits>

namespace vdbtestgrids {

/// A value of type T from a random word (bools, reals, integers and 3-vectors of them).
template <typename T> T valueFrom(std::uint32_t r)
{
    if constexpr (std::is_same<T, bool>::value)
        return (r & 1) != 0;
    else if constexpr (std::is_floating_point<T>::value)
        return T(double(r % 100000) / 997.0 - 50.0);
    else if constexpr (std::is_integral<T>::value)
        return T(std::int32_t(r));
    else {
        using E = typename T::value_type;
        return T(valueFrom<E>(r), valueFrom<E>(r * 2654435761u + 1), valueFrom<E>(r * 40503u + 7));
    }
}

/// A grid with the features the layout depends on: two root children (one at negative
/// coordinates), a full leaf of noise, partly active leaves with inactive values that differ
/// from the background (both signs, and others), and an active tile at the lower internal level.
template <typename GridT> typename GridT::Ptr featureGrid(const std::string& name)
{
    using T = typename GridT::ValueType;
    std::mt19937 rng(42);
    auto grid = GridT::create(valueFrom<T>(7));
    grid->setName(name);
    auto acc = grid->getAccessor();
    for (int k = 0; k < 8; ++k)
        for (int j = 0; j < 8; ++j)
            for (int i = 0; i < 8; ++i) acc.setValue(openvdb::Coord(i, j, k), valueFrom<T>(rng()));
    for (int n = 0; n < 40; ++n) {
        const openvdb::Coord c(8 + int(rng() % 16), int(rng() % 16), int(rng() % 16));
        if (n % 3 == 0)
            acc.setValueOff(c, valueFrom<T>(rng()));
        else
            acc.setValue(c, valueFrom<T>(rng()));
    }
    acc.setValue(openvdb::Coord(4100, 5, 5), valueFrom<T>(3));
    acc.setValue(openvdb::Coord(-5000, -3, 20), valueFrom<T>(5));
    grid->tree().addTile(/*level=*/1, openvdb::Coord(256, 0, 0), valueFrom<T>(9), /*active=*/true);
    return grid;
}

} // namespace vdbtestgrids
