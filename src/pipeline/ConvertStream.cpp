// The value transforms and the slab-streamed grid build of convert (see ConvertStream.h).
#include "ConvertStream.h"

#include <splinevdb/io/VdbFile.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/util/Progress.h>
#include <splinevdb/Version.h>
#include <openvdb/tools/Count.h>
#include <openvdb/tools/Dense.h>
#include <openvdb/tools/LevelSetRebuild.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tools/ValueTransformer.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>
#include <vector>

namespace splinevdb {
namespace detail {

namespace {

/// The values of @a g on the faces of the index box [0, dims), except those on in @a marks.
std::vector<float> gridFaceValues(const openvdb::FloatGrid& g,
                                  const std::array<std::size_t, 3>& dims,
                                  const openvdb::MaskGrid* marks)
{
    std::vector<float> faces;
    auto acc = g.getConstAccessor();
    std::unique_ptr<openvdb::MaskGrid::ConstAccessor> macc;
    if (marks) macc.reset(new openvdb::MaskGrid::ConstAccessor(marks->getConstAccessor()));
    forEachFaceVoxel(dims, [&](std::size_t i, std::size_t j, std::size_t k) {
        const openvdb::Coord c{int(i), int(j), int(k)};
        if (!(macc && macc->isValueOn(c))) faces.push_back(acc.getValue(c));
    });
    return faces;
}

} // namespace

/// Gives @a g (built with background 0 over the index box [0, dims)) the background @a b, in place:
/// voxels within @a tol of @a b and those on in @a marks become inactive @a b, every other voxel of
/// the box (the stored zeros included) is active with its value; wholly inactive blocks are pruned.
void setBackground(openvdb::FloatGrid& g, const std::array<std::size_t, 3>& dims, float b,
                   float tol, const openvdb::MaskGrid* marks)
{
    using Leaf = openvdb::FloatTree::LeafNodeType;
    const int nx = int(dims[0]), ny = int(dims[1]), nz = int(dims[2]), D = int(Leaf::DIM);
    std::vector<Leaf*> leaves;
    {
        auto acc = g.getAccessor(); // every block of the box gets a leaf: tiles and empty blocks
                                    // hold zeros
        for (int z = 0; z < nz; z += D)
            for (int y = 0; y < ny; y += D)
                for (int x = 0; x < nx; x += D)
                    leaves.push_back(acc.touchLeaf(openvdb::Coord(x, y, z)));
    }
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, leaves.size(), 16),
        [&](const tbb::blocked_range<std::size_t>& r) {
            std::unique_ptr<openvdb::MaskGrid::ConstAccessor> macc;
            if (marks) macc.reset(new openvdb::MaskGrid::ConstAccessor(marks->getConstAccessor()));
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                Leaf& leaf = *leaves[i];
                for (openvdb::Index n = 0; n < Leaf::SIZE; ++n) {
                    const openvdb::Coord c = leaf.offsetToGlobalCoord(n);
                    const float v = leaf.getValue(n);
                    if (c.x() >= nx || c.y() >= ny || c.z() >= nz || (macc && macc->isValueOn(c))
                        || openvdb::math::isApproxEqual(v, b, tol))
                        leaf.setValueOff(n, b);
                    else
                        leaf.setValueOn(n, v);
                }
            }
        });
    g.tree().root().setBackground(b, /*updateChildNodes=*/true);
    openvdb::tools::pruneInactive(g.tree());
}

/// The range of the values @a g holds anywhere: its active values and its background (and, for a
/// level set, the negated background of its inside).
void gridValueRange(const openvdb::FloatGrid& g, double& lo, double& hi)
{
    lo = hi = g.background();
    if (g.getGridClass() == openvdb::GRID_LEVEL_SET) lo = std::min(lo, -hi), hi = std::max(hi, -lo);
    if (g.activeVoxelCount() == 0) return;
    const auto mm = openvdb::tools::minMax(g.tree());
    lo = std::min(lo, double(mm.min()));
    hi = std::max(hi, double(mm.max()));
}

/// Value options that need no global pass over the samples, so each slab can be transformed alone.
bool valuesStreamable(const ValueOptions& v)
{
    if (v.normalize && !v.window) return false;
    if (v.invert && !(v.normalize && v.window)) return false;
    return true;
}

