// TIFF stacks: one multi-page file, or a directory / glob of slices in natural order, read through
// the OpenImageIO plugin (src/plugin/ImagePlugin.h, TiffStackReaderOiio.cpp).
#include "ArrayDecode.h"
#include "../plugin/ImagePlugin.h"

#include <splinevdb/read/MedicalReaders.h>

namespace splinevdb {

void detail::readTiffSlices(const std::string& path, const VolumeSelect& sel, openvdb::util::NullInterrupter* interrupter,
                            DenseVolume& vol, const std::function<void(const float*, std::size_t)>& slice)
{
    imagePlugin().readTiffSlices(path, sel, interrupter, vol, slice);
}

DenseVolume readTiffStack(const std::string& path, const VolumeSelect& sel, openvdb::util::NullInterrupter* interrupter)
{
    DenseVolume vol;
    detail::readTiffSlices(path, sel, interrupter, vol, [&vol](const float* v, std::size_t) {
        vol.values.insert(vol.values.end(), v, v + vol.dims[0] * vol.dims[1]);
    });
    return vol;
}

} // namespace splinevdb
