// detail::boxDilatedLeafMasks against H iterations of OpenVDB's 26-neighbour dilation.
#include "coeff/BoxDilation.h"

#include <openvdb/tools/Morphology.h>

#include <gtest/gtest.h>

#include <random>

namespace {

using splinevdb::detail::LeafMask;

/// The reference: a MaskTree of the same topology dilated H times by NN_FACE_EDGE_VERTEX.
openvdb::MaskTree reference(const openvdb::FloatTree& tree, int H)
{
    openvdb::MaskTree m(false);
    m.topologyUnion(tree);
    if (H > 0)
        openvdb::tools::dilateActiveValues(m, H, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                           openvdb::tools::EXPAND_TILES);
    return m;
}

void expectSameSet(const openvdb::FloatTree& tree, int H)
{
    const openvdb::MaskTree ref = reference(tree, H);
    const std::vector<LeafMask> got = splinevdb::detail::boxDilatedLeafMasks(tree, H);
    openvdb::Index64 on = 0;
    openvdb::tree::ValueAccessor<const openvdb::MaskTree> acc(ref);
    for (std::size_t i = 0; i < got.size(); ++i) {
        if (i > 0) ASSERT_LT(got[i - 1].first, got[i].first) << "cells must be sorted and unique";
        const openvdb::Coord o(got[i].first.x() * 8, got[i].first.y() * 8, got[i].first.z() * 8);
        ASSERT_FALSE(got[i].second.isOff()) << "empty cell listed at " << o;
        for (openvdb::Index n = 0; n < 512; ++n) {
            const openvdb::Coord c = o + openvdb::FloatTree::LeafNodeType::offsetToLocalCoord(n);
            ASSERT_EQ(got[i].second.isOn(n), acc.isValueOn(c)) << "H " << H << " voxel " << c;
            on += got[i].second.isOn(n);
        }
    }
    EXPECT_EQ(on, ref.activeVoxelCount()) << "H " << H << ": a voxel of the reference is missing";
}

TEST(BoxDilation, MatchesIteratedNeighbourDilation)
{
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> pos(-40, 40);
    openvdb::FloatTree tree(0.0f);
    for (int i = 0; i < 60; ++i)
        tree.setValueOn(openvdb::Coord(pos(rng), pos(rng), pos(rng)), 1.0f);
    // a dense block, a lone voxel at a leaf corner, an inactive leaf
    tree.fill(openvdb::CoordBBox(openvdb::Coord(100, 3, -9), openvdb::Coord(120, 30, 4)), 2.0f,
              true);
    tree.setValueOn(openvdb::Coord(-65, 71, 7), 3.0f);
    tree.setValueOff(openvdb::Coord(300, 300, 300), 4.0f);
    for (int H : {0, 1, 3, 7, 8, 9, 13, 17}) expectSameSet(tree, H);
}

TEST(BoxDilation, ActiveTilesAreVoxelized)
{
    openvdb::FloatTree tree(0.0f);
    tree.addTile(1, openvdb::Coord(0), 1.0f, true);          // a 128^3 active tile
    tree.addTile(1, openvdb::Coord(512, 0, 0), 1.0f, false); // an inactive one: not dilated
    tree.setValueOn(openvdb::Coord(-300, 5, 5), 1.0f);
    for (int H : {2, 13}) expectSameSet(tree, H);
}

} // namespace
