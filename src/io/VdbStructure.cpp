// A byte-level walk of a .vdb file that finds, before OpenVDB reads it, what OpenVDB 10 does
// not check: sizes past the end of a section, counts that make it loop or allocate for
// minutes, misaligned metadata, and voxel blocks whose declared size exceeds their node.
//
// The layout follows OpenVDB 10's readers: io/Archive, io/GridDescriptor and math/Transform
// here, the trees in VdbTree.cpp, both on the bounded reader of VdbScanner.h. The file is
// memory-mapped; nothing is allocated from a size read from it.
#include "VdbStructure.h"
#include "VdbScanner.h"
#include "VdbTree.h"
#include <splinevdb/util/Error.h>

#include <openvdb/openvdb.h>
#include <openvdb/io/Compression.h>

#include <algorithm>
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
        if (fd < 0)
            throw Error(path, std::string("cannot open for reading: ") + std::strerror(errno));
        void* p = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
        const int err = errno;
        ::close(fd);
        if (p == MAP_FAILED)
            throw Error(path,
                        std::string("cannot map the file for reading: ") + std::strerror(err));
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

/// Bytes OpenVDB's typed metadata of @a type reads whatever size the file declares
/// (TypedMetadata::readValue ignores it); 0 for variable-size and unknown types, which read the
/// declared size.
std::uint32_t metadataValueSize(const std::string& type)
{
    static const std::pair<const char*, std::uint32_t> table[] = {
        {"bool", 1},   {"int32", 4},  {"int64", 8},  {"float", 4},  {"double", 8}, {"vec2i", 8},
        {"vec2s", 8},  {"vec2d", 16}, {"vec3i", 12}, {"vec3s", 12}, {"vec3d", 24}, {"vec4i", 16},
        {"vec4s", 16}, {"vec4d", 32}, {"mat4s", 64}, {"mat4d", 128}};
    for (const auto& [name, bytes] : table)
        if (type == name) return bytes;
    return 0;
}

