// The direct cubic B-spline transform against scipy.ndimage (value-for-value
// reference vectors). The vectors are in tests/data/scipy/, written by
// tools/make_scipy_reference.py with Debian's scipy 1.10.1 (see each file's header);
// the last test regenerates them and checks they equal the committed files.
//
// Tolerances (chosen from the arithmetic, not from observed errors; R = max|f - b|
// of the line or volume, b = 0 except for the constant boundary):
// - double with tolerance DBL_EPSILON (horizon 28, truncation ~|z|^28 ~ 1e-16):
//   1e-12 R, i.e. a few thousand double ulps; scipy's own interpolation residual is ~1e-16.
// - double with the default tolerance 1e-7 (horizon 13): the truncated mirror
//   initial sum is off by at most 6 R |z|^13 / (1 - |z|) = 3.0e-7 R, which the
//   anticausal pass scales by |z| / (1 - z^2) = 0.29: 0.9e-7 R. Bound used: 2e-7 R.
// - float data (prefilterLine<float>, accumulating in double): the truncation above,
//   plus rounding of the stored coefficients (|c| <= 3 R in 1D: 1.8e-7 R) and, if the
//   causal result is stored in float, of it (|c+| <= 6 R / (1 - |z|) = 8.2 R, rounding
//   4.9e-7 R through the anticausal pass's l1 gain |z| / (1 - |z|) = 0.37: 1.8e-7 R):
//   at most 4.6e-7 R. Bound used: 1e-6 R.
// - float volumes (prefilterVolume(float*), three passes, each storing in float):
//   coefficients reach ~12 R here (up to 27 R in 3D), so storage alone costs up to
//   2^-24 |c| per pass; bound used: 1e-6 * max|c_ref|, i.e. at least 8 float ulps of
//   the largest coefficient.
#include "TestSupport.h"

#include <splinevdb/coeff/Prefilter.h>
#include <splinevdb/util/Error.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

using namespace splinevdb;