namespace {

/// Builds the grid from z slabs handed to it in order: each is checked for non-finite samples,
/// transformed by the value options and copied into the grid, so peak memory is the grid plus one
/// slab.
class SlabSink
{
public:
    /// With @a autoBackground the grid is built with background 0 and finish() gives it the
    /// defaultBackground() of the values as stored (gopt.background is then 0).
    SlabSink(const std::string& input, const VolumeGeometry& geometry, const ConvertOptions& opt,
             const GridOptions& gopt, bool autoBackground)
        : mInput(input), mOpt(opt), mGopt(gopt), mAuto(autoBackground)
    {
        if (!std::isfinite(gopt.background) || !std::isfinite(gopt.tolerance)
            || gopt.tolerance < 0.0f || gopt.name.empty())
            throw Error(input, "invalid background, tolerance or grid name");
        openvdb::math::Transform::Ptr xform;
        try {
            xform = makeTransform(geometry);
        } catch (const Error& e) {
            throw Error(input, e.what());
        }
        mGrid = openvdb::FloatGrid::create(gopt.background);
        mGrid->setName(gopt.name);
        mGrid->setGridClass(gopt.gridClass);
        mGrid->setTransform(xform);
        mPart.sourceFile = input;
    }

    /// Slices to hand over at once for slices of @a nx * @a ny samples: about 16 MB, a multiple of
    /// the leaf size.
    static std::size_t slabSlices(std::size_t nx, std::size_t ny)
    {
        const std::size_t leaf = openvdb::FloatTree::LeafNodeType::DIM;
        const std::size_t sliceBytes = nx * ny * sizeof(float);
        const std::size_t slab =
            std::max<std::size_t>(1, (std::size_t(16) << 20) / std::max<std::size_t>(1, sliceBytes))
            / leaf * leaf;
        return std::max(slab, leaf);
    }

    /// Replaces the grid's transform (TIFF: the x/y spacing of the pages is known after the first
    /// one).
    void setGeometry(const VolumeGeometry& geometry)
    {
        mGrid->setTransform(makeTransform(geometry));
    }

    /// The slab buffer to fill: mPart.values of nx*ny*nk samples.
    DenseVolume& part() { return mPart; }

    /// Adds mPart (dims nx, ny, nk) as slices k0 .. k0+nk-1.
    void add(std::size_t k0)
    {
        DenseVolume& part = mPart;
        const std::size_t nx = part.dims[0], ny = part.dims[1], nk = part.dims[2];
        double plo, phi;
        if (finiteRange(part, plo, phi)) mLo = std::min(mLo, plo), mHi = std::max(mHi, phi);
        const NonFiniteReport nf = findNonFinite(part);
        if (nf.count > 0) {
            if (mNonFinite == 0) mFirst = {{nf.first[0], nf.first[1], nf.first[2] + k0}};
            mNonFinite += nf.count;
            if (mGopt.nonFinite != NonFinitePolicy::Error) {
                const float sub =
                    mGopt.nonFinite == NonFinitePolicy::Zero ? 0.0f : mGopt.background;
                for (float& x : part.values)
                    if (!std::isfinite(x)) x = sub;
            }
        }
        if (mNonFinite > 0 && mGopt.nonFinite == NonFinitePolicy::Error)
            return;                      // keep counting, build nothing
        std::vector<std::uint8_t> marks; // auto background: the samples that become the background
        if (mAuto && nf.count > 0 && mGopt.nonFinite == NonFinitePolicy::Background) {
            marks.assign(part.values.size(), 0);
            for (std::size_t m = 0; m < part.values.size(); ++m)
                if (!std::isfinite(part.values[m])) marks[m] = 1;
        }
        if (mAuto && nf.count > 0 && mGopt.nonFinite == NonFinitePolicy::Background)
            for (float& x : part.values)
                if (!std::isfinite(x)) x = 0.0f;
        const std::string d0 =
            applyValues(part, mOpt.values, mGopt.background, mAuto ? &marks : nullptr);
        if (k0 == 0) mDesc = d0;
        mDims = {{nx, ny, std::max(mDims[2], k0 + nk)}};
        if (mAuto) {
            mStoredLo = std::min(mStoredLo, unmarkedMin(part, marks));
            if (!marks.empty()) {
                if (!mMarks) mMarks = openvdb::MaskGrid::create(false);
                auto macc = mMarks->getAccessor();
                for (std::size_t m = 0; m < marks.size(); ++m) {
                    if (!marks[m]) continue;
                    part.values[m] = 0.0f;
                    macc.setValueOn(
                        openvdb::Coord(int(m % nx), int((m / nx) % ny), int(k0 + m / (nx * ny))));
                }
            }
        }
        const openvdb::CoordBBox box(openvdb::Coord(0, 0, int(k0)),
                                     openvdb::Coord(int(nx - 1), int(ny - 1), int(k0 + nk - 1)));
        openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> dense(box, part.values.data());
        openvdb::tools::copyFromDense(dense, *mGrid, mGopt.tolerance);
    }

