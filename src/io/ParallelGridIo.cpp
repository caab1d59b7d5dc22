// Float grids whose leaf buffers are read and written on every thread.
//
// Contract: the bytes written and the trees read are those of OpenVDB's serial
// Grid::writeBuffers / Grid::readBuffers. Both visit the leaves in the order RootNode and
// InternalNode::write/readBuffers do, which is the order of a LeafManager over the tree.
// Writing: runs of leaves are serialized into buffers of their own (each stream carrying the
// output stream's format state) in a TBB pipeline and written in order. Reading: the leaf
// buffers are framed from the bytes (value mask, metadata byte, inactive values, selection
// mask, values as a blosc/zip block or raw, as io::readCompressedValues reads them), a chunk of
// the file at a time, and the framed leaves are decoded in parallel by OpenVDB's own
// LeafNode::readBuffers from memory; each leaf must end where its frame does. Streams that are
// not seekable, memory-mapped (delayed loading) or older than the node-mask-compression format
// take OpenVDB's serial path.
#include "ParallelGridIo.h"

#include <splinevdb/util/Error.h>

#include <openvdb/io/Compression.h>
#include <openvdb/io/io.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <istream>
#include <memory>
#include <sstream>
#include <streambuf>
#include <string>
#include <vector>

namespace splinevdb {
namespace detail {
namespace {

using LeafT = openvdb::FloatTree::LeafNodeType;

std::size_t gChunkBytes = kParallelReadChunkBytes; // file bytes framed and decoded at a time

/// A read-only, seekable stream buffer over bytes in memory.
class MemoryBuffer : public std::streambuf
{
public:
    MemoryBuffer(const char* begin, const char* end)
    {
        char* b = const_cast<char*>(begin);
        setg(b, b, const_cast<char*>(end));
    }

protected:
    pos_type seekoff(off_type off, std::ios_base::seekdir dir, std::ios_base::openmode) override
    {
        char* base = dir == std::ios_base::beg   ? eback()
                     : dir == std::ios_base::cur ? gptr()
                                                 : egptr();
        const off_type at = (base - eback()) + off;
        if (at < 0 || at > egptr() - eback()) return pos_type(off_type(-1));
        setg(eback(), eback() + at, egptr());
        return pos_type(at);
    }
    pos_type seekpos(pos_type pos, std::ios_base::openmode which) override
    {
        return seekoff(off_type(pos), std::ios_base::beg, which);
    }
};

/// Bytes of one leaf's buffer record starting at @a p (of which @a avail are at hand), as
/// LeafNode::readBuffers consumes them from a seekable stream of the current format; 0 when
/// the record does not end within @a avail bytes.
std::size_t leafRecordBytes(const char* p, std::size_t avail, const LeafT& leaf,
                            std::uint32_t compression, bool half)
{
    namespace io = openvdb::io;
    std::size_t at = 64; // the value mask (the topology's copy is the one used)
    if (avail < at + 1) return 0;
    const std::int8_t meta = std::int8_t(p[at]);
    at += 1;
    if (meta < io::NO_MASK_OR_INACTIVE_VALS || meta > io::NO_MASK_AND_ALL_VALS)
        throw Error("leaf at " + std::to_string(leaf.origin().x()) + ","
                    + std::to_string(leaf.origin().y()) + "," + std::to_string(leaf.origin().z())
                    + " has an unknown compression metadata byte " + std::to_string(int(meta)));
    if (meta == io::NO_MASK_AND_ONE_INACTIVE_VAL || meta == io::MASK_AND_ONE_INACTIVE_VAL)
        at += sizeof(float);
    else if (meta == io::MASK_AND_TWO_INACTIVE_VALS)
        at += 2 * sizeof(float);
    if (meta == io::MASK_AND_NO_INACTIVE_VALS || meta == io::MASK_AND_ONE_INACTIVE_VAL
        || meta == io::MASK_AND_TWO_INACTIVE_VALS)
        at += 64; // the selection mask
    const std::size_t values =
        ((compression & io::COMPRESS_ACTIVE_MASK) && meta != io::NO_MASK_AND_ALL_VALS)
            ? std::size_t(leaf.getValueMask().countOn())
            : std::size_t(LeafT::SIZE);
    const std::size_t raw = values * (half ? 2 : sizeof(float));
    if (half && values < 1) return avail >= at ? at : 0; // the half reader reads nothing then
    std::size_t data = raw;
    if (compression & (io::COMPRESS_BLOSC | io::COMPRESS_ZIP)) {
        if (avail < at + 8) return 0;
        std::int64_t n = 0;
        std::memcpy(&n, p + at, 8);
        at += 8;
        // A block holds at most its values' raw bytes (larger compressed output is stored raw);
        // blosc adds a 16-byte header.
        const std::int64_t bound = std::int64_t(raw) + 64;
        if (n < -bound || n > bound)
            throw Error("leaf at " + std::to_string(leaf.origin().x()) + ","
                        + std::to_string(leaf.origin().y()) + ","
                        + std::to_string(leaf.origin().z()) + " declares a " + std::to_string(n)
                        + "-byte block for " + std::to_string(raw) + " bytes of values");
        data = std::size_t(n <= 0 ? -n : n);
    }
    return avail >= at + data ? at + data : 0;
}

/// A FloatGrid whose leaf buffers are read and written in parallel (the contract above). It adds
/// no state: copies made through the Grid API are plain FloatGrids.
class ParallelFloatGrid final : public openvdb::FloatGrid
{
public:
    ParallelFloatGrid() = default;
    ParallelFloatGrid(const openvdb::FloatGrid& grid, openvdb::ShallowCopy)
        : openvdb::FloatGrid(const_cast<openvdb::FloatGrid&>(grid), openvdb::ShallowCopy())
    {}

