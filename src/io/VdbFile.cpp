// Reading .vdb files after the structure check (VdbStructure.h), with errors that name the file.
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/util/Error.h>
#include "ParallelGridIo.h"
#include "VdbStructure.h"

#include <openvdb/io/File.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <map>
#include <mutex>
#include <sstream>
#include <vector>

namespace splinevdb {

void initialize()
{
    static std::once_flag once;
    std::call_once(once, [] {
        openvdb::initialize();
        detail::registerParallelFloatGridIo(); // float grids read and written with every thread
    });
}

namespace {

std::string describeGrids(const openvdb::GridPtrVec& grids)
{
    std::ostringstream s;
    for (std::size_t n = 0; n < grids.size(); ++n)
        s << (n ? ", " : "") << "'" << grids[n]->getName() << "' (" << grids[n]->valueType() << ")";
    return s.str();
}

} // namespace

VdbFileContents readVdbFile(const std::string& path)
{
    initialize();
    // OpenVDB reads whatever sizes a file declares; the walk rejects what it would overrun.
    const detail::VdbFileLayout layout = detail::checkVdbStructure(path);
    std::size_t unchecked = 0;
    std::string uncheckedTypes;
    for (const auto& g : layout.grids) {
        if (g.treeChecked) continue;
        if (uncheckedTypes.find(g.gridType) == std::string::npos)
            uncheckedTypes += (uncheckedTypes.empty() ? "" : ", ") + g.gridType;
        ++unchecked;
    }
    if (unchecked > 0 && !layout.hasGridOffsets)
        throw Error(path,
                    "holds a grid of type " + uncheckedTypes
                        + " in a stream archive (no grid offsets): expected grids of the standard "
                          "float, double, integer, vector, bool or mask types, or a file written "
                          "by io::File");
    VdbFileContents out;
    try {
        openvdb::io::File file(path);
        file.open(/*delayLoad=*/false);
        // Grid by grid in file order (getGrids() would order them by name). Trees of types the
        // walk does not know (points, custom) are not read: those grids keep only their metadata
        // and transform (which include the file's voxel count and bounding box statistics).
        // A stored name held twice (only a corrupt file) could load the other grid's tree by name.
        // Trees are read in parallel, each through its own io::File (a grid's decompression and
        // allocation run on one thread, so a value grid and its coefficients read side by side).
        std::map<std::string, int> stored;
        for (const auto& g : layout.grids) ++stored[g.storedName];
        out.grids.resize(layout.grids.size());
        std::vector<std::size_t> trees;
        for (std::size_t i = 0; i < layout.grids.size(); ++i) {
            const detail::VdbGridLayout& g = layout.grids[i];
            const std::string name = openvdb::io::GridDescriptor::nameAsString(g.storedName);
            if (g.treeChecked && stored[g.storedName] == 1) {
                trees.push_back(i);
            } else {
                out.grids[i] = file.readGridMetadata(name);
                out.grids[i]->insertMeta(kMetaTreeNotLoaded, openvdb::StringMetadata(g.gridType));
            }
        }
        out.metadata = file.getMetadata();
        auto readTree = [&](std::size_t i, openvdb::io::File& from) {
            out.grids[i] = from.readGrid(
                openvdb::io::GridDescriptor::nameAsString(layout.grids[i].storedName));
        };
        if (trees.size() == 1) readTree(trees[0], file);
        file.close();
        if (trees.size() > 1)
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, trees.size(), 1),
                              [&](const tbb::blocked_range<std::size_t>& r) {
                                  for (std::size_t k = r.begin(); k != r.end(); ++k) {
                                      openvdb::io::File own(path);
                                      own.open(/*delayLoad=*/false);
                                      readTree(trees[k], own);
                                      own.close();
                                  }
                              });
    } catch (const Error&) {
        throw;
    } catch (const openvdb::Exception& e) {
        throw Error(path,
                    std::string("cannot read the VDB file (truncated or corrupt?): ") + e.what());
    } catch (const std::exception& e) {
        throw Error(path,
                    std::string("cannot read the VDB file (truncated or corrupt?): ") + e.what());
    }
    if (!out.metadata) out.metadata.reset(new openvdb::MetaMap);
    return out;
}