    /// The grid, after the non-finite policy; fills the range and count of @a res.
    openvdb::FloatGrid::Ptr finish(ConvertResult& res, bool& hasRange, std::string& desc)
    {
        if (mNonFinite > 0 && mGopt.nonFinite == NonFinitePolicy::Error) {
            std::ostringstream s;
            s << mNonFinite << " non-finite sample" << (mNonFinite == 1 ? "" : "s")
              << " (NaN or Inf), the first at voxel (" << mFirst[0] << "," << mFirst[1] << ","
              << mFirst[2]
              << "): expected finite values (replace them with the zero or background policy)";
            throw Error(mInput, s.str());
        }
        res.nonFinite = mNonFinite;
        hasRange = mLo <= mHi;
        if (hasRange) res.minValue = mLo, res.maxValue = mHi;
        desc = mDesc;
        if (mAuto) {
            const BackgroundChoice c =
                defaultBackground(mStoredLo, gridFaceValues(*mGrid, mDims, mMarks.get()));
            if (c.value != 0.0f)
                setBackground(*mGrid, mDims, c.value, mGopt.tolerance, mMarks.get());
            res.background = c.value;
            res.backgroundRule = c.rule;
        }
        mMarks.reset();
        return mGrid;
    }

private:
    std::string mInput;
    const ConvertOptions& mOpt;
    const GridOptions& mGopt;
    openvdb::FloatGrid::Ptr mGrid;
    DenseVolume mPart;
    double mLo = std::numeric_limits<double>::infinity(),
           mHi = -std::numeric_limits<double>::infinity();
    std::size_t mNonFinite = 0;
    std::array<std::size_t, 3> mFirst{{0, 0, 0}};
    std::string mDesc;
    bool mAuto;
    double mStoredLo = std::numeric_limits<double>::infinity();
    std::array<std::size_t, 3> mDims{{0, 0, 0}};
    openvdb::MaskGrid::Ptr mMarks;
};

} // namespace

/// Reads the x-fastest block @a p in z slabs of a few MB into the grid. @a meta is the volume (no
/// values) readVolume would give; fills the range of @a res.
openvdb::FloatGrid::Ptr streamToGrid(const std::string& input, const detail::RawPayload& p,
                                     const ConvertOptions& opt, const GridOptions& gopt,
                                     const DenseVolume& meta, ConvertResult& res, bool& hasRange,
                                     std::string& desc, bool autoBackground,
                                     openvdb::util::NullInterrupter* interrupter)
{
    const std::array<std::uint64_t, 3> d{{meta.dims[0], meta.dims[1], meta.dims[2]}};
    const ScalarType type = p.type;
    const std::size_t esize = scalarTypeSize(type);
    const std::uint64_t count = checkedSampleCount(input, d, esize);
    const std::uint64_t offset = p.offset;
    const std::uint64_t size = detail::fileSize(p.file);
    if (size < offset || size - offset < count * esize) {
        readVolume(input, opt.read); // throws the reader's own size message
        throw Error(p.file, "holds " + std::to_string(size > offset ? size - offset : 0)
                                + " data bytes, expected " + std::to_string(count * esize)
                                + ": the file is truncated or the header is wrong");
    }
    constexpr std::uint64_t maxDim = std::uint64_t(std::numeric_limits<std::int32_t>::max());
    if (d[0] > maxDim || d[1] > maxDim || d[2] > maxDim)
        throw Error(input, "dims " + detail::dimsText(d) + " do not fit VDB index coordinates");
    SlabSink sink(input, meta.geometry, opt, gopt, autoBackground);

    const std::size_t nx = meta.dims[0], ny = meta.dims[1], nz = meta.dims[2];
    const std::size_t slab = SlabSink::slabSlices(nx, ny);
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(p.file.c_str(), "rb"),
                                                         &std::fclose);
    if (!file) throw Error(p.file, std::string("cannot open for reading: ") + std::strerror(errno));
    if (::fseeko(file.get(), off_t(offset), SEEK_SET) != 0)
        throw Error(p.file, "cannot seek to the data");

    std::vector<unsigned char> bytes;
    if (interrupter) interrupter->start(("streaming " + input).c_str());
    for (std::size_t k0 = 0; k0 < nz; k0 += slab) {
        if (interrupter && interrupter->wasInterrupted(int(100 * k0 / nz))) {
            interrupter->end();
            throw Error(input, "interrupted while reading");
        }
        const std::size_t nk = std::min(slab, nz - k0), n = nx * ny * nk;
        bytes.resize(n * esize);
        if (std::fread(bytes.data(), esize, n, file.get()) != n)
            throw Error(p.file, "read failed at slice " + std::to_string(k0)
                                    + ": the file ended early or is unreadable");
        DenseVolume& part = sink.part();
        part.dims = {{nx, ny, nk}};
        part.values.resize(n);
        detail::decodeBuffer(input, bytes.data(), n, type, p.endian, part.values.data());
        sink.add(k0);
        if (k0 == 0) ConsoleProgress::pauseForTest("read");
    }
    if (interrupter) {
        interrupter->wasInterrupted(100);
        interrupter->end();
    }
    return sink.finish(res, hasRange, desc);
}