    static openvdb::GridBase::Ptr factory()
    {
        return openvdb::GridBase::Ptr(new ParallelFloatGrid);
    }

    /// Replaces the registry's factory of float grids (the type name stays FloatGrid's).
    static void registerType()
    {
        const openvdb::Name type = openvdb::FloatGrid::gridType();
        openvdb::GridBase::unregisterGrid(type);
        openvdb::GridBase::registerGrid(type, &ParallelFloatGrid::factory);
    }

    using openvdb::FloatGrid::readBuffers;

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
                                                })
                & tbb::make_filter<std::size_t, std::string>(
                    tbb::filter_mode::parallel,
                    [&](std::size_t r) {
                        std::ostringstream bytes;
                        bytes.copyfmt(os);
                        bytes.exceptions(std::ios::goodbit);
                        const std::size_t end = std::min(count, (r + 1) * run);
                        for (std::size_t i = r * run; i < end; ++i)
                            leaves.leaf(i).writeBuffers(bytes, toHalf);
                        return bytes.str();
                    })
                & tbb::make_filter<std::string, void>(
                    tbb::filter_mode::serial_in_order, [&](const std::string& bytes) {
                        if (failed) return;
                        os.write(bytes.data(), std::streamsize(bytes.size()));
                        failed = !os;
                    }));
    }

    void readBuffers(std::istream& is) override
    {
        namespace io = openvdb::io;
        const io::StreamMetadata::Ptr meta = io::getStreamMetadataPtr(is);
        if (hasMultiPassIO() || !meta || !meta->seekable() || io::getMappedFilePtr(is)
            || io::getFormatVersion(is) < openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION)
            return openvdb::FloatGrid::readBuffers(is);
        openvdb::tree::LeafManager<openvdb::FloatTree> leaves(tree());
        const std::size_t count = leaves.leafCount();
        if (count == 0) return;
        const std::uint32_t compression = io::getDataCompression(is);
        const bool half = saveFloatAsHalf();
        const std::streamoff start = is.tellg();
        const std::uint64_t firstLeaf = meta->leaf();

        is.seekg(0, std::ios_base::end);
        const std::streamoff fileEnd = is.tellg();
        is.seekg(start);
        if (fileEnd < start || !is)
            throw Error("cannot find the end of the file while reading voxel buffers");
        // A chunk of the file (uninitialized: only bytes read are used), no larger than what is
        // left.
        std::size_t capacity = std::max<std::size_t>(
            1, std::min<std::size_t>(gChunkBytes, std::size_t(fileEnd - start)));
        std::unique_ptr<char[]> bytes(new char[capacity]);
        std::size_t filled = 0;      // bytes of the chunk read
        std::streamoff consumed = 0; // file bytes before the chunk
        bool atEnd = false;
        std::vector<std::size_t> frame; // start of each framed leaf, then the end
        std::size_t next = 0;
        while (next < count) {
            if (!atEnd && filled < capacity) {
                is.read(bytes.get() + filled, std::streamsize(capacity - filled));
                const std::size_t got = std::size_t(is.gcount());
                atEnd = filled + got < capacity;
                filled += got;
                if (atEnd) is.clear();
            }
            frame.clear();
            std::size_t at = 0;
            const std::size_t first = next;
            while (next < count) {
                const std::size_t n = leafRecordBytes(bytes.get() + at, filled - at,
                                                      leaves.leaf(next), compression, half);
                if (n == 0) break;
                frame.push_back(at);
                at += n;
                ++next;
            }
            if (frame.empty()) {
                if (atEnd)
                    throw Error("the file ends inside the voxel buffer of leaf "
                                + std::to_string(next) + " of " + std::to_string(count));
                std::unique_ptr<char[]> larger(new char[capacity * 2]);
                std::memcpy(larger.get(), bytes.get(), filled);
                bytes = std::move(larger);
                capacity *= 2;
                continue;
            }
            frame.push_back(at);
            tbb::parallel_for(
                tbb::blocked_range<std::size_t>(first, next, 64),
                [&](const tbb::blocked_range<std::size_t>& r) {
                    MemoryBuffer mem(bytes.get(), bytes.get() + filled);
                    std::istream in(&mem);
                    in.copyfmt(is); // format version, compression, background, grid class
                    in.exceptions(std::ios::goodbit);
                    // its leaf counter is per stream
                    io::StreamMetadata::Ptr local(new io::StreamMetadata(*meta));
                    io::setStreamMetadataPtr(in, local, /*transfer=*/false);
                    for (std::size_t i = r.begin(); i != r.end(); ++i) {
                        const std::size_t f = i - first;
                        in.seekg(std::streamoff(frame[f]));
                        local->setLeaf(firstLeaf + i);
                        leaves.leaf(i).readBuffers(in, half);
                        if (!in || in.tellg() != std::streamoff(frame[f + 1]))
                            throw Error("the voxel buffer of leaf " + std::to_string(i) + " of "
                                        + std::to_string(count)
                                        + " does not end where its framing does: expected a "
                                          "well-formed leaf record");
                    }
                    io::StreamMetadata::Ptr none;
                    io::setStreamMetadataPtr(in, none, false);
                });
            std::memmove(bytes.get(), bytes.get() + at, filled - at);
            filled -= at;
            consumed += std::streamoff(at);
        }
        is.clear();
        is.seekg(start + consumed);
        meta->setLeaf(firstLeaf + count);
    }
};

} // namespace

