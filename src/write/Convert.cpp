// The convert pipeline: read, build the sparse grid, optionally its coefficients, write atomically.
#include <splinevdb/write/Convert.h>
#include <splinevdb/write/GridFile.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/Version.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>

namespace fs = std::filesystem;

namespace splinevdb {

void checkOutputPath(const std::string& input, const std::string& output)
{
    if (output.empty()) throw Error("empty output path: expected a file name ending in .vdb");
    std::string ext = fs::path(output).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (ext != ".vdb") throw Error(output, "output name does not end in .vdb: expected OUT.vdb");
    std::error_code ec;
    if (fs::is_directory(output, ec)) throw Error(output, "is a directory: expected a file name ending in .vdb");
    const fs::path dir = fs::path(output).has_parent_path() ? fs::path(output).parent_path() : fs::path(".");
    if (!fs::is_directory(dir, ec))
        throw Error(output, "directory " + dir.string() + " does not exist: expected an existing directory");
    if (fs::exists(output, ec) && fs::exists(input, ec) && fs::equivalent(input, output, ec))
        throw Error(output, "is the input file: refusing to overwrite the input; expected a different output");
}

bool finiteRange(const DenseVolume& vol, double& minValue, double& maxValue)
{
    using Range = std::pair<float, float>;
    const float* v = vol.values.data();
    const Range r = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, vol.values.size(), 1 << 16),
        Range(std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity()),
        [v](const tbb::blocked_range<std::size_t>& b, Range a) {
            for (std::size_t n = b.begin(); n != b.end(); ++n) {
                if (!std::isfinite(v[n])) continue;
                a.first = std::min(a.first, v[n]);
                a.second = std::max(a.second, v[n]);
            }
            return a;
        },
        [](Range a, const Range& b) { return Range(std::min(a.first, b.first), std::max(a.second, b.second)); });
    if (!(r.first <= r.second)) return false;
    minValue = r.first;
    maxValue = r.second;
    return true;
}

ConvertResult convertToVdb(const std::string& input, const std::string& output, const ConvertOptions& opt,
                           openvdb::util::NullInterrupter* interrupter)
{
    initialize();
    checkOutputPath(input, output);
    if (opt.coefficients && !(opt.coeff.relTolerance > 0.0 && opt.coeff.relTolerance < 1.0))
        throw Error("coefficient tolerance " + std::to_string(opt.coeff.relTolerance)
                    + " is invalid: expected a relative tolerance between 0 and 1, e.g. 1e-6");

    DenseVolume vol = readVolume(input, opt.read, interrupter);

    ConvertResult res;
    res.dims = vol.dims;
    res.sourceFormat = vol.sourceFormat;
    res.sourceType = vol.sourceType;
    res.world = vol.space.empty() ? "file" : vol.space;
    const bool hasRange = finiteRange(vol, res.minValue, res.maxValue);

    openvdb::FloatGrid::Ptr grid = gridFromDense(vol, opt.grid, interrupter);
    res.nonFinite = opt.grid.nonFinite == NonFinitePolicy::Error ? 0 : findNonFinite(vol).count;
    res.activeVoxels = grid->activeVoxelCount();
    { DenseVolume().values.swap(vol.values); } // release the dense copy before the coefficients

    openvdb::GridCPtrVec grids{grid};
    if (opt.coefficients) {
        openvdb::FloatGrid::Ptr coeff;
        try {
            coeff = buildCoefficients(*grid, opt.coeff, interrupter);
        } catch (const Error& e) {
            throw Error(input, std::string("cannot build the B-spline coefficients: ") + e.what());
        }
        if (!coeff) throw Error(input, "cannot build the B-spline coefficients: interrupted");
        res.coefficientVoxels = coeff->activeVoxelCount();
        grids.push_back(coeff);
    }

    openvdb::MetaMap meta;
    meta.insertMeta(filemeta::kVersion, openvdb::StringMetadata(SPLINEVDB_VERSION));
    meta.insertMeta(filemeta::kSourceFile, openvdb::StringMetadata(input));
    meta.insertMeta(filemeta::kSourceFormat, openvdb::StringMetadata(res.sourceFormat));
    meta.insertMeta(filemeta::kSourceType, openvdb::StringMetadata(res.sourceType));
    meta.insertMeta(filemeta::kSourceDims,
                    openvdb::Vec3IMetadata(openvdb::Vec3i(int(res.dims[0]), int(res.dims[1]), int(res.dims[2]))));
    meta.insertMeta(filemeta::kSourceAxes, openvdb::StringMetadata(axesName(opt.read.axes)));
    meta.insertMeta(filemeta::kWorld, openvdb::StringMetadata(res.world));
    meta.insertMeta(filemeta::kSourceSpace, openvdb::StringMetadata(vol.fileSpace));
    if (!vol.units.empty()) meta.insertMeta(filemeta::kUnits, openvdb::StringMetadata(vol.units));
    if (vol.rescaleSlope != 1.0 || vol.rescaleIntercept != 0.0) {
        meta.insertMeta(filemeta::kRescaleSlope, openvdb::DoubleMetadata(vol.rescaleSlope));
        meta.insertMeta(filemeta::kRescaleIntercept, openvdb::DoubleMetadata(vol.rescaleIntercept));
    }
    if (hasRange) {
        meta.insertMeta(filemeta::kValueMin, openvdb::DoubleMetadata(res.minValue));
        meta.insertMeta(filemeta::kValueMax, openvdb::DoubleMetadata(res.maxValue));
    }
    if (res.nonFinite > 0) meta.insertMeta(filemeta::kNonFinite, openvdb::Int64Metadata(openvdb::Int64(res.nonFinite)));

    if (interrupter && interrupter->wasInterrupted()) throw Error(input, "interrupted before writing " + output);
    if (interrupter) interrupter->start(("writing " + output).c_str());
    try {
        writeGridsAtomic(output, grids, meta);
    } catch (...) {
        if (interrupter) interrupter->end();
        throw;
    }
    if (interrupter) interrupter->end();
    return res;
}

} // namespace splinevdb
