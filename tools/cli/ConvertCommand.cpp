// `splinevdb convert IN OUT.vdb`: raw or .npy input to a sparse FloatGrid (and its B-spline
// coefficients).
#include "Commands.h"

#include <splinevdb/util/Error.h>
#include <splinevdb/util/Parse.h>
#include <splinevdb/util/Progress.h>
#include <splinevdb/pipeline/Convert.h>

#include <algorithm>
#include <cstdio>
#include <limits>
#include <utility>
#include <memory>

namespace splinevdb {
namespace cli {

namespace {

struct ConvertArgs {
    std::string input, output, format, dims, type, endian, offset, axes = "zyx", spacing, origin;
    std::string name = "density", nonFinite = "error", world = "ras", frame, channel;
    std::string series, dataset;
    bool listSeries = false;
    std::string threshold, rescale, window, compression = "auto", coeffCompression = "none", array,
                                            gridClass = "fog", iso, band;
    bool normalize = false, invert = false, half = false;
    std::string background;
    double tolerance = 0.0, coeffTolerance = 1e-6;
    bool coefficients = false, quiet = false, stats = false;
    bool keepSourcePath = false, nanovdb = false;
    std::string nanovdbType = "float";
    double nanovdbTolerance = 1e-3;
};

/// Runs @a f, prefixing an error with the input file and the option name.
template <typename F> auto option(const std::string& input, const std::string& flag, F f)
{
    try {
        return f();
    } catch (const Error& e) {
        throw Error(input, flag + ": " + e.what());
    }
}

/// "A,B" (or "A" when @a optionalSecond, B = +inf) as two numbers.
std::pair<double, double> parsePair(const std::string& text, const std::string& what,
                                    bool optionalSecond)
{
    const std::size_t comma = text.find(',');
    if (comma == std::string::npos) {
        if (!optionalSecond) throw Error("'" + text + "' is not two numbers: expected " + what);
        return {parseDouble(text, what), std::numeric_limits<double>::infinity()};
    }
    return {parseDouble(text.substr(0, comma), what), parseDouble(text.substr(comma + 1), what)};
}

/// The read options of the command line.
ReadOptions readOptionsOf(const ConvertArgs& a)
{
    ReadOptions r;
    r.format = a.format;
    if (!a.dims.empty())
        r.dims = option(a.input, "--dims", [&] { return parseUnsignedTriple(a.dims, "dims"); });
    if (!a.type.empty())
        r.type = option(a.input, "--type", [&] { return parseScalarType(a.type); });
    if (!a.endian.empty())
        r.endian = option(a.input, "--endian", [&] { return parseEndian(a.endian); });
    if (!a.offset.empty())
        r.offset = option(a.input, "--offset", [&] { return parseUnsigned(a.offset, "offset"); });
    r.axes = option(a.input, "--axes", [&] { return parseAxes(a.axes); });
    if (!a.spacing.empty() && a.spacing.find(',') == std::string::npos) {
        r.sliceSpacing =
            option(a.input, "--spacing", [&] { return parseDouble(a.spacing, "spacing"); });
    } else if (!a.spacing.empty()) {
        const auto s =
            option(a.input, "--spacing", [&] { return parseDoubleTriple(a.spacing, "spacing"); });
        r.spacing = openvdb::Vec3d(s[0], s[1], s[2]);
    }
    if (!a.origin.empty()) {
        const auto o =
            option(a.input, "--origin", [&] { return parseDoubleTriple(a.origin, "origin"); });
        r.origin = openvdb::Vec3d(o[0], o[1], o[2]);
    }
    r.world = option(a.input, "--world", [&] { return parseWorldConvention(a.world); });
    if (!a.frame.empty())
        r.select.frame =
            option(a.input, "--frame", [&] { return parseUnsigned(a.frame, "frame"); });
    if (!a.channel.empty())
        r.select.channel =
            option(a.input, "--channel", [&] { return parseUnsigned(a.channel, "channel"); });
    r.array = a.array;
    r.series = a.series;
    r.dataset = a.dataset;
    return r;
}

/// The grid, value, coefficient and output options of the command line.
ConvertOptions convertOptionsOf(const ConvertArgs& a)
{
    ConvertOptions opt;
    opt.read = readOptionsOf(a);
    if (a.gridClass == "levelset")
        opt.grid.gridClass = openvdb::GRID_LEVEL_SET;
    else if (a.gridClass != "fog")
        throw Error(a.input,
                    "--class: unknown class '" + a.gridClass + "': expected fog or levelset");
    if (!a.iso.empty())
        opt.iso = option(a.input, "--iso", [&] { return parseDouble(a.iso, "isovalue"); });
    if (!a.band.empty())
        opt.band = option(a.input, "--band", [&] { return parseDouble(a.band, "band"); });
    opt.grid.name = a.name;
    if (!a.background.empty())
        opt.background = float(option(a.input, "--background",
                                      [&] { return parseDouble(a.background, "background"); }));
    opt.grid.tolerance = float(a.tolerance);
    if (a.nonFinite == "error")
        opt.grid.nonFinite = NonFinitePolicy::Error;
    else if (a.nonFinite == "zero")
        opt.grid.nonFinite = NonFinitePolicy::Zero;
    else if (a.nonFinite == "background")
        opt.grid.nonFinite = NonFinitePolicy::Background;
    else
        throw Error(a.input, "--nan: unknown policy '" + a.nonFinite
                                 + "': expected error, zero or background");
    ValueOptions& v = opt.values;
    if (!a.threshold.empty())
        v.threshold =
            option(a.input, "--threshold", [&] { return parsePair(a.threshold, "LO[,HI]", true); });
    if (!a.rescale.empty())
        v.rescale = option(a.input, "--rescale",
                           [&] { return parsePair(a.rescale, "SLOPE,INTERCEPT", false); });
    if (!a.window.empty())
        v.window = option(a.input, "--window", [&] { return parsePair(a.window, "LO,HI", false); });
    v.normalize = a.normalize;
    v.invert = a.invert;
    opt.output.half = a.half;
    opt.output.compression = a.compression;
    opt.output.coefficientCompression = a.coeffCompression;
    opt.coefficients = a.coefficients;
    opt.coeff.relTolerance = a.coeffTolerance;
    opt.keepSourcePath = a.keepSourcePath;
    opt.output.nanovdb = a.nanovdb;
    opt.output.nano.precision =
        option(a.input, "--nanovdb-type", [&] { return parseNanoVdbPrecision(a.nanovdbType); });
    opt.output.nano.tolerance = a.nanovdbTolerance;
    return opt;
}

/// What a finished convert tells the user on stderr (the background it chose; with progress, what
/// it wrote).
void reportConvert(const ConvertArgs& a, const ConvertResult& res, bool progress)
{
    if (!a.quiet && res.backgroundRule != "given" && res.background != 0.0f)
        std::fprintf(stderr, "splinevdb: %s: background %.9g (%s; --background V sets it)\n",
                     a.output.c_str(), double(res.background),
                     res.backgroundRule == "boundary"
                         ? "the most common value on the volume's faces"
                         : "the smallest value: the data go below 0");
    if (!progress) return;
    std::fprintf(stderr,
                 "splinevdb: wrote %s: grid '%s', %zu x %zu x %zu %s samples, %llu active voxels",
                 a.output.c_str(), a.name.c_str(), res.dims[0], res.dims[1], res.dims[2],
                 res.sourceType.c_str(), static_cast<unsigned long long>(res.activeVoxels));
    if (a.coefficients)
        std::fprintf(stderr, ", %llu coefficient voxels",
                     static_cast<unsigned long long>(res.coefficientVoxels));
    std::fprintf(stderr, "\n");
}

int runConvert(const ConvertArgs& a)
{
    if (a.listSeries) {
        std::vector<std::pair<std::string, std::string>> skipped;
        const auto series = listDicomSeries(a.input, &skipped);
        for (const auto& s : series) std::printf("%s\t%zu files\n", s.first.c_str(), s.second);
        for (const auto& s : skipped)
            std::fprintf(stderr, "splinevdb: %s: skipped: %s\n", s.first.c_str(), s.second.c_str());
        return 0;
    }
    if (a.output.empty()) throw Error(a.input, "no output file: expected convert IN OUT.vdb");
    const ConvertOptions opt = convertOptionsOf(a);
    const bool progress = showProgress(a.quiet);
    ConsoleProgress::installInterruptHandler();
    ConsoleProgress reporter(progress);
    runClock().lap("options");
    const ConvertResult res = convertToVdb(a.input, a.output, opt, &reporter);
    {
        const double whole = runClock().sinceLap();
        runClock().times().append(res.phases);
        runClock().lap("convert set-up");
        runClock().times().list.back().second = std::max(0.0, whole - res.phases.total());
    }
    reportConvert(a, res, progress);
    if (a.stats) printPhases("convert");
    return 0;
}

// The options of `convert` in groups: each adds its options to @a c, bound to the fields of @a a.

/// The input and output files, the input format, and the layout and geometry of a raw file.
void addFileOptions(CLI::App* c, ConvertArgs& a)
{
    c->add_option("input", a.input,
                  "Input volume (.npy, .npz, .nrrd/.nhdr, .nii/.nii.gz/.hdr, .mha/.mhd, .vti (VTK "
                  "ImageData), .tif stack or directory/glob of slices with --spacing, DICOM series "
                  "directory or multi-frame .dcm, .h5/.hdf5/.nc (HDF5, NetCDF-4), or raw with "
                  "--dims and --type)")
        ->required();
    c->add_option("output", a.output,
                  "Output .vdb file, or .nvdb for NanoVDB (written atomically; never the input; "
                  "not with --list-series)");
    c->add_option("--format", a.format,
                  "Input format raw|npy|npz|nrrd|nifti|metaimage|tiff|dicom|hdf5|vti (default: "
                  "from the file name; a directory is a TIFF stack when it holds .tif files, else "
                  "a DICOM series; a glob is a TIFF stack)");
    c->add_option("--dims", a.dims, "Raw: samples along x,y,z, e.g. 256,256,128");
    c->add_option("--type", a.type, "Raw: element type u8|i8|u16|i16|u32|i32|f32|f64");
    c->add_option("--endian", a.endian, "Raw: byte order little|big (default little)");
    c->add_option("--offset", a.offset, "Raw: header bytes to skip (default 0)");
    c->add_option("--axes", a.axes,
                  "Array index order: zyx = shape (nz,ny,nx), x fastest (default; raw, SimpleITK); "
                  "xyz = indexed [x][y][z] (nibabel, pyopenvdb)");
    c->add_option("--spacing", a.spacing,
                  "Voxel spacing sx,sy,sz (world = origin + index * spacing); SZ alone for a TIFF "
                  "stack whose resolution tags give x,y");
    c->add_option("--origin", a.origin, "World position ox,oy,oz of the centre of voxel (0,0,0)");
}

/// The grid's name, background, tolerance, non-finite policy and world convention.
void addGridOptions(CLI::App* c, ConvertArgs& a)
{
    c->add_option("--name", a.name, "Grid name (default density)");
    c->add_option(
        "--background", a.background,
        "Background value (default: 0 when no value is below 0, else the most common value on the "
        "volume's faces when it covers a quarter of them, else the smallest value)");
    c->add_option("--tolerance", a.tolerance,
                  "Voxels within this of the background become inactive (default 0)");
    c->add_option("--nan,--non-finite", a.nonFinite,
                  "NaN/Inf samples: error|zero|background (default error)");
    c->add_option(
        "--world", a.world,
        "World convention ras|lps|file (default ras: +x right, +y anterior, +z superior, as NIfTI; "
        "lps as DICOM/ITK; file = the file's own). Raw and npy inputs keep their coordinates");
}

/// Which array, dataset, series, frame or channel of the input is converted.
void addSelectOptions(CLI::App* c, ConvertArgs& a)
{
    c->add_option("--array", a.array,
                  ".npz or .vti input: the array to convert (default: the only one; .vti: a point "
                  "data array)");
    c->add_option("--dataset", a.dataset,
                  "HDF5/NetCDF-4 input: the dataset to convert, e.g. /group/name (default: the "
                  "only 3-D dataset)");
    c->add_option("--series", a.series, "DICOM directory: the series instance UID to convert");
    c->add_flag("--list-series", a.listSeries,
                "DICOM directory: list its series (UID, file count) and exit");
    c->add_option("--frame", a.frame, "4-D input: the frame (time index) to convert");
    c->add_option("--channel", a.channel,
                  "Multi-channel input: the channel to convert (.vti: the component of a "
                  "multi-component array)");
}

/// The grid class and the value maps (threshold, rescale, normalize, invert).
void addValueOptions(CLI::App* c, ConvertArgs& a)
{
    c->add_option(
        "--class", a.gridClass,
        "fog (the values; default) or levelset (narrow-band signed distance to the --iso surface)");
    c->add_option("--iso", a.iso,
                  "--class levelset: isovalue V; inside (negative) is where values exceed V");
    c->add_option("--band", a.band,
                  "--class levelset: half width in voxels (default 2 + the coefficient halo of "
                  "--coeff-tolerance)");
    c->add_option(
        "--threshold", a.threshold,
        "Keep values in [LO,HI] (HI optional: no upper bound); others become inactive background");
    c->add_option("--rescale", a.rescale,
                  "value = value * SLOPE + INTERCEPT (after the file's own scaling)");
    c->add_flag("--normalize", a.normalize, "Map the data range (or --window) to [0,1], clamped");
    c->add_option("--window", a.window, "With --normalize: the LO,HI mapped to 0 and 1");
    c->add_flag("--invert", a.invert, "value = 1 - value when normalized, else min + max - value");
}

/// How the output is stored (half floats, compression, coefficients, NanoVDB) and reported.
void addOutputOptions(CLI::App* c, ConvertArgs& a)
{
    c->add_flag("--half", a.half, "Save the values as 16-bit half floats");
    c->add_option(
        "--compression", a.compression,
        "auto|blosc|zip|none (default auto: blosc where a sample of the grid's leaves shrinks by "
        "10% or more with it, else none; incompressible floats then cost no compression time)");
    c->add_option(
        "--coeff-compression", a.coeffCompression,
        "blosc|zip|none for the coefficient grid (default none: coefficients are incompressible "
        "floats, blosc saves about 5% of their size for a slower write and read)");
    c->add_flag("--coefficients", a.coefficients,
                "Also store the sparse interpolating B-spline coefficient grid");
    c->add_option("--coeff-tolerance", a.coeffTolerance,
                  "Coefficient tolerance relative to the data range (default 1e-6)");
    c->add_flag("--nanovdb", a.nanovdb,
                "Write NanoVDB (also chosen by OUT.nvdb): the grid, and the coefficients with "
                "--coefficients (grid <name>_bspline_coeff); no file metadata");
    c->add_option("--nanovdb-type", a.nanovdbType,
                  "NanoVDB values: float (exact; default), fp16 (16 bits per leaf range) or fpn "
                  "(fewest bits within --nanovdb-tolerance)");
    c->add_option("--nanovdb-tolerance", a.nanovdbTolerance,
                  "fpn: largest error relative to the grid's value range (default 1e-3)");
    c->add_flag(
        "--keep-source-path", a.keepSourcePath,
        "Record the input path as given in splinevdb_source_file (default: its file name only)");
    c->add_flag(
        "--stats", a.stats,
        "Print the wall time of every phase of the process on stderr (they sum to its wall time)");
    c->add_flag("-q,--quiet", a.quiet, "No progress output");
}

} // namespace

Action addConvert(CLI::App& app)
{
    auto args = std::make_shared<ConvertArgs>();
    CLI::App* c =
        app.add_subcommand("convert", "Convert a raw, .npy, NRRD, NIfTI, MetaImage, VTK ImageData, "
                                      "TIFF, DICOM or HDF5 volume to a sparse .vdb FloatGrid");
    // The options in the order --help lists them.
    addFileOptions(c, *args);
    addGridOptions(c, *args);
    addSelectOptions(c, *args);
    addValueOptions(c, *args);
    addOutputOptions(c, *args);
    // OUT is required except with --list-series: a missing OUT is a usage error (exit 2).
    c->parse_complete_callback([args] {
        if (!args->listSeries && args->output.empty()) throw CLI::RequiredError("output");
    });
    return [args] { return runConvert(*args); };
}

} // namespace cli
} // namespace splinevdb
