// Writing .vdb files atomically, with errors that name the file.
#include <splinevdb/write/GridFile.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/util/Progress.h>
#include <splinevdb/util/Error.h>
#include "../io/ParallelGridIo.h"

#include <openvdb/io/File.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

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

namespace {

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
            const int c = i < compression.size() ? compression[i]
                                                 : (compression.empty() ? -1 : compression.back());
            if (c == kCompressionAuto) {
                if (i >= grids.size()) return fileDefault;
                const auto* fg = dynamic_cast<const openvdb::FloatGrid*>(grids[i].get());
                return fg ? detail::measuredCompression(*fg) : fileDefault;
            }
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
            for (int n = 1; used.count(name); ++n)
                name = io::GridDescriptor::addSuffix(grid->getName(), n);
            used.insert(name);
            io::GridDescriptor gd(name, grid->type(), grid->saveFloatAsHalf());
            setCompression(flagsOf(i));
            io::setDataCompression(os, this->compression());
            if (const auto* fg = dynamic_cast<const openvdb::FloatGrid*>(grid.get()))
                writeGrid(gd, detail::parallelWriteView(*fg), os, /*seekable=*/true);
            else
                writeGrid(gd, grid, os, /*seekable=*/true);
        }
        io::StreamMetadata::Ptr none;
        io::setStreamMetadataPtr(os, none, false);
    }
};

} // namespace

void writeGridsAtomic(const std::string& path, const openvdb::GridCPtrVec& grids,
                      const openvdb::MetaMap& fileMeta, int compression,
                      openvdb::util::NullInterrupter* interrupter)
{
    writeGridsAtomic(path, grids, fileMeta, std::vector<int>{compression}, interrupter);
}

void writeGridsAtomic(const std::string& path, const openvdb::GridCPtrVec& grids,
                      const openvdb::MetaMap& fileMeta, const std::vector<int>& compression,
                      openvdb::util::NullInterrupter* interrupter)
{
    initialize();
    writeFileAtomic(
        path,
        [&](std::ostream& os) {
            for (const auto& g : grids)
                if (!g) throw Error("null grid in the list of grids to write");
            CheckedWriter(path).writeTo(os, grids, fileMeta, compression);
        },
        interrupter);
}

namespace {

/// Permissions for a new file at @a path: those of the file it replaces, else 0666 minus the umask.
mode_t outputMode(const std::string& path)
{
    struct stat st;
    if (::stat(path.c_str(), &st) == 0) return st.st_mode & 07777;
    const mode_t mask = ::umask(0);
    ::umask(mask);
    return 0666 & ~mask;
}

/// Creates an empty temporary file with permissions @a mode in @a dir, beside @a target's name,
/// and returns its path; throws Error naming @a path when it cannot.
std::string createTemporary(const std::string& path, const fs::path& dir, const fs::path& target,
                            mode_t mode)
{
    std::string tmp = (dir / ("." + target.filename().string() + ".tmp-XXXXXX")).string();
    std::vector<char> buf(tmp.begin(), tmp.end());
    buf.push_back('\0');
    const int fd = ::mkstemp(buf.data());
    if (fd < 0)
        throw Error(path, "cannot create a temporary file in " + dir.string() + ": "
                              + std::strerror(errno));
    tmp.assign(buf.data());
    ::fchmod(fd, mode);
    ::close(fd);
    return tmp;
}

/// Runs @a write on a buffered stream over file @a tmp and closes it; throws Error on a failure.
void writeThroughBuffer(const std::string& tmp, const std::function<void(std::ostream&)>& write)
{
    // OpenVDB writes a leaf in several small pieces: a 4 MiB buffer makes them a few large writes.
    std::vector<char> buffer(std::size_t(4) << 20);
    std::ofstream os;
    os.rdbuf()->pubsetbuf(buffer.data(), std::streamsize(buffer.size()));
    os.open(tmp, std::ios::out | std::ios::binary | std::ios::trunc);
    if (!os) throw Error(std::string("cannot open the temporary file: ") + std::strerror(errno));
    write(os);
    os.flush();
    if (!os)
        throw Error(std::string("write failed (disk full or file size limit?): ")
                    + std::strerror(errno));
    os.close();
    if (os.fail())
        throw Error(std::string("closing the temporary file failed: ") + std::strerror(errno));
}

/// Flushes file @a tmp to disk; throws Error when that fails or the file is empty.
void syncNonEmpty(const std::string& tmp)
{
    const int rfd = ::open(tmp.c_str(), O_RDONLY);
    if (rfd < 0)
        throw Error(std::string("cannot reopen the temporary file: ") + std::strerror(errno));
    const bool synced = ::fsync(rfd) == 0;
    const int syncErr = errno;
    struct stat ts;
    const bool sized = ::fstat(rfd, &ts) == 0 && ts.st_size > 0;
    ::close(rfd);
    if (!synced)
        throw Error(std::string("cannot flush the temporary file to disk: ")
                    + std::strerror(syncErr));
    if (!sized) throw Error("the temporary file is empty after writing");
}

} // namespace

void writeFileAtomic(const std::string& path, const std::function<void(std::ostream&)>& write,
                     openvdb::util::NullInterrupter* interrupter)
{
    if (path.empty()) throw Error("empty output path: expected a file name such as out.vdb");
    const fs::path target(path);
    std::error_code ec;
    if (fs::is_directory(target, ec))
        throw Error(path, "is a directory: expected a file name such as out.vdb");
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    if (!fs::is_directory(dir, ec))
        throw Error(path, "directory " + dir.string()
                              + " does not exist: expected an existing directory");
    const std::string tmp = createTemporary(path, dir, target, outputMode(path));
    try {
        writeThroughBuffer(tmp, write);
        syncNonEmpty(tmp);
        ConsoleProgress::pauseForTest("write");
        if (interrupter && interrupter->wasInterrupted())
            throw Error("interrupted: nothing written");
        if (std::rename(tmp.c_str(), path.c_str()) != 0)
            throw Error(std::string("cannot rename the temporary file into place: ")
                        + std::strerror(errno));
    } catch (const Error& e) {
        std::remove(tmp.c_str());
        throw Error(path, std::string("cannot write: ") + e.what());
    } catch (const std::exception& e) {
        std::remove(tmp.c_str());
        throw Error(path, std::string("cannot write: ") + e.what());
    }
}

} // namespace splinevdb