/// Checks OpenVDB's "__delayedload" metadata (io::DelayedLoadMetadata, one mask byte and one
/// compressed size per leaf) within its declared @a size: its readValue sizes vectors by the
/// count it reads and hands blosc a header it does not check.
void checkDelayedLoad(Scanner& in, const unsigned char* p, std::uint32_t size,
                      const std::string& what)
{
    std::uint64_t at = 0;
    auto word = [&]() {
        if (at + 4 > size)
            in.corrupt(what + " is shorter than its fields (" + std::to_string(size) + " bytes)");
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
            if (at + want > size)
                in.corrupt(what + " " + name + " extends past the metadata's "
                           + std::to_string(size) + " bytes");
            at += want;
            return;
        }
        if (at + bytes > size)
            in.corrupt(what + " " + name + " extends past the metadata's " + std::to_string(size)
                       + " bytes");
        // compression::bloscCompress pads inputs under 128 bytes to 128, and OpenVDB sizes the
        // array by the header's count.
        const BloscSizes b = bytes >= 16 ? bloscSizes(p + at) : BloscSizes{0, 0};
        const bool sized = b.nbytes == want || (want < 128 && b.nbytes == 128);
        if (bytes < 16 || !sized || b.cbytes > bytes || b.cbytes < 16)
            in.corrupt(what + " " + name + " is not a blosc block of " + std::to_string(want)
                       + " bytes");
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
void checkMetadataItem(Scanner& in, const std::string& what, const char* flagName = nullptr,
                       int* flag = nullptr)
{
    const std::string name = in.readString(what + " name", 4096);
    const std::string type = in.readString(what + " type", 256);
    const std::uint32_t size = in.read<std::uint32_t>(what + " value");
    const std::uint32_t want = metadataValueSize(type);
    if (want != 0 && size != want)
        throw Error(in.path(), "corrupt VDB file: " + what + " '" + name + "' of type " + type
                                   + " declares " + std::to_string(size) + " bytes, expected "
                                   + std::to_string(want));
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
    if (type == "AffineMap" || type == "UnitaryMap") return in.skip(16 * 8, what);     // Mat4d
    if (type == "ScaleMap" || type == "UniformScaleMap") return in.skip(5 * 24, what); // five Vec3d
    if (type == "ScaleTranslateMap" || type == "UniformScaleTranslateMap")
        return in.skip(6 * 24, what);
    if (type == "TranslationMap") return in.skip(24, what);
    if (type == "NonlinearFrustumMap" && !nested) {
        in.skip(version < openvdb::OPENVDB_FILE_VERSION_FLOAT_FRUSTUM_BBOX ? 24 : 48, what); // bbox
        in.skip(16, what); // taper and depth
        // The second map: OpenVDB writes an AffineMap; a nested frustum would recurse without
        // bound.
        return skipTransform(in, version, what + " (second map)", true);
    }
    in.corrupt(what + " has type '" + type
               + "': expected one of OpenVDB's maps (AffineMap, ScaleMap, ...)"
               + (nested ? ", and a linear map inside a frustum" : ""));
}

/// The grid's own data (compression, metadata, transform, tree) as io::Archive::readGrid reads
/// it, within [start, end) and with the topology before @a blockEnd.
void walkGrid(Scanner& in, std::uint32_t version, std::uint32_t fileCompression, VdbGridLayout& g,
              bool suffixHalf, const std::string& what, std::uint64_t blockEnd, std::uint64_t end)
{
    in.limit(blockEnd);
    std::uint32_t compression = fileCompression;
    if (version >= openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION)
        compression = in.read<std::uint32_t>(what + " compression");
    const std::int32_t gridMeta = in.read<std::int32_t>(what + " metadata");
    if (gridMeta < 0) in.truncated(what + " metadata count");
    int half = -1;
    for (std::int32_t m = 0; m < gridMeta; ++m)
        checkMetadataItem(in, what + " metadata", openvdb::GridBase::META_SAVE_HALF_FLOAT, &half);
    // OpenVDB writes the flag with the grid's metadata and as the type's "_HalfFloat" suffix, and
    // reads the metadata; a file where the two disagree has lost one of them.
    if ((half == 1) != suffixHalf)
        in.corrupt(what
                   + (suffixHalf ? " is typed _HalfFloat but its metadata does not say half float"
                                 : " metadata says half float but its type is not _HalfFloat"));
    skipTransform(in, version, what + " transform");
    TreeLayout layout;
    if (!treeLayout(g.gridType, layout)) return;
    if (g.instance) {
        g.treeChecked = true;
        return;
    } // shares the (checked) tree of its parent
    checkTree(in, layout, version, compression, half == 1, what, end);
    g.treeChecked = true;
}

/// What the file header says, as io::Archive::readHeader reads it.
struct FileHeader {
    std::uint32_t version = 0;
    /// before per-grid compression (222): zip or none
    std::uint32_t compression = openvdb::io::COMPRESS_NONE;
    bool hasGridOffsets = false;
};

/// Checks the header from the magic number to the file metadata, leaving @a in at the grid count.
FileHeader checkHeader(Scanner& in, const std::string& path, std::uint64_t size)
{
    if (size < 8 || in.read<std::int64_t>("the magic number") != openvdb::OPENVDB_MAGIC)
        throw Error(path,
                    "not a VDB file (no OpenVDB header): expected a .vdb file written by OpenVDB");
    FileHeader h;
    h.version = in.read<std::uint32_t>("the file version");
    const std::uint32_t version = h.version;
    // OpenVDB 10 reads file versions from 220 on (OpenVDB 2.x and later) without checking the
    // range: a garbage version sends it through legacy layouts with garbage sizes (found by
    // fuzz_vdb: 20 GB and 80 s for a 390-byte file).
    if (version < 220)
        throw Error(path, "VDB file format version " + std::to_string(version)
                              + " is not supported: expected 220 to "
                              + std::to_string(openvdb::OPENVDB_FILE_VERSION)
                              + " (files written by OpenVDB 2.0 or later)");
    if (version > openvdb::OPENVDB_FILE_VERSION)
        throw Error(path, "VDB file format version " + std::to_string(version)
                              + " is newer than this OpenVDB ("
                              + std::to_string(openvdb::OPENVDB_FILE_VERSION)
                              + ") reads: expected a file written by OpenVDB "
                              + openvdb::getLibraryVersionString()
                              + " or older, or a corrupt header");
    in.read<std::uint32_t>("the library version");
    in.read<std::uint32_t>("the library version");
    h.hasGridOffsets = in.read<std::uint8_t>("the header") != 0;
    // Before per-grid compression (222), a header flag chose zip or nothing.
    if (version < openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION)
        h.compression = in.read<std::uint8_t>("the compression flag") ? openvdb::io::COMPRESS_ZIP
                                                                      : openvdb::io::COMPRESS_NONE;
    in.skip(36, "the file UUID");
    const std::int32_t metaCount = in.read<std::int32_t>("the file metadata");
    if (metaCount < 0) in.truncated("the file metadata count");
    for (std::int32_t m = 0; m < metaCount; ++m) checkMetadataItem(in, "file metadata");
    return h;
}

/// A grid descriptor as io::GridDescriptor::read reads it (file version >= 216).
struct Descriptor {
    VdbGridLayout grid;      ///< name, type without the "_HalfFloat" suffix, instance flag
    bool suffixHalf = false; ///< the stored type ended in "_HalfFloat"
    /// the grid's, its buffers' and its end's byte offsets
    std::int64_t gridPos = 0, blockPos = 0, endPos = 0;
};

Descriptor readDescriptor(Scanner& in, const std::string& what)
{
    Descriptor d;
    VdbGridLayout& g = d.grid;
    g.storedName = in.readString(what + " name", 1u << 20);
    g.gridType = in.readString(what + " type", 256);
    const std::string halfSuffix = "_HalfFloat";
    d.suffixHalf =
        g.gridType.size() > halfSuffix.size()
        && g.gridType.compare(g.gridType.size() - halfSuffix.size(), halfSuffix.size(), halfSuffix)
               == 0;
    if (d.suffixHalf) g.gridType.resize(g.gridType.size() - halfSuffix.size());
    // instance parent name (version >= 216)
    const std::uint32_t parentLen = in.read<std::uint32_t>(what);
    in.skip(parentLen, what);
    g.instance = parentLen > 0;
    d.gridPos = in.read<std::int64_t>(what);
    d.blockPos = in.read<std::int64_t>(what);
    d.endPos = in.read<std::int64_t>(what);
    return d;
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
    const FileHeader header = checkHeader(in, path, size);
    VdbFileLayout out;
    out.hasGridOffsets = header.hasGridOffsets;
    const std::int32_t gridCount = in.read<std::int32_t>("the grid count");
    if (gridCount < 0) in.truncated("the grid count");
    // Each grid takes at least its descriptor's three offsets.
    in.require(std::uint64_t(gridCount) * 24,
               "the " + std::to_string(gridCount) + " grid descriptors");
    out.grids.reserve(std::size_t(gridCount));
    for (std::int32_t n = 0; n < gridCount; ++n) {
        const std::string what =
            "grid " + std::to_string(n + 1) + " of " + std::to_string(gridCount);
        Descriptor d = readDescriptor(in, what);
        VdbGridLayout& g = d.grid;
        const std::string label =
            what + " ('" + openvdb::io::GridDescriptor::nameAsString(g.storedName) + "')";
        if (!out.hasGridOffsets) {
            // A stream archive: the grid follows its descriptor.
            walkGrid(in, header.version, header.compression, g, d.suffixHalf, label, size, size);
            out.grids.push_back(g);
            if (!g.treeChecked) return out; // the rest cannot be located without walking this tree
            continue;
        }
        if (g.instance && d.blockPos == 0)
            d.blockPos = d.endPos; // an instance: metadata and transform only
        if (d.gridPos < 0 || d.blockPos < d.gridPos || d.endPos < d.blockPos
            || std::uint64_t(d.endPos) > size)
            in.truncated(what + " (bytes " + std::to_string(d.gridPos) + " to "
                         + std::to_string(d.endPos) + ")");
        in.seek(std::uint64_t(d.gridPos), what);
        walkGrid(in, header.version, header.compression, g, d.suffixHalf, label,
                 std::uint64_t(d.blockPos), std::uint64_t(d.endPos));
        in.limit(size);
        in.seek(std::uint64_t(d.endPos), what); // io::File reads the next descriptor there
        out.grids.push_back(g);
    }
    return out;
}

} // namespace detail
} // namespace splinevdb
