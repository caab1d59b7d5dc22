// End-to-end tests of the splinevdb CLI: convert -> info -> sample, geometry, and failures.
#include "TestSupport.h"

#include <cmath>
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

namespace fs = std::filesystem;

namespace {

constexpr int NX = 7, NY = 6, NZ = 5;

/// Value of voxel (i,j,k) in the test volumes (negative, zero and positive values).
int rampValue(int i, int j, int k) { return i + 10 * j + 100 * k - 50; }

std::string cli() { return "'" + testsupport::cliPath() + "'"; }
std::string q(const std::string& s) { return "'" + s + "'"; }

void writeRampI16(const std::string& path)
{
    std::ofstream f(path, std::ios::binary);
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i) {
                const auto v = std::int16_t(rampValue(i, j, k));
                f.write(reinterpret_cast<const char*>(&v), 2);
            }
}

std::string allVoxels(double sx = 1, double sy = 1, double sz = 1, double ox = 0, double oy = 0,
                      double oz = 0)
{
    std::ostringstream s;
    s.precision(17);
    s << "# every voxel centre\n";
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i)
                s << ox + sx * i << " " << oy + sy * j << " " << oz + sz * k << "\n";
    return s.str();
}

/// Rows of numbers of the sample output; each must have 7 columns.
std::vector<std::vector<double>> rows(const std::string& out)
{
    std::vector<std::vector<double>> r;
    std::istringstream in(out);
    std::string line;
    while (std::getline(in, line)) {
        std::istringstream ls(line);
        std::vector<double> v;
        double x;
        while (ls >> x) v.push_back(x);
        EXPECT_EQ(v.size(), 7u) << "line: " << line;
        r.push_back(v);
    }
    return r;
}

using testsupport::contains;

/// stderr is one line "splinevdb: ...".
void expectOneLineError(const testsupport::RunResult& r, const std::string& mustContain)
{
    EXPECT_NE(r.exitCode, 0);
    EXPECT_EQ(r.err.rfind("splinevdb: ", 0), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_TRUE(contains(r.err, mustContain)) << "expected '" << mustContain << "' in: " << r.err;
}

std::vector<std::string> leftovers(const std::string& dir)
{
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(dir))
        if (contains(e.path().filename().string(), ".tmp-")) out.push_back(e.path().string());
    return out;
}

} // namespace

