// The walk of a .vdb grid's tree as OpenVDB 10's readers read it (tree/RootNode, InternalNode,
// LeafNode, LeafNodeBool, LeafNodeMask, io/Compression), on the bounded reader of VdbScanner.h.
#include "VdbTree.h"

#include <openvdb/version.h>
#include <openvdb/io/Compression.h>

#include <array>
#include <vector>

namespace splinevdb {
namespace detail {

bool treeLayout(const std::string& gridType, TreeLayout& out)
{
    struct Row {
        const char* name;
        std::size_t value, half;
        TreeLayout::Leaf leaf;
    };
    static const Row table[] = {{"Tree_float_5_4_3", 4, 2, TreeLayout::Values},
                                {"Tree_double_5_4_3", 8, 2, TreeLayout::Values},
                                {"Tree_int32_5_4_3", 4, 0, TreeLayout::Values},
                                {"Tree_int64_5_4_3", 8, 0, TreeLayout::Values},
                                {"Tree_vec3s_5_4_3", 12, 6, TreeLayout::Values},
                                {"Tree_vec3d_5_4_3", 24, 6, TreeLayout::Values},
                                {"Tree_vec3i_5_4_3", 12, 0, TreeLayout::Values},
                                {"Tree_bool_5_4_3", 1, 0, TreeLayout::Bool},
                                {"Tree_mask_5_4_3", 1, 0, TreeLayout::Mask}};
    for (const Row& r : table) {
        if (gridType == r.name) {
            out.valueSize = r.value;
            out.halfSize = r.half;
            out.leaf = r.leaf;
            return true;
        }
    }
    return false;
}

namespace {

/// A root child: its origin and the active-voxel counts of its leaves, in traversal order.
struct RootChild {
    std::array<std::int32_t, 3> key;
    std::vector<std::uint16_t> leafActive;
};

/// Walks one tree's topology and buffers as Tree::readTopology / readBuffers read them.
class TreeWalker
{
public:
    TreeWalker(Scanner& in, const TreeLayout& layout, std::uint32_t version,
               std::uint32_t compression, bool half, const std::string& what)
        : mIn(in), mL(layout), mVersion(version), mCompression(compression), mWhat(what)
    {
        mValueBytes = layout.valueSize;
        mBools = layout.leaf != TreeLayout::Values;
        mDataBytes = (half && layout.halfSize) ? layout.halfSize : layout.valueSize;
        mHalf = half && layout.halfSize;
    }

    void topology()
    {
        const std::int32_t bufferCount = mIn.read<std::int32_t>(mWhat + " tree");
        if (bufferCount != 1)
            mIn.corrupt(mWhat + " tree has buffer count " + std::to_string(bufferCount)
                        + ": expected 1");
        skipValues(1, mWhat + " background");
        const std::uint32_t tiles = mIn.read<std::uint32_t>(mWhat + " root");
        const std::uint32_t children = mIn.read<std::uint32_t>(mWhat + " root");
        // A tile: origin + value + active flag; a child: origin + two node masks of 4096 bytes.
        // Checked up front: OpenVDB loops over the counts and inserts each before it notices the
        // stream ended.
        const std::uint64_t least =
            std::uint64_t(tiles) * (12 + mValueBytes + 1) + std::uint64_t(children) * (12 + 8192);
        mIn.require(least, mWhat + " root (" + std::to_string(tiles) + " tiles, "
                               + std::to_string(children) + " children)");
        std::vector<std::array<std::int32_t, 3>> keys;
        keys.reserve(std::size_t(tiles) + children);
        for (std::uint32_t t = 0; t < tiles; ++t) {
            keys.push_back(rootKey("root tile"));
            skipValues(1, mWhat + " root tile value");
            checkBools(mIn, mIn.bytes(1, mWhat + " root tile"), 1,
                       mWhat + " root tile's active flag");
        }
        mChildren.reserve(children);
        for (std::uint32_t c = 0; c < children; ++c) {
            RootChild child;
            child.key = rootKey("root child");
            keys.push_back(child.key);
            mLeaves = &child.leafActive;
            internalTopology(5);
            mChildren.push_back(std::move(child));
        }
        // The root's table is a std::map keyed by origin: a repeated origin replaces (and leaks)
        // the earlier node, and buffers are then read for fewer nodes than the topology holds.
        std::sort(keys.begin(), keys.end());
        const auto dup = std::adjacent_find(keys.begin(), keys.end());
        if (dup != keys.end())
            mIn.corrupt(mWhat + " root holds two nodes at origin (" + std::to_string((*dup)[0])
                        + ", " + std::to_string((*dup)[1]) + ", " + std::to_string((*dup)[2])
                        + ")");
    }

