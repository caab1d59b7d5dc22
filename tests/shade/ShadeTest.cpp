// Transfer functions (presets, CSV, ParaView JSON, errors) and shading (normals, Blinn-Phong).
#include "TestSupport.h"

#include <splinevdb/shade/Shading.h>
#include <splinevdb/shade/TransferFunction.h>
#include <splinevdb/util/Error.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <random>

using namespace splinevdb;

namespace {
std::string errorOf(const std::function<void()>& f)
{
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}
} // namespace

TEST(TransferFunction, CsvParsesAndInterpolates)
{
    const auto tf = TransferFunction::parseCsv(
        "# comment\nvalue,r,g,b,a\n10, 1,0,0, 0\n\n0,0,0,1,0.5 # inline\n20,0,1,0,1\n", "t.csv");
    ASSERT_EQ(tf.points().size(), 3u);
    EXPECT_FLOAT_EQ(tf.points().front().value, 0.0f) << "sorted";
    const auto v = tf(5.0f);
    EXPECT_FLOAT_EQ(v[0], 0.5f);
    EXPECT_FLOAT_EQ(v[2], 0.5f);
    EXPECT_FLOAT_EQ(v[3], 0.25f);
    EXPECT_FLOAT_EQ(tf(-100.0f)[3], 0.5f) << "constant beyond the ends";
    EXPECT_FLOAT_EQ(tf(100.0f)[3], 1.0f);
    EXPECT_FLOAT_EQ(tf.maxOpacity(2.0f, 12.0f), 0.4f);
    EXPECT_FLOAT_EQ(tf.maxOpacity(9.0f, 11.0f), 0.1f);
    EXPECT_FALSE(tf.normalized());
}

TEST(TransferFunction, CsvErrorsNameFileAndLine)
{
    std::string e = errorOf([] { TransferFunction::parseCsv("0,0,0,0,0\n1,1,1,1\n", "bad.csv"); });
    EXPECT_NE(e.find("bad.csv"), std::string::npos) << e;
    EXPECT_NE(e.find("line 2"), std::string::npos) << e;
    EXPECT_NE(e.find("5"), std::string::npos) << e;
    e = errorOf([] { TransferFunction::parseCsv("0,0,0,0,0\n1,255,0,0,1\n", "bad.csv"); });
    EXPECT_NE(e.find("line 2"), std::string::npos) << e;
    EXPECT_NE(e.find("[0,1]"), std::string::npos) << e;
    e = errorOf([] { TransferFunction::parseCsv("0,0,0,0,0\nfoo,1,1,1,1\n", "bad.csv"); });
    EXPECT_NE(e.find("line 2"), std::string::npos) << e;
    e = errorOf([] { TransferFunction::parseCsv("# nothing\n", "empty.csv"); });
    EXPECT_NE(e.find("empty.csv"), std::string::npos) << e;
    e = errorOf([] { TransferFunction::parseCsv("0,0,0,0,nan\n", "nan.csv"); });
    EXPECT_NE(e.find("nan.csv"), std::string::npos) << e;
}

TEST(TransferFunction, ParaViewJson)
{
    const std::string json = R"([
  {
    "ColorSpace" : "RGB",
    "Name" : "Test map",
    "RGBPoints" : [ 0, 0, 0, 1,   100, 1, 0, 0 ],
    "Points" : [ 20, 0, 0.5, 0,   60, 0.8, 0.5, 0 ]
  }
])";
    const auto tf = TransferFunction::parseParaViewJson(json, "m.json");
    EXPECT_EQ(tf.name(), "Test map");
    EXPECT_FLOAT_EQ(tf(50.0f)[0], 0.5f);
    EXPECT_FLOAT_EQ(tf(40.0f)[3], 0.4f);
    EXPECT_FLOAT_EQ(tf(10.0f)[3], 0.0f);
    EXPECT_FLOAT_EQ(tf(90.0f)[3], 0.8f);
    EXPECT_FLOAT_EQ(tf.maxOpacity(0.0f, 20.0f), 0.0f);
    // Without "Points": opacity ramps 0..1 over the colour points.
    const auto ramp =
        TransferFunction::parseParaViewJson(R"({"RGBPoints":[-1,0,0,0, 1,1,1,1]})", "r.json");
    EXPECT_FLOAT_EQ(ramp(0.0f)[3], 0.5f);
}

