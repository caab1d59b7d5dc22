// libFuzzer target: the HDF5 plugin (the HDF5 library's parse of the superblock, object headers,
// B-trees and filters, then the reader's checks) on a temp .h5 file: the dataset list and the read.
#include "FuzzSupport.h"
#include <splinevdb/read/Hdf5Reader.h>
#include <exception>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = fuzzsupport::writeTemp(data, size, ".h5");
    try {
        splinevdb::listHdf5Datasets(path);
    } catch (const std::exception&) {}
    try {
        splinevdb::readHdf5(path);
    } catch (const std::exception&) {}
    return 0;
}
