// DICOM series via GDCM: a directory of slices, sorted along the slice normal (the DICOM plugin's
// code, see src/detail/DicomPlugin.h).
#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/util/Error.h>

#include "../detail/DicomPlugin.h"

#include <gdcmDirectory.h>
#include <gdcmImage.h>
#include <gdcmImageReader.h>
#include <gdcmPixelFormat.h>
#include <gdcmScanner.h>
#include <gdcmTag.h>

#include <openvdb/math/Vec3.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <sstream>

namespace splinevdb {

namespace {

const gdcm::Tag kSeriesUid(0x0020, 0x000e);
const gdcm::Tag kSeriesDescription(0x0008, 0x103e);

std::string trimUid(const char* v)
{
    std::string s = v ? v : "";
    while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
    return s;
}

std::map<std::string, std::vector<std::string>> scanSeries(const std::string& dir)
{
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec)) throw Error(dir, "is not a directory: expected a directory of DICOM slices");
    gdcm::Directory d;
    d.Load(dir, false);
    gdcm::Scanner scanner;
    scanner.AddTag(kSeriesUid);
    if (!scanner.Scan(d.GetFilenames())) throw Error(dir, "cannot scan the directory for DICOM files");
    std::map<std::string, std::vector<std::string>> series;
    for (const std::string& f : d.GetFilenames()) {
        if (!scanner.IsKey(f.c_str())) continue;
        const char* uid = scanner.GetValue(f.c_str(), kSeriesUid);
        if (!uid) continue;
        series[trimUid(uid)].push_back(f);
    }
    if (series.empty()) throw Error(dir, "holds no DICOM image files: expected a directory of DICOM slices");
    return series;
}

} // namespace