TEST(TransferFunction, JsonErrorsNameFileAndLine)
{
    std::string e = errorOf([] {
        TransferFunction::parseParaViewJson("[\n {\n \"RGBPoints\": [0,0,0,\n }\n]", "x.json");
    });
    EXPECT_NE(e.find("x.json"), std::string::npos) << e;
    EXPECT_NE(e.find("line 4"), std::string::npos) << e;
    e = errorOf([] { TransferFunction::parseParaViewJson("{\"Name\": \"no points\"}", "y.json"); });
    EXPECT_NE(e.find("RGBPoints"), std::string::npos) << e;
    e = errorOf([] { TransferFunction::parseParaViewJson("{\"RGBPoints\": [0,0,0]}", "z.json"); });
    EXPECT_NE(e.find("groups of 4"), std::string::npos) << e;
    e = errorOf(
        [] { TransferFunction::parseParaViewJson("{\"RGBPoints\": [0,0,0,\"red\"]}", "w.json"); });
    EXPECT_NE(e.find("only numbers"), std::string::npos) << e;
}

TEST(TransferFunction, PresetsFilesAndUnknownNames)
{
    for (const auto& n : TransferFunction::presetNames()) {
        const auto tf = TransferFunction::preset(n);
        EXPECT_TRUE(tf.normalized()) << n;
        EXPECT_FALSE(tf.empty());
        const auto abs = tf.rescaled(100.0, 300.0);
        EXPECT_FALSE(abs.normalized());
        EXPECT_GE(abs.points().front().value, 100.0f);
        EXPECT_LE(abs.points().back().value, 300.0f);
    }
    EXPECT_FLOAT_EQ(TransferFunction::preset("fog").maxOpacity(0.0f, 0.0f), 0.0f)
        << "background is transparent";
    std::string e = errorOf([] { TransferFunction::load("no-such-preset-or-file"); });
    EXPECT_NE(e.find("ct-bone"), std::string::npos) << "lists the presets: " << e;
    const std::string dir = testsupport::tempDir("tf");
    {
        std::ofstream f(dir + "/a.csv");
        f << "0,0,0,0,0\n1,1,1,1,1\n";
    }
    {
        std::ofstream f(dir + "/b.json");
        f << R"({"RGBPoints":[0,0,0,0, 1,1,1,1]})";
    }
    {
        std::ofstream f(dir + "/c.csv");
        f << "0,0,0,0,0\n1,1,1,1\n";
    }
    EXPECT_EQ(TransferFunction::load(dir + "/a.csv").points().size(), 2u);
    EXPECT_EQ(TransferFunction::load(dir + "/b.json").points().size(), 2u);
    e = errorOf([&] { TransferFunction::load(dir + "/c.csv"); });
    EXPECT_NE(e.find("c.csv: line 2"), std::string::npos) << e;
}

