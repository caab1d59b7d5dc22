// NIfTI-1 and NIfTI-2 (.nii, .nii.gz, .hdr/.img) and Analyze 7.5 (.hdr/.img) via libnifti2.
#include "ArrayDecode.h"

#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/util/Error.h>

#include <nifti/nifti2_io.h>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

namespace splinevdb {

namespace {

struct NiftiDeleter {
    void operator()(nifti_image* n) const { nifti_image_free(n); }
};

bool niftiType(int dt, ScalarType& t, std::string& name)
{
    switch (dt) {
    case DT_UINT8:
        t = ScalarType::U8;
        break;
    case DT_INT8:
        t = ScalarType::I8;
        break;
    case DT_UINT16:
        t = ScalarType::U16;
        break;
    case DT_INT16:
        t = ScalarType::I16;
        break;
    case DT_UINT32:
        t = ScalarType::U32;
        break;
    case DT_INT32:
        t = ScalarType::I32;
        break;
    case DT_FLOAT32:
        t = ScalarType::F32;
        break;
    case DT_FLOAT64:
        t = ScalarType::F64;
        break;
    default:
        return false;
    }
    name = scalarTypeName(t);
    return true;
}

std::string unitsName(int code)
{
    switch (XYZT_TO_SPACE(code)) {
    case NIFTI_UNITS_METER:
        return "m";
    case NIFTI_UNITS_MM:
        return "mm";
    case NIFTI_UNITS_MICRON:
        return "um";
    default:
        return "";
    }
}

/// Captures what libnifti prints on stderr (it reports errors there even at debug level 0) so that
/// the failure reaches the user as one line; text() returns the captured message, trimmed.
class StderrCapture
{
public:
    StderrCapture()
    {
        std::fflush(stderr);
        mFile = std::tmpfile();
        if (!mFile) return;
        mSaved = dup(2);
        if (mSaved < 0 || dup2(fileno(mFile), 2) < 0) {
            if (mSaved >= 0) close(mSaved);
            mSaved = -1;
        }
    }
    ~StderrCapture()
    {
        restore();
        if (mFile) std::fclose(mFile);
    }
    StderrCapture(const StderrCapture&) = delete;
    StderrCapture& operator=(const StderrCapture&) = delete;
    /// Restores stderr and returns what was written meanwhile ("" if nothing), as one line.
    std::string text()
    {
        restore();
        std::string s;
        if (!mFile) return s;
        std::rewind(mFile);
        char buf[512];
        std::size_t n;
        while ((n = std::fread(buf, 1, sizeof(buf), mFile)) > 0 && s.size() < 4096)
            s.append(buf, n);
        std::string out;
        for (char c : s) {
            if (c == '\n' || c == '\r' || c == '\t') c = ' ';
            if (c == ' ' && (out.empty() || out.back() == ' ')) continue;
            out += c;
        }
        while (!out.empty() && out.back() == ' ') out.pop_back();
        if (out.rfind("** ERROR: ", 0) == 0) out = out.substr(10);
        return out;
    }

private:
    void restore()
    {
        if (mSaved < 0) return;
        std::fflush(stderr);
        dup2(mSaved, 2);
        close(mSaved);
        mSaved = -1;
    }
    std::FILE* mFile = nullptr;
    int mSaved = -1;
};

std::string withDetail(const std::string& msg, const std::string& detail)
{
    return detail.empty() ? msg : msg + " (libnifti: " + detail + ")";
}

template <typename T> T field(const unsigned char* h, std::size_t off, bool swap)
{
    unsigned char b[sizeof(T)];
    std::memcpy(b, h + off, sizeof(T));
    if (swap) std::reverse(b, b + sizeof(T));
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
}

std::string numberText(double v)
{
    char b[64];
    std::snprintf(b, sizeof(b), "%.10g", v);
    return b;
}

/// Checks that the image data file of header @a hname (@a hname itself for a @a single-file
/// .nii, NIfTI-2 when @a v2) holds @a voxels voxels of type @a t (named @a tname) from byte
/// @a voxOffset on, or, gzipped, can inflate to them. Throws Error naming the file.
void checkImageFileHolds(const std::string& path, const std::string& hname, bool single, bool v2,
                         double voxOffset, std::uint64_t voxels, ScalarType t,
                         const std::string& tname)
{
    // Uncompressed data: the voxels must fit between vox_offset and the end of the data file.
    std::unique_ptr<char, decltype(&std::free)> imgName(
        nifti_findimgname(path.c_str(), single
                                            ? (v2 ? NIFTI_FTYPE_NIFTI2_1 : NIFTI_FTYPE_NIFTI1_1)
                                            : (v2 ? NIFTI_FTYPE_NIFTI2_2 : NIFTI_FTYPE_NIFTI1_2)),
        &std::free);
    const std::string iname =
        single ? hname : (imgName ? std::string(imgName.get()) : std::string());
    if (iname.empty())
        throw Error(hname, "the NIfTI image file (.img) that goes with this header is missing");
    const std::uint64_t need = voxels > (std::uint64_t(1) << 60)
                                   ? std::numeric_limits<std::uint64_t>::max() / 2
                                   : voxels * std::uint64_t(scalarTypeSize(t));
    if (nifti_is_gzfile(iname.c_str())) {
        // libnifti allocates the voxels before it inflates them: the gzip data must be able to hold
        // them.
        detail::checkDeflateCanHold(
            iname, detail::fileSize(iname), std::uint64_t(std::min(voxOffset, 4e18)) + need,
            "the gzip file", "the NIfTI header's vox_offset, dims and datatype");
    } else {
        const std::uint64_t size = detail::fileSize(iname);
        if (double(size) < voxOffset + double(need))
            throw Error(iname, "holds " + std::to_string(size) + " bytes but NIfTI vox_offset "
                                   + numberText(voxOffset) + " plus " + std::to_string(need)
                                   + " bytes of voxels (" + std::to_string(voxels) + " of " + tname
                                   + ") need " + numberText(voxOffset + double(need))
                                   + ": the file is truncated or the header is wrong");
    }
}

/// Checks the fixed header fields libnifti trusts or reports only on stderr: sizeof_hdr, dim,
/// datatype and vox_offset against the file's size. Throws Error naming @a path; returns "nifti1",
/// "nifti2" or, for a NIfTI-1-sized header without the NIfTI magic ("n+1"/"ni1"), "analyze"
/// (Analyze 7.5), whose SPM `originator` (five 16-bit integers at byte 253, 1-based voxel indices)
/// is copied to @a originator.
std::string checkHeader(const std::string& path, std::array<std::int16_t, 3>& originator)
{
    std::unique_ptr<char, decltype(&std::free)> hdrName(nifti_findhdrname(path.c_str()),
                                                        &std::free);
    if (!hdrName)
        throw Error(path, "no NIfTI header found: expected a .nii, .nii.gz or .hdr/.img file");
    const std::string hname = hdrName.get();
    znzFile f = znzopen(hname.c_str(), "rb", nifti_is_gzfile(hname.c_str()));
    if (znz_isnull(f)) throw Error(hname, "cannot open the NIfTI header");
    unsigned char h[540];
    std::memset(h, 0, sizeof(h));
    const std::size_t got = znzread(h, 1, sizeof(h), f);
    znzclose(f);
    if (got < 4)
        throw Error(hname, "the NIfTI header is cut short: " + std::to_string(got)
                               + " bytes, expected 348 (NIfTI-1) or 540 (NIfTI-2)");
    const std::int32_t le = field<std::int32_t>(h, 0, false), be = field<std::int32_t>(h, 0, true);
    const bool v2 = le == 540 || be == 540;
    const bool swap = v2 ? be == 540 : be == 348;
    if (le != 348 && be != 348 && !v2)
        throw Error(hname, "not a NIfTI file: sizeof_hdr is " + std::to_string(le)
                               + ", expected 348 (NIfTI-1) or 540 (NIfTI-2)");
    const std::size_t hsize = v2 ? 540 : 348;
    if (got < hsize)
        throw Error(hname, "the NIfTI header is cut short: " + std::to_string(got)
                               + " bytes, expected " + std::to_string(hsize));
    std::int64_t dim[8];
    for (int k = 0; k < 8; ++k)
        dim[k] = v2 ? field<std::int64_t>(h, 16 + 8 * k, swap)
                    : field<std::int16_t>(h, 40 + 2 * k, swap);
    const int datatype = v2 ? field<std::int16_t>(h, 12, swap) : field<std::int16_t>(h, 70, swap);
    const double voxOffset =
        v2 ? double(field<std::int64_t>(h, 168, swap)) : double(field<float>(h, 108, swap));
    const std::string magic(reinterpret_cast<const char*>(h + (v2 ? 4 : 344)), 3);
    if (dim[0] < 1 || dim[0] > 7)
        throw Error(hname, "NIfTI dim[0] is " + std::to_string(dim[0])
                               + ": expected the number of dimensions, 1 to 7");
    std::uint64_t voxels = 1;
    for (int k = 1; k <= dim[0]; ++k) {
        if (dim[k] < 1)
            throw Error(hname, "NIfTI dim[" + std::to_string(k) + "] is " + std::to_string(dim[k])
                                   + ": expected a size >= 1");
        if (voxels > (std::uint64_t(1) << 62) / std::uint64_t(dim[k]))
            throw Error(hname, "NIfTI dims overflow 64 bits: the header is corrupt");
        voxels *= std::uint64_t(dim[k]);
    }
    ScalarType t;
    std::string tname;
    if (!niftiType(datatype, t, tname))
        throw Error(hname, "NIfTI datatype " + std::to_string(datatype) + " ('"
                               + nifti_datatype_string(datatype)
                               + "') is not supported: expected a scalar integer or float type");
    const bool single = magic == "n+1" || magic == "n+2";
    if (!std::isfinite(voxOffset) || voxOffset < 0 || (single && voxOffset < double(hsize)))
        throw Error(hname,
                    "NIfTI vox_offset is " + numberText(voxOffset)
                        + ": expected a finite byte offset >= " + std::to_string(single ? hsize : 0)
                        + (single ? " (the header size)" : ""));
    checkImageFileHolds(path, hname, single, v2, voxOffset, voxels, t, tname);
    if (v2) return "nifti2";
    if (magic == "n+1" || magic == "ni1") return "nifti1";
    for (int k = 0; k < 3; ++k)
        originator[std::size_t(k)] = field<std::int16_t>(h, std::size_t(253 + 2 * k), swap);
    return "analyze";
}

/// The array's dims (1-based as NIfTI's dim[]), checked; returns the "a x b x ..." text.
std::string checkedDims(const std::string& path, const nifti_image& nim, std::int64_t (&d)[8])
{
    const int ndim = int(nim.dim[0]);
    std::string sizes;
    std::uint64_t total = 1;
    for (int a = 1; a <= ndim && a <= 7; ++a) {
        d[a] = nim.dim[a] < 1 ? 1 : nim.dim[a];
        if (total > (std::uint64_t(1) << 62) / std::uint64_t(d[a]))
            throw Error(path, "NIfTI dims overflow 64 bits: the header is corrupt");
        total *= std::uint64_t(d[a]);
        sizes += (a > 1 ? " x " : "") + std::to_string(d[a]);
    }
    checkVolumeFitsMemory(path, total, sizes);
    for (int a = 6; a <= 7; ++a)
        if (d[a] > 1)
            throw Error(path, "NIfTI dims " + sizes + ": dimensions 6 and 7 are not supported");
    return sizes;
}

/// The index of the 3-D volume @a sel picks among the frames (dim 4) and channels (dim 5).
std::uint64_t pickVolume(const std::string& path, const std::int64_t (&d)[8],
                         const std::string& sizes, const VolumeSelect& sel)
{
    const std::uint64_t nt = std::uint64_t(d[4]), nu = std::uint64_t(d[5]);
    if (nt > 1 && !sel.frame)
        throw Error(path, "is 4-D: dimension 4 (time) holds " + std::to_string(nt)
                              + " frames (dims " + sizes
                              + "): expected --frame N to pick one, 0 <= N < "
                              + std::to_string(nt));
    if (nu > 1 && !sel.channel)
        throw Error(path, "is 5-D: dimension 5 holds " + std::to_string(nu) + " channels (dims "
                              + sizes + "): expected --channel N to pick one, 0 <= N < "
                              + std::to_string(nu));
    if (sel.frame && *sel.frame >= nt)
        throw Error(path, "frame " + std::to_string(*sel.frame) + " is out of range: the file has "
                              + std::to_string(nt) + " frame(s), expected 0 <= N < "
                              + std::to_string(nt));
    if (sel.channel && *sel.channel >= nu)
        throw Error(path, "channel " + std::to_string(*sel.channel)
                              + " is out of range: the file has " + std::to_string(nu)
                              + " channel(s), expected 0 <= N < " + std::to_string(nu));
    return sel.frame.value_or(0) + nt * sel.channel.value_or(0);
}

/// Reads the bytes of volume @a pick with znzlib (.gz inflated as read). Read here rather than by
/// nifti_image_load, which replaces NaN and Inf floats by 0 and so would hide them from the
/// non-finite policy.
std::vector<unsigned char> readVolumeBytes(const std::string& path, const nifti_image& nim,
                                           std::uint64_t pick, std::uint64_t bytes)
{
    const std::string iname = nim.iname ? std::string(nim.iname) : path;
    std::vector<unsigned char> raw(bytes);
    znzFile f = znzopen(iname.c_str(), "rb", nifti_is_gzfile(iname.c_str()));
    if (znz_isnull(f)) throw Error(iname, "cannot open the NIfTI image data for reading");
    const std::uint64_t start =
        std::uint64_t(std::max<std::int64_t>(0, nim.iname_offset)) + pick * bytes;
    const bool seeked = znzseek(f, long(start), SEEK_SET) >= 0;
    std::uint64_t got = 0;
    while (seeked && got < bytes) {
        const std::size_t chunk =
            std::size_t(std::min<std::uint64_t>(bytes - got, std::uint64_t(1) << 26));
        const std::size_t n = znzread(raw.data() + got, 1, chunk, f);
        if (n == 0) break;
        got += n;
    }
    znzclose(f);
    if (got != bytes)
        throw Error(
            iname,
            "cannot read the NIfTI data: the file is truncated or its data is unreadable (expected "
                + std::to_string(bytes) + " bytes of voxels from byte " + std::to_string(start)
                + ", read " + std::to_string(got) + ")");
    return raw;
}

/// The index-to-world affine: sform if set, else qform, else pixdim (NIfTI-1 method 1); world is
/// RAS. Analyze 7.5 (no NIfTI magic) is placed as nibabel and SPM place it: x flipped
/// (radiological storage), voxel spacing pixdim, and the voxel at the SPM originator (1-based) at
/// world 0 when that field is set and lies within (-dim, 2 dim) on every axis, else the volume's
/// centre.
nifti_dmat44 indexToWorld(const nifti_image& nim, bool analyze,
                          const std::array<std::int16_t, 3>& originator, const std::int64_t (&d)[8])
{
    nifti_dmat44 m;
    std::memset(&m, 0, sizeof(m));
    if (analyze) {
        const double zoom[3] = {nim.dx > 0 ? nim.dx : 1.0, nim.dy > 0 ? nim.dy : 1.0,
                                nim.dz > 0 ? nim.dz : 1.0};
        bool useOrigin = originator[0] != 0 || originator[1] != 0 || originator[2] != 0;
        for (int a = 0; a < 3; ++a)
            useOrigin = useOrigin && originator[std::size_t(a)] > -d[a + 1]
                        && originator[std::size_t(a)] < 2 * d[a + 1];
        for (int a = 0; a < 3; ++a) {
            const double z = a == 0 ? -zoom[a] : zoom[a];
            const double o = useOrigin ? double(originator[std::size_t(a)]) - 1.0
                                       : (double(d[a + 1]) - 1.0) / 2.0;
            m.m[a][a] = z;
            m.m[a][3] = -o * z;
        }
        m.m[3][3] = 1.0;
    } else if (nim.sform_code > 0) {
        m = nim.sto_xyz;
    } else if (nim.qform_code > 0) {
        m = nim.qto_xyz;
    } else {
        m.m[0][0] = nim.dx > 0 ? nim.dx : 1.0;
        m.m[1][1] = nim.dy > 0 ? nim.dy : 1.0;
        m.m[2][2] = nim.dz > 0 ? nim.dz : 1.0;
        m.m[3][3] = 1.0;
    }
    return m;
}

/// Applies the header's scl_slope / scl_inter to @a vol's values and records them (a slope of 0,
/// or slope 1 with intercept 0, means no scaling; non-finite ones are ignored).
void applyScaling(const nifti_image& nim, DenseVolume& vol)
{
    const double slope = nim.scl_slope, inter = nim.scl_inter;
    if (std::isfinite(slope) && slope != 0.0 && std::isfinite(inter)
        && !(slope == 1.0 && inter == 0.0)) {
        for (float& v : vol.values) v = float(double(v) * slope + inter);
        vol.rescaleSlope = slope;
        vol.rescaleIntercept = inter;
    }
}

/// Spacing, direction and origin of @a g from index-to-world matrix @a m; throws Error naming
/// @a path when a column of @a m is zero or not finite.
void setGeometry(const std::string& path, const nifti_image& nim, const nifti_dmat44& m,
                 VolumeGeometry& g)
{
    for (int c = 0; c < 3; ++c) {
        const double len =
            std::sqrt(m.m[0][c] * m.m[0][c] + m.m[1][c] * m.m[1][c] + m.m[2][c] * m.m[2][c]);
        if (!(len > 0.0) || !std::isfinite(len))
            throw Error(path, "NIfTI " + std::string(nim.sform_code > 0 ? "sform" : "qform")
                                  + " column " + std::to_string(c)
                                  + " is zero or not finite: expected a non-singular affine");
        g.spacing[c] = len;
        for (int r = 0; r < 3; ++r) g.direction(r, c) = m.m[r][c] / len;
        g.origin[c] = m.m[c][3];
    }
}

} // namespace

DenseVolume readNifti(const std::string& path, const VolumeSelect& sel,
                      openvdb::util::NullInterrupter* interrupter)
{
    detail::fileSize(path);
    nifti_set_debug_level(0);
    std::array<std::int16_t, 3> originator{{0, 0, 0}};
    const std::string version = checkHeader(path, originator);
    std::unique_ptr<nifti_image, NiftiDeleter> nim;
    {
        StderrCapture capture;
        nim.reset(nifti_image_read(path.c_str(), 0));
        if (!nim)
            throw Error(
                path,
                withDetail(
                    "cannot read the NIfTI header: not a NIfTI-1/NIfTI-2 file, or a corrupt header",
                    capture.text()));
    }
    ScalarType type;
    std::string tname;
    if (!niftiType(nim->datatype, type, tname))
        throw Error(path, std::string("NIfTI datatype '") + nifti_datatype_string(nim->datatype)
                              + "' is not supported: expected a scalar integer or float type");
    std::int64_t d[8] = {1, 1, 1, 1, 1, 1, 1, 1};
    const std::string sizes = checkedDims(path, *nim, d);
    const std::uint64_t pick = pickVolume(path, d, sizes, sel);

    // Only the chosen frame/channel is read.
    if (interrupter) interrupter->start(("reading " + path).c_str());
    struct End {
        openvdb::util::NullInterrupter* i;
        ~End()
        {
            if (i) i->end();
        }
    } end{interrupter};
    DenseVolume vol;
    vol.sourceFile = path;
    vol.sourceFormat = version;
    vol.sourceType = tname;
    vol.dims = {{std::size_t(d[1]), std::size_t(d[2]), std::size_t(d[3])}};
    std::vector<unsigned char> raw =
        readVolumeBytes(path, *nim, pick, std::uint64_t(vol.size()) * scalarTypeSize(type));
    vol.values.resize(vol.size());
    const std::uint16_t one = 1;
    unsigned char little;
    std::memcpy(&little, &one, 1);
    const bool hostOrder = nim->byteorder == nifti_short_order(); // libnifti: the data's byte order
    detail::decodeBuffer(path, raw.data(), vol.size(), type,
                         (little != 0) == hostOrder ? Endian::Little : Endian::Big,
                         vol.values.data());
    {
        std::vector<unsigned char>().swap(raw);
    }

    applyScaling(*nim, vol);

    const bool analyze = version == "analyze";
    const nifti_dmat44 m = indexToWorld(*nim, analyze, originator, d);
    setGeometry(path, *nim, m, vol.geometry);
    vol.space = (analyze || nim->sform_code > 0 || nim->qform_code > 0) ? "RAS" : "";
    vol.units = unitsName(nim->xyz_units);
    return vol;
}

} // namespace splinevdb
