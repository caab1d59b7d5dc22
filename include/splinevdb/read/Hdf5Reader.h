/// @file Hdf5Reader.h
/// @brief Reading a 3-D numeric dataset of an HDF5 file (NetCDF-4 files included) into a
/// DenseVolume.
/// @details The array convention is that of .npy: the last dimension varies fastest; with Axes::ZYX
/// (the default) shape (nz, ny, nx) and element [k][j][i] is voxel (i,j,k), with Axes::XYZ shape
/// (nx, ny, nz). Every integer and float type is read (chunked, gzip/szip/shuffle-filtered datasets
/// included), as float; 64-bit integers beyond 2^24 lose precision, float64 values beyond the float
/// range are refused. The geometry comes from the dataset's attributes when present: `spacing`
/// (else `element_size_um`, which also sets the units to "um") and `origin`, three numbers each in
/// the dataset's dimension order (as its shape: (z, y, x) for ZYX); otherwise spacing 1, origin 0.
/// The HDF5 library lives in a plugin (libsplinevdb_hdf5.so) loaded on first use.
/// @code
/// splinevdb::Hdf5Options o;
/// o.dataset = "/scan/ct"; // "" takes the file's only 3-D dataset
/// splinevdb::DenseVolume v = splinevdb::readHdf5("ct.h5", o);
/// for (const auto& d : splinevdb::listHdf5Datasets("ct.h5")) std::cout << d.name << "\n";
/// @endcode
#pragma once

#include <splinevdb/grid/DenseVolume.h>
#include <splinevdb/read/ArrayLayout.h>

#include <openvdb/util/NullInterrupter.h>

#include <cstdint>
#include <string>
#include <vector>

namespace splinevdb {

/// @brief A dataset of an HDF5 file as listHdf5Datasets() reports it.
struct Hdf5DatasetInfo {
    std::string name;                 ///< full path, e.g. "/group/data"
    std::vector<std::uint64_t> shape; ///< dimensions as stored (slowest first)
    std::string type;     ///< "u8", "i16", "f32", "f64", "i64", "f16", ... or the class of a
                          ///< non-numeric type ("string", "compound", ...)
    bool numeric = false; ///< an integer or float type readHdf5() can read
};

/// @brief Options of readHdf5().
struct Hdf5Options {
    /// full path of the dataset; "" = the only 3-D numeric dataset of the file
    std::string dataset;
    Axes axes = Axes::ZYX; ///< how the dataset is indexed (default: shape (nz, ny, nx))
};

/// @brief Every dataset of @a path (hard links, depth first, by name).
/// @throws splinevdb::Error naming the file when it is not a readable HDF5 file.
std::vector<Hdf5DatasetInfo> listHdf5Datasets(const std::string& path);

/// @brief Reads a 3-D dataset of @a path as a dense x-fastest volume with the geometry of its
/// attributes.
/// @details sourceFormat is "hdf5", sourceType the element type name.
/// @throws splinevdb::Error naming the file: not HDF5, truncated or corrupt, no such dataset,
/// several 3-D datasets and none named (the message lists them), not 3-D, not numeric, malformed
/// attributes.
DenseVolume readHdf5(const std::string& path, const Hdf5Options& opt = {},
                     openvdb::util::NullInterrupter* interrupter = nullptr);

} // namespace splinevdb
