// DICOM via GDCM: a directory of slices sorted along the slice normal, or one multi-frame file
// (the DICOM plugin's code, see src/read/DicomPlugin.h).
//
// GDCM (as Debian builds it) keeps its assert()s: a malformed data set, or a well-formed one that
// its image code does not expect (an RT Dose without NumberOfFrames), aborts the process. So every
// file is first walked here (walkHeader): the element structure down to the last pixel data
// fragment, and the attributes the volume needs. Only a file whose structure is sound is parsed by
// gdcm::Reader, and GDCM's image code (ImageReader, ImageHelper) is never used: the geometry comes
// from the walked attributes, and GDCM only decodes the pixel data (gdcm::Image::GetBuffer) of an
// image whose size, sample format and pixel data length were checked first.
#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/util/Error.h>

#include "DicomPlugin.h"
#include "DicomHeader.h"

#include <gdcmByteValue.h>
#include <gdcmDataSet.h>
#include <gdcmDict.h>
#include <gdcmDicts.h>
#include <gdcmGlobal.h>
#include <gdcmImage.h>
#include <gdcmPhotometricInterpretation.h>
#include <gdcmPixelFormat.h>
#include <gdcmReader.h>
#include <gdcmTag.h>
#include <gdcmTrace.h>
#include <gdcmTransferSyntax.h>

#include <openvdb/math/Vec3.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>

#include <unistd.h>

namespace splinevdb {

namespace {

namespace fs = std::filesystem;
using detail::dicom::Checked;
using detail::dicom::checkFile;
using detail::dicom::Header;
using detail::dicom::looksLikeDicom;

/// GDCM's warnings and errors go to this stream instead of std::cerr; the last lines explain a
/// failed decode in the error message.
std::ostringstream& gdcmLog()
{
    static std::ostringstream log;
    static std::once_flag once;
    std::call_once(once, [] {
        gdcm::Trace::SetStream(log);
        gdcm::Trace::SetWarningStream(log);
        gdcm::Trace::SetErrorStream(log);
        gdcm::Trace::SetDebugStream(log);
        gdcm::Trace::DebugOff();
        gdcm::Trace::WarningOff();
    });
    return log;
}

/// The last non-empty line GDCM logged since the log was cleared ("" if none).
std::string lastGdcmMessage()
{
    std::istringstream in(gdcmLog().str());
    std::string line, last;
    while (std::getline(in, line))
        if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
    return last;
}

/// Redirects file descriptor 2 to a temporary file while it lives: GDCM's codecs (OpenJPEG's
/// message handlers among them) print some of their errors straight to stderr.
class StderrCapture
{
public:
    StderrCapture()
    {
        std::fflush(stderr);
        tmp_ = std::tmpfile();
        if (tmp_) saved_ = ::dup(2);
        if (saved_ >= 0 && ::dup2(::fileno(tmp_), 2) < 0) {
            ::close(saved_);
            saved_ = -1;
        }
    }
    StderrCapture(const StderrCapture&) = delete;
    StderrCapture& operator=(const StderrCapture&) = delete;
    ~StderrCapture() { release(); }

