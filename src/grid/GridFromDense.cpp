// Dense float volumes to sparse FloatGrids and back (tools::copyFromDense / copyToDense).
#include <splinevdb/grid/GridFromDense.h>
#include <splinevdb/util/Error.h>

#include <openvdb/tools/Dense.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>

namespace splinevdb {

namespace {

using XyzDense = openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ>;

std::string dimsText(const std::array<std::size_t, 3>& d)
{
    return std::to_string(d[0]) + " x " + std::to_string(d[1]) + " x " + std::to_string(d[2]);
}

void checkDims(const std::array<std::size_t, 3>& d, const std::string& file)
{
    if (d[0] == 0 || d[1] == 0 || d[2] == 0)
        throw Error(file, "empty volume (" + dimsText(d) + " voxels): expected at least one voxel");
    constexpr std::size_t maxDim = std::size_t(std::numeric_limits<std::int32_t>::max());
    if (d[0] > maxDim || d[1] > maxDim || d[2] > maxDim)
        throw Error(file, "volume of " + dimsText(d)
                              + " voxels does not fit VDB index coordinates: expected each "
                                "dimension <= 2147483647");
}

void checkShape(const DenseVolume& vol)
{
    const auto& d = vol.dims;
    checkDims(d, vol.sourceFile);
    if (vol.values.size() != d[0] * d[1] * d[2])
        throw Error(vol.sourceFile, "volume holds " + std::to_string(vol.values.size())
                                        + " values but its dims " + dimsText(d) + " need "
                                        + std::to_string(d[0] * d[1] * d[2]));
}

DenseVolumeView viewOf(const DenseVolume& vol)
{
    DenseVolumeView v;
    v.values = vol.values.data();
    v.dims = vol.dims;
    v.geometry = vol.geometry;
    v.sourceFile = vol.sourceFile;
    return v;
}

} // namespace

NonFiniteReport findNonFinite(const DenseVolume& vol)
{
    DenseVolumeView v = viewOf(vol);
    v.dims = {{vol.values.size(), 1, 1}}; // every value, whatever the dims say
    NonFiniteReport rep = findNonFinite(v);
    if (rep.count > 0 && vol.dims[0] > 0 && vol.dims[1] > 0) {
        const std::size_t n = rep.first[0], nx = vol.dims[0], ny = vol.dims[1];
        rep.first = {{n % nx, (n / nx) % ny, n / (nx * ny)}};
    }
    return rep;
}

NonFiniteReport findNonFinite(const DenseVolumeView& view)
{
    const std::size_t size = view.dims[0] * view.dims[1] * view.dims[2];
    struct Acc {
        std::size_t count = 0;
        std::size_t first = std::numeric_limits<std::size_t>::max();
    };
    const float* v = view.values;
    const Acc acc = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, size, 1 << 16), Acc(),
        [v](const tbb::blocked_range<std::size_t>& r, Acc a) {
            for (std::size_t n = r.begin(); n != r.end(); ++n) {
                if (!std::isfinite(v[n])) {
                    ++a.count;
                    a.first = std::min(a.first, n);
                }
            }
            return a;
        },
        [](Acc a, const Acc& b) {
            a.count += b.count;
            a.first = std::min(a.first, b.first);
            return a;
        });
    NonFiniteReport rep;
    rep.count = acc.count;
    if (acc.count > 0 && view.dims[0] > 0 && view.dims[1] > 0) {
        const std::size_t nx = view.dims[0], ny = view.dims[1];
        rep.first = {{acc.first % nx, (acc.first / nx) % ny, acc.first / (nx * ny)}};
    }
    return rep;
}

BackgroundChoice defaultBackground(double lo, std::vector<float> faces)
{
    BackgroundChoice c;
    if (!(lo < 0.0) || !std::isfinite(lo)) {
        c.value = 0.0f;
        c.rule = "zero";
        return c;
    }
    faces.erase(
        std::remove_if(faces.begin(), faces.end(), [](float v) { return !std::isfinite(v); }),
        faces.end());
    std::sort(faces.begin(), faces.end());
    float mode = 0.0f;
    std::size_t best = 0;
    for (std::size_t a = 0; a < faces.size();) {
        std::size_t b = a;
        while (b < faces.size() && faces[b] == faces[a]) ++b;
        if (b - a > best) best = b - a, mode = faces[a];
        a = b;
    }
    if (best > 0 && 4 * best >= faces.size()) {
        c.value = mode;
        c.rule = "boundary";
    } else {
        c.value = float(lo);
        c.rule = "minimum";
    }
    return c;
}

