// HDF5 datasets through the HDF5 C library (compiled into the HDF5 plugin, see
// src/read/Hdf5Plugin.h).
#include "Hdf5Plugin.h"
#include "ArrayDecode.h"

#include <splinevdb/read/RawReader.h>
#include <splinevdb/util/Error.h>

#include <hdf5.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

namespace splinevdb {
namespace detail {

namespace {

/// HDF5 prints its error stack on stderr by default; the errors become Error messages instead.
/// The setting is per thread in a thread-safe HDF5 build, so every entry point calls this.
void silence() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

herr_t innermost(unsigned n, const H5E_error2_t* e, void* data)
{
    if (n == 0 && e && e->desc) *static_cast<std::string*>(data) = e->desc;
    return 0;
}

/// " (HDF5: what the library's innermost error says)", or "" when its error stack is empty; clears
/// it.
std::string h5Error()
{
    std::string s;
    H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, &innermost, &s);
    H5Eclear2(H5E_DEFAULT);
    return s.empty() ? std::string() : " (HDF5: " + s + ")";
}

/// An HDF5 identifier closed by its close function.
class Id
{
public:
    Id(hid_t id, herr_t (*close)(hid_t)) : mId(id), mClose(close) {}
    Id(Id&& o) noexcept : mId(o.mId), mClose(o.mClose) { o.mId = -1; }
    Id(const Id&) = delete;
    Id& operator=(const Id&) = delete;
    ~Id()
    {
        if (mId >= 0) mClose(mId);
    }
    hid_t get() const { return mId; }
    bool ok() const { return mId >= 0; }

private:
    hid_t mId;
    herr_t (*mClose)(hid_t);
};

std::string shapeText(const std::vector<std::uint64_t>& s)
{
    std::string t = "(";
    for (std::size_t n = 0; n < s.size(); ++n) t += (n ? ", " : "") + std::to_string(s[n]);
    if (s.size() == 1) t += ",";
    return t + ")";
}

/// Name of a datatype as Hdf5DatasetInfo::type; @a numeric says whether it is an integer type of
/// 1, 2, 4 or 8 bytes or a float type of 2, 4 or 8 bytes, the ones HDF5 converts to float and
/// double. (An integer of another size, which only a corrupt file declares, would go through
/// HDF5's conversion of arbitrary precisions, and that reads past its buffers.)
std::string typeName(hid_t type, bool& numeric)
{
    numeric = false;
    const H5T_class_t c = H5Tget_class(type);
    const std::size_t size = H5Tget_size(type);
    switch (c) {
    case H5T_INTEGER: {
        numeric = size == 1 || size == 2 || size == 4 || size == 8;
        const bool sign = H5Tget_sign(type) == H5T_SGN_2;
        return (sign ? "i" : "u") + std::to_string(8 * size);
    }
    case H5T_FLOAT:
        numeric = size == 2 || size == 4 || size == 8;
        return "f" + std::to_string(8 * size);
    case H5T_STRING:
        return "string";
    case H5T_COMPOUND:
        return "compound";
    case H5T_ENUM:
        return "enum";
    case H5T_BITFIELD:
        return "bitfield";
    case H5T_OPAQUE:
        return "opaque";
    case H5T_REFERENCE:
        return "reference";
    case H5T_ARRAY:
        return "array";
    case H5T_VLEN:
        return "variable-length";
    case H5T_TIME:
        return "time";
    default:
        return "unknown type";
    }
}

Hdf5DatasetInfo datasetInfo(hid_t ds, const std::string& name)
{
    Hdf5DatasetInfo d;
    d.name = name;
    Id space(H5Dget_space(ds), &H5Sclose), type(H5Dget_type(ds), &H5Tclose);
    if (space.ok()) {
        const int nd = H5Sget_simple_extent_ndims(space.get());
        if (nd > 0 && nd <= H5S_MAX_RANK) {
            std::vector<hsize_t> dims(std::size_t(nd), 0);
            H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
            d.shape.assign(dims.begin(), dims.end());
        }
    }
    d.type = type.ok() ? typeName(type.get(), d.numeric) : "unknown type";
    return d;
}

Id openFile(const std::string& path)
{
    fileSize(path); // missing, a directory, unreadable: the project's own messages
    const htri_t is = H5Fis_hdf5(path.c_str());
    if (is <= 0)
        throw Error(
            path,
            "not an HDF5 file (no HDF5 signature at byte 0, 512, 1024, ...)" + h5Error()
                + ": expected an HDF5 or NetCDF-4 file (NetCDF-3 classic files are not HDF5)");
    Id f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), &H5Fclose);
    if (!f.ok())
        throw Error(path,
                    "cannot open the HDF5 file" + h5Error() + ": the file is truncated or corrupt");
    return f;
}

