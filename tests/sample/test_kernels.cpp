// Kernel weights: moments, identities and consistency (docs/bspline.md §1).
#include <splinevdb/sample/Kernels.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace splinevdb::kernels;

namespace {
const double ts[] = {0.0, 0.1, 0.25, 0.5, 0.7, 0.999};

double moment(const double w[4], double t, int order)
{
    double s = 0;
    for (int k = 0; k < 4; ++k) s += w[k] * std::pow(double(k - 1) - t, order);
    return s;
}
} // namespace

TEST(Kernels, BSplineMoments)
{
    for (double t : ts) {
        double w[4], d[4], s[4];
        bsplineWeights(t, w);
        bsplineDerivWeights(t, d);
        bsplineSecondWeights(t, s);
        EXPECT_NEAR(moment(w, t, 0), 1.0, 1e-15);
        EXPECT_NEAR(moment(w, t, 1), 0.0, 1e-15);
        EXPECT_NEAR(moment(w, t, 2), 1.0 / 3.0, 1e-15);
        EXPECT_NEAR(moment(d, t, 0), 0.0, 1e-15);
        // d/dx of sum c_k beta(x-k) with c_k = k - x0 has slope 1: sum w'_k (k - t) = 1 (taps at
        // k-1)
        EXPECT_NEAR(moment(d, t, 1), 1.0, 1e-15);
        EXPECT_NEAR(moment(s, t, 0), 0.0, 1e-15);
        EXPECT_NEAR(moment(s, t, 2), 2.0, 1e-14);
        for (int k = 0; k < 4; ++k) EXPECT_GE(w[k], 0.0);
    }
}

TEST(Kernels, WeightsSampleTheKernel)
{
    for (double t : ts) {
        double w[4], d[4];
        bsplineWeights(t, w);
        bsplineDerivWeights(t, d);
        for (int k = 0; k < 4; ++k) {
            const double x = t - double(k - 1); // distance from tap i-1+k
            EXPECT_NEAR(w[k], bspline3(x), 1e-15);
            EXPECT_NEAR(d[k], bspline3Derivative(x), 1e-15);
        }
    }
}

TEST(Kernels, DerivativeIdentityEq34)
{
    // beta3'(x) = beta2(x + 1/2) - beta2(x - 1/2) (docs/bspline.md §1)
    for (double x = -2.5; x <= 2.5; x += 0.0137)
        EXPECT_NEAR(bspline3Derivative(x), bspline2(x + 0.5) - bspline2(x - 0.5), 1e-14) << x;
}

TEST(Kernels, DerivativesMatchFiniteDifferences)
{
    const double h = 1e-5;
    for (double x = -2.2; x <= 2.2; x += 0.0913) {
        EXPECT_NEAR(bspline3Derivative(x), (bspline3(x + h) - bspline3(x - h)) / (2 * h), 1e-8)
            << x;
        for (auto bc : {std::pair<double, double>{0.0, 0.5}, {1.0 / 3, 1.0 / 3}, {1.0, 0.0}}) {
            const double fd = (mitchellNetravali(x + h, bc.first, bc.second)
                               - mitchellNetravali(x - h, bc.first, bc.second))
                              / (2 * h);
            EXPECT_NEAR(mitchellNetravaliDerivative(x, bc.first, bc.second), fd, 1e-8) << x;
        }
    }
}

TEST(Kernels, BCFamilyContainsBSplineAndCatmullRom)
{
    for (double t : ts) {
        double w[4], d[4], s[4], bw[4], bd[4], bs[4], cr[4];
        bcWeights(t, 1.0, 0.0, w, d, s);
        bsplineWeights(t, bw);
        bsplineDerivWeights(t, bd);
        bsplineSecondWeights(t, bs);
        for (int k = 0; k < 4; ++k) {
            EXPECT_NEAR(w[k], bw[k], 1e-15);
            EXPECT_NEAR(d[k], bd[k], 1e-15);
            EXPECT_NEAR(s[k], bs[k], 1e-14);
        }
        bcWeights(t, 0.0, 0.5, w, d, s);
        catmullRomWeights(t, cr);
        // different polynomial forms of the same weights: a few ulps apart
        for (int k = 0; k < 4; ++k) EXPECT_NEAR(w[k], cr[k], 1e-14);
        for (int k = 0; k < 4; ++k)
            EXPECT_NEAR(w[k], mitchellNetravali(t - double(k - 1), 0.0, 0.5), 1e-14);
        // first derivative weights are the kernel derivative at each tap's distance
        for (int k = 0; k < 4; ++k)
            EXPECT_NEAR(d[k], mitchellNetravaliDerivative(t - double(k - 1), 0.0, 0.5), 1e-14);
    }
}

TEST(Kernels, CatmullRomInterpolatesAndIsNotConvex)
{
    double w[4];
    catmullRomWeights(0.0, w);
    EXPECT_DOUBLE_EQ(w[0], 0.0);
    EXPECT_DOUBLE_EQ(w[1], 1.0);
    EXPECT_DOUBLE_EQ(w[2], 0.0);
    EXPECT_DOUBLE_EQ(w[3], 0.0);
    catmullRomWeights(0.5, w);
    EXPECT_LT(w[0], 0.0); // negative lobe
}
