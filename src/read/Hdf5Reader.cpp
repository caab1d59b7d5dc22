// HDF5 datasets: the HDF5 code lives in a plugin loaded on first use (src/read/Hdf5Plugin.h).
#include <splinevdb/read/Hdf5Reader.h>
#include <splinevdb/util/Error.h>

#include "Hdf5Plugin.h"
#include "../plugin/PluginLoader.h"

#include <algorithm>

namespace splinevdb {

namespace detail {

const Hdf5Plugin& hdf5Plugin()
{
#ifdef SPLINEVDB_HDF5_BUILTIN
    return *splinevdb_hdf5_plugin();
#else
    return plugin<Hdf5Plugin>("libsplinevdb_hdf5.so", "splinevdb_hdf5_plugin",
                              "HDF5 plugin (libhdf5)", kHdf5PluginAbi);
#endif
}

void applyHdf5Geometry(const std::string& path, const std::string& dataset, const ReadOptions& opt,
                       DenseVolume& vol)
{
    VolumeGeometry& g = vol.geometry;
    if (opt.spacing) g.spacing = *opt.spacing, vol.units.clear();
    if (opt.origin) g.origin = *opt.origin;
    try {
        makeTransform(g);
    } catch (const Error& e) {
        throw Error(path,
                    "dataset " + dataset
                        + ": invalid geometry in its spacing/element_size_um/origin attributes: "
                        + e.what() + " (--spacing and --origin replace them)");
    }
}

std::unique_ptr<Hdf5Volume> openHdf5Volume(const std::string& path, const ReadOptions& opt)
{
    std::unique_ptr<Hdf5Volume> h = hdf5Plugin().openVolume(path, opt.dataset, opt.axes);
    applyHdf5Geometry(path, h->dataset, opt, h->meta);
    return h;
}

bool hdf5Streamable(const std::string& path, const ReadOptions& opt)
{
    const bool rawGiven = opt.dims || opt.type || opt.endian || opt.offset;
    try {
        if (volumeFormat(path, opt.format, rawGiven) != "hdf5") return false;
    } catch (const Error&) {
        return false;
    }
    return !rawGiven && !opt.sliceSpacing && !opt.select.frame && !opt.select.channel
           && opt.series.empty() && opt.array.empty();
}

} // namespace detail

std::vector<Hdf5DatasetInfo> listHdf5Datasets(const std::string& path)
{
    return detail::hdf5Plugin().listDatasets(path);
}

DenseVolume readHdf5(const std::string& path, const Hdf5Options& opt,
                     openvdb::util::NullInterrupter* interrupter)
{
    std::unique_ptr<detail::Hdf5Volume> h =
        detail::hdf5Plugin().openVolume(path, opt.dataset, opt.axes);
    DenseVolume vol = h->meta;
    const std::size_t nx = vol.dims[0], ny = vol.dims[1], nz = vol.dims[2];
    vol.values.resize(vol.size());
    // Slabs of about 16 MB: the interrupter is polled between them, and an [x][y][z] dataset is
    // reordered through one slab-sized buffer rather than a second copy of the volume.
    const std::size_t slab = std::max<std::size_t>(
        1, (std::size_t(16) << 20) / std::max<std::size_t>(1, nx * ny * sizeof(float)));
    if (interrupter) interrupter->start(("reading " + path).c_str());
    struct End {
        openvdb::util::NullInterrupter* i;
        ~End()
        {
            if (i) i->end();
        }
    } end{interrupter};
    for (std::size_t k0 = 0; k0 < nz; k0 += slab) {
        if (interrupter && interrupter->wasInterrupted(int(100 * k0 / nz)))
            throw Error(path, "interrupted while reading");
        h->readSlab(k0, std::min(slab, nz - k0), vol.values.data() + nx * ny * k0);
    }
    return vol;
}

} // namespace splinevdb