struct Visit {
    std::vector<Hdf5DatasetInfo> found;
    std::string error;
};

herr_t visitLink(hid_t group, const char* name, const H5L_info_t* info, void* data)
{
    Visit& v = *static_cast<Visit*>(data);
    if (!info || info->type != H5L_TYPE_HARD)
        return 0; // soft and external links name objects found elsewhere
    Id obj(H5Oopen(group, name, H5P_DEFAULT), &H5Oclose);
    if (!obj.ok()) {
        v.error = std::string("cannot open object '/") + name + "'" + h5Error();
        return -1;
    }
    if (H5Iget_type(obj.get()) == H5I_DATASET)
        v.found.push_back(datasetInfo(obj.get(), std::string("/") + name));
    return 0;
}

std::vector<Hdf5DatasetInfo> listOpen(const std::string& path, hid_t file)
{
    Visit v;
    if (H5Lvisit(file, H5_INDEX_NAME, H5_ITER_INC, &visitLink, &v) < 0)
        throw Error(path, (v.error.empty() ? "cannot walk the HDF5 groups" + h5Error() : v.error)
                              + ": the file is truncated or corrupt");
    return v.found;
}

std::string listText(const std::vector<Hdf5DatasetInfo>& ds)
{
    std::string t;
    for (const Hdf5DatasetInfo& d : ds)
        t += (t.empty() ? "" : ", ") + d.name + " " + shapeText(d.shape) + " " + d.type;
    return t.empty() ? "no dataset" : t;
}

bool isVolume(const Hdf5DatasetInfo& d) { return d.numeric && d.shape.size() == 3; }

/// Attribute @a name of @a obj as three numbers in the dataset's dimension order; false when it is
/// absent.
bool readTriple(const std::string& path, const std::string& dataset, hid_t obj, const char* name,
                std::array<double, 3>& out)
{
    const htri_t has = H5Aexists(obj, name);
    if (has < 0)
        throw Error(path,
                    dataset + ": cannot read its attributes" + h5Error() + ": the file is corrupt");
    if (has == 0) return false;
    const std::string what = dataset + ": attribute '" + name + "' ";
    Id a(H5Aopen(obj, name, H5P_DEFAULT), &H5Aclose);
    if (!a.ok()) throw Error(path, what + "cannot be opened" + h5Error() + ": the file is corrupt");
    Id space(H5Aget_space(a.get()), &H5Sclose), type(H5Aget_type(a.get()), &H5Tclose);
    bool numeric = false;
    const std::string tn = type.ok() ? typeName(type.get(), numeric) : "unknown type";
    const hssize_t n = space.ok() ? H5Sget_simple_extent_npoints(space.get()) : -1;
    if (!numeric || n != 3)
        throw Error(path, what + "holds " + (n >= 0 ? std::to_string(n) : std::string("unreadable"))
                              + " " + tn + " value" + (n == 1 ? "" : "s")
                              + ": expected 3 numbers, one per dimension in the dataset's "
                                "dimension order (or leave it out and give --spacing/--origin)");
    double v[3];
    if (H5Aread(a.get(), H5T_NATIVE_DOUBLE, v) < 0)
        throw Error(path, what + "cannot be read" + h5Error());
    out = {{v[0], v[1], v[2]}};
    return true;
}