TEST(TransferFunction, MayBeVisibleHoldsEveryNonZeroOpacity)
{
    // mayBeVisible is a superset of maxOpacity > 0, and where it says no, every value has opacity
    // 0; on every preset (rescaled) and a function with transparent gaps, opaque ends and a step.
    std::vector<TransferFunction> tfs;
    for (const auto& n : TransferFunction::presetNames())
        tfs.push_back(TransferFunction::preset(n).rescaled(-50.0, 300.0));
    tfs.push_back(TransferFunction::parseCsv(
        "0,1,1,1,0.3\n10,1,1,1,0\n20,1,1,1,0\n30,1,1,1,0.5\n30,1,1,1,0\n40,1,1,1,0\n50,1,1,1,0.2\n",
        "gaps.csv"));
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> U(-80.0f, 330.0f), W(0.0f, 1.0f);
    for (const auto& tf : tfs) {
        SCOPED_TRACE(tf.name());
        int no = 0, yes = 0;
        for (int i = 0; i < 20000; ++i) {
            float lo = U(rng), hi = lo + (i % 2 ? 0.5f : 30.0f) * W(rng);
            if (i % 7 == 0) hi = lo;
            const bool may = tf.mayBeVisible(lo, hi);
            if (tf.maxOpacity(lo, hi) > 0.0f) {
                ASSERT_TRUE(may) << "[" << lo << ", " << hi << "]";
            }
            if (may) {
                ++yes;
                continue;
            }
            ++no;
            for (int k = 0; k < 8; ++k) {
                const float v = lo + (hi - lo) * W(rng);
                ASSERT_EQ(tf(v)[3], 0.0f) << v << " in [" << lo << ", " << hi << "]";
            }
            ASSERT_EQ(tf(lo)[3], 0.0f);
            ASSERT_EQ(tf(hi)[3], 0.0f);
        }
        EXPECT_GT(yes, 100);
        EXPECT_GT(no, 100) << "it can say no";
    }
    const auto gaps = tfs.back();
    EXPECT_TRUE(gaps.mayBeVisible(-1e30f, -1e29f)) << "opaque below the first point";
    EXPECT_FALSE(gaps.mayBeVisible(10.5f, 19.5f)) << "a transparent gap";
    EXPECT_TRUE(gaps.mayBeVisible(25.0f, 25.0f));
    EXPECT_TRUE(gaps.mayBeVisible(1e30f, 1e30f)) << "opaque beyond the last point";
    EXPECT_TRUE(gaps.mayBeVisible(std::nanf(""), 0.0f)) << "no claim for NaN";
    EXPECT_FALSE(TransferFunction().mayBeVisible(0.0f, 1.0f)) << "empty: nothing visible";
}

TEST(Shading, NormalsConventionsAndDegenerateGradients)
{
    const openvdb::Vec3d ray(0, 0, -1);
    EXPECT_EQ(surfaceNormal(openvdb::Vec3d(0.0), NormalConvention::Gradient, ray, false),
              openvdb::Vec3d(0, 0, 1));
    EXPECT_EQ(surfaceNormal(openvdb::Vec3d(NAN, 0, 0), NormalConvention::Gradient, ray, true),
              openvdb::Vec3d(0, 0, 1));
    EXPECT_EQ(surfaceNormal(openvdb::Vec3d(0, 0, 2), NormalConvention::Gradient, ray, false),
              openvdb::Vec3d(0, 0, 1));
    EXPECT_EQ(
        surfaceNormal(openvdb::Vec3d(0, 0, 2), NormalConvention::NegativeGradient, ray, false),
        openvdb::Vec3d(0, 0, -1));
    EXPECT_EQ(surfaceNormal(openvdb::Vec3d(0, 0, 2), NormalConvention::NegativeGradient, ray, true),
              openvdb::Vec3d(0, 0, 1))
        << "two-sided: faces the viewer";
    EXPECT_EQ(surfaceNormal(openvdb::Vec3d(0, 0, -2), NormalConvention::Gradient, ray, false),
              openvdb::Vec3d(0, 0, -1))
        << "level sets are one-sided";
}

TEST(Shading, BlinnPhong)
{
    ShadingOptions o;
    const openvdb::Vec3f base(1.0f);
    const openvdb::Vec3d ray(0, 0, -1);
    const auto front = blinnPhong(base, openvdb::Vec3d(0, 0, 1), ray, o);
    EXPECT_NEAR(front[0], o.ambient + o.diffuse + o.specular, 1e-6)
        << "headlight, normal toward the eye";
    const auto back = blinnPhong(base, openvdb::Vec3d(0, 0, -1), ray, o);
    EXPECT_NEAR(back[0], o.ambient, 1e-6);
    o.headlight = false;
    o.lightDir = openvdb::Vec3d(1, 0, 0);
    const auto side = blinnPhong(base, openvdb::Vec3d(0, 0, 1), ray, o);
    EXPECT_NEAR(side[0], o.ambient, 1e-6) << "light at 90 degrees";
    o.lightDir = openvdb::Vec3d(0.0);
    const auto fallback = blinnPhong(base, openvdb::Vec3d(0, 0, 1), ray, o);
    EXPECT_TRUE(std::isfinite(fallback[0]));
}

