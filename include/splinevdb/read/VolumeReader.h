/// @file VolumeReader.h
/// @brief Reading a dense volume from any supported file format (raw, .npy, .npz, NRRD, NIfTI,
/// MetaImage, TIFF, DICOM, HDF5, VTK ImageData).
#pragma once

#include <splinevdb/grid/DenseVolume.h>
#include <splinevdb/read/ArrayLayout.h>
#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/read/RawReader.h>

#include <openvdb/math/Vec3.h>
#include <openvdb/util/NullInterrupter.h>

#include <array>
#include <cstdint>
#include <optional>
#include <string>

namespace splinevdb {

/// @brief World coordinate convention of the output grid.
/// @details RAS: +x right, +y anterior, +z superior (NIfTI, 3D Slicer's internal space; the
/// default). LPS: +x left, +y posterior, +z superior (DICOM, ITK, MetaImage, most NRRD). File: the
/// file's own coordinates, unchanged. Inputs that state no convention (raw, npy) keep their
/// coordinates whatever is chosen.
enum class WorldConvention {
    Ras, ///< right-anterior-superior (default)
    Lps, ///< left-posterior-superior
    File ///< whatever the file uses, unchanged
};

/// @brief Parses "ras|lps|file"; throws splinevdb::Error listing the valid names.
WorldConvention parseWorldConvention(const std::string& name);
/// @brief Name of a convention: "ras", "lps" or "file".
const char* worldConventionName(WorldConvention w);

/// @brief What readVolume() needs to know about an input file.
struct ReadOptions {
    std::string format; ///< "raw", "npy", "npz", "nrrd", "nifti", "metaimage", "tiff", "dicom",
                        ///< "hdf5", "vti", or "" to choose from the file
    std::optional<std::array<std::uint64_t, 3>> dims; ///< raw only, required: samples along x, y, z
    std::optional<ScalarType> type;                   ///< raw only, required: element type
    std::optional<Endian> endian;                     ///< raw only: byte order (default little)
    std::optional<std::uint64_t> offset;   ///< raw only: header bytes to skip (default 0)
    Axes axes = Axes::ZYX;                 ///< array index order (raw, npy, npz and HDF5)
    std::optional<openvdb::Vec3d> spacing; ///< voxel spacing (default 1,1,1)
    std::optional<double>
        sliceSpacing; ///< TIFF stacks: z spacing, x and y from the pages' resolution tags
    std::optional<openvdb::Vec3d>
        origin; ///< world position of voxel (0,0,0)'s centre (default 0 or the file's)
    /// world convention of the result (files that state theirs)
    WorldConvention world = WorldConvention::Ras;
    VolumeSelect select; ///< frame / channel of a 4-D input (.vti: channel = component)
    std::string array;   ///< .npz, .vti: the array to read ("" = the only one; .vti: point data)
    std::string series;  ///< DICOM: the series instance UID ("" = the only series)
    std::string dataset; ///< HDF5: the dataset's path, e.g. "/scan/ct" ("" = the only 3-D dataset)
};

/// @brief The format readVolume() would use for @a path: @a format if given, else from
/// the extension (.npy; .nrrd .nhdr; .nii .nii.gz .hdr; .mha .mhd; .vti; .h5 .hdf5 .hdf .he5 .nc;
/// .raw .bin .dat .img), the magic bytes ("<VTKFile" in the first 1 KB: vti), or "raw" when @a
/// rawHint.
/// @throws splinevdb::Error when it cannot tell, or for an unknown format name.
std::string volumeFormat(const std::string& path, const std::string& format, bool rawHint = false);

/// @brief Reads @a path as a DenseVolume with the geometry of @a opt.
/// @throws splinevdb::Error naming the file: unknown format, raw options given for
/// .npy input, missing raw dims/type, invalid geometry, or any reader error.
DenseVolume readVolume(const std::string& path, const ReadOptions& opt,
                       openvdb::util::NullInterrupter* interrupter = nullptr);

} // namespace splinevdb
