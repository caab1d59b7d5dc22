// The batch sampling engine on one thread: BatchSampler::evaluate (bspline-interp, analytic
// value + gradient) at 1M random and 1M ray-ordered points of a 128^3 volume, against the
// Sampler called point by point in the same run, and a stream-like copy that measures the memory
// bandwidth in the same run. Prints "key value" lines (medians of alternated runs) that
// tools/bench_vs_scipy.py reads and sets against scipy measured in its own invocation.
// On one thread every time is the thread's CPU time (the share of a loaded machine it was given);
// the phases are the call's CPU time split in the proportions of their wall-clock times.
// Usage: bench_batch [--points N] [--runs R] [--threads T (default 1)]
#include "BenchSupport.h"

#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/sample/BatchSampler.h>
#include <splinevdb/sample/Sampler.h>

#include <openvdb/openvdb.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <random>
#include <string>
#include <vector>

using benchsupport::median;
using benchsupport::seconds;
using namespace splinevdb;

namespace {

constexpr int kN = 128;

/// CPU seconds of the calling thread that @a f takes (one thread: the time the loaded machine
/// gave this process, unlike the wall clock).
template <typename F> double cpuSeconds(F&& f)
{
    timespec a, b;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &a);
    f();
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &b);
    return double(b.tv_sec - a.tv_sec) + 1e-9 * double(b.tv_nsec - a.tv_nsec);
}

struct Scene {
    openvdb::FloatGrid::Ptr data, coeffs;
    std::vector<openvdb::Vec3d> random, rays;
};

/// The volume and points of bench_reconstruction's BM_Sample: a smooth 128^3 field, points
/// uniform in [2, 125]^3, and rays through it in half-voxel steps.
Scene makeScene(std::size_t n)
{
    Scene s;
    s.data = openvdb::FloatGrid::create(0.0f);
    auto acc = s.data->getAccessor();
    for (int i = 0; i < kN; ++i)
        for (int j = 0; j < kN; ++j)
            for (int k = 0; k < kN; ++k)
                acc.setValue(openvdb::Coord(i, j, k), float(std::sin(0.11 * i) * std::cos(0.07 * j)
                                                            * std::sin(0.05 * k + 0.3)));
    s.coeffs = buildCoefficients(*s.data);
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> U(2.0, kN - 3.0);
    s.random.resize(n);
    for (auto& p : s.random) p = openvdb::Vec3d(U(rng), U(rng), U(rng));
    std::normal_distribution<double> G;
    while (s.rays.size() < n) {
        openvdb::Vec3d o(U(rng), U(rng), U(rng)), d(G(rng), G(rng), G(rng));
        d.normalize();
        for (int t = 0; t < 256; ++t) {
            const openvdb::Vec3d p = o + d * (0.5 * t);
            if (p.x() < 2 || p.y() < 2 || p.z() < 2 || p.x() > kN - 3 || p.y() > kN - 3
                || p.z() > kN - 3)
                break;
            s.rays.push_back(p);
        }
    }
    s.rays.resize(n);
    return s;
}

/// Bytes per second of a copy of @a bytes between two buffers (read + write counted), best of 3
/// (CPU time).
double copyBandwidth(std::size_t bytes)
{
    std::vector<double> a(bytes / sizeof(double), 1.0), b(a.size(), 0.0);
    double best = 1e30;
    for (int r = 0; r < 3; ++r) {
        best = std::min(best, cpuSeconds([&] {
                            double* dst = b.data();
                            const double* src = a.data();
                            for (std::size_t i = 0; i < a.size(); ++i) dst[i] = src[i];
                        }));
        a[r] = b[a.size() - 1 - r]; // keep both buffers live
    }
    return 2.0 * double(bytes) / best;
}

} // namespace

int main(int argc, char** argv)
{
    std::size_t n = 1 << 20;
    int runs = 5, threads = 1;
    for (int a = 1; a + 1 < argc; a += 2) {
        if (!std::strcmp(argv[a], "--points"))
            n = std::size_t(std::atoll(argv[a + 1]));
        else if (!std::strcmp(argv[a], "--runs"))
            runs = std::atoi(argv[a + 1]);
        else if (!std::strcmp(argv[a], "--threads"))
            threads = std::atoi(argv[a + 1]);
    }
    openvdb::initialize();
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    const Scene s = makeScene(n);
    const Sampler proto(*s.data, s.coeffs.get(), Filter::BSplineInterp, Gradient::Analytic);
    std::vector<float> v(n), g(3 * n);

    struct Case {
        const char* name;
        const std::vector<openvdb::Vec3d>* pts;
        std::vector<double> batch, single, check, bin, eval;
    } cases[] = {{"random", &s.random, {}, {}, {}, {}, {}}, {"rays", &s.rays, {}, {}, {}, {}, {}}};
    std::vector<double> bw;
    float sink = 0.0f;
    // One thread: its CPU time; several: the wall clock.
    auto time = [threads](auto&& f) { return threads == 1 ? cpuSeconds(f) : seconds(f); };
    for (int r = 0; r < runs; ++r) {
        for (Case& c : cases) {
            BatchPhases ph;
            c.batch.push_back(time([&] {
                BatchSampler(proto).evaluate(c.pts->data(), n, false, v.data(), g.data(), nullptr,
                                             &ph);
            }));
            // The phases are wall-clock times: their shares of this call's time.
            const double total = ph.check + ph.bin + ph.evaluate, t = c.batch.back();
            c.check.push_back(t * ph.check / total);
            c.bin.push_back(t * ph.bin / total);
            c.eval.push_back(t * ph.evaluate / total);
            Sampler one(proto);
            c.single.push_back(time([&] {
                for (const auto& p : *c.pts) {
                    const Sample x = one.sample(p);
                    sink += x.value + x.gradient[0];
                }
            }));
        }
        bw.push_back(copyBandwidth(std::size_t(64) << 20));
    }
    // Bytes the counting-sort path moves per point (index-space points): the point read in each
    // of the three binning passes (3 x 24), its caller index and index position written and read
    // back in leaf order (2 x 28), the value and gradient written (16); the dense blocks add
    // 11^3 floats per leaf, about 22 bytes per point here (4096 leaves).
    const double bytes = 3 * 24 + 2 * 28 + 16 + 22;
    std::printf("threads %d\npoints %zu\nruns %d\n", threads, n, runs);
    std::printf("copy_bandwidth_GBps %.2f\nbytes_per_point %.0f\n", median(bw) * 1e-9, bytes);
    std::printf("bandwidth_limit_ns %.2f\n", bytes / median(bw) * 1e9);
    for (const Case& c : cases) {
        const double ns = 1e9 / double(n);
        std::printf("%s_batch_ns %.2f\n%s_sampler_ns %.2f\n", c.name, median(c.batch) * ns, c.name,
                    median(c.single) * ns);
        std::printf("%s_check_ns %.2f\n%s_bin_ns %.2f\n%s_evaluate_ns %.2f\n", c.name,
                    median(c.check) * ns, c.name, median(c.bin) * ns, c.name, median(c.eval) * ns);
    }
    if (sink == 12345.0f) std::printf("#\n");
    return 0;
}