    void buffers()
    {
        // RootNode::readBuffers visits its children in the table's (sorted) order.
        std::sort(mChildren.begin(), mChildren.end(),
                  [](const RootChild& a, const RootChild& b) { return a.key < b.key; });
        for (const RootChild& c : mChildren)
            for (const std::uint16_t active : c.leafActive) leafBuffers(active);
    }

private:
    std::array<std::int32_t, 3> rootKey(const char* node)
    {
        std::array<std::int32_t, 3> k;
        for (auto& v : k) v = mIn.read<std::int32_t>(mWhat + " " + node);
        for (const std::int32_t v : k)
            if ((v & 4095) != 0)
                mIn.corrupt(mWhat + " " + node + " origin (" + std::to_string(k[0]) + ", "
                            + std::to_string(k[1]) + ", " + std::to_string(k[2])
                            + ") is not a multiple of 4096");
        return k;
    }

    void internalTopology(int log2Dim)
    {
        const std::uint64_t numValues = std::uint64_t(1) << (3 * log2Dim);
        const std::uint64_t maskBytes = numValues / 8;
        const std::string what =
            mWhat + (log2Dim == 5 ? " upper internal node" : " lower internal node");
        const std::uint32_t childCount =
            popcount(mIn.bytes(maskBytes, what + " child mask"), maskBytes);
        const std::uint32_t valueOn =
            popcount(mIn.bytes(maskBytes, what + " value mask"), maskBytes);
        const bool oldVersion = mVersion < openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION;
        values(oldVersion ? numValues - childCount : numValues, valueOn, maskBytes, mDataBytes,
               what);
        for (std::uint32_t c = 0; c < childCount; ++c) {
            if (log2Dim == 5) {
                internalTopology(4);
            } else {
                const unsigned char* mask = mIn.bytes(64, mWhat + " leaf mask");
                mLeaves->push_back(std::uint16_t(popcount(mask, 64)));
            }
        }
    }

    void leafBuffers(std::uint16_t active)
    {
        const std::string what = mWhat + " leaf buffer";
        if (mL.leaf == TreeLayout::Mask) return mIn.skip(64 + 12, what); // the mask and the origin
        if (mL.leaf == TreeLayout::Bool)
            return mIn.skip(64 + 12 + 64, what); // value mask, origin, values
        const std::uint32_t again = popcount(mIn.bytes(64, what + " mask"), 64);
        // OpenVDB reads the count of stored values from one of the two copies of the mask.
        if (again != active)
            mIn.corrupt(what + ": its value mask has " + std::to_string(again)
                        + " active voxels where the topology has " + std::to_string(active));
        int numBuffers = 1;
        if (mVersion < openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION) {
            mIn.skip(12, what + " origin");
            numBuffers = mIn.read<std::int8_t>(what);
        }
        values(512, active, 64, mDataBytes, what);
        // Auxiliary buffers of old files: all 512 values, zip-compressed or raw.
        const std::uint32_t aux =
            (mCompression & openvdb::io::COMPRESS_ZIP) ? openvdb::io::COMPRESS_ZIP : 0;
        for (int b = 1; b < numBuffers; ++b) block(aux, 512 * mDataBytes, what + " (auxiliary)");
    }

