// Private to the DICOM plugin: the walk of a DICOM file's element structure that every file
// passes before gdcm::Reader parses it (GDCM keeps its assert()s, which abort on malformed data
// sets), and the attributes of the volume that the walk reads.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace splinevdb {
namespace detail {
namespace dicom {

/// What walkHeader learns of a file.
struct Header {
    std::string transferSyntax, sopClass, seriesUid, photometric;
    bool explicitVr = true, bigEndian = false;
    std::uint64_t fileSize = 0;
    unsigned rows = 0, columns = 0, samples = 1, bitsAllocated = 0, bitsStored = 0, highBit = 0,
             pixelRep = 0;
    bool hasRows = false, hasColumns = false, hasBitsAllocated = false, hasBitsStored = false,
         hasHighBit = false;
    std::optional<std::string> numberOfFrames;
    std::vector<double> position, orientation, pixelSpacing, gridOffsets;
    std::optional<double> slope, intercept, doseScaling;
    bool pixelData = false, floatPixelData = false, encapsulated = false, functionalGroups = false;
    /// the value length (native) or the fragments' bytes (encapsulated)
    std::uint64_t pixelBytes = 0;
};

/// A file checked for what the volume needs; why is non-empty when it cannot be used.
struct Checked {
    Header h;
    std::uint64_t frames = 1;
    std::string why;
    bool image = false; ///< a DICOM image (false: not DICOM, a DICOMDIR, or no pixel data)
};

/// True when @a file is named .dcm or .dicom, or holds the "DICM" marker at byte 128.
bool looksLikeDicom(const std::string& file);

/// Walks @a file's element structure without trusting any length (each element, item and
/// fragment must lie inside its parent; sequences nest at most 16 deep) and checks that it is a
/// grey-scale image whose pixel data can hold Rows x Columns x frames; Checked::why says what is
/// wrong otherwise. Never throws for a bad file.
Checked checkFile(const std::string& file);

} // namespace dicom
} // namespace detail
} // namespace splinevdb