namespace {

std::string scipyDir() { return testsupport::testDataDir() + "/scipy"; }
using testsupport::dataLines;

struct LineCase {
    std::string mode;
    std::size_t n = 0;
    double background = 0.0;
    std::vector<double> f, c;
};

std::vector<LineCase> readLines()
{
    std::vector<LineCase> cases;
    for (const std::string& l : dataLines(scipyDir() + "/prefilter_1d.txt")) {
        std::istringstream s(l);
        LineCase lc;
        s >> lc.mode >> lc.n >> lc.background;
        lc.f.resize(lc.n);
        lc.c.resize(lc.n);
        for (double& v : lc.f) s >> v;
        for (double& v : lc.c) s >> v;
        EXPECT_FALSE(s.fail()) << "bad line: " << l.substr(0, 60);
        cases.push_back(lc);
    }
    return cases;
}

Boundary boundaryOf(const std::string& mode)
{
    if (mode == "mirror") return Boundary::Mirror;
    if (mode == "grid-wrap") return Boundary::Periodic;
    if (mode == "constant") return Boundary::Constant;
    ADD_FAILURE() << "unknown mode " << mode;
    return Boundary::Mirror;
}

double rangeOf(const LineCase& lc)
{
    double r = 0.0;
    for (double v : lc.f) r = std::max(r, std::abs(v - lc.background));
    return r;
}

struct Volume {
    std::size_t nx = 0, ny = 0, nz = 0;
    std::vector<double> f, cm, cw;
};

Volume readRandomVolume()
{
    Volume v;
    const auto lines = dataLines(scipyDir() + "/volume_random.txt");
    if (lines.empty()) return v;
    std::istringstream d(lines[0]);
    std::string tag;
    d >> tag >> v.nx >> v.ny >> v.nz;
    EXPECT_EQ(tag, "dims");
    EXPECT_EQ(lines.size(), 1 + v.nx * v.ny * v.nz);
    for (std::size_t n = 1; n < lines.size(); ++n) {
        std::istringstream s(lines[n]);
        std::size_t i, j, k;
        double f, cm, cw;
        s >> i >> j >> k >> f >> cm >> cw;
        EXPECT_FALSE(s.fail());
        // the file is x fastest: line n-1 is element i + nx*(j + ny*k)
        EXPECT_EQ(n - 1, i + v.nx * (j + v.ny * k));
        v.f.push_back(f);
        v.cm.push_back(cm);
        v.cw.push_back(cw);
    }
    return v;
}

struct ConstantVolume {
    std::size_t nx = 0, ny = 0, nz = 0;
    double background = 0.0;
    std::vector<double> f;
    int box0[3] = {0, 0, 0};
    std::size_t boxDims[3] = {0, 0, 0};
    std::vector<double> c; // over the cbox, x fastest
};

ConstantVolume readConstantVolume()
{
    ConstantVolume v;
    const auto lines = dataLines(scipyDir() + "/volume_constant.txt");
    if (lines.size() < 3) return v;
    std::string tag;
    std::istringstream d(lines[0]);
    d >> tag >> v.nx >> v.ny >> v.nz;
    EXPECT_EQ(tag, "dims");
    std::istringstream b(lines[1]);
    b >> tag >> v.background;
    EXPECT_EQ(tag, "background");
    std::size_t n = 2;
    for (; n < 2 + v.nx * v.ny * v.nz; ++n) v.f.push_back(std::strtod(lines[n].c_str(), nullptr));
    std::istringstream cb(lines[n++]);
    cb >> tag >> v.box0[0] >> v.box0[1] >> v.box0[2] >> v.boxDims[0] >> v.boxDims[1]
        >> v.boxDims[2];
    EXPECT_EQ(tag, "cbox");
    for (; n < lines.size(); ++n) v.c.push_back(std::strtod(lines[n].c_str(), nullptr));
    EXPECT_EQ(v.c.size(), v.boxDims[0] * v.boxDims[1] * v.boxDims[2]);
    return v;
}

double maxAbs(const std::vector<double>& v)
{
    double m = 0.0;
    for (double x : v) m = std::max(m, std::abs(x));
    return m;
}

template <typename T>
double runLine(const LineCase& lc, const PrefilterOptions& opt, std::ptrdiff_t stride,
               std::vector<T>& out)
{
    // the line at the given stride inside a buffer whose other entries must stay untouched
    const T junk = T(12345.5);
    std::vector<T> buf(lc.n * std::size_t(stride), junk);
    for (std::size_t k = 0; k < lc.n; ++k) buf[k * std::size_t(stride)] = T(lc.f[k]);
    prefilterLine<T>(buf.data(), lc.n, stride, opt);
    out.assign(lc.n, T(0));
    double err = 0.0;
    for (std::size_t k = 0; k < buf.size(); ++k) {
        if (k % std::size_t(stride) == 0) {
            out[k / std::size_t(stride)] = buf[k];
            err = std::max(err, std::abs(double(buf[k]) - lc.c[k / std::size_t(stride)]));
        } else {
            EXPECT_EQ(buf[k], junk)
                << lc.mode << " N=" << lc.n << ": entry " << k << " off the line was written";
        }
    }
    return err;
}

template <typename T> void checkLines(double relTol, double tolerance, const char* label)
{
    const auto cases = readLines();
    ASSERT_EQ(cases.size(), 21u);
    double worst = 0.0;
    for (const LineCase& lc : cases) {
        PrefilterOptions opt;
        opt.boundary = boundaryOf(lc.mode);
        opt.background = lc.background;
        if (tolerance > 0) opt.tolerance = tolerance;
        const double R = std::max(rangeOf(lc), 1e-30);
        for (std::ptrdiff_t stride : {1, 3}) {
            std::vector<T> out;
            const double err = runLine<T>(lc, opt, stride, out);
            worst = std::max(worst, err / R);
            EXPECT_LE(err, relTol * R)
                << label << " " << lc.mode << " N=" << lc.n << " stride " << stride
                << ": max |c - scipy| = " << err << " (R = " << R << ")";
        }
    }
    std::printf("[scipy] %s: max |c - scipy| / R = %.3g (bound %.1g)\n", label, worst, relTol);
}

} // namespace

TEST(ScipyPrefilter, LinesDoubleExactInit)
{
    checkLines<double>(1e-12, DBL_EPSILON, "prefilterLine<double>, tolerance DBL_EPSILON");
}

TEST(ScipyPrefilter, LinesDoubleDefaultTolerance)
{
    checkLines<double>(2e-7, 0.0, "prefilterLine<double>, default tolerance 1e-7");
}