std::uint32_t measuredCompression(const openvdb::FloatGrid& grid)
{
    namespace io = openvdb::io;
    const std::uint32_t blosc = io::COMPRESS_BLOSC | io::COMPRESS_ACTIVE_MASK,
                        plain = io::COMPRESS_ACTIVE_MASK;
    if (!io::Archive::hasBloscCompression()) return plain;
    const openvdb::tree::LeafManager<const openvdb::FloatTree> leaves(grid.constTree());
    const std::size_t count = leaves.leafCount();
    if (count == 0) return blosc;
    const std::size_t samples = std::min<std::size_t>(count, 128);
    // Each sample written as the archive would: the same stream state, the grid's background.
    io::StreamMetadata::Ptr meta(new io::StreamMetadata);
    auto bytes = [&](std::uint32_t flags) {
        std::ostringstream os;
        io::setStreamMetadataPtr(os, meta, false);
        io::setDataCompression(os, flags);
        const float background = grid.background();
        io::setGridBackgroundValuePtr(os, &background);
        for (std::size_t k = 0; k < samples; ++k)
            leaves.leaf(k * count / samples).writeBuffers(os, grid.saveFloatAsHalf());
        io::StreamMetadata::Ptr none;
        io::setStreamMetadataPtr(os, none, false);
        return double(os.tellp());
    };
    return bytes(blosc) <= 0.9 * bytes(plain) ? blosc : plain;
}

void registerParallelFloatGridIo() { ParallelFloatGrid::registerType(); }

void setParallelReadChunkBytes(std::size_t bytes) { gChunkBytes = bytes; }

openvdb::GridBase::ConstPtr parallelWriteView(const openvdb::FloatGrid& grid)
{
    return std::make_shared<const ParallelFloatGrid>(grid, openvdb::ShallowCopy());
}

} // namespace detail
} // namespace splinevdb
