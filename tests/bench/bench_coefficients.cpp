// Sparse B-spline coefficients against the dense prefilter on the same voxels, alternated in one
// process: buildCoefficients on a grid dense in its active region (every voxel of an N^3 block
// active) against prefilterVolume on the N^3 array padded by the halo on every side (what the
// sparse build computes), and buildCoefficients on a thin shell in the same box (its cost should
// follow the active voxels and their halo, not the box). Prints medians and ratios.
// Usage: bench_coefficients [N, default 192] [RUNS, default 5]
#include "BenchSupport.h"

#include <splinevdb/coeff/Prefilter.h>
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/util/Heap.h>
#include <splinevdb/io/VdbFile.h>

#include <openvdb/openvdb.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

using benchsupport::median;
using benchsupport::seconds;

int main(int argc, char** argv)
{
    const int n = argc > 1 ? std::max(16, std::atoi(argv[1])) : 192;
    const int runs = argc > 2 ? std::max(1, std::atoi(argv[2])) : 5;
    splinevdb::useHugePageHeap(); // as the CLI does
    splinevdb::initialize();
    std::mt19937 rng(1);
    std::normal_distribution<float> noise(0.0f, 1.0f);
    std::vector<float> values(std::size_t(n) * n * n);
    for (float& v : values) v = noise(rng) + 3.0f; // no value equals the background 0
    auto dense = openvdb::FloatGrid::create(0.0f);
    auto shell = openvdb::FloatGrid::create(0.0f);
    {
        auto d = dense->getAccessor();
        auto s = shell->getAccessor();
        const double c = 0.5 * (n - 1), r = 0.4 * n;
        for (int k = 0; k < n; ++k)
            for (int j = 0; j < n; ++j)
                for (int i = 0; i < n; ++i) {
                    const float v =
                        values[std::size_t(i)
                               + std::size_t(n) * (std::size_t(j) + std::size_t(n) * k)];
                    d.setValue(openvdb::Coord(i, j, k), v);
                    const double dist =
                        std::sqrt((i - c) * (i - c) + (j - c) * (j - c) + (k - c) * (k - c));
                    if (std::abs(dist - r) < 1.5) s.setValue(openvdb::Coord(i, j, k), v);
                }
    }
    splinevdb::CoefficientOptions co; // tolerance 1e-6
    const int H = splinevdb::coefficientHalo(co.relTolerance);
    const int m = n + 2 * H;
    std::vector<openvdb::FloatGrid::Ptr> keep; // not freed inside the timings
    std::vector<double> sparse, prefilter, thin;
    for (int r = 0; r < runs; ++r) {
        prefilter.push_back(seconds([&] {
            // kept: not freed here
            std::vector<float>* padded = new std::vector<float>(std::size_t(m) * m * m, 0.0f);
            for (int k = 0; k < n; ++k)
                for (int j = 0; j < n; ++j)
                    std::copy_n(
                        &values[std::size_t(n) * (std::size_t(j) + std::size_t(n) * k)], n,
                        &(*padded)[std::size_t(H)
                                   + std::size_t(m)
                                         * (std::size_t(j + H) + std::size_t(m) * (k + H))]);
            splinevdb::PrefilterOptions po;
            po.boundary = splinevdb::Boundary::Constant;
            splinevdb::prefilterVolume(padded->data(), m, m, m, po);
        }));
        sparse.push_back(
            seconds([&] { keep.push_back(splinevdb::buildCoefficients(*dense, co)); }));
        thin.push_back(seconds([&] { keep.push_back(splinevdb::buildCoefficients(*shell, co)); }));
    }
    const double p = median(prefilter), s = median(sparse), t = median(thin);
    std::printf("%d^3 block (halo %d), median of %d alternated runs:\n", n, H, runs);
    std::printf("  prefilterVolume of the padded %d^3 array:  %.3f s\n", m, p);
    std::printf("  buildCoefficients of the dense grid:         %.3f s = %.2fx the dense prefilter "
                "(goal <= 1.5)\n",
                s, s / p);
    std::printf("  buildCoefficients of a shell (%llu of %llu voxels active): %.3f s = %.2fx the "
                "dense grid's\n",
                static_cast<unsigned long long>(shell->activeVoxelCount()),
                static_cast<unsigned long long>(dense->activeVoxelCount()), t, t / s);
    std::fflush(stdout);
    std::_Exit(0);
}
