/// @file MedicalReaders.h
/// @brief Readers of self-describing medical volume formats: NRRD, NIfTI-1/2 and MetaImage.
///
/// Each reader returns the volume in the file's own world coordinates (geometry,
/// DenseVolume::space = "RAS", "LPS" or "" when the file does not say), with the
/// file's value scaling applied. readVolume() then maps it to the requested world convention.
/// @par Example
/// @code
/// splinevdb::VolumeSelect sel;
/// sel.frame = 0;                                   // a 4-D file: its first frame
/// splinevdb::DenseVolume v = splinevdb::readNifti("bold.nii.gz", sel);
/// for (const auto& [uid, files] : splinevdb::listDicomSeries("ct_dir/"))
///     std::cout << uid << ": " << files << " files\n";
/// @endcode
#pragma once

#include <splinevdb/grid/DenseVolume.h>

#include <openvdb/util/NullInterrupter.h>

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace splinevdb {

/// @brief Which 3-D volume to take from a 4-D (or 5-D) file.
struct VolumeSelect {
    std::optional<std::uint64_t>
        frame; ///< index along the time axis (NIfTI dim 4, NRRD time/list axis)
    std::optional<std::uint64_t> channel; ///< index along the vector/channel axis (NIfTI dim 5,
                                          ///< NRRD vector axis, MHA channels)
};

/// @brief Reads a NRRD file (.nrrd, or a detached .nhdr header; raw, gzip, bzip2 and ascii
/// encodings) via teem.
/// @throws splinevdb::Error naming the file.
DenseVolume readNrrd(const std::string& path, const VolumeSelect& sel = {},
                     openvdb::util::NullInterrupter* interrupter = nullptr);

/// @brief Reads a NIfTI-1 or NIfTI-2 file (.nii, .nii.gz, .hdr/.img) via libnifti2; sform preferred
/// over qform, scl_slope/scl_inter applied.
/// @throws splinevdb::Error naming the file.
DenseVolume readNifti(const std::string& path, const VolumeSelect& sel = {},
                      openvdb::util::NullInterrupter* interrupter = nullptr);

/// @brief Reads a MetaImage file (.mha, or .mhd with ElementDataFile = LOCAL, a file name or LIST;
/// zlib-compressed or not).
/// @throws splinevdb::Error naming the file.
DenseVolume readMetaImage(const std::string& path, const VolumeSelect& sel = {},
                          openvdb::util::NullInterrupter* interrupter = nullptr);

/// @brief The slice files of a TIFF stack in natural sort order ("s2" before "s10"): @a path
/// itself, the .tif/.tiff files of a directory, or the files matching a glob pattern.
std::vector<std::string> tiffStackFiles(const std::string& path);

/// @brief Reads a TIFF stack (a multi-page file, a directory or a glob of slices) via OpenImageIO;
/// page n is z = n.
/// @details TIFF states no slice spacing: the geometry's z spacing is 1, its x and y spacing come
/// from XResolution/YResolution when ResolutionUnit is inch or cm (units "mm"), else 1;
/// readVolume() requires ReadOptions::spacing, or ReadOptions::sliceSpacing with those tags.
/// @throws splinevdb::Error naming the file: unreadable pages, slices of different sizes or channel
/// counts.
DenseVolume readTiffStack(const std::string& path, const VolumeSelect& sel = {},
                          openvdb::util::NullInterrupter* interrupter = nullptr);

/// @brief Series instance UIDs of the DICOM image files in directory @a dir, with their file
/// counts.
/// @param skipped when given, receives the DICOM files that cannot be read (file, why): malformed
/// or truncated files, DICOMDIR indexes, files without pixel data, colour images. Files that are
/// not DICOM at all are ignored.
std::vector<std::pair<std::string, std::size_t>>
listDicomSeries(const std::string& dir,
                std::vector<std::pair<std::string, std::string>>* skipped = nullptr);

/// @brief Reads DICOM via GDCM: one series of directory @a path (slices sorted along the normal,
/// spacing from the positions), or @a path itself when it is a multi-frame file whose frames are
/// placed by GridFrameOffsetVector (RT Dose). Rescale slope/intercept (or DoseGridScaling) applied
/// (CT in HU), LPS geometry; PixelRepresentation 1 is sign-extended from BitsStored.
/// @details Every file's element structure is walked before GDCM parses it; refused: truncated or
/// malformed files, pixel data shorter than Rows x Columns x frames (compressed: more than 4096:1
/// over its fragments), colour, float pixel data, enhanced multi-frame, deflated files.
/// @param seriesUid the series to read; "" when the directory holds one series.
/// @throws splinevdb::Error naming the file for several series without a UID, missing/duplicate/
/// inconsistent slices (size, orientation, PixelSpacing), gantry tilt, a single-slice file.
DenseVolume readDicomSeries(const std::string& path, const std::string& seriesUid = "",
                            openvdb::util::NullInterrupter* interrupter = nullptr);

/// @brief Throws splinevdb::Error naming @a path when @a count float samples would not fit in this
/// machine's memory.
void checkVolumeFitsMemory(const std::string& path, std::uint64_t count,
                           const std::string& dimsText);

} // namespace splinevdb