TEST(Cli, ConvertInfoSampleRoundTrip)
{
    const std::string dir = testsupport::tempDir("cli_roundtrip");
    writeRampI16(dir + "/in.raw");
    auto r = testsupport::run(cli() + " convert " + q(dir + "/in.raw") + " " + q(dir + "/out.vdb")
                              + " --dims 7,6,5 --type i16");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(r.out, "");
    // No progress when stderr is not a terminal; the ramp goes down to -50, so convert chose (and
    // reports) the background -50, its smallest value (no face value covers a quarter of the
    // faces).
    EXPECT_EQ(r.err, "splinevdb: " + dir
                         + "/out.vdb: background -50 (the smallest value: the data go below 0; "
                           "--background V sets it)\n");

    r = testsupport::run(cli() + " info " + q(dir + "/out.vdb"));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_TRUE(contains(r.out, "grid 0: density")) << r.out;
    EXPECT_TRUE(contains(r.out, "dims (x,y,z):   7 x 6 x 5")) << r.out;
    EXPECT_TRUE(contains(r.out, "value type:     float")) << r.out;
    EXPECT_TRUE(contains(r.out, "class:          fog volume")) << r.out;
    EXPECT_TRUE(contains(r.out, "active voxels:  209"))
        << r.out; // 210 minus the voxel equal to the background -50
    EXPECT_TRUE(contains(r.out, "background:     -50")) << r.out;
    EXPECT_TRUE(contains(r.out, "splinevdb_source_type: i16")) << r.out;
    EXPECT_TRUE(contains(r.out, "splinevdb_value_min: -50")) << r.out;
    EXPECT_TRUE(contains(r.out, "splinevdb_value_max: 406")) << r.out;
    EXPECT_TRUE(contains(r.out, "splinevdb_version: ")) << r.out;
    EXPECT_TRUE(contains(r.out, "splinevdb_source_file: in.raw\n"))
        << r.out; // the name, not the directory
    EXPECT_FALSE(contains(r.out.substr(r.out.find('\n')), dir))
        << r.out; // only the first line names out.vdb
    r = testsupport::run(cli() + " convert " + q(dir + "/in.raw") + " " + q(dir + "/path.vdb")
                         + " --dims 7,6,5 --type i16 --keep-source-path -q");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    r = testsupport::run(cli() + " info " + q(dir + "/path.vdb"));
    EXPECT_TRUE(contains(r.out, "splinevdb_source_file: " + dir + "/in.raw\n")) << r.out;

    for (const char* filter : {"nearest", "trilinear"}) {
        r = testsupport::run(cli() + " sample " + q(dir + "/out.vdb") + " --filter " + filter,
                             allVoxels());
        ASSERT_EQ(r.exitCode, 0) << r.err;
        const auto v = rows(r.out);
        ASSERT_EQ(v.size(), std::size_t(NX * NY * NZ)) << filter;
        std::size_t n = 0;
        for (int k = 0; k < NZ; ++k)
            for (int j = 0; j < NY; ++j)
                for (int i = 0; i < NX; ++i, ++n) {
                    ASSERT_EQ(v[n][0], i);
                    ASSERT_EQ(v[n][3], rampValue(i, j, k))
                        << filter << " at voxel " << i << "," << j << "," << k;
                }
    }
    // Trilinear gradient of the linear ramp in the interior, index space.
    r = testsupport::run(cli() + " sample " + q(dir + "/out.vdb")
                             + " --filter trilinear --gradient analytic",
                         "2.25 3.5 1.75\n");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto g = rows(r.out);
    ASSERT_EQ(g.size(), 1u);
    EXPECT_NEAR(g[0][3], 2.25 + 35 + 175 - 50, 1e-4);
    EXPECT_NEAR(g[0][4], 1.0, 1e-5);
    EXPECT_NEAR(g[0][5], 10.0, 1e-5);
    EXPECT_NEAR(g[0][6], 100.0, 1e-4);
}

TEST(Cli, WorldSpaceFollowsSpacingAndOrigin)
{
    const std::string dir = testsupport::tempDir("cli_world");
    writeRampI16(dir + "/in.raw");
    auto r =
        testsupport::run(cli() + " convert " + q(dir + "/in.raw") + " " + q(dir + "/w.vdb")
                         + " --dims 7,6,5 --type i16 --spacing 2,3,4 --origin 10,-20,30 --name ct");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    r = testsupport::run(cli() + " info " + q(dir + "/w.vdb"));
    EXPECT_TRUE(contains(r.out, "voxel size:     2, 3, 4")) << r.out;
    EXPECT_TRUE(contains(r.out, "t:          10, -20, 30")) << r.out;

    // World position origin + spacing * ijk is the centre of voxel (i,j,k).
    r = testsupport::run(cli() + " sample " + q(dir + "/w.vdb")
                             + " --grid ct --filter nearest --space world",
                         allVoxels(2, 3, 4, 10, -20, 30));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto v = rows(r.out);
    ASSERT_EQ(v.size(), std::size_t(NX * NY * NZ));
    std::size_t n = 0;
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i, ++n)
                ASSERT_EQ(v[n][3], rampValue(i, j, k)) << i << "," << j << "," << k;

    // Gradients are in the space of the points: world divides by the spacing.
    r = testsupport::run(cli() + " sample " + q(dir + "/w.vdb")
                             + " --filter trilinear --gradient central --space world",
                         "16.5 -8.5 42\n");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    auto w = rows(r.out);
    ASSERT_EQ(w.size(), 1u);
    EXPECT_NEAR(w[0][3], 3.25 + 10 * (11.5 / 3) + 100 * 3 - 50, 1e-3);
    EXPECT_NEAR(w[0][4], 1.0 / 2, 1e-4);
    EXPECT_NEAR(w[0][5], 10.0 / 3, 1e-4);
    EXPECT_NEAR(w[0][6], 100.0 / 4, 1e-3);
    r = testsupport::run(cli() + " sample " + q(dir + "/w.vdb")
                             + " --filter trilinear --gradient central",
                         "3.25 3.8333333333333335 3\n");
    w = rows(r.out);
    ASSERT_EQ(w.size(), 1u);
    EXPECT_NEAR(w[0][4], 1.0, 1e-4); // float central differences of values near 380
    EXPECT_NEAR(w[0][6], 100.0, 1e-3);
}

