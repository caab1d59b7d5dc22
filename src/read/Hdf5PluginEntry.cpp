// The HDF5 plugin's entry point (compiled into libsplinevdb_hdf5.so, or into the library itself
// in a static build).
#include "Hdf5Plugin.h"

extern "C" const splinevdb::detail::Hdf5Plugin* splinevdb_hdf5_plugin()
{
    using namespace splinevdb::detail;
    static const Hdf5Plugin plugin{kHdf5PluginAbi, &hdf5ListDatasets, &hdf5OpenVolume};
    return &plugin;
}