    /// Restores stderr; the last non-empty line written meanwhile ("" if none).
    std::string release()
    {
        std::string last;
        if (saved_ >= 0) {
            std::fflush(stderr);
            ::dup2(saved_, 2);
            ::close(saved_);
            saved_ = -1;
            std::rewind(tmp_);
            char line[512];
            while (std::fgets(line, sizeof line, tmp_)) {
                std::string l = line;
                while (!l.empty() && (l.back() == '\n' || l.back() == '\r')) l.pop_back();
                if (!l.empty()) last = l;
            }
        }
        if (tmp_) std::fclose(tmp_);
        tmp_ = nullptr;
        return last;
    }

private:
    std::FILE* tmp_ = nullptr;
    int saved_ = -1;
};

/// The files of @a dir by series, and the DICOM files that cannot be read (with why).
struct Scan {
    std::map<std::string, std::vector<std::string>> series;
    std::vector<std::pair<std::string, std::string>> skipped;
    std::map<std::string, std::vector<std::pair<std::string, std::string>>> badInSeries;
    bool subdirectories = false;
};

Scan scanDirectory(const std::string& dir)
{
    Scan s;
    std::vector<std::string> files;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
        std::error_code e2;
        if (e.is_regular_file(e2))
            files.push_back(e.path().string());
        else if (e.is_directory(e2))
            s.subdirectories = true;
    }
    if (ec) throw Error(dir, "cannot list the directory: " + ec.message());
    std::sort(files.begin(), files.end());
    for (const std::string& f : files) {
        const Checked c = checkFile(f);
        if (c.why.empty()) {
            if (c.h.seriesUid.empty())
                s.skipped.emplace_back(f, "has no SeriesInstanceUID (0020,000e)");
            else
                s.series[c.h.seriesUid].push_back(f);
        } else if (c.image && !c.h.seriesUid.empty()) {
            s.badInSeries[c.h.seriesUid].emplace_back(f, c.why);
            s.skipped.emplace_back(f, c.why);
        } else if (c.image || looksLikeDicom(f)) {
            s.skipped.emplace_back(f, c.why);
        }
    }
    return s;
}

std::string noSeriesMessage(const std::string& dir, const Scan& s)
{
    std::string m = "holds no readable DICOM image files";
    if (!s.skipped.empty())
        m += " (" + std::to_string(s.skipped.size()) + " DICOM file"
             + (s.skipped.size() == 1 ? "" : "s") + " skipped; "
             + fs::path(s.skipped[0].first).filename().string() + " " + s.skipped[0].second + ")";
    m += ": expected a directory of DICOM slices";
    if (s.subdirectories)
        m += " (its subdirectories may hold series: give one of them, e.g. " + dir + "/NAME)";
    return m;
}

/// One decoded frame set of a file: values (x fastest, then y, then frame) and its geometry.
struct Decoded {
    std::vector<float> values;
    openvdb::Vec3d pos, row, col;
    double sx = 1, sy = 1;
    bool hasPosition = false, hasSpacing = false;
};

/// Orientation, position and pixel spacing of the header into @a d, checked.
void sliceGeometry(const std::string& file, const Header& h, Decoded& d)
{
    if (h.orientation.size() == 6) {
        d.row = openvdb::Vec3d(h.orientation[0], h.orientation[1], h.orientation[2]);
        d.col = openvdb::Vec3d(h.orientation[3], h.orientation[4], h.orientation[5]);
    } else if (!h.orientation.empty()) {
        throw Error(file, "ImageOrientationPatient has " + std::to_string(h.orientation.size())
                              + " values: expected 6");
    } else {
        d.row = openvdb::Vec3d(1, 0, 0), d.col = openvdb::Vec3d(0, 1, 0);
    }
    if (h.position.size() == 3) {
        d.pos = openvdb::Vec3d(h.position[0], h.position[1], h.position[2]);
        d.hasPosition = true;
    } else if (!h.position.empty()) {
        throw Error(file, "ImagePositionPatient has " + std::to_string(h.position.size())
                              + " values: expected 3");
    }
    if (h.pixelSpacing.size() == 2) {
        // PixelSpacing is row spacing (between rows, along y), then column spacing (along x).
        d.sy = h.pixelSpacing[0], d.sx = h.pixelSpacing[1];
        if (!(d.sx > 0 && d.sy > 0)) throw Error(file, "PixelSpacing must be positive");
        d.hasSpacing = true;
    } else if (!h.pixelSpacing.empty()) {
        throw Error(file, "PixelSpacing has " + std::to_string(h.pixelSpacing.size())
                              + " values: expected 2");
    }
}

/// The raw samples of @a file's frames (BitsAllocated/8 bytes each, in host order): native
/// pixel data copied from the element, encapsulated pixel data decoded by GDCM.
std::vector<char> pixelBytes(const std::string& file, const Checked& c)
{
    const Header& h = c.h;
    gdcmLog().str("");
    gdcm::Reader reader;
    reader.SetFileName(file.c_str());
    if (!reader.Read()) {
        const std::string why = lastGdcmMessage();
        throw Error(file, "cannot be read as a DICOM file"
                              + (why.empty() ? std::string() : " (GDCM: " + why + ")"));
    }
    const gdcm::DataSet& ds = reader.GetFile().GetDataSet();
    const gdcm::Tag pixelTag(0x7fe0, 0x0010);
    if (!ds.FindDataElement(pixelTag)) throw Error(file, "holds no pixel data (7fe0,0010)");
    gdcm::Image img;
    img.SetNumberOfDimensions(c.frames > 1 ? 3 : 2);
    img.SetDimension(0, h.columns);
    img.SetDimension(1, h.rows);
    if (c.frames > 1) img.SetDimension(2, unsigned(c.frames));
    const unsigned stored = h.hasBitsStored ? h.bitsStored : h.bitsAllocated;
    const unsigned high = h.hasHighBit ? h.highBit : stored - 1;
    img.SetPixelFormat(gdcm::PixelFormat(1, std::uint16_t(h.bitsAllocated), std::uint16_t(stored),
                                         std::uint16_t(high), std::uint16_t(h.pixelRep)));
    img.SetPhotometricInterpretation(h.photometric == "MONOCHROME1"
                                         ? gdcm::PhotometricInterpretation::MONOCHROME1
                                         : gdcm::PhotometricInterpretation::MONOCHROME2);
    img.SetTransferSyntax(reader.GetFile().GetHeader().GetDataSetTransferSyntax());
    img.SetDataElement(ds.GetDataElement(pixelTag));
    const std::size_t n = std::size_t(h.rows) * h.columns * c.frames;
    const std::size_t bytes = h.bitsAllocated / 8;
    if (img.GetBufferLength() != n * bytes)
        throw Error(file, "GDCM sizes the pixels at " + std::to_string(img.GetBufferLength())
                              + " bytes: expected " + std::to_string(n * bytes));
    std::vector<char> buf(n * bytes);
    if (!h.encapsulated) {
        // Native samples are copied from the element in the file's byte order.
        const gdcm::ByteValue* bv = ds.GetDataElement(pixelTag).GetByteValue();
        if (!bv || std::uint64_t(bv->GetLength()) < buf.size())
            throw Error(file,
                        "holds "
                            + std::to_string(bv ? std::uint64_t(bv->GetLength()) : std::uint64_t(0))
                            + " bytes of pixel data: expected " + std::to_string(buf.size()));
        std::memcpy(buf.data(), bv->GetPointer(), buf.size());
        if (h.bigEndian) {
            // gdcm::Reader has already swapped an OW value in 16-bit words: undo that to get the
            // file's bytes, then reverse each sample.
            if (ds.GetDataElement(pixelTag).GetVR() & gdcm::VR::OW)
                for (std::size_t m = 0; m + 1 < buf.size(); m += 2) std::swap(buf[m], buf[m + 1]);
            if (bytes > 1)
                for (std::size_t m = 0; m < n; ++m)
                    std::reverse(&buf[m * bytes], &buf[m * bytes] + bytes);
        }
    } else {
        StderrCapture capture;
        const bool ok = img.GetBuffer(buf.data());
        const std::string printed = capture.release();
        if (!ok) {
            std::string why = lastGdcmMessage();
            if (!printed.empty()) why = printed + (why.empty() ? "" : "; " + why);
            throw Error(file, "cannot decode the pixel data (transfer syntax " + h.transferSyntax
                                  + ")" + (why.empty() ? std::string() : ": GDCM: " + why));
        }
    }
    return buf;
}

/// Samples to values: BitsStored-bit integers ending at HighBit; PixelRepresentation 1 is two's
/// complement of that width, sign-extended here (a JPEG 2000 stream may be marked unsigned); then
/// the rescale (or dose grid scaling).
void samplesToValues(const Header& h, const std::vector<char>& buf, std::vector<float>& values)
{
    const std::size_t bytes = h.bitsAllocated / 8;
    const std::size_t n = buf.size() / bytes;
    const unsigned stored = h.hasBitsStored ? h.bitsStored : h.bitsAllocated;
    const unsigned high = h.hasHighBit ? h.highBit : stored - 1;
    const double slope = h.slope ? *h.slope : h.doseScaling ? *h.doseScaling : 1.0;
    const double inter = h.intercept ? *h.intercept : 0.0;
    const unsigned shift = high + 1 - stored;
    const std::uint64_t mask = stored >= 64 ? ~std::uint64_t(0) : (std::uint64_t(1) << stored) - 1;
    const bool narrow = stored < 8 * bytes || shift > 0;
    values.resize(n);
    for (std::size_t m = 0; m < n; ++m) {
        std::uint64_t u = 0;
        if (bytes == 1)
            u = std::uint8_t(buf[m]);
        else if (bytes == 2) {
            std::uint16_t v;
            std::memcpy(&v, &buf[2 * m], 2);
            u = v;
        } else {
            std::uint32_t v;
            std::memcpy(&v, &buf[4 * m], 4);
            u = v;
        }
        double x;
        if (h.pixelRep == 1) {
            std::int64_t s;
            if (narrow) {
                const std::uint64_t b = (u >> shift) & mask;
                s = std::int64_t(b) - ((b >> (stored - 1)) & 1 ? std::int64_t(mask) + 1 : 0);
            } else {
                s = bytes == 1   ? std::int64_t(std::int8_t(u))
                    : bytes == 2 ? std::int64_t(std::int16_t(u))
                                 : std::int64_t(std::int32_t(u));
            }
            x = double(s);
        } else {
            x = double(shift > 0 ? (u >> shift) & mask : u);
        }
        values[m] = float(x * slope + inter);
    }
}

/// Reads @a file (already checked as @a c) with gdcm::Reader and decodes its pixels with GDCM.
Decoded decode(const std::string& file, const Checked& c)
{
    Decoded d;
    sliceGeometry(file, c.h, d);
    samplesToValues(c.h, pixelBytes(file, c), d.values);
    return d;
}

std::string name(const std::string& file) { return fs::path(file).filename().string(); }

/// One decoded slice of a series and its position along the slice normal.
struct Slice {
    std::string file;
    Decoded d;
    double along = 0.0;
};

/// Decodes the single-frame files of one series, checking that they share size and spacing.
/// @a nx, @a ny get the slices' size, @a typeName the sample type's name.
std::vector<Slice> readSlices(const std::string& dir, const std::vector<std::string>& files,
                              std::string& typeName, unsigned& nx, unsigned& ny,
                              openvdb::util::NullInterrupter* interrupter)
{
    std::vector<Slice> slices;
    for (const std::string& f : files) {
        if (interrupter && interrupter->wasInterrupted(int(100 * slices.size() / files.size())))
            throw Error(dir, "interrupted while reading");
        const Checked c = checkFile(f);
        if (!c.why.empty()) throw Error(f, c.why);
        if (c.frames != 1)
            throw Error(f, "is a multi-frame DICOM image (" + std::to_string(c.frames)
                               + " frames) in a series directory: expected one slice per file (or "
                                 "convert the file alone)");
        if (slices.empty()) {
            nx = c.h.columns, ny = c.h.rows;
            typeName = std::string(c.h.pixelRep ? "i" : "u") + std::to_string(c.h.bitsAllocated);
            checkVolumeFitsMemory(dir, std::uint64_t(nx) * ny * files.size(),
                                  std::to_string(nx) + " x " + std::to_string(ny) + " x "
                                      + std::to_string(files.size()));
        } else if (c.h.columns != nx || c.h.rows != ny) {
            throw Error(f, "is " + std::to_string(c.h.columns) + " x " + std::to_string(c.h.rows)
                               + ": expected " + std::to_string(nx) + " x " + std::to_string(ny)
                               + " like the other slices of the series");
        }
        Slice s;
        s.file = f;
        s.d = decode(f, c);
        if (!slices.empty()) {
            const Decoded& a = slices[0].d;
            if (s.d.hasSpacing != a.hasSpacing || std::abs(s.d.sx - a.sx) > 1e-4 * a.sx
                || std::abs(s.d.sy - a.sy) > 1e-4 * a.sy) {
                std::ostringstream m;
                m << "has PixelSpacing " << s.d.sy << "\\" << s.d.sx << " but "
                  << name(slices[0].file) << " has " << a.sy << "\\" << a.sx
                  << ": expected one pixel spacing for the series";
                throw Error(f, m.str());
            }
        }
        slices.push_back(std::move(s));
    }
    return slices;
}

/// Sorts @a slices along @a normal; checks orientation, positions, duplicates, gaps and gantry
/// tilt; returns the slice spacing.
double orderSlices(const std::string& dir, std::vector<Slice>& slices, const openvdb::Vec3d& normal)
{
    const openvdb::Vec3d row = slices[0].d.row, col = slices[0].d.col;
    for (Slice& s : slices) {
        if ((s.d.row - row).length() > 1e-4 || (s.d.col - col).length() > 1e-4)
            throw Error(s.file, "has a different ImageOrientationPatient from the rest of the "
                                "series: expected one orientation");
        if (slices.size() > 1 && !s.d.hasPosition)
            throw Error(
                s.file,
                "has no ImagePositionPatient: the slices of a series cannot be ordered without it");
        s.along = s.d.pos.dot(normal);
    }
    std::stable_sort(slices.begin(), slices.end(),
                     [](const Slice& a, const Slice& b) { return a.along < b.along; });
    if (slices.size() < 2) return 1.0;
    for (std::size_t n = 1; n < slices.size(); ++n)
        if (slices[n].along - slices[n - 1].along < 1e-6) {
            std::ostringstream m;
            m << "is a duplicate slice: it and " << name(slices[n - 1].file) << " are both at "
              << slices[n].along << " mm along the slice normal (position " << slices[n].d.pos
              << ")";
            throw Error(slices[n].file, m.str());
        }
    const double sz = (slices.back().along - slices.front().along) / double(slices.size() - 1);
    for (std::size_t n = 1; n < slices.size(); ++n) {
        const double gap = slices[n].along - slices[n - 1].along;
        if (std::abs(gap - sz) > 0.01 * sz + 1e-3) {
            std::ostringstream m;
            m << "slice gap " << gap << " mm between " << slices[n - 1].file
              << " and this slice differs from the mean " << sz
              << " mm: a slice is missing or the spacing is not uniform";
            throw Error(slices[n].file, m.str());
        }
    }
    const openvdb::Vec3d step =
        (slices.back().d.pos - slices.front().d.pos) / double(slices.size() - 1);
    const openvdb::Vec3d off = step - normal * step.dot(normal);
    if (off.length() > 1e-3 * sz + 1e-4) {
        std::ostringstream m;
        m << "slice positions step " << step << " is not along the slice normal " << normal
          << " (gantry tilt or sheared series): not supported";
        throw Error(dir, m.str());
    }
    return sz;
}

/// Sorts and stacks the single-frame files of one series.
DenseVolume stackSeries(const std::string& dir, const std::vector<std::string>& files,
                        openvdb::util::NullInterrupter* interrupter)
{
    std::string typeName;
    unsigned nx = 0, ny = 0;
    std::vector<Slice> slices = readSlices(dir, files, typeName, nx, ny, interrupter);
    const openvdb::Vec3d row = slices[0].d.row, col = slices[0].d.col;
    openvdb::Vec3d normal = row.cross(col);
    if (!(normal.length() > 0.5))
        throw Error(slices[0].file, "has no valid ImageOrientationPatient");
    normal.normalize();
    const double sz = orderSlices(dir, slices, normal);

    DenseVolume vol;
    vol.sourceFile = dir;
    vol.sourceFormat = "dicom";
    vol.sourceType = typeName;
    vol.dims = {{nx, ny, slices.size()}};
    vol.values.reserve(vol.size());
    for (const Slice& s : slices)
        vol.values.insert(vol.values.end(), s.d.values.begin(), s.d.values.end());
    VolumeGeometry& g = vol.geometry;
    g.spacing = openvdb::Vec3d(slices[0].d.sx, slices[0].d.sy, sz);
    for (int r = 0; r < 3; ++r)
        g.direction(r, 0) = row[r], g.direction(r, 1) = col[r], g.direction(r, 2) = normal[r];
    g.origin = slices.front().d.pos;
    vol.space = "LPS";
    vol.units = "mm";
    return vol;
}

/// One multi-frame file whose frames lie along the slice normal (GridFrameOffsetVector).
DenseVolume readMultiFrame(const std::string& file)
{
    const Checked c = checkFile(file);
    if (!c.why.empty()) throw Error(file, c.why);
    if (c.frames == 1)
        throw Error(file, "is a single DICOM slice: a DICOM series is read from the directory that "
                          "holds its slices "
                          "(convert DIR OUT.vdb)");
    if (c.h.functionalGroups || c.h.gridOffsets.empty())
        throw Error(file,
                    "is a multi-frame DICOM image with " + std::to_string(c.frames)
                        + " frames but no GridFrameOffsetVector (3004,000c): per-frame positions "
                          "(enhanced multi-frame functional groups) are not supported");
    checkVolumeFitsMemory(file, std::uint64_t(c.h.columns) * c.h.rows * c.frames,
                          std::to_string(c.h.columns) + " x " + std::to_string(c.h.rows) + " x "
                              + std::to_string(c.frames));
    Decoded d = decode(file, c);
    openvdb::Vec3d normal = d.row.cross(d.col);
    if (!(normal.length() > 0.5)) throw Error(file, "has no valid ImageOrientationPatient");
    normal.normalize();
    const std::vector<double>& o = c.h.gridOffsets;
    // Offsets are relative to ImagePositionPatient (the first is 0) or absolute along the normal.
    const double first = o[0];
    double dz = 1.0;
    if (o.size() > 1) {
        dz = (o.back() - o.front()) / double(o.size() - 1);
        if (!(std::abs(dz) > 1e-6))
            throw Error(file, "GridFrameOffsetVector puts all frames at one position");
        for (std::size_t k = 1; k < o.size(); ++k)
            if (std::abs((o[k] - o[k - 1]) - dz) > 0.01 * std::abs(dz) + 1e-3)
                throw Error(file, "GridFrameOffsetVector is not uniform (frames "
                                      + std::to_string(k - 1) + " and " + std::to_string(k)
                                      + "): not supported");
    }
    DenseVolume vol;
    vol.sourceFile = file;
    vol.sourceFormat = "dicom";
    vol.sourceType = std::string(c.h.pixelRep ? "i" : "u") + std::to_string(c.h.bitsAllocated);
    vol.dims = {{c.h.columns, c.h.rows, std::size_t(c.frames)}};
    vol.values = std::move(d.values);
    VolumeGeometry& g = vol.geometry;
    const openvdb::Vec3d along = normal * (dz < 0 ? -1.0 : 1.0);
    g.spacing = openvdb::Vec3d(d.sx, d.sy, std::abs(dz));
    for (int r = 0; r < 3; ++r)
        g.direction(r, 0) = d.row[r], g.direction(r, 1) = d.col[r], g.direction(r, 2) = along[r];
    g.origin = d.pos + normal * (first == 0.0 ? 0.0 : first - d.pos.dot(normal));
    vol.space = "LPS";
    vol.units = "mm";
    return vol;
}

} // namespace