TEST(Cli, CoefficientsAreStoredAndReused)
{
    const std::string dir = testsupport::tempDir("cli_coeff");
    writeRampI16(dir + "/in.raw");
    auto r = testsupport::run(cli() + " convert " + q(dir + "/in.raw") + " " + q(dir + "/c.vdb")
                              + " --dims 7,6,5 --type i16 --coefficients --coeff-tolerance 1e-6");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    r = testsupport::run(cli() + " info " + q(dir + "/c.vdb"));
    EXPECT_TRUE(contains(r.out, "grid 1: ")) << r.out;
    EXPECT_TRUE(contains(r.out, "coefficients of grid 'density'")) << r.out;
    r = testsupport::run(cli() + " sample " + q(dir + "/c.vdb")
                             + " --filter bspline-interp --gradient analytic",
                         allVoxels());
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto v = rows(r.out);
    ASSERT_EQ(v.size(), std::size_t(NX * NY * NZ));
    std::size_t n = 0;
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i, ++n)
                ASSERT_NEAR(v[n][3], rampValue(i, j, k), 556 * 1e-5)
                    << "interpolation at " << i << "," << j << "," << k;
}

TEST(Cli, NpyAxesConventions)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy");
    const std::string dir = testsupport::tempDir("cli_npy");
    const std::string script =
        "import sys, numpy as np\n"
        "k, j, i = np.meshgrid(np.arange(5), np.arange(6), np.arange(7), indexing='ij')\n"
        "a = (i + 10 * j + 100 * k - 50).astype(np.float32)\n"
        "np.save(sys.argv[1] + '/zyx.npy', a)\n"
        "np.save(sys.argv[1] + '/xyz.npy', np.ascontiguousarray(a.transpose(2, 1, 0)))\n"
        "np.save(sys.argv[1] + '/xyzF.npy', np.asfortranarray(a.transpose(2, 1, 0)))\n";
    {
        std::ofstream(dir + "/make.py") << script;
    }
    auto r = testsupport::run(py + " " + q(dir + "/make.py") + " " + q(dir));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    for (const std::string name : {"zyx", "xyz", "xyzF"}) {
        const std::string axes = name == "zyx" ? "" : " --axes xyz";
        r = testsupport::run(cli() + " convert " + q(dir + "/" + name + ".npy") + " "
                             + q(dir + "/" + name + ".vdb") + axes);
        ASSERT_EQ(r.exitCode, 0) << r.err;
        r = testsupport::run(cli() + " info " + q(dir + "/" + name + ".vdb"));
        EXPECT_TRUE(contains(r.out, "dims (x,y,z):   7 x 6 x 5")) << name << "\n" << r.out;
        r = testsupport::run(cli() + " sample " + q(dir + "/" + name + ".vdb")
                                 + " --filter nearest",
                             "6 0 0\n0 5 0\n0 0 4\n3 2 1\n");
        ASSERT_EQ(r.exitCode, 0) << r.err;
        const auto v = rows(r.out);
        ASSERT_EQ(v.size(), 4u);
        EXPECT_EQ(v[0][3], rampValue(6, 0, 0)) << name;
        EXPECT_EQ(v[1][3], rampValue(0, 5, 0)) << name;
        EXPECT_EQ(v[2][3], rampValue(0, 0, 4)) << name;
        EXPECT_EQ(v[3][3], rampValue(3, 2, 1)) << name;
    }
    // Without --axes xyz the [x][y][z] array is read as (nz, ny, nx): the scrambled volume info
    // makes visible.
    r = testsupport::run(cli() + " convert " + q(dir + "/xyz.npy") + " " + q(dir + "/wrong.vdb"));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    r = testsupport::run(cli() + " info " + q(dir + "/wrong.vdb"));
    EXPECT_TRUE(contains(r.out, "dims (x,y,z):   5 x 6 x 7")) << r.out;
}