TEST(ScipyPrefilter, LinesFloat)
{
    checkLines<float>(1e-6, 0.0, "prefilterLine<float>, default tolerance");
}

TEST(ScipyPrefilter, LinesFloatExactInit)
{
    checkLines<float>(1e-6, DBL_EPSILON, "prefilterLine<float>, tolerance DBL_EPSILON");
}

namespace {

template <typename T>
void checkVolume(Boundary boundary, double relTolOfMaxCoeff, double tolerance, const char* label)
{
    const Volume v = readRandomVolume();
    ASSERT_EQ(v.f.size(), 7u * 6u * 5u);
    const std::vector<double>& ref = boundary == Boundary::Mirror ? v.cm : v.cw;
    std::vector<T> data(v.f.begin(), v.f.end());
    PrefilterOptions opt;
    opt.boundary = boundary;
    if (tolerance > 0) opt.tolerance = tolerance;
    prefilterVolume(data.data(), v.nx, v.ny, v.nz, opt);
    const double cmax = maxAbs(ref), R = maxAbs(v.f);
    double err = 0.0;
    std::size_t worstAt = 0;
    for (std::size_t n = 0; n < ref.size(); ++n) {
        const double e = std::abs(double(data[n]) - ref[n]);
        if (e > err) {
            err = e;
            worstAt = n;
        }
    }
    EXPECT_LE(err, relTolOfMaxCoeff * cmax)
        << label << ": max |c - scipy| = " << err << " at element " << worstAt << " (library "
        << data[worstAt] << ", scipy " << ref[worstAt] << "), max|c| = " << cmax;
    std::printf("[scipy] %s: max |c - scipy| = %.3g = %.3g max|c| = %.3g R (bound %.1g max|c|)\n",
                label, err, err / cmax, err / R, relTolOfMaxCoeff);
}

} // namespace

TEST(ScipyPrefilter, VolumeMirrorDouble)
{
    checkVolume<double>(Boundary::Mirror, 1e-12, DBL_EPSILON, "prefilterVolume(double) mirror");
}

TEST(ScipyPrefilter, VolumeMirrorFloat)
{
    checkVolume<float>(Boundary::Mirror, 1e-6, 0.0, "prefilterVolume(float) mirror");
}

TEST(ScipyPrefilter, VolumePeriodicDouble)
{
    checkVolume<double>(Boundary::Periodic, 1e-12, DBL_EPSILON, "prefilterVolume(double) periodic");
}

TEST(ScipyPrefilter, VolumePeriodicFloat)
{
    checkVolume<float>(Boundary::Periodic, 1e-6, 0.0, "prefilterVolume(float) periodic");
}

namespace {

/// prefilterVolume with Boundary::Constant on the data box padded with b out to the
/// reference's coefficient box. The constant boundary continues b beyond the padded
/// box, so the padding changes nothing but makes the coefficients outside the data
/// box (which differ from b by up to |z|^d) available for comparison.
template <typename T> void checkConstantVolume(double relTolOfMaxCoeff, const char* label)
{
    const ConstantVolume v = readConstantVolume();
    ASSERT_EQ(v.f.size(), 9u * 8u * 7u);
    const std::size_t mx = v.boxDims[0], my = v.boxDims[1], mz = v.boxDims[2];
    std::vector<T> data(mx * my * mz, T(v.background));
    for (std::size_t k = 0; k < v.nz; ++k)
        for (std::size_t j = 0; j < v.ny; ++j)
            for (std::size_t i = 0; i < v.nx; ++i) {
                const std::size_t pi = i - v.box0[0], pj = j - v.box0[1], pk = k - v.box0[2];
                data[pi + mx * (pj + my * pk)] = T(v.f[i + v.nx * (j + v.ny * k)]);
            }
    PrefilterOptions opt;
    opt.boundary = Boundary::Constant;
    opt.background = v.background;
    prefilterVolume(data.data(), mx, my, mz, opt);
    double cmax = 0.0, R = 0.0, err = 0.0, outside = 0.0;
    for (double c : v.c) cmax = std::max(cmax, std::abs(c));
    for (double f : v.f) R = std::max(R, std::abs(f - v.background));
    std::size_t worstAt = 0;
    for (std::size_t n = 0; n < v.c.size(); ++n) {
        const double e = std::abs(double(data[n]) - v.c[n]);
        if (e > err) {
            err = e;
            worstAt = n;
        }
        const int i = int(n % mx) + v.box0[0], j = int(n / mx % my) + v.box0[1],
                  k = int(n / (mx * my)) + v.box0[2];
        if (i < 0 || j < 0 || k < 0 || i >= int(v.nx) || j >= int(v.ny) || k >= int(v.nz))
            outside = std::max(outside, std::abs(v.c[n] - v.background));
    }
    // the coefficients outside the data box are not b (they decay like |z|^d): a
    // prefilter that treated the box as mirror or ignored the background would fail
    EXPECT_GT(outside, 1e-3);
    EXPECT_LE(err, relTolOfMaxCoeff * cmax)
        << label << ": max |c - scipy| = " << err << " at box element " << worstAt << " (library "
        << data[worstAt] << ", scipy " << v.c[worstAt] << ")";
    std::printf("[scipy] %s: max |c - scipy| = %.3g = %.3g max|c| = %.3g R (bound %.1g max|c|)\n",
                label, err, err / cmax, err / R, relTolOfMaxCoeff);
}

} // namespace