    /// io::readCompressedValues: a metadata byte, up to two inactive values, a selection mask, then
    /// the values (all of them, or only the active ones under mask compression).
    void values(std::uint64_t destCount, std::uint64_t activeCount, std::uint64_t maskBytes,
                std::size_t dataBytes, const std::string& what)
    {
        using namespace openvdb::io;
        int meta = NO_MASK_AND_ALL_VALS;
        if (mVersion >= openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION)
            meta = mIn.read<std::int8_t>(what);
        if (meta == NO_MASK_AND_ONE_INACTIVE_VAL || meta == MASK_AND_ONE_INACTIVE_VAL
            || meta == MASK_AND_TWO_INACTIVE_VALS)
            skipValues(meta == MASK_AND_TWO_INACTIVE_VALS ? 2 : 1, what + " inactive values");
        if (meta == MASK_AND_NO_INACTIVE_VALS || meta == MASK_AND_ONE_INACTIVE_VAL
            || meta == MASK_AND_TWO_INACTIVE_VALS)
            mIn.skip(maskBytes, what + " selection mask");
        std::uint64_t count = destCount;
        if ((mCompression & COMPRESS_ACTIVE_MASK) && meta != NO_MASK_AND_ALL_VALS
            && mVersion >= openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION)
            count = activeCount;
        if (mHalf && count < 1) return; // HalfReader reads nothing for no values
        block(mCompression, count * dataBytes, what);
    }

    /// io::readData: a blosc or zip block (int64 size, negative for stored bytes) or raw bytes.
    void block(std::uint32_t compression, std::uint64_t bytes, const std::string& what)
    {
        using namespace openvdb::io;
        if (!(compression & (COMPRESS_BLOSC | COMPRESS_ZIP))) {
            const unsigned char* p = mIn.bytes(bytes, what + " values");
            if (mBools) checkBools(mIn, p, bytes, what + " values");
            return;
        }
        const bool blosc = compression & COMPRESS_BLOSC;
        const std::int64_t n = mIn.read<std::int64_t>(what + " block size");
        if (n <= 0) {
            // Stored uncompressed: OpenVDB 10 copies -n bytes into a buffer of the node's size.
            const std::uint64_t stored =
                n == INT64_MIN ? std::uint64_t(1) << 63 : std::uint64_t(-n);
            if (stored != bytes)
                mIn.corrupt(what + " declares " + std::to_string(stored)
                            + " uncompressed bytes, expected " + std::to_string(bytes));
            const unsigned char* p = mIn.bytes(stored, what + " values");
            if (mBools) checkBools(mIn, p, stored, what + " values");
            return;
        }
        const std::uint64_t size = std::uint64_t(n);
        if (blosc) {
            // cbytes may not exceed the block OpenVDB reads.
            if (size < 16)
                mIn.corrupt(what + " holds a " + std::to_string(size)
                            + "-byte blosc block: expected at least its 16-byte header");
            const auto [nbytes, cbytes] = bloscSizes(mIn.bytes(size, what + " blosc block"));
            if (nbytes != bytes)
                mIn.corrupt(what + " holds a blosc block of " + std::to_string(nbytes)
                            + " bytes, expected " + std::to_string(bytes));
            if (cbytes > size || cbytes < 16)
                mIn.corrupt(what + " blosc header claims " + std::to_string(cbytes)
                            + " compressed bytes in a " + std::to_string(size) + "-byte block");
            return;
        }
        mIn.skip(size, what + " zip block"); // zlib's uncompress is bounded by both sizes
    }

    /// @a n values of the tree's value type (bool trees: bytes 0 or 1).
    void skipValues(std::uint64_t n, const std::string& what)
    {
        const unsigned char* p = mIn.bytes(n * mValueBytes, what);
        if (mBools) checkBools(mIn, p, n * mValueBytes, what);
    }

    Scanner& mIn;
    TreeLayout mL;
    std::uint32_t mVersion, mCompression;
    std::string mWhat;
    std::size_t mValueBytes = 0, mDataBytes = 0;
    bool mHalf = false, mBools = false;
    std::vector<RootChild> mChildren;
    std::vector<std::uint16_t>* mLeaves = nullptr;
};

} // namespace

void checkTree(Scanner& in, const TreeLayout& layout, std::uint32_t version,
               std::uint32_t compression, bool half, const std::string& what, std::uint64_t end)
{
    TreeWalker walker(in, layout, version, compression, half, what);
    walker.topology();
    in.limit(end);
    walker.buffers();
}

} // namespace detail
} // namespace splinevdb