namespace detail {

std::vector<std::pair<std::string, std::size_t>>
gdcmListDicomSeries(const std::string& dir,
                    std::vector<std::pair<std::string, std::string>>* skipped)
{
    std::error_code ec;
    if (!fs::is_directory(dir, ec))
        throw Error(dir, "is not a directory: expected a directory of DICOM slices");
    const Scan s = scanDirectory(dir);
    if (skipped) *skipped = s.skipped;
    if (s.series.empty() && s.skipped.empty()) throw Error(dir, noSeriesMessage(dir, s));
    std::vector<std::pair<std::string, std::size_t>> out;
    for (const auto& e : s.series) out.emplace_back(e.first, e.second.size());
    return out;
}

DenseVolume gdcmReadDicomSeries(const std::string& path, const std::string& seriesUid,
                                openvdb::util::NullInterrupter* interrupter)
{
    std::error_code ec;
    if (!fs::is_directory(path, ec)) {
        if (!fs::is_regular_file(path, ec))
            throw Error(path, "does not exist: expected a DICOM directory or multi-frame file");
        if (!seriesUid.empty())
            throw Error(path, "--series applies to DICOM directories: this is one file");
        return readMultiFrame(path);
    }
    const std::string& dir = path;
    const Scan scan = scanDirectory(dir);
    if (scan.series.empty()) throw Error(dir, noSeriesMessage(dir, scan));
    std::string list;
    for (const auto& s : scan.series)
        list += "\n  " + s.first + " (" + std::to_string(s.second.size()) + " files)";
    const std::vector<std::string>* files = nullptr;
    std::string uid;
    if (seriesUid.empty()) {
        if (scan.series.size() > 1)
            throw Error(dir, "holds " + std::to_string(scan.series.size())
                                 + " DICOM series: expected --series UID, one of:" + list);
        uid = scan.series.begin()->first;
        files = &scan.series.begin()->second;
    } else {
        auto it = scan.series.find(seriesUid);
        if (it == scan.series.end())
            throw Error(dir, "has no DICOM series " + seriesUid + ": expected one of:" + list);
        uid = it->first;
        files = &it->second;
    }
    auto bad = scan.badInSeries.find(uid);
    if (bad != scan.badInSeries.end()) throw Error(bad->second[0].first, bad->second[0].second);
    if (interrupter) interrupter->start(("reading " + dir).c_str());
    struct End {
        openvdb::util::NullInterrupter* i;
        ~End()
        {
            if (i) i->end();
        }
    } end{interrupter};
    return stackSeries(dir, *files, interrupter);
}

} // namespace detail
} // namespace splinevdb
