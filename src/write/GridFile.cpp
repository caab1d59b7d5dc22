// Reading .vdb files with errors that name the file, and writing them atomically.
#include <splinevdb/write/GridFile.h>
#include <splinevdb/util/Progress.h>
#include <splinevdb/util/Error.h>
#include "../detail/VdbStructure.h"

#include <openvdb/io/File.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <cerrno>
#include <cstdio>
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <vector>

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

/// A FloatGrid sharing another grid's tree, metadata and transform whose writeBuffers gives
/// the bytes of Grid::writeBuffers, made on every thread: consecutive runs of leaves are
/// serialized into byte buffers of their own (each with the output stream's format state:
/// compression flags, stream metadata, background) and written in the tree's leaf order, which
/// is the order RootNode and InternalNode::writeBuffers visit. Compression and the writes
/// overlap in a pipeline whose memory is bounded by a few runs per thread.
class ParallelBuffersGrid final : public openvdb::FloatGrid
{
public:
    explicit ParallelBuffersGrid(const openvdb::FloatGrid& grid)
        : openvdb::FloatGrid(const_cast<openvdb::FloatGrid&>(grid), openvdb::ShallowCopy())
    {
    }

    void writeBuffers(std::ostream& os) const override
    {
        if (hasMultiPassIO()) return openvdb::FloatGrid::writeBuffers(os);
        const openvdb::tree::LeafManager<const openvdb::FloatTree> leaves(constTree());
        const std::size_t count = leaves.leafCount();
        constexpr std::size_t run = 256; // leaves per buffer: 512 KiB of raw floats
        const std::size_t runs = (count + run - 1) / run;
        const bool toHalf = saveFloatAsHalf();
        std::size_t next = 0;
        bool failed = false;
        tbb::parallel_pipeline(
            std::size_t(4) * std::size_t(tbb::this_task_arena::max_concurrency()),
            tbb::make_filter<void, std::size_t>(tbb::filter_mode::serial_in_order,
                                                [&](tbb::flow_control& fc) -> std::size_t {
                                                    if (next >= runs) {
                                                        fc.stop();
                                                        return 0;
                                                    }
                                                    return next++;
                                                }) &
                tbb::make_filter<std::size_t, std::string>(
                    tbb::filter_mode::parallel,
                    [&](std::size_t r) {
                        std::ostringstream bytes;
                        bytes.copyfmt(os);
                        bytes.exceptions(std::ios::goodbit);
                        const std::size_t end = std::min(count, (r + 1) * run);
                        for (std::size_t i = r * run; i < end; ++i) leaves.leaf(i).writeBuffers(bytes, toHalf);
                        return bytes.str();
                    }) &
                tbb::make_filter<std::string, void>(tbb::filter_mode::serial_in_order,
                                                    [&](const std::string& bytes) {
                                                        if (failed) return;
                                                        os.write(bytes.data(), std::streamsize(bytes.size()));
                                                        failed = !os;
                                                    }));
    }
};

/// io::File::write does not check its stream after writing (a full disk would leave a
/// truncated file behind); this writes the same seekable archive to a stream we check. It is
/// Archive::write with one difference: each grid may have its own compression (the format
/// stores the flags per grid; Archive::write gives every grid the archive's). Trees shared
/// between grids are written once per grid (no instancing).
class CheckedWriter : public openvdb::io::File
{
public:
    explicit CheckedWriter(const std::string& path) : openvdb::io::File(path) {}
    void writeTo(std::ostream& os, const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& meta,
                 const std::vector<int>& compression)
    {
        namespace io = openvdb::io;
        const std::uint32_t fileDefault = this->compression();
        auto flagsOf = [&](std::size_t i) {
            const int c = i < compression.size() ? compression[i] : (compression.empty() ? -1 : compression.back());
            return c >= 0 ? std::uint32_t(c) : fileDefault;
        };
        io::StreamMetadata::Ptr streamMeta(new io::StreamMetadata);
        io::setStreamMetadataPtr(os, streamMeta, /*transfer=*/false);
        setCompression(flagsOf(0));
        io::setDataCompression(os, this->compression());
        io::setWriteGridStatsMetadata(os, isGridStatsMetadataEnabled());
        writeHeader(os, /*seekable=*/true);
        meta.writeMeta(os);
        const std::int32_t count = std::int32_t(grids.size());
        os.write(reinterpret_cast<const char*>(&count), sizeof(count));
        // Grid names as Archive::write makes them unique: a name held twice gets a suffix.
        std::map<std::string, int> nameCount;
        for (const auto& g : grids) ++nameCount[g->getName()];
        std::set<std::string> used;
        for (std::size_t i = 0; i < grids.size(); ++i) {
            const openvdb::GridBase::ConstPtr& grid = grids[i];
            std::string name = grid->getName();
            if (name.empty() || nameCount[name] > 1) name = io::GridDescriptor::addSuffix(name, 0);
            for (int n = 1; used.count(name); ++n) name = io::GridDescriptor::addSuffix(grid->getName(), n);
            used.insert(name);
            io::GridDescriptor gd(name, grid->type(), grid->saveFloatAsHalf());
            setCompression(flagsOf(i));
            io::setDataCompression(os, this->compression());
            if (const auto* fg = dynamic_cast<const openvdb::FloatGrid*>(grid.get()))
                writeGrid(gd, std::make_shared<const ParallelBuffersGrid>(*fg), os, /*seekable=*/true);
            else
                writeGrid(gd, grid, os, /*seekable=*/true);
        }
        io::StreamMetadata::Ptr none;
        io::setStreamMetadataPtr(os, none, false);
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
        throw Error(path, "holds a grid of type " + uncheckedTypes
                              + " in a stream archive (no grid offsets): expected grids of the standard "
                                "float, double, integer, vector, bool or mask types, or a file written by io::File");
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
            out.grids[i] = from.readGrid(openvdb::io::GridDescriptor::nameAsString(layout.grids[i].storedName));
        };
        if (trees.size() == 1) readTree(trees[0], file);
        file.close();
        if (trees.size() > 1)
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, trees.size(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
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
                      int compression, openvdb::util::NullInterrupter* interrupter)
{
    writeGridsAtomic(path, grids, fileMeta, std::vector<int>{compression}, interrupter);
}

void writeGridsAtomic(const std::string& path, const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& fileMeta,
                      const std::vector<int>& compression, openvdb::util::NullInterrupter* interrupter)
{
    initialize();
    writeFileAtomic(path, [&](std::ostream& os) {
        for (const auto& g : grids)
            if (!g) throw Error("null grid in the list of grids to write");
        CheckedWriter(path).writeTo(os, grids, fileMeta, compression);
    }, interrupter);
}

void writeFileAtomic(const std::string& path, const std::function<void(std::ostream&)>& write,
                     openvdb::util::NullInterrupter* interrupter)
{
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
        {
            // OpenVDB writes a leaf in several small pieces: a 4 MiB buffer makes them a few large writes.
            std::vector<char> buffer(std::size_t(4) << 20);
            std::ofstream os;
            os.rdbuf()->pubsetbuf(buffer.data(), std::streamsize(buffer.size()));
            os.open(tmp, std::ios::out | std::ios::binary | std::ios::trunc);
            if (!os) throw Error(std::string("cannot open the temporary file: ") + std::strerror(errno));
            write(os);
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
        ConsoleProgress::pauseForTest("write");
        if (interrupter && interrupter->wasInterrupted()) throw Error("interrupted: nothing written");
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