openvdb::FloatGrid::Ptr gridFromDense(const DenseVolume& vol, const GridOptions& opt,
                                      openvdb::util::NullInterrupter* interrupter)
{
    checkShape(vol);
    return gridFromDense(viewOf(vol), opt, interrupter);
}

openvdb::FloatGrid::Ptr gridFromDense(const DenseVolumeView& vol, const GridOptions& opt,
                                      openvdb::util::NullInterrupter* interrupter)
{
    checkDims(vol.dims, vol.sourceFile);
    if (!std::isfinite(opt.background))
        throw Error(vol.sourceFile, "background value is not finite: expected a finite number");
    if (!std::isfinite(opt.tolerance) || opt.tolerance < 0.0f)
        throw Error(vol.sourceFile, "tolerance " + std::to_string(opt.tolerance)
                                        + " is invalid: expected a finite number >= 0");
    if (opt.name.empty())
        throw Error(vol.sourceFile, "empty grid name: expected a name such as \"density\"");

    openvdb::math::Transform::Ptr xform;
    try {
        xform = makeTransform(vol.geometry);
    } catch (const Error& e) {
        throw Error(vol.sourceFile, e.what());
    }

    // Non-finite samples: refuse, or replace them in a copy.
    const float* data = vol.values;
    std::vector<float> replaced;
    const NonFiniteReport nf = findNonFinite(vol);
    if (nf.count > 0) {
        if (opt.nonFinite == NonFinitePolicy::Error) {
            std::ostringstream s;
            s << nf.count << " non-finite sample" << (nf.count == 1 ? "" : "s")
              << " (NaN or Inf), the first at voxel (" << nf.first[0] << "," << nf.first[1] << ","
              << nf.first[2]
              << "): expected finite values (replace them with the zero or background policy)";
            throw Error(vol.sourceFile, s.str());
        }
        const float sub = opt.nonFinite == NonFinitePolicy::Zero ? 0.0f : opt.background;
        replaced.assign(vol.values, vol.values + vol.dims[0] * vol.dims[1] * vol.dims[2]);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, replaced.size(), 1 << 16),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                              for (std::size_t n = r.begin(); n != r.end(); ++n)
                                  if (!std::isfinite(replaced[n])) replaced[n] = sub;
                          });
        data = replaced.data();
    }

    auto grid = openvdb::FloatGrid::create(opt.background);
    grid->setName(opt.name);
    grid->setGridClass(opt.gridClass);
    grid->setTransform(xform);

    // Copy in leaf-aligned z slabs so progress can be reported and the copy interrupted;
    // each slab is copied in parallel by OpenVDB.
    const std::size_t nx = vol.dims[0], ny = vol.dims[1], nz = vol.dims[2];
    const std::size_t leaf = openvdb::FloatTree::LeafNodeType::DIM;
    std::size_t slab = ((nz + 15) / 16 + leaf - 1) / leaf * leaf;
    slab = std::max(slab, leaf);
    if (interrupter) interrupter->start("building the sparse grid");
    for (std::size_t k0 = 0; k0 < nz; k0 += slab) {
        if (interrupter && interrupter->wasInterrupted(int(100 * k0 / nz))) {
            interrupter->end();
            throw Error(vol.sourceFile, "interrupted while building the sparse grid");
        }
        const std::size_t k1 = std::min(nz, k0 + slab) - 1;
        const openvdb::CoordBBox box(openvdb::Coord(0, 0, int(k0)),
                                     openvdb::Coord(int(nx - 1), int(ny - 1), int(k1)));
        // copyFromDense only reads the array; Dense wants a mutable pointer.
        XyzDense dense(box, const_cast<float*>(data + k0 * nx * ny));
        openvdb::tools::copyFromDense(dense, *grid, opt.tolerance);
    }
    if (interrupter) {
        interrupter->wasInterrupted(100);
        interrupter->end();
    }
    return grid;
}

std::vector<float> denseFromGrid(const openvdb::FloatGrid& grid, const openvdb::Coord& min,
                                 const openvdb::Coord& dims)
{
    if (dims[0] <= 0 || dims[1] <= 0 || dims[2] <= 0)
        throw Error("denseFromGrid: box dims " + std::to_string(dims[0]) + " x "
                    + std::to_string(dims[1]) + " x " + std::to_string(dims[2])
                    + ": expected positive dimensions");
    std::vector<float> out(std::size_t(dims[0]) * std::size_t(dims[1]) * std::size_t(dims[2]));
    const openvdb::CoordBBox box(min, min + dims.offsetBy(-1));
    XyzDense dense(box, out.data());
    openvdb::tools::copyToDense(grid, dense);
    return out;
}

} // namespace splinevdb