TEST(ScipyPrefilter, VolumeConstantDouble)
{
    checkConstantVolume<double>(1e-12, "prefilterVolume(double) constant b=0.25");
}

TEST(ScipyPrefilter, VolumeConstantFloat)
{
    checkConstantVolume<float>(1e-6, "prefilterVolume(float) constant b=0.25");
}

/// The committed vectors are provably the script's output: regenerate them with
/// /usr/bin/python3 into a temporary directory and compare with tests/data/scipy.
TEST(ScipyReference, GeneratorReproducesCommittedFiles)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "scipy");
    const std::string out = testsupport::tempDir("scipy_reference");
    const std::string script = std::string(SPLINEVDB_SOURCE_DIR) + "/tools/make_scipy_reference.py";
    const auto r = testsupport::run(py + " " + script + " --out " + out);
    ASSERT_EQ(r.exitCode, 0) << r.out << r.err;
    // the header line naming the versions, as the script writes it
    const auto version = testsupport::run(py
                                          + " -c \"import scipy, numpy; print('# scipy %s, numpy "
                                            "%s (' % (scipy.__version__, numpy.__version__))\"");
    ASSERT_EQ(version.exitCode, 0) << version.err;
    const std::string versionLine = version.out.substr(0, version.out.find('\n'));
    // "scipy X, numpy Y"
    const std::string versions = versionLine.substr(2, versionLine.size() - 4);
    const bool sameVersions =
        testsupport::readFile(scipyDir() + "/prefilter_1d.txt").find(versionLine)
        != std::string::npos;
    for (const char* name : {"prefilter_1d.txt", "volume_random.txt", "points_mirror.txt",
                             "volume_constant.txt", "points_constant.txt"}) {
        const std::string committed = testsupport::readFile(scipyDir() + "/" + name);
        const std::string fresh = testsupport::readFile(out + "/" + name);
        ASSERT_FALSE(committed.empty()) << name;
        if (sameVersions) {
            EXPECT_TRUE(committed == fresh) << name << " differs from the output of " << script
                                            << " (regenerate and commit it)";
        } else {
            // Another scipy/numpy: the numbers must still agree (the headers name the versions).
            const auto a = dataLines(scipyDir() + "/" + name), b = dataLines(out + "/" + name);
            ASSERT_EQ(a.size(), b.size()) << name;
            for (std::size_t n = 0; n < a.size(); ++n) {
                std::istringstream sa(a[n]), sb(b[n]);
                std::string ta, tb;
                while (sa >> ta && sb >> tb) {
                    char* ea = nullptr;
                    char* eb = nullptr;
                    const double va = std::strtod(ta.c_str(), &ea),
                                 vb = std::strtod(tb.c_str(), &eb);
                    if (*ea || *eb) {
                        EXPECT_EQ(ta, tb) << name << " line " << n;
                        continue;
                    }
                    EXPECT_NEAR(va, vb, 1e-10 * std::max(1.0, std::abs(va)))
                        << name << " line " << n;
                }
            }
        }
    }
    std::printf("[scipy] regenerated with %s (%s): %s\n", py.c_str(), versions.c_str(),
                sameVersions
                    ? "same versions as the committed files, compared byte for byte"
                    : "other versions than the committed files, numbers compared to 1e-10");
}
