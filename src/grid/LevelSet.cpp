// LevelSet.h: narrow-band level sets from an isosurface, and widened.
#include <splinevdb/grid/LevelSet.h>

#include <openvdb/tools/LevelSetRebuild.h>
#include <openvdb/tools/LevelSetTracker.h>
#include <openvdb/tools/ValueTransformer.h>

namespace splinevdb {

openvdb::FloatGrid::Ptr levelSetFromIsovalue(const openvdb::FloatGrid& grid, double iso,
                                             double band)
{
    // Level sets are negative inside; inside here is where the values exceed the isovalue.
    openvdb::FloatGrid::Ptr neg = grid.deepCopy();
    openvdb::tools::foreach (neg->beginValueAll(),
                             [](const openvdb::FloatGrid::ValueAllIter& it) { it.setValue(-*it); });
    neg->tree().root().setBackground(-grid.background(), /*updateChildNodes=*/false);
    return openvdb::tools::levelSetRebuild(*neg, float(-iso), float(band), float(band),
                                           &grid.transform());
}

openvdb::FloatGrid::Ptr widenLevelSet(const openvdb::FloatGrid& ls, openvdb::Index halfWidth)
{
    openvdb::FloatGrid::Ptr widened = ls.deepCopy();
    openvdb::tools::LevelSetTracker<openvdb::FloatGrid> tracker(*widened);
    tracker.resize(halfWidth);
    return widened;
}

} // namespace splinevdb
