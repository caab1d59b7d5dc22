// PointText: the parallel parser reads every number as strtod does, the formatter prints as
// "%.9g" does, and errors name the right line in any chunk of a large input.
#include "probe/PointText.h"

#include <splinevdb/util/Error.h>

#include "TestSupport.h"

#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <sstream>
#include <string>

using namespace splinevdb;
using testsupport::contains;
using testsupport::errorOf;

namespace {

/// The old reader's verdict on one token: strtod, the whole token consumed, no ERANGE, finite.
bool strtodAccepts(const std::string& tok, double& x)
{
    char* end = nullptr;
    errno = 0;
    x = std::strtod(tok.c_str(), &end);
    return !(end == tok.c_str() || *end || errno == ERANGE || !std::isfinite(x));
}

double randomDouble(std::mt19937_64& rng)
{
    switch (rng() % 4) {
    case 0: { // any bit pattern (subnormals, huge, tiny; not NaN or Inf)
        for (;;) {
            const std::uint64_t bits = rng();
            double x;
            std::memcpy(&x, &bits, 8);
            if (std::isfinite(x)) return x;
        }
    }
    case 1:
        return double(std::int64_t(rng() % 2001) - 1000); // integers
    // float values
    case 2:
        return double(float(std::uniform_real_distribution<double>(-300, 300)(rng)));
    default:
        return std::ldexp(std::uniform_real_distribution<double>(-1, 1)(rng), int(rng() % 80) - 40);
    }
}

} // namespace

TEST(PointText, FormatIsPrintfG9)
{
    std::mt19937_64 rng(3);
    char a[64], b[64];
    for (int n = 0; n < 200000; ++n) {
        const double x = randomDouble(rng);
        const int len = std::snprintf(a, sizeof a, "%.9g", x);
        const char* end = pointtext::formatG9(b, x);
        ASSERT_EQ(std::string(a, std::size_t(len)), std::string(static_cast<const char*>(b), end))
            << x;
    }
    const char* end = pointtext::formatG9(b, -0.0);
    EXPECT_EQ(std::string(static_cast<const char*>(b), end), "-0");
}

TEST(PointText, NumbersReadAsStrtodReadsThem)
{
    std::mt19937_64 rng(4);
    const char* forms[] = {"%.17g", "%.9g", "%a", "%+.3e", "%.0f"};
    char tok[512];
    for (int n = 0; n < 100000; ++n) {
        const double x = randomDouble(rng);
        std::snprintf(tok, sizeof tok, forms[n % 5], x);
        double want;
        const bool ok = strtodAccepts(tok, want);
        if (!ok) {
            EXPECT_THROW(pointtext::parsePoints(std::string(tok) + " 1 2\n", "p"), Error) << tok;
            continue;
        }
        const auto p = pointtext::parsePoints(std::string(tok) + " 1 2\n", "p");
        ASSERT_EQ(p.points.size(), 1u) << tok;
        ASSERT_EQ(std::memcmp(p.points[0].asPointer(), &want, 8), 0) << tok;
    }
    // The forms from_chars alone would read differently: underflow and subnormals (ERANGE), '+',
    // hex.
    for (const char* t : {"1e-400", "4.9e-324", "1e-310", "+1.5", "0x1.8p1", "-0", "0e5", ".5",
                          "5.", "1e", "--1"}) {
        double want;
        const bool ok = strtodAccepts(t, want);
        const std::string text = std::string(t) + ",1,2\n";
        if (!ok) {
            EXPECT_THROW(pointtext::parsePoints(text, "p"), Error) << t;
        } else {
            const auto p = pointtext::parsePoints(text, "p");
            ASSERT_EQ(p.points.size(), 1u) << t;
            EXPECT_EQ(std::memcmp(p.points[0].asPointer(), &want, 8), 0) << t;
        }
    }
}

TEST(PointText, LargeInputsKeepOrderAndLineNumbersAcrossChunks)
{
    // About 5 MiB: several parse chunks; comments, blank and CRLF lines between the points.
    std::string text;
    std::size_t line = 0, bad = 0;
    for (int i = 0; i < 150000; ++i) {
        text +=
            std::to_string(i) + " " + std::to_string(-i) + ".5,\t" + std::to_string(i % 7) + "e-1";
        text += (i % 3 == 0) ? "  # note\r\n" : "\n";
        ++line;
        if (i % 1000 == 0) {
            text += "\n# comment line\n";
            line += 2;
        }
        if (i == 123456) bad = line;
    }
    const auto p = pointtext::parsePoints(text, "big.txt");
    ASSERT_EQ(p.points.size(), 150000u);
    for (int i = 1; i < 150000; i += 997)
        EXPECT_EQ(p.points[std::size_t(i)], openvdb::Vec3d(i, -i - 0.5, double(i % 7) / 10.0)) << i;
    EXPECT_EQ(pointtext::lineOfPoint(text, 123456), bad);
    EXPECT_EQ(pointtext::lineOfPoint(text, 0), 1u);
    // An error far into the input names its line.
    std::string broken = text;
    const std::size_t at = broken.find("\n123456 ") + 1;
    broken.insert(at, "1 2\n");
    const std::string m = errorOf([&] { pointtext::parsePoints(broken, "big.txt"); });
    EXPECT_TRUE(contains(m, "big.txt") && contains(m, "line " + std::to_string(bad) + ":")
                && contains(m, "found 2 numbers"))
        << m;
}

TEST(PointText, LinesArePrintedInOrder)
{
    std::vector<openvdb::Vec3d> pts;
    std::vector<float> v, g;
    std::string want;
    char buf[256];
    for (int i = 0; i < 70000; ++i) { // several print tasks
        pts.emplace_back(i * 0.1, -i, 1.0 / (i + 1));
        v.push_back(float(i) / 3.0f);
        for (int c = 0; c < 3; ++c) g.push_back(float(c - i) * 1e-3f);
        std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", pts.back()[0],
                      pts.back()[1], pts.back()[2], double(v.back()), double(g[3 * i]),
                      double(g[3 * i + 1]), double(g[3 * i + 2]));
        want += buf;
    }
    std::ostringstream out;
    pointtext::writeLines(out, pts.data(), v.data(), g.data(), pts.size());
    EXPECT_TRUE(out.str() == want);
}
