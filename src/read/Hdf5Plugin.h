/// @file Hdf5Plugin.h
/// @brief (private) HDF5 datasets through the HDF5 C library, loaded on first use.
/// @details libhdf5 links libcurl, OpenSSL, Kerberos and LDAP (36 shared libraries): loaded at
/// every process start they would cost every command. The library therefore keeps its HDF5 code
/// (Hdf5ReaderHdf5.cpp) in a plugin, libsplinevdb_hdf5.so next to libsplinevdb.so, that
/// hdf5Plugin() dlopens the first time an HDF5 file is read. A static build links the same code
/// in directly (SPLINEVDB_HDF5_BUILTIN).
#pragma once

#include <splinevdb/grid/DenseVolume.h>
#include <splinevdb/read/Hdf5Reader.h>
#include <splinevdb/read/VolumeReader.h>

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace splinevdb {
namespace detail {

/// One 3-D numeric dataset, open for reading in z slabs.
class Hdf5Volume
{
public:
    virtual ~Hdf5Volume() = default;
    /// Reads slices k0 .. k0+nk-1 into @a dst: nx*ny*nk floats, x fastest. Throws Error naming the
    /// file (corrupt or truncated data, float64 values beyond the float range).
    virtual void readSlab(std::size_t k0, std::size_t nk, float* dst) = 0;

    DenseVolume meta;    ///< what readHdf5() returns, without the values
    std::string dataset; ///< full path of the dataset
};

/// The HDF5 implementations (defined in the plugin).
std::vector<Hdf5DatasetInfo> hdf5ListDatasets(const std::string& path);
std::unique_ptr<Hdf5Volume> hdf5OpenVolume(const std::string& path, const std::string& dataset,
                                           Axes axes);

/// The plugin's entry points.
struct Hdf5Plugin {
    int abi;
    std::vector<Hdf5DatasetInfo> (*listDatasets)(const std::string&);
    std::unique_ptr<Hdf5Volume> (*openVolume)(const std::string&, const std::string&, Axes);
};

/// Version of Hdf5Plugin; a plugin of another version is refused.
constexpr int kHdf5PluginAbi = 1;

/// The plugin, loaded once (thread-safe); throws Error naming the plugin file when it cannot be
/// loaded.
const Hdf5Plugin& hdf5Plugin();

/// Gives @a vol (read from dataset @a dataset of @a path) @a opt's spacing and origin in place of
/// its attributes' and checks the geometry. Throws Error naming the file.
void applyHdf5Geometry(const std::string& path, const std::string& dataset, const ReadOptions& opt,
                       DenseVolume& vol);

/// Opens @a path's dataset as readVolume(@a path, @a opt) reads it: @a opt's spacing and origin
/// replace the attributes'. Throws Error naming the file.
std::unique_ptr<Hdf5Volume> openHdf5Volume(const std::string& path, const ReadOptions& opt);

/// Whether readVolume would read @a path as an HDF5 file without complaint about the options.
bool hdf5Streamable(const std::string& path, const ReadOptions& opt);

} // namespace detail
} // namespace splinevdb

extern "C" const splinevdb::detail::Hdf5Plugin* splinevdb_hdf5_plugin();