class Volume final : public Hdf5Volume
{
public:
    Volume(const std::string& path, Id&& file, hid_t ds, Axes axes, const Hdf5DatasetInfo& info)
        : mPath(path), mFile(std::move(file)), mDs(ds, &H5Dclose), mAxes(axes)
    {
        dataset = info.name;
        Id type(H5Dget_type(ds), &H5Tclose);
        const H5T_class_t c = H5Tget_class(type.get());
        const std::size_t size = H5Tget_size(type.get());
        // Every integer and float type up to 32 bits converts exactly (or, for u32/i32 beyond 2^24,
        // with float rounding) to float in HDF5; wider ones go through double, so that float64
        // values beyond the float range are refused instead of clipped.
        mWide = size > 4 || (c != H5T_INTEGER && c != H5T_FLOAT);
        const std::vector<std::uint64_t>& s = info.shape;
        const bool zyx = axes == Axes::ZYX;
        const std::array<std::uint64_t, 3> dims =
            zyx ? std::array<std::uint64_t, 3>{{s[2], s[1], s[0]}}
                : std::array<std::uint64_t, 3>{{s[0], s[1], s[2]}};
        // A dataset's shape is not bounded by the file (unwritten chunks read as the fill value):
        // by memory, then.
        checkVolumeFitsMemory(path, checkedSampleCount(path, dims, sizeof(float)),
                              detail::dimsText(dims));
        meta.dims = {{std::size_t(dims[0]), std::size_t(dims[1]), std::size_t(dims[2])}};
        meta.sourceFile = path;
        meta.sourceFormat = "hdf5";
        meta.sourceType = info.type;
        std::array<double, 3> a;
        auto xyz = [&](const std::array<double, 3>& t) {
            return zyx ? openvdb::Vec3d(t[2], t[1], t[0]) : openvdb::Vec3d(t[0], t[1], t[2]);
        };
        if (readTriple(path, dataset, ds, "spacing", a))
            meta.geometry.spacing = xyz(a);
        else if (readTriple(path, dataset, ds, "element_size_um", a))
            meta.geometry.spacing = xyz(a), meta.units = "um";
        if (readTriple(path, dataset, ds, "origin", a)) meta.geometry.origin = xyz(a);
        mSpace = H5Dget_space(ds);
        if (mSpace < 0) throw Error(path, dataset + ": cannot read its dataspace" + h5Error());
    }

    ~Volume() override
    {
        if (mSpace >= 0) H5Sclose(mSpace);
    }

    void readSlab(std::size_t k0, std::size_t nk, float* dst) override
    {
        silence();
        const std::size_t nx = meta.dims[0], ny = meta.dims[1], n = nx * ny * nk;
        const bool zyx = mAxes == Axes::ZYX;
        const hsize_t start[3] = {zyx ? hsize_t(k0) : 0, 0, zyx ? 0 : hsize_t(k0)};
        const hsize_t count[3] = {zyx ? hsize_t(nk) : hsize_t(nx), hsize_t(ny),
                                  zyx ? hsize_t(nx) : hsize_t(nk)};
        if (H5Sselect_hyperslab(mSpace, H5S_SELECT_SET, start, nullptr, count, nullptr) < 0)
            throw Error(mPath, dataset + ": cannot select slices" + h5Error());
        Id mem(H5Screate_simple(3, count, nullptr), &H5Sclose);
        auto fail = [&] {
            return Error(mPath, dataset + ": cannot read slices " + std::to_string(k0) + " to "
                                    + std::to_string(k0 + nk - 1) + h5Error()
                                    + ": the file is truncated or corrupt");
        };
        // File order: x fastest for ZYX; z fastest (index kk + nk*(j + ny*i)) for XYZ.
        auto put = [&](std::size_t m, float v) {
            if (zyx)
                dst[m] = v;
            else {
                const std::size_t kk = m % nk, j = (m / nk) % ny, i = m / (nk * ny);
                dst[i + nx * (j + ny * kk)] = v;
            }
        };
        if (!mWide) {
            if (zyx) {
                if (H5Dread(mDs.get(), H5T_NATIVE_FLOAT, mem.get(), mSpace, H5P_DEFAULT, dst) < 0)
                    throw fail();
                return;
            }
            mFloat.resize(n);
            if (H5Dread(mDs.get(), H5T_NATIVE_FLOAT, mem.get(), mSpace, H5P_DEFAULT, mFloat.data())
                < 0)
                throw fail();
            for (std::size_t m = 0; m < n; ++m) put(m, mFloat[m]);
            return;
        }
        mDouble.resize(n);
        if (H5Dread(mDs.get(), H5T_NATIVE_DOUBLE, mem.get(), mSpace, H5P_DEFAULT, mDouble.data())
            < 0)
            throw fail();
        constexpr double fmax = double(std::numeric_limits<float>::max());
        for (std::size_t m = 0; m < n; ++m) {
            const double v = mDouble[m];
            if (std::isfinite(v) && std::abs(v) > fmax) {
                std::ostringstream s;
                s.precision(10);
                s << v;
                const std::size_t i = zyx ? m % nx : m / (nk * ny),
                                  j = zyx ? (m / nx) % ny : (m / nk) % ny,
                                  k = k0 + (zyx ? m / (nx * ny) : m % nk);
                throw Error(mPath, dataset + ": value " + s.str() + " at voxel ("
                                       + std::to_string(i) + "," + std::to_string(j) + ","
                                       + std::to_string(k)
                                       + ") is beyond the float range: expected values within "
                                         "+-3.4e38 (rescale them first)");
            }
            put(m, float(v));
        }
    }

private:
    std::string mPath;
    Id mFile, mDs;
    Axes mAxes;
    bool mWide = false;
    hid_t mSpace = -1;
    std::vector<float> mFloat;   // XYZ: one slab in file order
    std::vector<double> mDouble; // wide types: one slab in file order
};

