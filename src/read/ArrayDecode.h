// Private helpers shared by the readers: decoding a block of file elements into floats.
#pragma once

#include <splinevdb/read/ArrayLayout.h>

#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/read/VolumeReader.h>
#include <splinevdb/read/VtkImageReader.h>

#include <openvdb/util/NullInterrupter.h>

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace splinevdb {
namespace detail {

/// "X x Y x Z" for messages.
std::string dimsText(const std::array<std::uint64_t, 3>& d);

/// Size of @a path in bytes; throws Error when it is missing, a directory or unreadable.
std::uint64_t fileSize(const std::string& path);

/// The most bytes a deflate (zlib, gzip) stream of @a packed bytes can expand to: deflate's
/// largest ratio is 1032:1 (a 258-byte match coded in 2 bits), plus a small allowance for the
/// stream's header and trailer.
std::uint64_t deflateExpansionBound(std::uint64_t packed);

/// Throws Error naming @a path unless @a packed bytes of deflate data can expand to @a need bytes;
/// @a what says which data (e.g. "the zlib data after the header"), @a header what the size came
/// from.
void checkDeflateCanHold(const std::string& path, std::uint64_t packed, std::uint64_t need,
                         const std::string& what, const std::string& header);

/// Reads nx*ny*nz elements of @a type at byte @a offset of @a path and returns them as floats,
/// x fastest. @a zFastest says the file holds them z fastest (index z + nz*(y + ny*x)).
/// The caller has checked the counts and the file size.
std::vector<float> decodeArray(const std::string& path, std::uint64_t offset, ScalarType type,
                               Endian endian, const std::array<std::uint64_t, 3>& dims,
                               bool zFastest, openvdb::util::NullInterrupter* interrupter);

/// Converts @a count elements of @a type at @a src (byte order @a endian) to floats at @a dst.
/// F64 values beyond the float range throw Error naming @a path and the element number.
void decodeBuffer(const std::string& path, const unsigned char* src, std::size_t count,
                  ScalarType type, Endian endian, float* dst);

/// @brief An uncompressed block of scalar samples in one file, x fastest, at a byte offset.
struct RawPayload {
    std::string file;                 ///< the file holding the samples
    std::uint64_t offset = 0;         ///< byte offset of the first sample
    ScalarType type = ScalarType::U8; ///< element type in the file
    Endian endian = Endian::Little;   ///< byte order in the file
};

/// @brief readNrrd() without the data: the header's volume (no values) and, when the samples are
/// one raw-encoded x-fastest block of 3-D scalars, where they lie.
DenseVolume readNrrdHeader(const std::string& path, const VolumeSelect& sel,
                           std::optional<RawPayload>& payload);

/// @brief readMetaImage() without the data: the header's volume (no values) and, when the samples
/// are one uncompressed single-channel block (LOCAL or one data file), where they lie.
DenseVolume readMetaImageHeader(const std::string& path, const VolumeSelect& sel,
                                std::optional<RawPayload>& payload);

/// @brief readVti() without the data: the volume (no values) and, when the array is one
/// uncompressed raw appended block of scalars of a ScalarType, where it lies; nullopt for other
/// layouts.
DenseVolume readVtiHeader(const std::string& path, const VtiOptions& opt,
                          std::optional<RawPayload>& payload);

/// @brief When readVolume(@a path, @a opt) would read one uncompressed x-fastest block (raw, NRRD,
/// MetaImage, .vti), fills @a meta with the volume it would return, without values, and returns the
/// block; otherwise nullopt.
std::optional<RawPayload> streamableVolume(const std::string& path, const ReadOptions& opt,
                                           DenseVolume& meta);

/// @brief Reads a TIFF stack as readTiffStack() does, handing each slice (nx*ny floats, x fastest)
/// and its z to @a slice instead of keeping it; fills @a vol's provenance and dims (nx, ny as soon
/// as the first page is open).
void readTiffSlices(const std::string& path, const VolumeSelect& sel,
                    openvdb::util::NullInterrupter* interrupter, DenseVolume& vol,
                    const std::function<void(const float*, std::size_t)>& slice);

/// @brief Sets the geometry of TIFF stack @a vol as readVolume() does: @a given when
/// ReadOptions::spacing is set, else the pages' x/y spacing with ReadOptions::sliceSpacing as z.
/// @throws splinevdb::Error without tags.
void tiffGeometry(DenseVolume& vol, const ReadOptions& opt, const VolumeGeometry& given);

} // namespace detail
} // namespace splinevdb
