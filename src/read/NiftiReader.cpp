// NIfTI-1 and NIfTI-2 (.nii, .nii.gz, .hdr/.img) via libnifti2.
#include "ArrayDecode.h"

#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/util/Error.h>

#include <nifti/nifti2_io.h>

#include <cmath>
#include <cstring>
#include <memory>

namespace splinevdb {

namespace {

struct NiftiDeleter { void operator()(nifti_image* n) const { nifti_image_free(n); } };

bool niftiType(int dt, ScalarType& t, std::string& name)
{
    switch (dt) {
    case DT_UINT8: t = ScalarType::U8; break;
    case DT_INT8: t = ScalarType::I8; break;
    case DT_UINT16: t = ScalarType::U16; break;
    case DT_INT16: t = ScalarType::I16; break;
    case DT_UINT32: t = ScalarType::U32; break;
    case DT_INT32: t = ScalarType::I32; break;
    case DT_FLOAT32: t = ScalarType::F32; break;
    case DT_FLOAT64: t = ScalarType::F64; break;
    default: return false;
    }
    name = scalarTypeName(t);
    return true;
}

std::string unitsName(int code)
{
    switch (XYZT_TO_SPACE(code)) {
    case NIFTI_UNITS_METER: return "m";
    case NIFTI_UNITS_MM: return "mm";
    case NIFTI_UNITS_MICRON: return "um";
    default: return "";
    }
}

/// "nifti2" when the header starts with sizeof_hdr 540 (either byte order, gzip or not), else "nifti1".
std::string niftiVersion(const std::string& header)
{
    znzFile f = znzopen(header.c_str(), "rb", 1);
    if (znz_isnull(f)) return "nifti1";
    unsigned char b[4] = {0, 0, 0, 0};
    const size_t got = znzread(b, 1, 4, f);
    znzclose(f);
    if (got != 4) return "nifti1";
    const std::uint32_t le = b[0] | (b[1] << 8) | (b[2] << 16) | (std::uint32_t(b[3]) << 24);
    const std::uint32_t be = b[3] | (b[2] << 8) | (b[1] << 16) | (std::uint32_t(b[0]) << 24);
    return le == 540 || be == 540 ? "nifti2" : "nifti1";
}

} // namespace

DenseVolume readNifti(const std::string& path, const VolumeSelect& sel, openvdb::util::NullInterrupter* interrupter)
{
    detail::fileSize(path);
    nifti_set_debug_level(0);
    std::unique_ptr<nifti_image, NiftiDeleter> nim(nifti_image_read(path.c_str(), 0));
    if (!nim) throw Error(path, "cannot read the NIfTI header: not a NIfTI-1/NIfTI-2 file, or a corrupt header");
    const int ndim = int(nim->dim[0]);
    ScalarType type;
    std::string tname;
    if (!niftiType(nim->datatype, type, tname))
        throw Error(path, std::string("NIfTI datatype '") + nifti_datatype_string(nim->datatype)
                              + "' is not supported: expected a scalar integer or float type");
    std::int64_t d[8] = {1, 1, 1, 1, 1, 1, 1, 1};
    std::string sizes;
    std::uint64_t total = 1;
    for (int a = 1; a <= ndim && a <= 7; ++a) {
        d[a] = nim->dim[a] < 1 ? 1 : nim->dim[a];
        if (total > (std::uint64_t(1) << 62) / std::uint64_t(d[a]))
            throw Error(path, "NIfTI dims overflow 64 bits: the header is corrupt");
        total *= std::uint64_t(d[a]);
        sizes += (a > 1 ? " x " : "") + std::to_string(d[a]);
    }
    checkVolumeFitsMemory(path, total, sizes);
    for (int a = 6; a <= 7; ++a)
        if (d[a] > 1) throw Error(path, "NIfTI dims " + sizes + ": dimensions 6 and 7 are not supported");

    std::uint64_t pick = 0;
    const std::uint64_t nt = std::uint64_t(d[4]), nu = std::uint64_t(d[5]);
    if (nt > 1 && !sel.frame)
        throw Error(path, "is 4-D: dimension 4 (time) holds " + std::to_string(nt) + " frames (dims " + sizes
                              + "): expected --frame N to pick one, 0 <= N < " + std::to_string(nt));
    if (nu > 1 && !sel.channel)
        throw Error(path, "is 5-D: dimension 5 holds " + std::to_string(nu) + " channels (dims " + sizes
                              + "): expected --channel N to pick one, 0 <= N < " + std::to_string(nu));
    if (sel.frame && *sel.frame >= nt)
        throw Error(path, "frame " + std::to_string(*sel.frame) + " is out of range: the file has " + std::to_string(nt)
                              + " frame(s), expected 0 <= N < " + std::to_string(nt));
    if (sel.channel && *sel.channel >= nu)
        throw Error(path, "channel " + std::to_string(*sel.channel) + " is out of range: the file has "
                              + std::to_string(nu) + " channel(s), expected 0 <= N < " + std::to_string(nu));
    pick = sel.frame.value_or(0) + nt * sel.channel.value_or(0);

    // Data (libnifti2 swaps to the host byte order and decompresses .gz).
    if (interrupter) interrupter->start(("reading " + path).c_str());
    const int rc = nifti_image_load(nim.get());
    if (interrupter) interrupter->end();
    if (rc != 0 || !nim->data)
        throw Error(path, "cannot read the NIfTI data: the file is truncated or its data is unreadable (expected "
                              + std::to_string(total * std::uint64_t(nim->nbyper)) + " bytes of voxels)");

    DenseVolume vol;
    vol.sourceFile = path;
    vol.sourceFormat = niftiVersion(nim->fname ? nim->fname : path);
    vol.sourceType = tname;
    vol.dims = {{std::size_t(d[1]), std::size_t(d[2]), std::size_t(d[3])}};
    vol.values.resize(vol.size());
    const std::size_t esize = scalarTypeSize(type);
    const unsigned char* src = static_cast<const unsigned char*>(nim->data) + pick * vol.size() * esize;
    const std::uint16_t one = 1;
    unsigned char little;
    std::memcpy(&little, &one, 1);
    detail::decodeBuffer(path, src, vol.size(), type, little ? Endian::Little : Endian::Big, vol.values.data());

    // Values: scl_slope / scl_inter (slope 0 means no scaling).
    const double slope = nim->scl_slope, inter = nim->scl_inter;
    if (std::isfinite(slope) && slope != 0.0 && std::isfinite(inter) && !(slope == 1.0 && inter == 0.0)) {
        for (float& v : vol.values) v = float(double(v) * slope + inter);
        vol.rescaleSlope = slope;
        vol.rescaleIntercept = inter;
    }

    // Geometry: sform if set, else qform, else pixdim (NIfTI-1 method 1). World is RAS.
    nifti_dmat44 m;
    std::memset(&m, 0, sizeof(m));
    if (nim->sform_code > 0) {
        m = nim->sto_xyz;
    } else if (nim->qform_code > 0) {
        m = nim->qto_xyz;
    } else {
        m.m[0][0] = nim->dx > 0 ? nim->dx : 1.0;
        m.m[1][1] = nim->dy > 0 ? nim->dy : 1.0;
        m.m[2][2] = nim->dz > 0 ? nim->dz : 1.0;
        m.m[3][3] = 1.0;
    }
    VolumeGeometry& g = vol.geometry;
    for (int c = 0; c < 3; ++c) {
        const double len = std::sqrt(m.m[0][c] * m.m[0][c] + m.m[1][c] * m.m[1][c] + m.m[2][c] * m.m[2][c]);
        if (!(len > 0.0) || !std::isfinite(len))
            throw Error(path, "NIfTI " + std::string(nim->sform_code > 0 ? "sform" : "qform") + " column "
                                  + std::to_string(c) + " is zero or not finite: expected a non-singular affine");
        g.spacing[c] = len;
        for (int r = 0; r < 3; ++r) g.direction(r, c) = m.m[r][c] / len;
        g.origin[c] = m.m[c][3];
    }
    vol.space = (nim->sform_code > 0 || nim->qform_code > 0) ? "RAS" : "";
    vol.units = unitsName(nim->xyz_units);
    return vol;
}

} // namespace splinevdb