openvdb::GridPtrVec readGrids(const std::string& path) { return readVdbFile(path).grids; }

VdbFileContents readVdbMetadata(const std::string& path)
{
    initialize();
    const detail::VdbFileLayout layout = detail::checkVdbStructure(path);
    VdbFileContents out;
    try {
        openvdb::io::File file(path);
        file.open(/*delayLoad=*/false);
        for (const auto& g : layout.grids)
            out.grids.push_back(
                file.readGridMetadata(openvdb::io::GridDescriptor::nameAsString(g.storedName)));
        out.metadata = file.getMetadata();
        file.close();
    } catch (const openvdb::Exception& e) {
        throw Error(path,
                    std::string("cannot read the VDB file's metadata (truncated or corrupt?): ")
                        + e.what());
    } catch (const std::exception& e) {
        throw Error(path,
                    std::string("cannot read the VDB file's metadata (truncated or corrupt?): ")
                        + e.what());
    }
    if (!out.metadata) out.metadata.reset(new openvdb::MetaMap);
    return out;
}

openvdb::FloatGrid::Ptr readFloatGridClipped(const std::string& path, const std::string& name,
                                             const openvdb::CoordBBox& box)
{
    initialize();
    const detail::VdbFileLayout layout = detail::checkVdbStructure(path);
    const detail::VdbGridLayout* found = nullptr;
    for (const auto& g : layout.grids)
        if (openvdb::io::GridDescriptor::nameAsString(g.storedName) == name) found = &g;
    if (!found) throw Error(path, "no grid named '" + name + "'");
    if (!found->treeChecked)
        throw Error(path, "grid '" + name + "' holds " + found->gridType
                              + " values: expected a float grid");
    openvdb::GridBase::Ptr base;
    try {
        openvdb::io::File file(path);
        file.open(/*delayLoad=*/false);
        // The world box of the index box's voxels (a superset for rotated transforms), then the
        // exact clip.
        const openvdb::GridBase::Ptr meta = file.readGridMetadata(name);
        openvdb::BBoxd world;
        // An empty box still reads the background and the transform: one voxel's box, cleared
        // below.
        const openvdb::CoordBBox readBox =
            box.empty() ? openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(0)) : box;
        const openvdb::Vec3d lo = readBox.min().asVec3d() - openvdb::Vec3d(0.5),
                             hi = readBox.max().asVec3d() + openvdb::Vec3d(0.5);
        for (int c = 0; c < 8; ++c)
            world.expand(meta->indexToWorld(openvdb::Vec3d(
                (c & 1) ? hi[0] : lo[0], (c & 2) ? hi[1] : lo[1], (c & 4) ? hi[2] : lo[2])));
        base = file.readGrid(name, world);
        file.close();
    } catch (const openvdb::Exception& e) {
        throw Error(path, std::string("cannot read grid '") + name
                              + "' (truncated or corrupt?): " + e.what());
    } catch (const std::exception& e) {
        throw Error(path, std::string("cannot read grid '") + name
                              + "' (truncated or corrupt?): " + e.what());
    }
    openvdb::FloatGrid::Ptr grid = openvdb::gridPtrCast<openvdb::FloatGrid>(base);
    if (!grid)
        throw Error(path, "grid '" + name + "' holds " + base->valueType()
                              + " values: expected a float grid");
    if (box.empty())
        grid->tree().clear();
    else
        grid->tree().clip(box);
    return grid;
}

openvdb::FloatGrid::Ptr selectFloatGrid(const openvdb::GridPtrVec& grids, const std::string& name,
                                        const std::string& path)
{
    if (grids.empty())
        throw Error(path, "the file holds no grids: expected at least one float grid");
    if (name.empty()) {
        for (const auto& g : grids)
            if (auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(g)) return f;
        throw Error(path,
                    "no float grid among " + describeGrids(grids) + ": expected a float grid");
    }
    for (const auto& g : grids) {
        if (g->getName() != name) continue;
        if (auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(g)) return f;
        throw Error(path, "grid '" + name + "' holds " + g->valueType()
                              + " values: expected a float grid");
    }
    throw Error(path, "no grid named '" + name + "'; the file holds " + describeGrids(grids));
}

} // namespace splinevdb
