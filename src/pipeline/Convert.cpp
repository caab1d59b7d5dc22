// The convert pipeline: read, build the sparse grid, optionally its coefficients, write atomically.
#include <splinevdb/pipeline/Convert.h>
#include <splinevdb/grid/LevelSet.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/write/GridFile.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/util/Progress.h>
#include <splinevdb/Version.h>

#include "ConvertStream.h"
#include "../read/Hdf5Plugin.h"

#include <openvdb/tools/Count.h>
#include <openvdb/tools/Dense.h>
#include <openvdb/tools/Prune.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>
#include <vector>

namespace fs = std::filesystem;

namespace splinevdb {

using detail::applyValues;
using detail::gridValueRange;
using detail::num;
using detail::setBackground;
using detail::streamTiffToGrid;
using detail::streamToGrid;
using detail::tiffStreamable;
using detail::unmarkedMin;
using detail::valuesStreamable;

void checkOutputPath(const std::string& input, const std::string& output, bool nanovdb)
{
    if (output.empty()) throw Error("empty output path: expected a file name ending in .vdb");
    std::string ext = fs::path(output).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    if (nanovdb && ext == ".vdb")
        throw Error(output, "--nanovdb writes a NanoVDB file, not a .vdb: expected OUT.nvdb");
    if (!nanovdb && ext != ".vdb" && ext != ".nvdb")
        throw Error(output,
                    "output name does not end in .vdb: expected OUT.vdb (or OUT.nvdb for NanoVDB)");
    std::error_code ec;
    if (fs::is_directory(output, ec))
        throw Error(output, "is a directory: expected a file name ending in .vdb");
    const fs::path dir =
        fs::path(output).has_parent_path() ? fs::path(output).parent_path() : fs::path(".");
    if (!fs::is_directory(dir, ec))
        throw Error(output, "directory " + dir.string()
                                + " does not exist: expected an existing directory");
    if (fs::exists(output, ec) && fs::exists(input, ec) && fs::equivalent(input, output, ec))
        throw Error(
            output,
            "is the input file: refusing to overwrite the input; expected a different output");
}

std::string sourceFileName(const std::string& input)
{
    fs::path p = fs::path(input).lexically_normal();
    if (!p.has_filename() && p.has_parent_path()) p = p.parent_path(); // "dir/" names the directory
    const std::string name = p.filename().string();
    if (name.find_first_of("*?[") != std::string::npos && p.parent_path().has_filename())
        return (p.parent_path().filename() / name).string();
    return name.empty() ? input : name;
}

double defaultLevelSetBand(double relTolerance)
{
    // Coefficients of the interpolating cubic B-spline decay like (sqrt(3) - 2)^n.
    const double halo = std::ceil(std::log(relTolerance) / std::log(2.0 - std::sqrt(3.0)));
    return 2.0 + std::max(1.0, halo);
}

namespace {

/// What the options decide before anything is read.
struct ConvertPlan {
    bool nano = false;            ///< NanoVDB output
    std::vector<int> compression; ///< value grid's and coefficient grid's
    bool levelSet = false;
    double band = 0.0; ///< level-set half width, voxels
    GridOptions gopt;  ///< the grid options the read uses (a level set is built from a fog volume)
    bool autoBackground = false; ///< the background follows the data's rule
};

int compressionFlags(const std::string& output, const std::string& name, const char* option)
{
    if (name.empty()) return -1;
    if (name == "auto") return kCompressionAuto;
    if (name == "blosc") {
        if (!openvdb::io::Archive::hasBloscCompression())
            throw Error(output,
                        std::string("this OpenVDB build has no blosc compression: expected ")
                            + option + " zip or none");
        return int(openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK);
    }
    if (name == "zip") return int(openvdb::io::COMPRESS_ZIP | openvdb::io::COMPRESS_ACTIVE_MASK);
    if (name == "none") return int(openvdb::io::COMPRESS_NONE);
    throw Error(output, "unknown compression '" + name + "' (" + option
                            + "): expected auto, blosc, zip or none");
}

/// Checks the options against each other and the paths; nothing is read.
ConvertPlan planConvert(const std::string& input, const std::string& output,
                        const ConvertOptions& opt)
{
    checkOutputPath(input, output, opt.output.nanovdb);
    ConvertPlan plan;
    plan.nano = opt.output.nanovdb || fs::path(output).extension() == ".nvdb"
                || fs::path(output).extension() == ".NVDB";
    if (plan.nano
        && (opt.output.half
            || (!opt.output.compression.empty() && opt.output.compression != "auto")))
        throw Error(output, "--half and --compression apply to .vdb output: expected "
                            "--nanovdb-type fp16|fpn for NanoVDB");
    if (opt.coefficients && !(opt.coeff.relTolerance > 0.0 && opt.coeff.relTolerance < 1.0))
        throw Error("coefficient tolerance " + std::to_string(opt.coeff.relTolerance)
                    + " is invalid: expected a relative tolerance between 0 and 1, e.g. 1e-6");
    plan.compression = {
        compressionFlags(output, opt.output.compression, "--compression"),
        compressionFlags(output, opt.output.coefficientCompression, "--coeff-compression")};
    plan.levelSet = opt.grid.gridClass == openvdb::GRID_LEVEL_SET;
    if (plan.levelSet && !opt.iso)
        throw Error(input, "--class levelset needs --iso V: expected the isovalue of the surface");
    if (!plan.levelSet && (opt.iso || opt.band))
        throw Error(input, "--iso and --band apply to --class levelset only");
    plan.band = opt.band.value_or(defaultLevelSetBand(opt.coeff.relTolerance));
    if (plan.levelSet && !(plan.band >= 1.0 && plan.band <= 1000.0))
        throw Error(input, "--band " + num(plan.band)
                               + ": expected a half width between 1 and 1000 voxels");
    plan.gopt = opt.grid;
    if (plan.levelSet) plan.gopt.gridClass = openvdb::GRID_FOG_VOLUME;
    if (opt.grid.background != 0.0f)
        throw Error(input, "ConvertOptions::grid.background is not used by convertToVdb: expected "
                           "ConvertOptions::background");
    plan.autoBackground = !opt.background;
    plan.gopt.background = opt.background.value_or(0.0f);
    if (!std::isfinite(plan.gopt.background))
        throw Error(input,
                    "--background " + num(plan.gopt.background) + ": expected a finite number");
    return plan;
}

/// The sparse grid and what the read learnt on the way.
struct ReadOutcome {
    openvdb::FloatGrid::Ptr grid;
    /// the volume's description; its values are released (or never held, when streamed)
    DenseVolume vol;
    bool hasRange = false;
    std::string transformDesc;
};

/// The dense path: the whole volume in memory, its value transforms, the background rule, the grid.
void denseToGrid(const std::string& input, const ConvertOptions& opt, GridOptions& gopt,
                 bool autoBackground, ConvertResult& res, ReadOutcome& r,
                 openvdb::util::NullInterrupter* interrupter)
{
    DenseVolume& vol = r.vol;
    vol = readVolume(input, opt.read, interrupter);
    ConsoleProgress::pauseForTest("read");
    r.hasRange = finiteRange(vol, res.minValue, res.maxValue);
    std::vector<std::uint8_t> marks; // auto background: the samples outside the threshold
    r.transformDesc =
        applyValues(vol, opt.values, gopt.background, autoBackground ? &marks : nullptr);
    if (autoBackground) {
        std::vector<float> faces;
        forEachFaceVoxel(vol.dims, [&](std::size_t i, std::size_t j, std::size_t k) {
            const std::size_t m = vol.index(i, j, k);
            if (marks.empty() || !marks[m]) faces.push_back(vol.values[m]);
        });
        const BackgroundChoice c = defaultBackground(unmarkedMin(vol, marks), std::move(faces));
        for (std::size_t m = 0; m < marks.size(); ++m)
            if (marks[m]) vol.values[m] = c.value;
        gopt.background = res.background = c.value;
        res.backgroundRule = c.rule;
    }
    r.grid = gridFromDense(vol, gopt, interrupter);
    res.nonFinite = opt.grid.nonFinite == NonFinitePolicy::Error ? 0 : findNonFinite(vol).count;
    {
        DenseVolume().values.swap(vol.values);
    } // release the dense copy
}

/// Reads @a input into a sparse grid: streamed by slabs where the format and the value options
/// allow, else through a dense volume.
ReadOutcome readToGrid(const std::string& input, const ConvertOptions& opt, ConvertPlan& plan,
                       ConvertResult& res, openvdb::util::NullInterrupter* interrupter)
{
    ReadOutcome r;
    GridOptions& gopt = plan.gopt;
    std::optional<detail::RawPayload> payload;
    if (valuesStreamable(opt.values)) payload = detail::streamableVolume(input, opt.read, r.vol);
    res.background = gopt.background;
    res.backgroundRule = "given";
    if (payload) {
        r.grid = streamToGrid(input, *payload, opt, gopt, r.vol, res, r.hasRange, r.transformDesc,
                              plan.autoBackground, interrupter);
    } else if (valuesStreamable(opt.values) && tiffStreamable(input, opt.read)) {
        r.grid = streamTiffToGrid(input, opt, gopt, r.vol, res, r.hasRange, r.transformDesc,
                                  plan.autoBackground, interrupter);
    } else if (valuesStreamable(opt.values) && detail::hdf5Streamable(input, opt.read)) {
        const std::unique_ptr<detail::Hdf5Volume> h5 = detail::openHdf5Volume(input, opt.read);
        r.vol = h5->meta;
        r.grid = detail::streamSlabsToGrid(
            input, r.vol,
            [&](std::size_t k0, std::size_t nk, float* dst) { h5->readSlab(k0, nk, dst); }, opt,
            gopt, res, r.hasRange, r.transformDesc, plan.autoBackground, interrupter);
    } else {
        denseToGrid(input, opt, gopt, plan.autoBackground, res, r, interrupter);
    }
    return r;
}

/// The level set of @a grid at the options' isovalue, named and classed for the output.
openvdb::FloatGrid::Ptr levelSetOf(const std::string& input, const openvdb::FloatGrid& grid,
                                   const ConvertOptions& opt, double band, const ConvertResult& res)
{
    openvdb::FloatGrid::Ptr ls;
    try {
        ls = levelSetFromIsovalue(grid, *opt.iso, band);
    } catch (const std::exception& e) {
        throw Error(input, std::string("cannot build the level set: ") + e.what());
    }
    if (!ls || ls->activeVoxelCount() == 0)
        throw Error(input, "the isovalue " + num(*opt.iso)
                               + " gives no surface: expected a value between " + num(res.minValue)
                               + " and " + num(res.maxValue));
    ls->setName(opt.grid.name);
    ls->setGridClass(openvdb::GRID_LEVEL_SET);
    return ls;
}

/// The file-level metadata of the output (filemeta keys).
openvdb::MetaMap fileMetadata(const std::string& input, const ConvertOptions& opt,
                              const ConvertPlan& plan, const ConvertResult& res,
                              const ReadOutcome& r)
{
    const DenseVolume& vol = r.vol;
    openvdb::MetaMap meta;
    meta.insertMeta(filemeta::kVersion, openvdb::StringMetadata(SPLINEVDB_VERSION));
    meta.insertMeta(filemeta::kSourceFile,
                    openvdb::StringMetadata(opt.keepSourcePath ? input : sourceFileName(input)));
    meta.insertMeta(filemeta::kSourceFormat, openvdb::StringMetadata(res.sourceFormat));
    meta.insertMeta(filemeta::kSourceType, openvdb::StringMetadata(res.sourceType));
    meta.insertMeta(filemeta::kSourceDims,
                    openvdb::Vec3IMetadata(
                        openvdb::Vec3i(int(res.dims[0]), int(res.dims[1]), int(res.dims[2]))));
    meta.insertMeta(filemeta::kSourceAxes, openvdb::StringMetadata(axesName(opt.read.axes)));
    meta.insertMeta(filemeta::kWorld, openvdb::StringMetadata(res.world));
    meta.insertMeta(filemeta::kSourceSpace, openvdb::StringMetadata(vol.fileSpace));
    if (!vol.units.empty()) meta.insertMeta(filemeta::kUnits, openvdb::StringMetadata(vol.units));
    if (vol.rescaleSlope != 1.0 || vol.rescaleIntercept != 0.0) {
        meta.insertMeta(filemeta::kRescaleSlope, openvdb::DoubleMetadata(vol.rescaleSlope));
        meta.insertMeta(filemeta::kRescaleIntercept, openvdb::DoubleMetadata(vol.rescaleIntercept));
    }
    meta.insertMeta(filemeta::kValueMin, openvdb::DoubleMetadata(res.storedMin));
    meta.insertMeta(filemeta::kValueMax, openvdb::DoubleMetadata(res.storedMax));
    if (r.hasRange) {
        meta.insertMeta(filemeta::kSourceValueMin, openvdb::DoubleMetadata(res.minValue));
        meta.insertMeta(filemeta::kSourceValueMax, openvdb::DoubleMetadata(res.maxValue));
    }
    meta.insertMeta(filemeta::kBackground, openvdb::DoubleMetadata(r.grid->background()));
    meta.insertMeta(filemeta::kBackgroundRule, openvdb::StringMetadata(res.backgroundRule));
    if (plan.levelSet) {
        meta.insertMeta(filemeta::kIso, openvdb::DoubleMetadata(*opt.iso));
        meta.insertMeta(filemeta::kBand, openvdb::DoubleMetadata(plan.band));
    }
    if (!r.transformDesc.empty())
        meta.insertMeta(filemeta::kValueTransform, openvdb::StringMetadata(r.transformDesc));
    if (res.nonFinite > 0)
        meta.insertMeta(filemeta::kNonFinite,
                        openvdb::Int64Metadata(openvdb::Int64(res.nonFinite)));
    return meta;
}

/// Writes @a grids atomically as .vdb or NanoVDB; @a interrupter shows the progress.
void writeOutput(const std::string& output, const ConvertOptions& opt, const ConvertPlan& plan,
                 const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& meta,
                 openvdb::util::NullInterrupter* interrupter)
{
    if (interrupter) interrupter->start(("writing " + output).c_str());
    try {
        if (plan.nano) {
            std::vector<openvdb::FloatGrid::ConstPtr> floats;
            for (const auto& g : grids)
                floats.push_back(openvdb::gridConstPtrCast<openvdb::FloatGrid>(g));
            writeNanoVdbAtomic(output, floats, opt.output.nano, interrupter);
        } else {
            writeGridsAtomic(output, grids, meta, plan.compression, interrupter);
        }
    } catch (...) {
        if (interrupter) interrupter->end();
        throw;
    }
    if (interrupter) interrupter->end();
}

} // namespace

ConvertResult convertToVdb(const std::string& input, const std::string& output,
                           const ConvertOptions& opt, openvdb::util::NullInterrupter* interrupter)
{
    initialize();
    ConvertPlan plan = planConvert(input, output, opt);
    ConvertResult res;
    PhaseClock clock;
    ReadOutcome r = readToGrid(input, opt, plan, res, interrupter);
    clock.lap("read + grid");
    ConsoleProgress::pauseForTest("build");
    res.dims = r.vol.dims;
    res.sourceFormat = r.vol.sourceFormat;
    res.sourceType = r.vol.sourceType;
    res.world = r.vol.space.empty() ? "file" : r.vol.space;
    if (plan.levelSet) {
        r.grid = levelSetOf(input, *r.grid, opt, plan.band, res);
        clock.lap("level set");
    }
    res.activeVoxels = r.grid->activeVoxelCount();
    gridValueRange(*r.grid, res.storedMin, res.storedMax);
    if (res.nonFinite > 0)
        r.transformDesc += std::string(r.transformDesc.empty() ? "" : "; ") + "non-finite "
                           + (opt.grid.nonFinite == NonFinitePolicy::Zero ? "0" : "background");
    if (plan.levelSet)
        r.transformDesc += std::string(r.transformDesc.empty() ? "" : "; ") + "levelset "
                           + num(*opt.iso) + "," + num(plan.band);
    r.grid->setSaveFloatAsHalf(opt.output.half);

    openvdb::GridCPtrVec grids{r.grid};
    if (opt.coefficients) {
        openvdb::FloatGrid::Ptr coeff;
        try {
            coeff = buildCoefficients(*r.grid, opt.coeff, interrupter);
        } catch (const Error& e) {
            throw Error(input, std::string("cannot build the B-spline coefficients: ") + e.what());
        }
        if (!coeff) throw Error(input, "cannot build the B-spline coefficients: interrupted");
        res.coefficientVoxels = coeff->activeVoxelCount();
        grids.push_back(coeff);
        clock.lap("coefficients");
    }
    const openvdb::MetaMap meta = fileMetadata(input, opt, plan, res, r);
    if (interrupter && interrupter->wasInterrupted())
        throw Error(input, "interrupted before writing " + output);
    writeOutput(output, opt, plan, grids, meta, interrupter);
    clock.lap("write");
    res.phases = clock.times();
    return res;
}

} // namespace splinevdb