TEST(Cli, BadInputsFailCleanly)
{
    const std::string dir = testsupport::tempDir("cli_errors");
    writeRampI16(dir + "/in.raw");
    const std::string out = dir + "/out.vdb";
    const std::string convert = cli() + " convert " + q(dir + "/in.raw") + " " + q(out);

    auto r = testsupport::run(convert + " --dims 7,6,6 --type i16"); // truncated raw
    expectOneLineError(r, "in.raw");
    EXPECT_TRUE(contains(r.err, "expected at least 504 bytes")
                && contains(r.err, "found 420 bytes"))
        << r.err;
    r = testsupport::run(convert + " --dims 4294967296,4294967296,2 --type u8");
    expectOneLineError(r, "overflow");
    r = testsupport::run(cli() + " convert " + q(dir + "/missing.raw") + " " + q(out)
                         + " --dims 1,1,1 --type u8");
    expectOneLineError(r, "missing.raw: no such file");
    r = testsupport::run(convert + " --dims 7,6,5 --type float");
    expectOneLineError(r, "--type: unknown element type 'float'");
    r = testsupport::run(convert + " --dims 7,6 --type i16");
    expectOneLineError(r, "--dims");
    r = testsupport::run(convert + " --dims 7,6,5 --type i16 --spacing 1,0,1");
    expectOneLineError(r, "spacing");
    r = testsupport::run(convert + " --type i16");
    expectOneLineError(r, "dims");
    EXPECT_FALSE(testsupport::exists(out)) << "no output file on error";

    // An existing output is untouched by a failing conversion.
    {
        std::ofstream(out) << "previous contents";
    }
    r = testsupport::run(convert + " --dims 7,6,6 --type i16");
    EXPECT_NE(r.exitCode, 0);
    EXPECT_EQ(testsupport::readFile(out), "previous contents");
    // ... also when the failure happens while writing (file size limit).
    std::string big(512 * 1024, '\0');
    for (std::size_t n = 0; n < big.size(); ++n) big[n] = char((n * 2654435761u) >> 13);
    {
        std::ofstream(dir + "/noise.raw", std::ios::binary) << big;
    }
    r = testsupport::run("ulimit -f 64; " + cli() + " convert " + q(dir + "/noise.raw") + " "
                         + q(out) + " --dims 64,64,32 --type f32 --non-finite zero");
    expectOneLineError(r, "out.vdb: cannot write");
    EXPECT_EQ(testsupport::readFile(out), "previous contents");
    EXPECT_TRUE(leftovers(dir).empty()) << leftovers(dir)[0];

    // The input is never overwritten.
    fs::copy_file(dir + "/in.raw", dir + "/data.vdb");
    r = testsupport::run(cli() + " convert " + q(dir + "/data.vdb") + " " + q(dir + "/data.vdb")
                         + " --format raw --dims 7,6,5 --type i16");
    expectOneLineError(r, "refusing to overwrite the input");
    EXPECT_EQ(testsupport::readFile(dir + "/data.vdb"), testsupport::readFile(dir + "/in.raw"));

    // info and sample.
    r = testsupport::run(cli() + " info " + q(dir + "/in.raw"));
    expectOneLineError(r, "in.raw: not a VDB file");
    r = testsupport::run(cli() + " info " + q(dir + "/nothing.vdb"));
    expectOneLineError(r, "nothing.vdb: no such file");
    ASSERT_EQ(testsupport::run(convert + " --dims 7,6,5 --type i16").exitCode, 0);
    r = testsupport::run(cli() + " sample " + q(out) + " --filter trilinear",
                         "1 2 3\n# fine\n\n1 2\n");
    expectOneLineError(r, "<stdin>: line 4");
    EXPECT_EQ(r.out, "") << "nothing printed when a line is malformed";
    {
        std::ofstream(dir + "/pts.txt") << "1 2 3\n1 2 x\n";
    }
    r = testsupport::run(cli() + " sample " + q(out) + " --points " + q(dir + "/pts.txt"));
    expectOneLineError(r, "pts.txt: line 2");
    r = testsupport::run(cli() + " sample " + q(out) + " --points " + q(dir + "/nopts.txt"));
    expectOneLineError(r, "nopts.txt: no such file");
    r = testsupport::run(cli() + " sample " + q(out) + " --filter cubic", "1 2 3\n");
    expectOneLineError(r, "cubic");
    r = testsupport::run(cli() + " sample " + q(out) + " --grid nope", "1 2 3\n");
    expectOneLineError(r, "no grid named 'nope'");
    r = testsupport::run(cli() + " sample " + q(out) + " --filter nearest --gradient analytic",
                         "1 2 3\n");
    expectOneLineError(r, "analytic");
    r = testsupport::run(cli() + " convert " + q(dir + "/in.raw"));
    EXPECT_EQ(r.exitCode, 2) << "usage errors exit with 2";
    EXPECT_TRUE(leftovers(dir).empty());
}

