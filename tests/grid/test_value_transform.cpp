// ValueTransform.h: rescale, threshold, normalize and invert on a DenseVolume, and its finite
// range.
#include <splinevdb/grid/ValueTransform.h>
#include <splinevdb/util/Error.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using splinevdb::DenseVolume;
using splinevdb::ValueOptions;

namespace {

DenseVolume volumeOf(std::vector<float> v)
{
    DenseVolume vol;
    vol.dims = {{v.size(), 1, 1}};
    vol.values = std::move(v);
    vol.sourceFile = "in.raw";
    return vol;
}

} // namespace

TEST(ValueTransform, AppliesRescaleThresholdNormalizeInvertInOrder)
{
    DenseVolume vol = volumeOf({0.0f, 1.0f, 2.0f, 3.0f, 4.0f});
    ValueOptions v;
    v.rescale = std::make_pair(2.0, 1.0);   // 1 3 5 7 9
    v.threshold = std::make_pair(2.0, 8.0); // -1 3 5 7 -1 (outside: the background -1)
    v.normalize = true;                     // [3, 7] -> [0, 1]
    v.invert = true;                        // 1 - v
    const std::string desc = splinevdb::applyValueOptions(vol, v, -1.0f);
    EXPECT_EQ(desc, "rescale 2,1; threshold 2,8; normalize 3,7; invert 1-v");
    const std::vector<float> expected{-1.0f, 1.0f, 0.5f, 0.0f, -1.0f};
    ASSERT_EQ(vol.values.size(), expected.size());
    for (std::size_t i = 0; i < expected.size(); ++i)
        EXPECT_FLOAT_EQ(vol.values[i], expected[i]) << i;
}

TEST(ValueTransform, MarksInsteadOfSettingTheBackground)
{
    DenseVolume vol = volumeOf({0.0f, 5.0f, 10.0f});
    ValueOptions v;
    v.threshold = std::make_pair(1.0, std::numeric_limits<double>::infinity());
    std::vector<std::uint8_t> marks(3, 0);
    splinevdb::detail::applyValues(vol, v, -7.0f, &marks);
    EXPECT_EQ(marks, (std::vector<std::uint8_t>{1, 0, 0}));
    EXPECT_EQ(vol.values[0], 0.0f); // marked, not overwritten
    EXPECT_EQ(splinevdb::detail::unmarkedMin(vol, marks), 5.0);
}

TEST(ValueTransform, NothingAppliedLeavesTheValues)
{
    DenseVolume vol = volumeOf({1.5f, -2.0f});
    EXPECT_EQ(splinevdb::applyValueOptions(vol, ValueOptions(), 0.0f), "");
    EXPECT_EQ(vol.values, (std::vector<float>{1.5f, -2.0f}));
}

TEST(ValueTransform, BadOptionsNameTheFile)
{
    DenseVolume vol = volumeOf({1.0f, 2.0f});
    ValueOptions v;
    v.window = std::make_pair(0.0, 1.0); // without normalize
    try {
        splinevdb::applyValueOptions(vol, v, 0.0f);
        FAIL() << "expected an error";
    } catch (const splinevdb::Error& e) {
        EXPECT_NE(std::string(e.what()).find("in.raw"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("--normalize"), std::string::npos) << e.what();
    }
    ValueOptions n;
    n.normalize = true;
    DenseVolume nan = volumeOf({std::nanf(""), std::numeric_limits<float>::infinity()});
    EXPECT_THROW(splinevdb::applyValueOptions(nan, n, 0.0f), splinevdb::Error); // no finite sample
}

TEST(ValueTransform, FiniteRangeSkipsNonFiniteSamples)
{
    double lo = 0.0, hi = 0.0;
    EXPECT_TRUE(splinevdb::finiteRange(
        volumeOf({3.0f, std::nanf(""), -1.0f, std::numeric_limits<float>::infinity()}), lo, hi));
    EXPECT_EQ(lo, -1.0);
    EXPECT_EQ(hi, 3.0);
    EXPECT_FALSE(splinevdb::finiteRange(volumeOf({std::nanf("")}), lo, hi));
}
