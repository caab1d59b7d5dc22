// Shared by the reader tests: a small signed ramp volume written by hand in each format's layout,
// file writing, and the checks of values, vectors and error messages.
#pragma once

#include <splinevdb/read/VolumeReader.h>
#include <splinevdb/util/Error.h>

#include <gtest/gtest.h>
#include <openvdb/openvdb.h>

#include <cstdint>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace readertest {

using splinevdb::DenseVolume;
using splinevdb::Error;

inline constexpr int NX = 5, NY = 4, NZ = 3;
inline int ramp(int i, int j, int k) { return i + 10 * j + 100 * k - 20; }

inline std::vector<unsigned char> rampI16(bool big)
{
    std::vector<unsigned char> out;
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i) {
                const std::uint16_t v = std::uint16_t(std::int16_t(ramp(i, j, k)));
                if (big)
                    out.push_back(std::uint8_t(v >> 8)), out.push_back(std::uint8_t(v & 0xff));
                else
                    out.push_back(std::uint8_t(v & 0xff)), out.push_back(std::uint8_t(v >> 8));
            }
    return out;
}

inline void writeFile(const std::string& path, const std::string& head,
                      const std::vector<unsigned char>& data = {})
{
    std::ofstream f(path, std::ios::binary);
    f << head;
    f.write(reinterpret_cast<const char*>(data.data()), std::streamsize(data.size()));
}

inline void expectRamp(const DenseVolume& v, double slope = 1.0, double inter = 0.0)
{
    ASSERT_EQ(v.dims[0], std::size_t(NX));
    ASSERT_EQ(v.dims[1], std::size_t(NY));
    ASSERT_EQ(v.dims[2], std::size_t(NZ));
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i)
                ASSERT_NEAR(v.at(i, j, k), ramp(i, j, k) * slope + inter, 1e-4)
                    << i << "," << j << "," << k;
}

inline void expectVec(const openvdb::Vec3d& a, const openvdb::Vec3d& b, double tol = 1e-9)
{
    for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(a[c], b[c], tol) << "component " << c << " of " << a << " vs " << b;
}

inline std::string expectError(const std::function<void()>& f)
{
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    ADD_FAILURE() << "no splinevdb::Error thrown";
    return "";
}

inline const std::string kNrrdOblique = "space: left-posterior-superior\n"
                                        "space directions: (0,2,0) (-1.5,0,0) (0,0,3)\n"
                                        "space origin: (10,20,30)\n";

} // namespace readertest