TEST(Cli, PointsFromAFile)
{
    const std::string dir = testsupport::tempDir("cli_points");
    writeRampI16(dir + "/in.raw");
    ASSERT_EQ(testsupport::run(cli() + " convert " + q(dir + "/in.raw") + " " + q(dir + "/o.vdb")
                               + " --dims 7,6,5 --type i16 --quiet")
                  .exitCode,
              0);
    {
        std::ofstream(dir + "/p.txt") << "# x y z\n1,2,3\n\n4 5 1   # comment\n";
    }
    const auto r = testsupport::run(cli() + " sample " + q(dir + "/o.vdb")
                                    + " --filter nearest --points " + q(dir + "/p.txt"));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto v = rows(r.out);
    ASSERT_EQ(v.size(), 2u);
    EXPECT_EQ(v[0][3], rampValue(1, 2, 3));
    EXPECT_EQ(v[1][3], rampValue(4, 5, 1));
}

TEST(Cli, RealCtHeadFromSharedData)
{
    SPLINEVDB_REQUIRE_SHARED_DATA(data);
    const std::string dir = testsupport::tempDir("cli_headsq");
    auto r = testsupport::run("gzip -dc " + q(data + "/headsq_int16.raw.gz") + " > "
                              + q(dir + "/head.raw"));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const std::string raw = testsupport::readFile(dir + "/head.raw");
    ASSERT_EQ(raw.size(), std::size_t(64 * 64 * 93 * 2));
    r = testsupport::run(cli() + " convert " + q(dir + "/head.raw") + " " + q(dir + "/head.vdb")
                         + " --dims 64,64,93 --type i16 --spacing 3.2,3.2,1.5");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    r = testsupport::run(cli() + " info " + q(dir + "/head.vdb"));
    EXPECT_TRUE(contains(r.out, "splinevdb_value_max: 3926")) << r.out;
    const int probes[][3] = {{32, 32, 46}, {10, 50, 20}, {63, 0, 92}, {20, 40, 70}};
    std::ostringstream pts;
    for (const auto& p : probes)
        pts << p[0] * 3.2 << " " << p[1] * 3.2 << " " << p[2] * 1.5 << "\n";
    r = testsupport::run(
        cli() + " sample " + q(dir + "/head.vdb") + " --filter nearest --space world", pts.str());
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto v = rows(r.out);
    ASSERT_EQ(v.size(), 4u);
    for (std::size_t n = 0; n < 4; ++n) {
        const std::size_t idx = std::size_t(probes[n][0] + 64 * (probes[n][1] + 64 * probes[n][2]));
        std::int16_t expected;
        std::memcpy(&expected, raw.data() + 2 * idx, 2);
        EXPECT_EQ(v[n][3], expected)
            << "voxel " << probes[n][0] << "," << probes[n][1] << "," << probes[n][2];
    }
}

