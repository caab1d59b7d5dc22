// Reading .vdb files with errors that name the file, and writing them atomically.
#include <splinevdb/write/GridFile.h>
#include <splinevdb/util/Error.h>

#include <openvdb/io/File.h>

#include <cerrno>
#include <cstdio>
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace splinevdb {

void initialize()
{
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
}

namespace {

/// Reads little-endian integers and length-prefixed strings from a file, bounded by its size.
class HeaderScanner
{
public:
    HeaderScanner(const std::string& path, std::uint64_t size) : mPath(path), mSize(size), mIn(path, std::ios::binary)
    {
        if (!mIn) throw Error(path, std::string("cannot open for reading: ") + std::strerror(errno));
    }
    template <typename T> T read(const char* what)
    {
        unsigned char b[sizeof(T)];
        need(sizeof(T), what);
        mIn.read(reinterpret_cast<char*>(b), sizeof(T));
        if (!mIn) truncated(what);
        mPos += sizeof(T);
        std::uint64_t v = 0;
        for (std::size_t n = 0; n < sizeof(T); ++n) v |= std::uint64_t(b[n]) << (8 * n);
        return static_cast<T>(v);
    }
    void skip(std::uint64_t n, const char* what)
    {
        need(n, what);
        mIn.seekg(std::streamoff(mPos + n));
        mPos += n;
    }
    void skipString(const char* what) { skip(read<std::uint32_t>(what), what); }
    /// A length-prefixed string of at most @a maxLen bytes (longer ones are skipped and read as "").
    std::string readString(const char* what, std::uint32_t maxLen)
    {
        const std::uint32_t n = read<std::uint32_t>(what);
        if (n > maxLen) { skip(n, what); return std::string(); }
        need(n, what);
        std::string str(n, '\0');
        mIn.read(&str[0], std::streamsize(n));
        if (!mIn) truncated(what);
        mPos += n;
        return str;
    }
    void seek(std::uint64_t pos, const char* what)
    {
        if (pos > mSize) truncated(what);
        mIn.seekg(std::streamoff(pos));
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
    /// Reads may not pass byte @a end (at most the file size) until the next limit().
    void limit(std::uint64_t end) { mEnd = std::min(end, mSize); }
    std::uint64_t pos() const { return mPos; }
    const std::string& path() const { return mPath; }

private:
    void need(std::uint64_t n, const char* what) const
    {
        if (n > mEnd || mPos > mEnd - n) truncated(what);
    }
    const std::string& mPath;
    std::uint64_t mSize;
    std::ifstream mIn;
    std::uint64_t mPos = 0;
    std::uint64_t mEnd = mSize;
};

/// Bytes of one value of the standard tree types (as the root node stores its background and
/// tiles); 0 for types not checked here.
std::size_t treeValueSize(const std::string& gridType)
{
    static const std::pair<const char*, std::size_t> table[] = {
        {"Tree_float_5_4_3", 4}, {"Tree_double_5_4_3", 8}, {"Tree_int32_5_4_3", 4}, {"Tree_int64_5_4_3", 8},
        {"Tree_bool_5_4_3", 1}, {"Tree_vec3s_5_4_3", 12}, {"Tree_vec3d_5_4_3", 24}, {"Tree_vec3i_5_4_3", 12},
        {"Tree_ptdataidx32_5_4_3", 4}, {"Tree_ptdataidx64_5_4_3", 8}};
    for (const auto& [name, bytes] : table)
        if (gridType == name) return bytes;
    return 0;
}

/// Bytes a map of @a type stores after its name (file versions >= 219); -1 for maps not sized here.
std::int64_t mapSize(const std::string& type)
{
    if (type == "AffineMap" || type == "UnitaryMap") return 16 * 8;            // Mat4d
    if (type == "ScaleMap" || type == "UniformScaleMap") return 5 * 24;        // five Vec3d
    if (type == "ScaleTranslateMap" || type == "UniformScaleTranslateMap") return 6 * 24;
    if (type == "TranslationMap") return 24;
    return -1; // NonlinearFrustumMap (nests a second map) and unknown maps: left to OpenVDB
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

/// One metadata item (name, type, declared value size + value) within the scanner's limit; a
/// fixed-size type must declare its own size, or OpenVDB reads the rest of the stream misaligned
/// (found by fuzz_vdb: a vec3i retyped vec2i led to 1.7 GB string allocations).
void checkMetadataItem(HeaderScanner& in, const std::string& what)
{
    const std::string name = in.readString((what + " name").c_str(), 4096);
    const std::string type = in.readString((what + " type").c_str(), 256);
    const std::uint32_t size = in.read<std::uint32_t>((what + " value").c_str());
    const std::uint32_t want = metadataValueSize(type);
    if (want != 0 && size != want)
        throw Error(in.path(), "corrupt VDB file: " + what + " '" + name + "' of type " + type + " declares "
                                   + std::to_string(size) + " bytes, expected " + std::to_string(want));
    in.skip(size, (what + " value").c_str());
}

/// Checks that @a path is a regular file with the OpenVDB magic number and, for the
/// seekable format OpenVDB writes (file version >= 222), that the header, the file
/// metadata and every grid's byte range lie within the file. OpenVDB itself does not
/// check this: a truncated file can read as fewer grids, or spend minutes on garbage sizes.
void checkVdbStructure(const std::string& path)
{
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (ec || !fs::exists(st)) throw Error(path, "no such file: expected an existing .vdb file");
    if (fs::is_directory(st)) throw Error(path, "is a directory: expected a .vdb file");
    const std::uint64_t size = std::uint64_t(fs::file_size(path, ec));
    if (ec) throw Error(path, "cannot read its size: " + ec.message());
    HeaderScanner in(path, size);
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
    const bool hasOffsets = in.read<std::uint8_t>("the header") != 0;
    if (version < 222) in.read<std::uint8_t>("the compression flag"); // versions 220 and 221
    in.skip(36, "the file UUID");
    const std::int32_t metaCount = in.read<std::int32_t>("the file metadata");
    if (metaCount < 0) in.truncated("the file metadata count");
    for (std::int32_t m = 0; m < metaCount; ++m) {
        checkMetadataItem(in, "file metadata");
    }
    const std::int32_t gridCount = in.read<std::int32_t>("the grid count");
    if (gridCount < 0) in.truncated("the grid count");
    if (!hasOffsets) return;
    for (std::int32_t g = 0; g < gridCount; ++g) {
        const std::string what = "grid " + std::to_string(g + 1) + " of " + std::to_string(gridCount);
        in.skipString(what.c_str());
        std::string gridType = in.readString(what.c_str(), 256);
        const std::string halfSuffix = "_HalfFloat";
        if (gridType.size() > halfSuffix.size() && gridType.compare(gridType.size() - halfSuffix.size(), halfSuffix.size(), halfSuffix) == 0)
            gridType.resize(gridType.size() - halfSuffix.size());
        const std::uint32_t parentLen = in.read<std::uint32_t>(what.c_str()); // instance parent name (version >= 216)
        in.skip(parentLen, what.c_str());
        const std::int64_t gridPos = in.read<std::int64_t>(what.c_str());
        std::int64_t blockPos = in.read<std::int64_t>(what.c_str());
        const std::int64_t endPos = in.read<std::int64_t>(what.c_str());
        if (parentLen > 0 && blockPos == 0) blockPos = endPos; // an instance: metadata and transform only
        if (gridPos < 0 || blockPos < gridPos || endPos < blockPos || std::uint64_t(endPos) > size)
            in.truncated(what + " (bytes " + std::to_string(gridPos) + " to " + std::to_string(endPos) + ")");
        const std::uint64_t next = in.pos();
        // The grid's own metadata (read by OpenVDB before anything else of the grid) within its range.
        in.seek(std::uint64_t(gridPos), what.c_str());
        in.limit(std::uint64_t(blockPos));
        if (version >= 222) in.read<std::uint32_t>((what + " compression").c_str());
        const std::int32_t gridMeta = in.read<std::int32_t>((what + " metadata").c_str());
        if (gridMeta < 0) in.truncated(what + " metadata count");
        for (std::int32_t m = 0; m < gridMeta; ++m) {
            checkMetadataItem(in, what + " metadata");
        }
        const std::string mapType = in.readString((what + " transform type").c_str(), 64);
        // The root of the tree: the counts of its tiles and children must fit the grid's section
        // (OpenVDB loops over them and inserts each before it notices the stream ended).
        const std::size_t valueSize = treeValueSize(gridType);
        const std::int64_t mapBytes = mapSize(mapType);
        if (valueSize > 0 && mapBytes >= 0 && parentLen == 0) { // an instance stores no tree
            in.skip(std::uint64_t(mapBytes), (what + " transform").c_str());
            in.read<std::int32_t>((what + " tree").c_str()); // buffer count
            in.skip(valueSize, (what + " background").c_str());
            const std::uint64_t tiles = in.read<std::uint32_t>((what + " root").c_str());
            const std::uint64_t children = in.read<std::uint32_t>((what + " root").c_str());
            // A tile: origin + value + active flag; a child: origin + two node masks of 4096 bytes.
            in.skip(tiles * (12 + valueSize + 1) + children * (12 + 8192),
                    (what + " root (" + std::to_string(tiles) + " tiles, " + std::to_string(children) + " children)").c_str());
        }
        in.limit(size);
        in.seek(next, what.c_str());
        in.seek(std::uint64_t(endPos), what.c_str());
    }
}

/// io::File::write does not check its stream after writing (a full disk would leave a
/// truncated file behind); this writes the same seekable archive to a stream we check.
class CheckedWriter : public openvdb::io::File
{
public:
    explicit CheckedWriter(const std::string& path) : openvdb::io::File(path) {}
    using openvdb::io::File::setCompression;
    void writeTo(std::ostream& os, const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& meta, int compression)
    {
        if (compression >= 0) setCompression(std::uint32_t(compression));
        openvdb::io::Archive::write(os, grids, /*seekable=*/true, meta);
    }
};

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
    checkVdbStructure(path);
    VdbFileContents out;
    try {
        openvdb::io::File file(path);
        file.open(/*delayLoad=*/false);
        openvdb::GridPtrVecPtr grids = file.getGrids();
        out.metadata = file.getMetadata();
        file.close();
        if (grids) out.grids = *grids;
    } catch (const openvdb::Exception& e) {
        throw Error(path, std::string("cannot read the VDB file (truncated or corrupt?): ") + e.what());
    } catch (const std::exception& e) {
        throw Error(path, std::string("cannot read the VDB file (truncated or corrupt?): ") + e.what());
    }
    if (!out.metadata) out.metadata.reset(new openvdb::MetaMap);
    return out;
}

openvdb::GridPtrVec readGrids(const std::string& path) { return readVdbFile(path).grids; }

openvdb::FloatGrid::Ptr selectFloatGrid(const openvdb::GridPtrVec& grids, const std::string& name,
                                        const std::string& path)
{
    if (grids.empty()) throw Error(path, "the file holds no grids: expected at least one float grid");
    if (name.empty()) {
        for (const auto& g : grids)
            if (auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(g)) return f;
        throw Error(path, "no float grid among " + describeGrids(grids) + ": expected a float grid");
    }
    for (const auto& g : grids) {
        if (g->getName() != name) continue;
        if (auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(g)) return f;
        throw Error(path, "grid '" + name + "' holds " + g->valueType() + " values: expected a float grid");
    }
    throw Error(path, "no grid named '" + name + "'; the file holds " + describeGrids(grids));
}

void writeGridsAtomic(const std::string& path, const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& fileMeta,
                      int compression)
{
    initialize();
    if (path.empty()) throw Error("empty output path: expected a file name such as out.vdb");
    const fs::path target(path);
    std::error_code ec;
    if (fs::is_directory(target, ec)) throw Error(path, "is a directory: expected a file name such as out.vdb");
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    if (!fs::is_directory(dir, ec))
        throw Error(path, "directory " + dir.string() + " does not exist: expected an existing directory");

    // Permissions of the result: those of the file it replaces, else 0666 minus the umask.
    mode_t mode = 0;
    struct stat st;
    if (::stat(path.c_str(), &st) == 0) {
        mode = st.st_mode & 07777;
    } else {
        const mode_t mask = ::umask(0);
        ::umask(mask);
        mode = 0666 & ~mask;
    }

    std::string tmp = (dir / ("." + target.filename().string() + ".tmp-XXXXXX")).string();
    std::vector<char> buf(tmp.begin(), tmp.end());
    buf.push_back('\0');
    const int fd = ::mkstemp(buf.data());
    if (fd < 0)
        throw Error(path, "cannot create a temporary file in " + dir.string() + ": " + std::strerror(errno));
    tmp.assign(buf.data());
    ::fchmod(fd, mode);
    ::close(fd);

    try {
        for (const auto& g : grids)
            if (!g) throw Error("null grid in the list of grids to write");
        {
            std::ofstream os(tmp, std::ios::out | std::ios::binary | std::ios::trunc);
            if (!os) throw Error(std::string("cannot open the temporary file: ") + std::strerror(errno));
            CheckedWriter(tmp).writeTo(os, grids, fileMeta, compression);
            os.flush();
            if (!os) throw Error(std::string("write failed (disk full or file size limit?): ") + std::strerror(errno));
            os.close();
            if (os.fail()) throw Error(std::string("closing the temporary file failed: ") + std::strerror(errno));
        }
        const int rfd = ::open(tmp.c_str(), O_RDONLY);
        if (rfd < 0) throw Error(std::string("cannot reopen the temporary file: ") + std::strerror(errno));
        const bool synced = ::fsync(rfd) == 0;
        const int syncErr = errno;
        struct stat ts;
        const bool sized = ::fstat(rfd, &ts) == 0 && ts.st_size > 0;
        ::close(rfd);
        if (!synced) throw Error(std::string("cannot flush the temporary file to disk: ") + std::strerror(syncErr));
        if (!sized) throw Error("the temporary file is empty after writing");
        if (std::rename(tmp.c_str(), path.c_str()) != 0)
            throw Error(std::string("cannot rename the temporary file into place: ") + std::strerror(errno));
    } catch (const Error& e) {
        std::remove(tmp.c_str());
        throw Error(path, std::string("cannot write: ") + e.what());
    } catch (const std::exception& e) {
        std::remove(tmp.c_str());
        throw Error(path, std::string("cannot write: ") + e.what());
    }
}

} // namespace splinevdb