/// Dataset access properties: no chunk cache. Each slab's hyperslab read decompresses the chunks it
/// touches (a chunk deeper than a slab once per slab it meets) and frees them. Measured on a 512^3
/// float shell in 64^3 gzip chunks (16-slice slabs): peak RSS 124 MB and 4.2 s without a cache, 206
/// MB and 3.5 s with HDF5's 1 MB or a 16 MB cache, 219 MB with one holding a whole row of chunks
/// (70 MB).
Id accessProperties(hid_t file, const std::string& name)
{
    Id dapl(H5Pcreate(H5P_DATASET_ACCESS), &H5Pclose);
    Id ds(H5Dopen2(file, name.c_str(), H5P_DEFAULT), &H5Dclose);
    if (!ds.ok()) return dapl;
    Id dcpl(H5Dget_create_plist(ds.get()), &H5Pclose);
    if (dcpl.ok() && H5Pget_layout(dcpl.get()) == H5D_CHUNKED)
        H5Pset_chunk_cache(dapl.get(), 0, 0, 1.0);
    return dapl;
}

} // namespace

std::vector<Hdf5DatasetInfo> hdf5ListDatasets(const std::string& path)
{
    silence();
    Id f = openFile(path);
    return listOpen(path, f.get());
}

std::unique_ptr<Hdf5Volume> hdf5OpenVolume(const std::string& path, const std::string& dataset,
                                           Axes axes)
{
    silence();
    Id f = openFile(path);
    const std::vector<Hdf5DatasetInfo> all = listOpen(path, f.get());
    const std::string expected = axes == Axes::ZYX
                                     ? "expected a 3-D numeric dataset of shape (nz, ny, nx)"
                                     : "expected a 3-D numeric dataset of shape (nx, ny, nz)";
    Hdf5DatasetInfo info;
    if (dataset.empty()) {
        std::vector<Hdf5DatasetInfo> volumes;
        std::copy_if(all.begin(), all.end(), std::back_inserter(volumes), &isVolume);
        if (volumes.empty())
            throw Error(path,
                        "holds no 3-D numeric dataset (found " + listText(all) + "): " + expected);
        if (volumes.size() > 1)
            throw Error(path, "holds " + std::to_string(volumes.size()) + " 3-D datasets ("
                                  + listText(volumes)
                                  + "): expected --dataset NAME naming one of them");
        info = volumes[0];
    } else {
        const std::string name = dataset[0] == '/' ? dataset : "/" + dataset;
        auto it = std::find_if(all.begin(), all.end(),
                               [&](const Hdf5DatasetInfo& d) { return d.name == name; });
        if (it == all.end())
            throw Error(path, "has no dataset '" + dataset + "': found " + listText(all));
        info = *it;
        if (!info.numeric)
            throw Error(path, "dataset " + name + " holds " + info.type + " values: " + expected
                                  + " (integer or float; h5py stores booleans as enum: convert "
                                    "them, e.g. a.astype('u1'))");
        if (info.shape.size() != 3)
            throw Error(path, "dataset " + name + " is " + std::to_string(info.shape.size())
                                  + "-D, of shape " + shapeText(info.shape) + ": " + expected);
    }
    for (std::uint64_t d : info.shape)
        if (d == 0)
            throw Error(path, "dataset " + info.name + " is empty, of shape "
                                  + shapeText(info.shape) + ": " + expected);
    Id dapl = accessProperties(f.get(), info.name);
    const hid_t ds = H5Dopen2(f.get(), info.name.c_str(), dapl.get());
    if (ds < 0)
        throw Error(path, "cannot open dataset " + info.name + h5Error()
                              + ": the file is truncated or corrupt");
    return std::unique_ptr<Hdf5Volume>(new Volume(path, std::move(f), ds, axes, info));
}

} // namespace detail
} // namespace splinevdb