/// Builds the grid of @a meta from z slabs that @a read fills in order (see ConvertStream.h).
openvdb::FloatGrid::Ptr
streamSlabsToGrid(const std::string& input, const DenseVolume& meta,
                  const std::function<void(std::size_t, std::size_t, float*)>& read,
                  const ConvertOptions& opt, const GridOptions& gopt, ConvertResult& res,
                  bool& hasRange, std::string& desc, bool autoBackground,
                  openvdb::util::NullInterrupter* interrupter)
{
    constexpr std::size_t maxDim = std::size_t(std::numeric_limits<std::int32_t>::max());
    const std::size_t nx = meta.dims[0], ny = meta.dims[1], nz = meta.dims[2];
    if (nx > maxDim || ny > maxDim || nz > maxDim)
        throw Error(input, "dims " + detail::dimsText({{nx, ny, nz}})
                               + " do not fit VDB index coordinates");
    SlabSink sink(input, meta.geometry, opt, gopt, autoBackground);
    const std::size_t slab = SlabSink::slabSlices(nx, ny);
    if (interrupter) interrupter->start(("streaming " + input).c_str());
    struct End {
        openvdb::util::NullInterrupter* i;
        ~End()
        {
            if (i) i->end();
        }
    } end{interrupter};
    for (std::size_t k0 = 0; k0 < nz; k0 += slab) {
        if (interrupter && interrupter->wasInterrupted(int(100 * k0 / nz)))
            throw Error(input, "interrupted while reading");
        const std::size_t nk = std::min(slab, nz - k0);
        DenseVolume& part = sink.part();
        part.dims = {{nx, ny, nk}};
        part.values.resize(nx * ny * nk);
        read(k0, nk, part.values.data());
        sink.add(k0);
        if (k0 == 0) ConsoleProgress::pauseForTest("read");
    }
    if (interrupter) interrupter->wasInterrupted(100);
    return sink.finish(res, hasRange, desc);
}

/// Whether readVolume would read @a input as a TIFF stack without complaint about the options.
bool tiffStreamable(const std::string& input, const ReadOptions& r)
{
    const bool rawGiven = r.dims || r.type || r.endian || r.offset;
    try {
        if (volumeFormat(input, r.format, rawGiven) != "tiff") return false;
    } catch (const Error&) {
        return false;
    }
    return !rawGiven && (r.spacing || r.sliceSpacing) && !(r.spacing && r.sliceSpacing)
           && r.series.empty();
}

/// Reads a TIFF stack slice by slice, handing slabs of a few MB to the grid.
openvdb::FloatGrid::Ptr streamTiffToGrid(const std::string& input, const ConvertOptions& opt,
                                         const GridOptions& gopt, DenseVolume& meta,
                                         ConvertResult& res, bool& hasRange, std::string& desc,
                                         bool autoBackground,
                                         openvdb::util::NullInterrupter* interrupter)
{
    const ReadOptions& r = opt.read;
    VolumeGeometry geometry;
    if (r.spacing) geometry.spacing = *r.spacing;
    if (r.sliceSpacing) geometry.spacing[2] = *r.sliceSpacing;
    if (r.origin) geometry.origin = *r.origin;
    // validates what is known before reading
    SlabSink sink(input, geometry, opt, gopt, autoBackground);
    std::size_t k0 = 0, slab = 0;
    auto flush = [&] {
        if (sink.part().dims[2] == 0) return;
        sink.add(k0);
        k0 += sink.part().dims[2];
        sink.part().dims[2] = 0;
        sink.part().values.clear();
    };
    if (interrupter) interrupter->start(("streaming " + input).c_str());
    struct End {
        openvdb::util::NullInterrupter* i;
        ~End()
        {
            if (i) i->end();
        }
    } end{interrupter};
    detail::readTiffSlices(input, r.select, nullptr, meta, [&](const float* v, std::size_t z) {
        if (interrupter && interrupter->wasInterrupted())
            throw Error(input, "interrupted while reading");
        DenseVolume& part = sink.part();
        const std::size_t nx = meta.dims[0], ny = meta.dims[1];
        if (slab == 0) slab = SlabSink::slabSlices(nx, ny), part.dims = {{nx, ny, 0}};
        part.values.insert(part.values.end(), v, v + nx * ny);
        ++part.dims[2];
        if (part.dims[2] == slab) flush();
        (void)z;
    });
    flush();
    detail::tiffGeometry(meta, r, geometry);
    sink.setGeometry(meta.geometry);
    if (meta.dims[2] == 0)
        gridFromDense(meta, gopt); // throws the in-memory path's message for an empty stack
    return sink.finish(res, hasRange, desc);
}

} // namespace detail

} // namespace splinevdb
