// NanoVDB output through nanovdb::openToNanoVDB and nanovdb::io (see NanoVdbWriter.h).
#include <splinevdb/write/NanoVdbWriter.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/write/GridFile.h>
#include <splinevdb/util/Error.h>

#include <openvdb/tools/Count.h>

#include <nanovdb/util/IO.h>
#include <nanovdb/util/OpenToNanoVDB.h>

#include <algorithm>
#include <cmath>
#include <tuple>
#include <vector>

namespace splinevdb {

namespace {

/// Whether every voxel of @a leaf (active or not) holds the same value, with one activity for all.
bool uniformLeaf(const openvdb::FloatTree::LeafNodeType& leaf)
{
    if (!leaf.isValueMaskOn() && !leaf.isValueMaskOff()) return false;
    const float first = leaf.getValue(0);
    for (openvdb::Index n = 1; n < openvdb::FloatTree::LeafNodeType::SIZE; ++n)
        if (!(leaf.getValue(n) == first)) return false;
    return true;
}

/// @a g, or when it has uniform leaves (uniformLeaf()) a copy in which each is a tile of its value
/// and activity: NanoVDB's Fp16 and FpN encoders scale a leaf's values by 1 / (max - min), which is
/// 0 / 0 for a leaf of one value (its codes then come from converting NaN to an integer). A tile
/// keeps the value as a full float and the same activity, so every voxel reads back exactly.
openvdb::FloatGrid::ConstPtr withUniformLeavesAsTiles(const openvdb::FloatGrid::ConstPtr& g)
{
    bool any = false;
    for (auto leaf = g->tree().cbeginLeaf(); leaf && !any; ++leaf) any = uniformLeaf(*leaf);
    if (!any) return g;
    openvdb::FloatGrid::Ptr copy = g->deepCopy();
    std::vector<std::tuple<openvdb::Coord, float, bool>> tiles;
    for (auto leaf = copy->tree().cbeginLeaf(); leaf; ++leaf)
        if (uniformLeaf(*leaf))
            tiles.emplace_back(leaf->origin(), leaf->getValue(0), leaf->isValueMaskOn());
    for (const auto& [origin, value, active] : tiles)
        copy->tree().addTile(1, origin, value, active);
    return copy;
}

} // namespace

NanoVdbPrecision parseNanoVdbPrecision(const std::string& name)
{
    if (name == "float") return NanoVdbPrecision::Float;
    if (name == "fp16") return NanoVdbPrecision::Fp16;
    if (name == "fpn") return NanoVdbPrecision::FpN;
    throw Error("unknown NanoVDB precision '" + name + "': expected float, fp16 or fpn");
}

const char* nanoVdbPrecisionName(NanoVdbPrecision p)
{
    return p == NanoVdbPrecision::Float ? "float" : p == NanoVdbPrecision::Fp16 ? "fp16" : "fpn";
}

void writeNanoVdbAtomic(const std::string& path,
                        const std::vector<openvdb::FloatGrid::ConstPtr>& grids,
                        const NanoVdbOptions& opt, openvdb::util::NullInterrupter* interrupter)
{
    initialize();
    if (opt.precision == NanoVdbPrecision::FpN && !(opt.tolerance > 0.0 && opt.tolerance < 1.0))
        throw Error(
            path,
            "NanoVDB fpn tolerance " + std::to_string(opt.tolerance)
                + ": expected a tolerance relative to the value range between 0 and 1, e.g. 1e-3");
    std::vector<nanovdb::GridHandle<nanovdb::HostBuffer>> handles;
    for (const openvdb::FloatGrid::ConstPtr& g : grids) {
        if (!g) throw Error(path, "null grid in the list of grids to write");
        switch (opt.precision) {
        case NanoVdbPrecision::Float:
            handles.push_back(nanovdb::openToNanoVDB(*g));
            break;
        case NanoVdbPrecision::Fp16:
            handles.push_back(
                nanovdb::openToNanoVDB<nanovdb::HostBuffer, openvdb::FloatTree, nanovdb::Fp16>(
                    *withUniformLeavesAsTiles(g)));
            break;
        case NanoVdbPrecision::FpN: {
            double lo = g->background(), hi = lo;
            if (g->activeVoxelCount() > 0) {
                const auto mm = openvdb::tools::minMax(g->tree());
                lo = std::min(lo, double(mm.min())), hi = std::max(hi, double(mm.max()));
            }
            nanovdb::OpenToNanoVDB<float, nanovdb::FpN, nanovdb::AbsDiff> convert;
            // A constant grid has range 0: any positive tolerance then keeps it exactly (1 bit per
            // leaf).
            convert.oracle().setTolerance(float(std::max(opt.tolerance * (hi - lo), 1e-30)));
            handles.push_back(convert(*withUniformLeavesAsTiles(g)));
            break;
        }
        }
        if (interrupter && interrupter->wasInterrupted())
            throw Error(path, "interrupted: nothing written");
    }
    writeFileAtomic(
        path, [&](std::ostream& os) { nanovdb::io::writeGrids(os, handles); }, interrupter);
}

} // namespace splinevdb
