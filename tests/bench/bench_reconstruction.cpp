// Google Benchmark programs for the reconstruction core (README.md, Speed):
//   prefilter throughput on a dense 256^3 float volume,
//   sparse coefficient build,
//   ns per sample for every filter x gradient pair, random and ray-coherent points.
// tools/bench_vs_scipy.py runs this and scipy on the same machine and prints the ratios.
#include <splinevdb/coeff/Prefilter.h>
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/sample/Sampler.h>

#include <benchmark/benchmark.h>
#include <openvdb/openvdb.h>
#include <tbb/global_control.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

using namespace splinevdb;

namespace {

constexpr int kN = 128; // sampled volume edge

float smoothValue(int i, int j, int k)
{
    return float(std::sin(0.11 * i) * std::cos(0.07 * j) * std::sin(0.05 * k + 0.3));
}

struct Scene {
    openvdb::FloatGrid::Ptr data, coeffs;
    std::vector<openvdb::Vec3d> random, coherent;
    Scene()
    {
        openvdb::initialize();
        data = openvdb::FloatGrid::create(0.0f);
        auto acc = data->getAccessor();
        for (int i = 0; i < kN; ++i)
            for (int j = 0; j < kN; ++j)
                for (int k = 0; k < kN; ++k)
                    acc.setValue(openvdb::Coord(i, j, k), smoothValue(i, j, k));
        coeffs = buildCoefficients(*data);
        std::mt19937_64 rng(1);
        std::uniform_real_distribution<double> U(2.0, kN - 3.0);
        random.resize(1 << 20);
        for (auto& p : random) p = openvdb::Vec3d(U(rng), U(rng), U(rng));
        // rays through the volume, 0.5-voxel steps (what a ray marcher asks for)
        std::normal_distribution<double> G;
        while (coherent.size() < (1u << 20)) {
            openvdb::Vec3d o(U(rng), U(rng), U(rng)), d(G(rng), G(rng), G(rng));
            d.normalize();
            for (int s = 0; s < 256; ++s) {
                const openvdb::Vec3d p = o + d * (0.5 * s);
                if (p.x() < 2 || p.y() < 2 || p.z() < 2 || p.x() > kN - 3 || p.y() > kN - 3
                    || p.z() > kN - 3)
                    break;
                coherent.push_back(p);
            }
        }
        coherent.resize(1 << 20);
    }
};

Scene& scene()
{
    static Scene s;
    return s;
}

void BM_PrefilterVolume256(benchmark::State& state)
{
    const std::size_t n = 256;
    std::vector<float> src(n * n * n);
    std::mt19937 rng(2);
    std::uniform_real_distribution<float> U(0, 1);
    for (auto& v : src) v = U(rng);
    std::vector<float> work(src.size());
    std::unique_ptr<tbb::global_control> threads;
    if (state.range(0) > 0)
        threads = std::make_unique<tbb::global_control>(
            tbb::global_control::max_allowed_parallelism, state.range(0));
    PrefilterOptions o;
    o.tolerance = 1e-7;
    for (auto _ : state) {
        state.PauseTiming();
        work = src;
        state.ResumeTiming();
        prefilterVolume(work.data(), n, n, n, o);
        benchmark::DoNotOptimize(work.data());
    }
    state.SetItemsProcessed(state.iterations() * std::int64_t(src.size()));
}
BENCHMARK(BM_PrefilterVolume256)
    ->Arg(1)
    ->Arg(0)
    ->ArgNames({"threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_BuildCoefficients(benchmark::State& state)
{
    Scene& s = scene();
    for (auto _ : state) benchmark::DoNotOptimize(buildCoefficients(*s.data));
    state.SetItemsProcessed(state.iterations() * std::int64_t(s.data->activeVoxelCount()));
}
BENCHMARK(BM_BuildCoefficients)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Sample(benchmark::State& state)
{
    Scene& s = scene();
    const Filter f = allFilters()[std::size_t(state.range(0))];
    const Gradient g =
        state.range(1) < 0 ? Gradient::None : allGradients()[std::size_t(state.range(1))];
    const auto& pts = state.range(2) ? s.coherent : s.random;
    if (!isValidPair(f, g)) {
        state.SkipWithError("pair not defined");
        return;
    }
    Sampler sampler(*s.data, s.coeffs.get(), f, g);
    std::size_t i = 0;
    float acc = 0;
    for (auto _ : state) {
        const Sample r = sampler.sample(pts[i]);
        acc += r.value + r.gradient[0];
        i = (i + 1) & (pts.size() - 1);
    }
    benchmark::DoNotOptimize(acc);
    state.SetItemsProcessed(state.iterations());
    state.SetLabel(std::string(filterName(f)) + "/" + gradientName(g)
                   + (state.range(2) ? "/coherent" : "/random"));
}

void sampleArgs(benchmark::internal::Benchmark* b)
{
    for (int coherent = 0; coherent <= 1; ++coherent)
        for (int f = 0; f < int(allFilters().size()); ++f)
            for (int g = -1; g < int(allGradients().size()); ++g) {
                if (!isValidPair(allFilters()[std::size_t(f)],
                                 g < 0 ? Gradient::None : allGradients()[std::size_t(g)]))
                    continue;
                b->Args({f, g, coherent});
            }
    b->ArgNames({"filter", "gradient", "coherent"});
}
BENCHMARK(BM_Sample)->Apply(sampleArgs);

} // namespace

BENCHMARK_MAIN();
