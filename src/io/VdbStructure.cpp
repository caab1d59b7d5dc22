// A byte-level walk of a .vdb file that finds, before OpenVDB reads it, what OpenVDB 10 does
// not check: sizes past the end of a section, counts that make it loop or allocate for
// minutes, misaligned metadata, and voxel blocks whose declared size exceeds their node.
//
// The layout follows OpenVDB 10's readers (io/Archive, io/GridDescriptor, math/Transform,
// tree/RootNode, InternalNode, LeafNode, LeafNodeBool, LeafNodeMask, io/Compression). The file
// is memory-mapped; nothing is allocated from a size read from it.
#include "VdbStructure.h"
#include <splinevdb/util/Error.h>

#include <openvdb/openvdb.h>
#include <openvdb/io/Compression.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace splinevdb {
namespace detail {

namespace {

/// A read-only memory map of a whole file (empty for an empty file).
class MappedBytes
{
public:
    MappedBytes(const std::string& path, std::uint64_t size) : mSize(size)
    {
        if (size == 0) return;
        const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
        if (fd < 0) throw Error(path, std::string("cannot open for reading: ") + std::strerror(errno));
        void* p = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
        const int err = errno;
        ::close(fd);
        if (p == MAP_FAILED) throw Error(path, std::string("cannot map the file for reading: ") + std::strerror(err));
        mData = static_cast<const unsigned char*>(p);
    }
    ~MappedBytes()
    {
        if (mData) ::munmap(const_cast<unsigned char*>(mData), mSize);
    }
    MappedBytes(const MappedBytes&) = delete;
    MappedBytes& operator=(const MappedBytes&) = delete;
    const unsigned char* data() const { return mData; }

private:
    const unsigned char* mData = nullptr;
    std::uint64_t mSize;
};

/// The little-endian uint32 at @a p.
std::uint32_t le32(const unsigned char* p)
{
    return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}

/// The sizes in a blosc frame's 16-byte header (version, versionlz, flags, typesize, then
/// nbytes, blocksize and cbytes): blosc trusts them, so callers compare them with the block.
struct BloscSizes {
    std::uint32_t nbytes; ///< uncompressed bytes
    std::uint32_t cbytes; ///< compressed bytes, header included
};
BloscSizes bloscSizes(const unsigned char* header) { return {le32(header + 4), le32(header + 12)}; }

/// Reads little-endian integers, byte runs and length-prefixed strings from a mapped file,
/// bounded by the current section's end (at most the file size).
class Scanner
{
public:
    Scanner(const std::string& path, const unsigned char* data, std::uint64_t size)
        : mPath(path), mData(data), mSize(size), mEnd(size)
    {}
    template <typename T> T read(const std::string& what)
    {
        const unsigned char* b = bytes(sizeof(T), what);
        std::uint64_t v = 0;
        for (std::size_t n = 0; n < sizeof(T); ++n) v |= std::uint64_t(b[n]) << (8 * n);
        return static_cast<T>(v);
    }
    /// @a n bytes at the current position, which moves past them.
    const unsigned char* bytes(std::uint64_t n, const std::string& what)
    {
        need(n, what);
        const unsigned char* p = mData + mPos;
        mPos += n;
        return p;
    }
    void skip(std::uint64_t n, const std::string& what)
    {
        need(n, what);
        mPos += n;
    }
    /// Fails unless @a n more bytes lie within the section; the position stays.
    void require(std::uint64_t n, const std::string& what) const { need(n, what); }
    /// A length-prefixed string of at most @a maxLen bytes (longer ones are skipped and read as "").
    std::string readString(const std::string& what, std::uint32_t maxLen)
    {
        const std::uint32_t n = read<std::uint32_t>(what);
        const unsigned char* p = bytes(n, what);
        if (n > maxLen) return std::string();
        return std::string(reinterpret_cast<const char*>(p), n);
    }
    void seek(std::uint64_t pos, const std::string& what)
    {
        if (pos > mSize) truncated(what);
        mPos = pos;
    }
    [[noreturn]] void truncated(const std::string& what) const
    {
        if (mEnd < mSize)
            throw Error(mPath, "corrupt VDB file: " + what + " extends past its section's end (byte "
                                   + std::to_string(mEnd) + " of the " + std::to_string(mSize) + "-byte file)");
        throw Error(mPath, "truncated or corrupt VDB file: " + what + " extends past the end of the "
                               + std::to_string(mSize) + "-byte file");
    }
    [[noreturn]] void corrupt(const std::string& what) const
    {
        throw Error(mPath, "corrupt VDB file: " + what + " (at byte " + std::to_string(mPos) + ")");
    }
    /// Reads may not pass byte @a end (at most the file size) until the next limit().
    void limit(std::uint64_t end) { mEnd = std::min(end, mSize); }
    std::uint64_t pos() const { return mPos; }
    std::uint64_t size() const { return mSize; }
    const std::string& path() const { return mPath; }

private:
    void need(std::uint64_t n, const std::string& what) const
    {
        if (n > mEnd || mPos > mEnd - n) truncated(what);
    }
    const std::string& mPath;
    const unsigned char* mData;
    std::uint64_t mSize;
    std::uint64_t mPos = 0;
    std::uint64_t mEnd;
};

/// Set bits in @a n bytes of a node mask.
std::uint32_t popcount(const unsigned char* p, std::size_t n)
{
    std::uint32_t c = 0;
    for (std::size_t i = 0; i + 8 <= n; i += 8) {
        std::uint64_t w;
        std::memcpy(&w, p + i, 8);
        c += std::uint32_t(__builtin_popcountll(w));
    }
    return c;
}

/// Fails unless each of @a n bytes is 0 or 1: OpenVDB reads them into bools (any other byte is
/// undefined behaviour, found by fuzz_vdb under UBSan).
void checkBools(Scanner& in, const unsigned char* p, std::uint64_t n, const std::string& what)
{
    for (std::uint64_t i = 0; i < n; ++i)
        if (p[i] > 1) in.corrupt(what + " holds byte " + std::to_string(p[i]) + " where a bool (0 or 1) is stored");
}

/// How a tree type stores its values.
struct TreeLayout {
    enum Leaf { Values, Bool, Mask };
    std::size_t valueSize = 0; ///< bytes of one value (root background and tiles, node values)
    std::size_t halfSize = 0;  ///< bytes of one value saved as half float; 0 when the type has no half form
    Leaf leaf = Values;
};

/// The layout of the standard 5-4-3 trees; false for types not walked here (points, custom).
bool treeLayout(const std::string& gridType, TreeLayout& out)
{
    struct Row { const char* name; std::size_t value, half; TreeLayout::Leaf leaf; };
    static const Row table[] = {
        {"Tree_float_5_4_3", 4, 2, TreeLayout::Values}, {"Tree_double_5_4_3", 8, 2, TreeLayout::Values},
        {"Tree_int32_5_4_3", 4, 0, TreeLayout::Values}, {"Tree_int64_5_4_3", 8, 0, TreeLayout::Values},
        {"Tree_vec3s_5_4_3", 12, 6, TreeLayout::Values}, {"Tree_vec3d_5_4_3", 24, 6, TreeLayout::Values},
        {"Tree_vec3i_5_4_3", 12, 0, TreeLayout::Values}, {"Tree_bool_5_4_3", 1, 0, TreeLayout::Bool},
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

/// Bytes OpenVDB's typed metadata of @a type reads whatever size the file declares
/// (TypedMetadata::readValue ignores it); 0 for variable-size and unknown types, which read the
/// declared size.
std::uint32_t metadataValueSize(const std::string& type)
{
    static const std::pair<const char*, std::uint32_t> table[] = {
        {"bool", 1}, {"int32", 4}, {"int64", 8}, {"float", 4}, {"double", 8}, {"vec2i", 8}, {"vec2s", 8},
        {"vec2d", 16}, {"vec3i", 12}, {"vec3s", 12}, {"vec3d", 24}, {"vec4i", 16}, {"vec4s", 16}, {"vec4d", 32},
        {"mat4s", 64}, {"mat4d", 128}};
    for (const auto& [name, bytes] : table)
        if (type == name) return bytes;
    return 0;
}

/// Checks OpenVDB's "__delayedload" metadata (io::DelayedLoadMetadata, one mask byte and one
/// compressed size per leaf) within its declared @a size: its readValue sizes vectors by the
/// count it reads and hands blosc a header it does not check.
void checkDelayedLoad(Scanner& in, const unsigned char* p, std::uint32_t size, const std::string& what)
{
    std::uint64_t at = 0;
    auto word = [&]() {
        if (at + 4 > size) in.corrupt(what + " is shorter than its fields (" + std::to_string(size) + " bytes)");
        const std::uint32_t v = le32(p + at);
        at += 4;
        return v;
    };
    if (size == 0) return;
    const std::uint64_t count = word();
    // One entry per leaf, and a leaf takes at least its 64-byte mask in the file.
    if (count > in.size() / 64 + 1)
        in.corrupt(what + " declares " + std::to_string(count) + " leaves, more than the "
                   + std::to_string(in.size()) + "-byte file can hold");
    auto array = [&](std::uint32_t bytes, std::uint64_t elemSize, const char* name) {
        const std::uint64_t want = count * elemSize;
        if (bytes == 0) {
            if (at + want > size) in.corrupt(what + " " + name + " extends past the metadata's " + std::to_string(size) + " bytes");
            at += want;
            return;
        }
        if (at + bytes > size) in.corrupt(what + " " + name + " extends past the metadata's " + std::to_string(size) + " bytes");
        // compression::bloscCompress pads inputs under 128 bytes to 128, and OpenVDB sizes the
        // array by the header's count.
        const BloscSizes b = bytes >= 16 ? bloscSizes(p + at) : BloscSizes{0, 0};
        const bool sized = b.nbytes == want || (want < 128 && b.nbytes == 128);
        if (bytes < 16 || !sized || b.cbytes > bytes || b.cbytes < 16)
            in.corrupt(what + " " + name + " is not a blosc block of " + std::to_string(want) + " bytes");
        at += bytes;
    };
    array(word(), 1, "mask array");
    const std::uint32_t sizes = word();
    if (sizes != 0xffffffffu) array(sizes, 8, "size array");
}

/// One metadata item (name, type, declared value size + value) within the scanner's limit; a
/// fixed-size type must declare its own size, or OpenVDB reads the rest of the stream misaligned
/// (found by fuzz_vdb: a vec3i retyped vec2i led to 1.7 GB string allocations). Sets @a flag to
/// the value (0 or 1) of a bool item named @a flagName.
void checkMetadataItem(Scanner& in, const std::string& what, const char* flagName = nullptr, int* flag = nullptr)
{
    const std::string name = in.readString(what + " name", 4096);
    const std::string type = in.readString(what + " type", 256);
    const std::uint32_t size = in.read<std::uint32_t>(what + " value");
    const std::uint32_t want = metadataValueSize(type);
    if (want != 0 && size != want)
        throw Error(in.path(), "corrupt VDB file: " + what + " '" + name + "' of type " + type + " declares "
                                   + std::to_string(size) + " bytes, expected " + std::to_string(want));
    const unsigned char* value = in.bytes(size, what + " value");
    if (type == "bool") checkBools(in, value, size, what + " '" + name + "'");
    if (type == "__delayedload") checkDelayedLoad(in, value, size, what + " '" + name + "'");
    if (flagName && name == flagName) {
        // GridBase::saveFloatAsHalf() reads this item, and it decides how the tree's values are
        // stored; OpenVDB writes it as a bool. Another type would leave the walk guessing.
        if (type != "bool")
            throw Error(in.path(), "corrupt VDB file: " + what + " '" + name + "' has type " + type
                                       + ": expected bool");
        *flag = value[0] != 0;
    }
}

/// Skips a transform (type name and map) as math::Transform::read does for file versions >= 219.
void skipTransform(Scanner& in, std::uint32_t version, const std::string& what, bool nested = false)
{
    const std::string type = in.readString(what + " type", 64);
    if (type == "AffineMap" || type == "UnitaryMap") return in.skip(16 * 8, what); // Mat4d
    if (type == "ScaleMap" || type == "UniformScaleMap") return in.skip(5 * 24, what); // five Vec3d
    if (type == "ScaleTranslateMap" || type == "UniformScaleTranslateMap") return in.skip(6 * 24, what);
    if (type == "TranslationMap") return in.skip(24, what);
    if (type == "NonlinearFrustumMap" && !nested) {
        in.skip(version < openvdb::OPENVDB_FILE_VERSION_FLOAT_FRUSTUM_BBOX ? 24 : 48, what); // bbox
        in.skip(16, what); // taper and depth
        // The second map: OpenVDB writes an AffineMap; a nested frustum would recurse without bound.
        return skipTransform(in, version, what + " (second map)", true);
    }
    in.corrupt(what + " has type '" + type + "': expected one of OpenVDB's maps (AffineMap, ScaleMap, ...)"
               + (nested ? ", and a linear map inside a frustum" : ""));
}

/// A root child: its origin and the active-voxel counts of its leaves, in traversal order.
struct RootChild {
    std::array<std::int32_t, 3> key;
    std::vector<std::uint16_t> leafActive;
};

/// Walks one tree's topology and buffers as Tree::readTopology / readBuffers read them.
class TreeWalker
{
public:
    TreeWalker(Scanner& in, const TreeLayout& layout, std::uint32_t version, std::uint32_t compression, bool half,
               const std::string& what)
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
            mIn.corrupt(mWhat + " tree has buffer count " + std::to_string(bufferCount) + ": expected 1");
        skipValues(1, mWhat + " background");
        const std::uint32_t tiles = mIn.read<std::uint32_t>(mWhat + " root");
        const std::uint32_t children = mIn.read<std::uint32_t>(mWhat + " root");
        // A tile: origin + value + active flag; a child: origin + two node masks of 4096 bytes.
        // Checked up front: OpenVDB loops over the counts and inserts each before it notices the
        // stream ended.
        const std::uint64_t least = std::uint64_t(tiles) * (12 + mValueBytes + 1) + std::uint64_t(children) * (12 + 8192);
        mIn.require(least, mWhat + " root (" + std::to_string(tiles) + " tiles, " + std::to_string(children) + " children)");
        std::vector<std::array<std::int32_t, 3>> keys;
        keys.reserve(std::size_t(tiles) + children);
        for (std::uint32_t t = 0; t < tiles; ++t) {
            keys.push_back(rootKey("root tile"));
            skipValues(1, mWhat + " root tile value");
            checkBools(mIn, mIn.bytes(1, mWhat + " root tile"), 1, mWhat + " root tile's active flag");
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
            mIn.corrupt(mWhat + " root holds two nodes at origin (" + std::to_string((*dup)[0]) + ", "
                        + std::to_string((*dup)[1]) + ", " + std::to_string((*dup)[2]) + ")");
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
                mIn.corrupt(mWhat + " " + node + " origin (" + std::to_string(k[0]) + ", " + std::to_string(k[1]) + ", "
                            + std::to_string(k[2]) + ") is not a multiple of 4096");
        return k;
    }

    void internalTopology(int log2Dim)
    {
        const std::uint64_t numValues = std::uint64_t(1) << (3 * log2Dim);
        const std::uint64_t maskBytes = numValues / 8;
        const std::string what = mWhat + (log2Dim == 5 ? " upper internal node" : " lower internal node");
        const std::uint32_t childCount = popcount(mIn.bytes(maskBytes, what + " child mask"), maskBytes);
        const std::uint32_t valueOn = popcount(mIn.bytes(maskBytes, what + " value mask"), maskBytes);
        const bool oldVersion = mVersion < openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION;
        values(oldVersion ? numValues - childCount : numValues, valueOn, maskBytes, mDataBytes, what);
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
        if (mL.leaf == TreeLayout::Bool) return mIn.skip(64 + 12 + 64, what); // value mask, origin, values
        const std::uint32_t again = popcount(mIn.bytes(64, what + " mask"), 64);
        // OpenVDB reads the count of stored values from one of the two copies of the mask.
        if (again != active)
            mIn.corrupt(what + ": its value mask has " + std::to_string(again) + " active voxels where the topology has "
                        + std::to_string(active));
        int numBuffers = 1;
        if (mVersion < openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION) {
            mIn.skip(12, what + " origin");
            numBuffers = mIn.read<std::int8_t>(what);
        }
        values(512, active, 64, mDataBytes, what);
        // Auxiliary buffers of old files: all 512 values, zip-compressed or raw.
        const std::uint32_t aux = (mCompression & openvdb::io::COMPRESS_ZIP) ? openvdb::io::COMPRESS_ZIP : 0;
        for (int b = 1; b < numBuffers; ++b) block(aux, 512 * mDataBytes, what + " (auxiliary)");
    }

    /// io::readCompressedValues: a metadata byte, up to two inactive values, a selection mask, then
    /// the values (all of them, or only the active ones under mask compression).
    void values(std::uint64_t destCount, std::uint64_t activeCount, std::uint64_t maskBytes,
                std::size_t dataBytes, const std::string& what)
    {
        using namespace openvdb::io;
        int meta = NO_MASK_AND_ALL_VALS;
        if (mVersion >= openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION) meta = mIn.read<std::int8_t>(what);
        if (meta == NO_MASK_AND_ONE_INACTIVE_VAL || meta == MASK_AND_ONE_INACTIVE_VAL || meta == MASK_AND_TWO_INACTIVE_VALS)
            skipValues(meta == MASK_AND_TWO_INACTIVE_VALS ? 2 : 1, what + " inactive values");
        if (meta == MASK_AND_NO_INACTIVE_VALS || meta == MASK_AND_ONE_INACTIVE_VAL || meta == MASK_AND_TWO_INACTIVE_VALS)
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
            const std::uint64_t stored = n == INT64_MIN ? std::uint64_t(1) << 63 : std::uint64_t(-n);
            if (stored != bytes)
                mIn.corrupt(what + " declares " + std::to_string(stored) + " uncompressed bytes, expected "
                            + std::to_string(bytes));
            const unsigned char* p = mIn.bytes(stored, what + " values");
            if (mBools) checkBools(mIn, p, stored, what + " values");
            return;
        }
        const std::uint64_t size = std::uint64_t(n);
        if (blosc) {
            // cbytes may not exceed the block OpenVDB reads.
            if (size < 16) mIn.corrupt(what + " holds a " + std::to_string(size) + "-byte blosc block: expected at least its 16-byte header");
            const auto [nbytes, cbytes] = bloscSizes(mIn.bytes(size, what + " blosc block"));
            if (nbytes != bytes)
                mIn.corrupt(what + " holds a blosc block of " + std::to_string(nbytes) + " bytes, expected "
                            + std::to_string(bytes));
            if (cbytes > size || cbytes < 16)
                mIn.corrupt(what + " blosc header claims " + std::to_string(cbytes) + " compressed bytes in a "
                            + std::to_string(size) + "-byte block");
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

/// The grid's own data (compression, metadata, transform, tree) as io::Archive::readGrid reads
/// it, within [start, end) and with the topology before @a blockEnd.
void walkGrid(Scanner& in, std::uint32_t version, std::uint32_t fileCompression, VdbGridLayout& g, bool suffixHalf,
              const std::string& what, std::uint64_t blockEnd, std::uint64_t end)
{
    in.limit(blockEnd);
    std::uint32_t compression = fileCompression;
    if (version >= openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION) compression = in.read<std::uint32_t>(what + " compression");
    const std::int32_t gridMeta = in.read<std::int32_t>(what + " metadata");
    if (gridMeta < 0) in.truncated(what + " metadata count");
    int half = -1;
    for (std::int32_t m = 0; m < gridMeta; ++m)
        checkMetadataItem(in, what + " metadata", openvdb::GridBase::META_SAVE_HALF_FLOAT, &half);
    // OpenVDB writes the flag with the grid's metadata and as the type's "_HalfFloat" suffix, and
    // reads the metadata; a file where the two disagree has lost one of them.
    if ((half == 1) != suffixHalf)
        in.corrupt(what + (suffixHalf ? " is typed _HalfFloat but its metadata does not say half float"
                                      : " metadata says half float but its type is not _HalfFloat"));
    skipTransform(in, version, what + " transform");
    TreeLayout layout;
    if (!treeLayout(g.gridType, layout)) return;
    if (g.instance) { g.treeChecked = true; return; } // shares the (checked) tree of its parent
    TreeWalker walker(in, layout, version, compression, half == 1, what);
    walker.topology();
    in.limit(end);
    walker.buffers();
    g.treeChecked = true;
}

} // namespace

VdbFileLayout checkVdbStructure(const std::string& path)
{
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (ec || !fs::exists(st)) throw Error(path, "no such file: expected an existing .vdb file");
    if (fs::is_directory(st)) throw Error(path, "is a directory: expected a .vdb file");
    const std::uint64_t size = std::uint64_t(fs::file_size(path, ec));
    if (ec) throw Error(path, "cannot read its size: " + ec.message());
    const MappedBytes map(path, size);
    Scanner in(path, map.data(), size);
    if (size < 8 || in.read<std::int64_t>("the magic number") != openvdb::OPENVDB_MAGIC)
        throw Error(path, "not a VDB file (no OpenVDB header): expected a .vdb file written by OpenVDB");
    const std::uint32_t version = in.read<std::uint32_t>("the file version");
    // OpenVDB 10 reads file versions from 220 on (OpenVDB 2.x and later) without checking the
    // range: a garbage version sends it through legacy layouts with garbage sizes (found by
    // fuzz_vdb: 20 GB and 80 s for a 390-byte file).
    if (version < 220)
        throw Error(path, "VDB file format version " + std::to_string(version)
                              + " is not supported: expected 220 to " + std::to_string(openvdb::OPENVDB_FILE_VERSION)
                              + " (files written by OpenVDB 2.0 or later)");
    if (version > openvdb::OPENVDB_FILE_VERSION)
        throw Error(path, "VDB file format version " + std::to_string(version) + " is newer than this OpenVDB ("
                              + std::to_string(openvdb::OPENVDB_FILE_VERSION)
                              + ") reads: expected a file written by OpenVDB " + openvdb::getLibraryVersionString()
                              + " or older, or a corrupt header");
    in.read<std::uint32_t>("the library version");
    in.read<std::uint32_t>("the library version");
    VdbFileLayout out;
    out.hasGridOffsets = in.read<std::uint8_t>("the header") != 0;
    // Before per-grid compression (222), a header flag chose zip or nothing.
    std::uint32_t fileCompression = openvdb::io::COMPRESS_NONE;
    if (version < openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION)
        fileCompression = in.read<std::uint8_t>("the compression flag") ? openvdb::io::COMPRESS_ZIP : openvdb::io::COMPRESS_NONE;
    in.skip(36, "the file UUID");
    const std::int32_t metaCount = in.read<std::int32_t>("the file metadata");
    if (metaCount < 0) in.truncated("the file metadata count");
    for (std::int32_t m = 0; m < metaCount; ++m) checkMetadataItem(in, "file metadata");
    const std::int32_t gridCount = in.read<std::int32_t>("the grid count");
    if (gridCount < 0) in.truncated("the grid count");
    // Each grid takes at least its descriptor's three offsets.
    in.require(std::uint64_t(gridCount) * 24, "the " + std::to_string(gridCount) + " grid descriptors");
    out.grids.reserve(std::size_t(gridCount));
    for (std::int32_t n = 0; n < gridCount; ++n) {
        const std::string what = "grid " + std::to_string(n + 1) + " of " + std::to_string(gridCount);
        VdbGridLayout g;
        g.storedName = in.readString(what + " name", 1u << 20);
        g.gridType = in.readString(what + " type", 256);
        const std::string halfSuffix = "_HalfFloat";
        const bool suffixHalf = g.gridType.size() > halfSuffix.size()
            && g.gridType.compare(g.gridType.size() - halfSuffix.size(), halfSuffix.size(), halfSuffix) == 0;
        if (suffixHalf) g.gridType.resize(g.gridType.size() - halfSuffix.size());
        const std::uint32_t parentLen = in.read<std::uint32_t>(what); // instance parent name (version >= 216)
        in.skip(parentLen, what);
        g.instance = parentLen > 0;
        const std::int64_t gridPos = in.read<std::int64_t>(what);
        std::int64_t blockPos = in.read<std::int64_t>(what);
        const std::int64_t endPos = in.read<std::int64_t>(what);
        const std::string label = what + " ('" + openvdb::io::GridDescriptor::nameAsString(g.storedName) + "')";
        if (!out.hasGridOffsets) {
            // A stream archive: the grid follows its descriptor.
            walkGrid(in, version, fileCompression, g, suffixHalf, label, size, size);
            if (!g.treeChecked) {
                out.grids.push_back(g);
                return out; // the rest cannot be located without walking this tree
            }
            out.grids.push_back(g);
            continue;
        }
        if (g.instance && blockPos == 0) blockPos = endPos; // an instance: metadata and transform only
        if (gridPos < 0 || blockPos < gridPos || endPos < blockPos || std::uint64_t(endPos) > size)
            in.truncated(what + " (bytes " + std::to_string(gridPos) + " to " + std::to_string(endPos) + ")");
        in.seek(std::uint64_t(gridPos), what);
        walkGrid(in, version, fileCompression, g, suffixHalf, label, std::uint64_t(blockPos), std::uint64_t(endPos));
        in.limit(size);
        in.seek(std::uint64_t(endPos), what); // io::File reads the next descriptor there
        out.grids.push_back(g);
    }
    return out;
}

} // namespace detail
} // namespace splinevdb