namespace {

/// The phase table `--stats` prints: (name, seconds) rows and the "total" line.
struct PhaseTable {
    std::vector<std::pair<std::string, double>> rows;
    double total = -1.0;
};

PhaseTable phaseTable(const std::string& err)
{
    PhaseTable t;
    std::istringstream in(err.substr(std::min(err.size(), err.find(" phases (wall clock"))));
    std::string line;
    std::getline(in, line); // the title
    while (std::getline(in, line)) {
        const std::size_t s = line.rfind(" s");
        if (line.size() < 3 || line.compare(0, 2, "  ") != 0 || s == std::string::npos) break;
        std::istringstream f(line);
        std::string name, word;
        double secs = 0.0;
        while (f >> word) {
            char* end = nullptr;
            const double v = std::strtod(word.c_str(), &end);
            if (end && *end == '\0' && !name.empty()) {
                secs = v;
                break;
            }
            name += (name.empty() ? "" : " ") + word;
        }
        if (name == "total")
            t.total = secs;
        else
            t.rows.emplace_back(name, secs);
    }
    return t;
}

/// Checks a phase table against the process's wall time measured from outside.
void expectPhasesSumToTheWallTime(const std::string& err, double wall,
                                  const std::vector<std::string>& names)
{
    const PhaseTable t = phaseTable(err);
    ASSERT_GT(t.total, 0.0) << err;
    double sum = 0.0;
    for (const auto& [name, secs] : t.rows) {
        EXPECT_GE(secs, 0.0) << name;
        sum += secs;
    }
    EXPECT_NEAR(sum, t.total, 0.002 * double(t.rows.size())) << "the rows add up to the total";
    for (const std::string& n : names)
        EXPECT_TRUE(
            std::any_of(t.rows.begin(), t.rows.end(), [&](const auto& r) { return r.first == n; }))
            << "no phase '" << n << "' in\n"
            << err;
    // The total covers the process from its start to its exit: within the time fork/exec and the
    // shell add around it, and never more than the wall time seen from outside.
    EXPECT_LE(t.total, wall + 0.02) << err;
    EXPECT_GE(t.total, 0.9 * wall - 0.1) << err;
}

double wallOf(const std::string& command, testsupport::RunResult& r)
{
    const auto t0 = std::chrono::steady_clock::now();
    r = testsupport::run(command);
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

} // namespace

TEST(Cli, StatsPhasesSumToTheProcessWallTime)
{
    const std::string dir = testsupport::tempDir("cli_stats");
    writeRampI16(dir + "/in.raw");
    testsupport::RunResult r;
    double wall = wallOf(cli() + " convert -q --stats " + q(dir + "/in.raw") + " "
                             + q(dir + "/c.vdb") + " --dims 7,6,5 --type i16 --coefficients",
                         r);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    expectPhasesSumToTheWallTime(
        r.err, wall, {"start (to main)", "read + grid", "coefficients", "write", "exit"});
    wall = wallOf(cli() + " render -q --stats --res 64x64 " + q(dir + "/c.vdb") + " "
                      + q(dir + "/c.png") + " --mode iso",
                  r);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    expectPhasesSumToTheWallTime(
        r.err, wall,
        {"start (to main)", "read", "skip mask", "rays", "image library (wait)", "write", "exit"});
}