TEST(Shading, SpecularExponentsWholeAndFractional)
{
    // Whole exponents are computed by squaring, others by std::pow: both match the
    // closed form ambient + diffuse cos + specular cos_h^e for a light at 60 degrees.
    const openvdb::Vec3f base(1.0f);
    const openvdb::Vec3d ray(0, 0, -1), n(0, 0, 1);
    ShadingOptions o;
    o.headlight = false;
    o.lightDir = openvdb::Vec3d(std::sin(M_PI / 3), 0, std::cos(M_PI / 3));
    const double cosH = std::cos(M_PI / 6); // the half vector is 30 degrees off the normal
    for (float e : {0.0f, 1.0f, 7.0f, 40.0f, 128.0f, 1024.0f, 2.5f, 1500.0f}) {
        o.shininess = e;
        const double want = o.ambient + o.diffuse * 0.5 + o.specular * std::pow(cosH, double(e));
        EXPECT_NEAR(blinnPhong(base, n, ray, o)[0], want, 1e-6) << "exponent " << e;
    }
}

TEST(Shading, GradientShaderMatchesNormalAndBlinnPhong)
{
    // The float DVR shader against the double pair it replaces, surfaceNormal(m g, ..., true) +
    // blinnPhong(): random gradients (over twelve orders of magnitude) through isotropic and
    // anisotropic, rotated gradient matrices, both conventions, a headlight and a directional
    // light, whole and fractional exponents; and the degenerate gradients (zero, tiny, NaN,
    // infinite) give the colour of the normal facing the viewer.
    std::mt19937 rng(31);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::uniform_real_distribution<double> e(-6.0, 6.0);
    auto unit = [&]() {
        openvdb::Vec3d v;
        do v = openvdb::Vec3d(u(rng), u(rng), u(rng));
        while (v.length() < 0.1);
        return v / v.length();
    };
    const openvdb::Mat3d rot =
        openvdb::math::rotation<openvdb::Mat3d>(openvdb::Vec3d(1, 2, 3).unit(), 0.7);
    const std::vector<openvdb::Mat3d> mats{
        openvdb::Mat3d::identity() * 2.0,
        rot * openvdb::Mat3d(1.0, 0.0, 0.0, 0.0, 0.25, 0.0, 0.0, 0.0, 4.0)};
    const openvdb::Vec3f base(0.9f, 0.5f, 0.2f);
    std::size_t lit = 0, checked = 0;
    for (const openvdb::Mat3d& m : mats)
        for (NormalConvention conv :
             {NormalConvention::Gradient, NormalConvention::NegativeGradient})
            for (int light = 0; light < 2; ++light)
                for (float shin : {40.0f, 7.5f}) {
                    ShadingOptions o;
                    o.headlight = light == 0;
                    o.lightDir = openvdb::Vec3d(0.3, -0.5, 0.8);
                    o.shininess = shin;
                    for (int n = 0; n < 500; ++n) {
                        const openvdb::Vec3d d = unit();
                        const GradientShader sh(d, conv, m, o);
                        const LightFrame f = lightFrame(d, o);
                        const openvdb::Vec3f g(unit() * std::pow(10.0, e(rng)));
                        const openvdb::Vec3f want = blinnPhong(
                            base, surfaceNormal(m * openvdb::Vec3d(g), conv, d, true), f, o);
                        const openvdb::Vec3f got = sh(base, g);
                        for (int c = 0; c < 3; ++c)
                            ASSERT_NEAR(got[c], want[c], 1e-5) << "gradient " << g << ", ray " << d;
                        if (want[0] > 0.9f * (o.ambient + 0.1f)) ++lit;
                        ++checked;
                        // degenerate gradients: the normal facing the viewer
                        const openvdb::Vec3f facing = blinnPhong(base, -d, f, o);
                        const float nan = std::numeric_limits<float>::quiet_NaN(),
                                    inf = std::numeric_limits<float>::infinity();
                        for (const openvdb::Vec3f& z :
                             {openvdb::Vec3f(0.0f), openvdb::Vec3f(1e-25f, 0.0f, 0.0f),
                              openvdb::Vec3f(nan, 1.0f, 0.0f), openvdb::Vec3f(0.0f, inf, 0.0f)}) {
                            const openvdb::Vec3f zc = sh(base, z);
                            for (int c = 0; c < 3; ++c) {
                                ASSERT_TRUE(std::isfinite(zc[c]));
                                ASSERT_NEAR(zc[c], facing[c], 1e-5) << "gradient " << z;
                            }
                        }
                    }
                }
    EXPECT_GT(lit, checked / 4) << "most samples see the light";
}