namespace detail {

std::vector<std::pair<std::string, std::size_t>> gdcmListDicomSeries(const std::string& dir)
{
    std::vector<std::pair<std::string, std::size_t>> out;
    for (const auto& s : scanSeries(dir)) out.emplace_back(s.first, s.second.size());
    return out;
}

DenseVolume gdcmReadDicomSeries(const std::string& dir, const std::string& seriesUid,
                                openvdb::util::NullInterrupter* interrupter)
{
    const auto series = scanSeries(dir);
    std::string list;
    for (const auto& s : series) list += "\n  " + s.first + " (" + std::to_string(s.second.size()) + " files)";
    const std::vector<std::string>* files = nullptr;
    if (seriesUid.empty()) {
        if (series.size() > 1)
            throw Error(dir, "holds " + std::to_string(series.size()) + " DICOM series: expected --series UID, one of:" + list);
        files = &series.begin()->second;
    } else {
        auto it = series.find(seriesUid);
        if (it == series.end()) throw Error(dir, "has no DICOM series " + seriesUid + ": expected one of:" + list);
        files = &it->second;
    }

    struct Slice {
        std::string file;
        openvdb::Vec3d pos, row, col;
        double along = 0.0;
        std::vector<float> values;
    };
    std::vector<Slice> slices;
    unsigned nx = 0, ny = 0;
    double sx = 1.0, sy = 1.0;
    std::string typeName;
    if (interrupter) interrupter->start(("reading " + dir).c_str());
    struct End { openvdb::util::NullInterrupter* i; ~End() { if (i) i->end(); } } end{interrupter};
    for (const std::string& f : *files) {
        if (interrupter && interrupter->wasInterrupted(int(100 * slices.size() / files->size())))
            throw Error(dir, "interrupted while reading");
        gdcm::ImageReader reader;
        reader.SetFileName(f.c_str());
        if (!reader.Read()) throw Error(f, "cannot read as a DICOM image");
        const gdcm::Image& img = reader.GetImage();
        const unsigned* d = img.GetDimensions();
        if (img.GetNumberOfDimensions() != 2 && !(img.GetNumberOfDimensions() == 3 && d[2] == 1))
            throw Error(f, "is a multi-frame DICOM image: expected one slice per file");
        const gdcm::PixelFormat& pf = img.GetPixelFormat();
        if (pf.GetSamplesPerPixel() != 1) throw Error(f, "has " + std::to_string(pf.GetSamplesPerPixel()) + " samples per pixel: expected grey-scale");
        if (slices.empty()) {
            nx = d[0], ny = d[1];
            sx = img.GetSpacing(0), sy = img.GetSpacing(1);
            typeName = pf.GetScalarTypeAsString();
        } else if (d[0] != nx || d[1] != ny) {
            throw Error(f, "is " + std::to_string(d[0]) + " x " + std::to_string(d[1]) + ": expected " + std::to_string(nx)
                               + " x " + std::to_string(ny) + " like the other slices of the series");
        }
        Slice s;
        s.file = f;
        const double* o = img.GetOrigin();
        const double* c = img.GetDirectionCosines();
        s.pos = openvdb::Vec3d(o[0], o[1], o[2]);
        s.row = openvdb::Vec3d(c[0], c[1], c[2]);
        s.col = openvdb::Vec3d(c[3], c[4], c[5]);
        std::vector<char> buf(img.GetBufferLength());
        if (!img.GetBuffer(buf.data())) throw Error(f, "cannot decode the pixel data");
        const std::size_t n = std::size_t(nx) * ny;
        s.values.resize(n);
        const double slope = img.GetSlope(), inter = img.GetIntercept();
        auto put = [&](auto tag) {
            using T = decltype(tag);
            if (buf.size() < n * sizeof(T)) throw Error(f, "pixel data is shorter than Rows x Columns");
            for (std::size_t m = 0; m < n; ++m) {
                T v;
                std::memcpy(&v, buf.data() + m * sizeof(T), sizeof(T));
                s.values[m] = float(double(v) * slope + inter);
            }
        };
        switch (pf.GetScalarType()) {
        case gdcm::PixelFormat::UINT8: put(std::uint8_t()); break;
        case gdcm::PixelFormat::INT8: put(std::int8_t()); break;
        case gdcm::PixelFormat::UINT16: put(std::uint16_t()); break;
        case gdcm::PixelFormat::INT16: put(std::int16_t()); break;
        case gdcm::PixelFormat::UINT32: put(std::uint32_t()); break;
        case gdcm::PixelFormat::INT32: put(std::int32_t()); break;
        case gdcm::PixelFormat::FLOAT32: put(float()); break;
        case gdcm::PixelFormat::FLOAT64: put(double()); break;
        default: throw Error(f, std::string("pixel type ") + pf.GetScalarTypeAsString() + " is not supported");
        }
        slices.push_back(std::move(s));
    }

    // Sort along the normal; spacing from positions; check orientation, gaps and gantry tilt.
    const openvdb::Vec3d row = slices[0].row, col = slices[0].col;
    openvdb::Vec3d normal = row.cross(col);
    if (!(normal.length() > 0.5)) throw Error(slices[0].file, "has no valid ImageOrientationPatient");
    normal.normalize();
    for (Slice& s : slices) {
        if ((s.row - row).length() > 1e-4 || (s.col - col).length() > 1e-4)
            throw Error(s.file, "has a different ImageOrientationPatient from the rest of the series: expected one orientation");
        s.along = s.pos.dot(normal);
    }
    std::sort(slices.begin(), slices.end(), [](const Slice& a, const Slice& b) { return a.along < b.along; });
    double sz = 1.0;
    openvdb::Vec3d step = normal;
    if (slices.size() > 1) {
        sz = (slices.back().along - slices.front().along) / double(slices.size() - 1);
        if (!(sz > 1e-6)) throw Error(dir, "slices share one position: expected distinct ImagePositionPatient values");
        for (std::size_t n = 1; n < slices.size(); ++n) {
            const double gap = slices[n].along - slices[n - 1].along;
            if (gap < 1e-6) throw Error(slices[n].file, "has the same position as " + slices[n - 1].file + ": duplicate slice");
            if (std::abs(gap - sz) > 0.01 * sz + 1e-3) {
                std::ostringstream m;
                m << "slice gap " << gap << " mm between " << slices[n - 1].file << " and this slice differs from the mean "
                  << sz << " mm: a slice is missing or the spacing is not uniform";
                throw Error(slices[n].file, m.str());
            }
        }
        step = (slices.back().pos - slices.front().pos) / double(slices.size() - 1);
        const openvdb::Vec3d off = step - normal * step.dot(normal);
        if (off.length() > 1e-3 * sz + 1e-4) {
            std::ostringstream m;
            m << "slice positions step " << step << " is not along the slice normal " << normal
              << " (gantry tilt or sheared series): not supported";
            throw Error(dir, m.str());
        }
    }

    DenseVolume vol;
    vol.sourceFile = dir;
    vol.sourceFormat = "dicom";
    vol.sourceType = typeName;
    vol.dims = {{nx, ny, slices.size()}};
    vol.values.reserve(vol.size());
    for (const Slice& s : slices) vol.values.insert(vol.values.end(), s.values.begin(), s.values.end());
    VolumeGeometry& g = vol.geometry;
    g.spacing = openvdb::Vec3d(sx > 0 ? sx : 1.0, sy > 0 ? sy : 1.0, sz);
    for (int r = 0; r < 3; ++r) g.direction(r, 0) = row[r], g.direction(r, 1) = col[r], g.direction(r, 2) = normal[r];
    g.origin = slices.front().pos;
    vol.space = "LPS";
    vol.units = "mm";
    return vol;
}

} // namespace detail
} // namespace splinevdb
