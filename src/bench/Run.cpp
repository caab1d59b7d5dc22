// runBench(): the whole measurement plan; markdownReport() and writeCsv(): its outputs.
#include <splinevdb/bench/Bench.h>

#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/march/Render.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/io/VdbFile.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace splinevdb {
namespace bench {

using Clock = std::chrono::steady_clock;

namespace {

struct Phase {
    openvdb::util::NullInterrupter* p;
    Phase(openvdb::util::NullInterrupter* pr, const std::string& name) : p(pr)
    {
        if (p) p->start(name.c_str());
    }
    ~Phase()
    {
        if (p) p->end();
    }
    void check()
    {
        if (p && p->wasInterrupted()) throw Error("bench interrupted");
    }
};

std::string fmt(const char* f, double v)
{
    char buf[64];
    std::snprintf(buf, sizeof buf, f, v);
    return buf;
}

std::string sci(double v) { return fmt("%.2e", v); }

/// Iso render time of each method on @a grid for one fixed camera (single thread).
void addRenderTimes(std::vector<SpeedRow>& rows, const openvdb::FloatGrid& grid,
                    const openvdb::FloatGrid& coeffs, float iso, int size,
                    openvdb::util::NullInterrupter* progress)
{
    for (std::size_t i = 0; i < rows.size(); ++i) {
        if (progress && progress->wasInterrupted(int(100 * i / rows.size())))
            throw Error("bench interrupted");
        RenderOptions opt;
        opt.mode = RenderMode::Iso;
        opt.iso = iso;
        opt.filter = rows[i].method.filter;
        opt.gradient = rows[i].method.gradient;
        opt.camera.eye = openvdb::Vec3d(0.0, -2.6, 2.6);
        opt.camera.lookat = openvdb::Vec3d(0.0);
        opt.camera.up = openvdb::Vec3d(0.0, 0.0, 1.0);
        opt.camera.width = opt.camera.height = size;
        opt.threads = 1;
        RenderStats st;
        render(grid, &coeffs, opt, &st);
        rows[i].renderMs = 1e3 * st.totalSeconds;
    }
}

} // namespace

namespace {

/// Accuracy on the analytic fields (with memory and build time of their grids), speed and render
/// times on Marschner-Lobb 41^3, float vs double, convergence and the tolerance sweep.
void analyticSections(const BenchOptions& opt, BenchResults& r)
{
    const auto methods = allMethods();
    const std::size_t nValue = opt.quick ? 4000 : 40000, nIso = opt.quick ? 2000 : 20000;
    const std::size_t nSpeed = opt.quick ? 100000 : 1000000;
    std::vector<TestField> fields{marschnerLobb(41), marschnerLobb(81), sphereDistance(),
                                  bandLimited()};
    if (!opt.quick) fields.insert(fields.begin() + 2, marschnerLobb(161));
    openvdb::FloatGrid::Ptr ml41, ml41Coeffs;
    for (const TestField& f : fields) {
        Phase ph(opt.progress, "bench: accuracy on " + f.name);
        auto grid = sampleField(f);
        openvdb::FloatGrid::Ptr c;
        r.grids.push_back(measureGrid(f.name, *grid, &c));
        const auto rows = measureAccuracy(f, methods, nValue, nIso, opt.progress);
        r.accuracy.insert(r.accuracy.end(), rows.begin(), rows.end());
        if (!ml41) {
            ml41 = grid;
            ml41Coeffs = c;
        }
    }
    {
        Phase ph(opt.progress, "bench: speed on " + fields[0].name);
        auto rows =
            measureSpeed(fields[0].name, *ml41, ml41Coeffs.get(), methods, nSpeed, opt.progress);
        Phase ph2(opt.progress, "bench: render times");
        addRenderTimes(rows, *ml41, *ml41Coeffs, 0.5f, opt.quick ? 96 : 256, opt.progress);
        r.speed.insert(r.speed.end(), rows.begin(), rows.end());
    }
    {
        Phase ph(opt.progress, "bench: float vs double");
        ph.check();
        r.precision = measurePrecision(*ml41, *ml41Coeffs, methods, opt.quick ? 5000 : 50000);
    }
    {
        Phase ph(opt.progress, "bench: convergence");
        r.convergence = measureConvergence(!opt.quick, opt.progress);
    }
    {
        Phase ph(opt.progress, "bench: coefficient tolerance sweep");
        ph.check();
        TestField f = marschnerLobb(41);
        f.margin = 0; // the 41^3 block inside background 0: the halo is what the tolerance buys
        auto grid = sampleField(f);
        r.tolerance = measureTolerance(*grid, {1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7},
                                       opt.quick ? 20000 : 200000);
    }
}

/// Real volumes: speed, memory and build time; the paper's Fig. 5 on the CT.
void realVolumeSections(const BenchOptions& opt, BenchResults& r)
{
    const std::size_t nSpeed = opt.quick ? 100000 : 1000000;
    std::vector<std::pair<std::string, openvdb::FloatGrid::Ptr>> real;
    openvdb::FloatGrid::Ptr ct;
    if (!opt.ctFile.empty()) {
        ct = loadVolume(opt.ctFile);
        real.emplace_back(std::filesystem::path(opt.ctFile).filename().string(), ct);
    }
    for (const std::string& path : opt.dataFiles) {
        auto grids = readGrids(path);
        real.emplace_back(std::filesystem::path(path).filename().string(),
                          selectFloatGrid(grids, "", path));
    }
    openvdb::FloatGrid::Ptr ctCoeffs;
    for (auto& [name, grid] : real) {
        Phase ph(opt.progress, "bench: speed on " + name);
        openvdb::FloatGrid::Ptr c;
        r.grids.push_back(measureGrid(name, *grid, &c));
        if (grid == ct) ctCoeffs = c;
        const auto rows =
            measureSpeed(name, *grid, c.get(), allMethods(), nSpeed / 2, opt.progress);
        r.speed.insert(r.speed.end(), rows.begin(), rows.end());
    }
    if (!ct) {
        r.figure5.note = "no CT given: Fig. 5 not rendered";
        return;
    }
    Phase ph(opt.progress, "bench: Fig. 5 renders");
    ph.check();
    std::filesystem::create_directories(opt.outDir);
    r.figure5 =
        compareGradients(*ct, ctCoeffs.get(), opt.ctIso, opt.quick ? 256 : 512,
                         (std::filesystem::path(opt.outDir) / "fig5_gradients.png").string());
    r.figure5.note = "iso " + fmt("%g", opt.ctIso) + " of "
                     + std::filesystem::path(opt.ctFile).filename().string() + ", bspline-interp";
}

} // namespace

BenchResults runBench(const BenchOptions& opt)
{
    const auto t0 = Clock::now();
    openvdb::initialize();
    BenchResults r;
    r.quick = opt.quick;
    analyticSections(opt, r);
    realVolumeSections(opt, r);
    r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    return r;
}

namespace {

const std::string kMl41 = "marschner-lobb-41";

const PrecisionRow* precisionOf(const BenchResults& r, const Method& m)
{
    for (const auto& p : r.precision)
        if (p.method.filter == m.filter && p.method.gradient == m.gradient) return &p;
    return nullptr;
}

const SpeedRow* speedOf(const BenchResults& r, const std::string& grid, const Method& m)
{
    for (const auto& s : r.speed)
        if (s.grid == grid && s.method.filter == m.filter && s.method.gradient == m.gradient)
            return &s;
    return nullptr;
}

void mlTable(std::ostringstream& o, const BenchResults& r)
{
    o << "### Marschner-Lobb 41^3 (float evaluation; ns/sample single thread; render "
      << (r.quick ? 96 : 256) << "^2 iso 0.5, 1 thread)\n\n";
    o << "| filter | gradient | value RMS | value max | normal mean ° | p95 ° | max ° | ns value | "
         "ns value+grad "
         "| ns v+g (rays) | render ms | float-double value | float-double grad |\n";
    o << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& a : r.accuracy) {
        if (a.field != kMl41) continue;
        const SpeedRow* s = speedOf(r, kMl41, a.method);
        const PrecisionRow* p = precisionOf(r, a.method);
        o << "| " << filterName(a.method.filter) << " | " << gradientName(a.method.gradient)
          << " | " << sci(a.valueRms) << " | " << sci(a.valueMax) << " | "
          << fmt("%.2f", a.angleMean) << " | " << fmt("%.2f", a.angleP95) << " | "
          << fmt("%.1f", a.angleMax) << " | " << (s ? fmt("%.0f", s->nsValueRandom) : "-") << " | "
          << (s ? fmt("%.0f", s->nsSampleRandom) : "-") << " | "
          << (s ? fmt("%.0f", s->nsSampleRay) : "-") << " | "
          << (s && s->renderMs >= 0 ? fmt("%.0f", s->renderMs) : "-") << " | "
          << (p ? sci(p->valueMax) : "-") << " | " << (p ? sci(p->gradientMax) : "-") << " |\n";
    }
}

void otherFieldsTable(std::ostringstream& o, const BenchResults& r)
{
    o << "\n### Other fields: value RMS / normal mean ° / normal p95 °\n\n| filter | gradient |";
    std::vector<std::string> others;
    for (const auto& a : r.accuracy)
        if (a.field != kMl41 && std::find(others.begin(), others.end(), a.field) == others.end())
            others.push_back(a.field);
    for (const auto& f : others) o << " " << f << " |";
    o << "\n|---|---|";
    for (std::size_t i = 0; i < others.size(); ++i) o << "---|";
    o << "\n";
    for (const Method& m : allMethods()) {
        o << "| " << filterName(m.filter) << " | " << gradientName(m.gradient) << " |";
        for (const auto& f : others)
            for (const auto& a : r.accuracy)
                if (a.field == f && a.method.filter == m.filter && a.method.gradient == m.gradient)
                    o << " " << sci(a.valueRms) << " / " << fmt("%.2f", a.angleMean) << " / "
                      << fmt("%.2f", a.angleP95) << " |";
        o << "\n";
    }
}

void gridsTable(std::ostringstream& o, const BenchResults& r)
{
    o << "\n### Grids: memory (memUsage) and coefficient build time (all threads)\n\n"
         "| grid | active bbox | data voxels | data MB | coeff voxels | coeff MB | coeff/data | "
         "build ms |\n"
         "|---|---|---|---|---|---|---|---|\n";
    for (const auto& g : r.grids)
        o << "| " << g.name << " | " << g.dims.x() << "x" << g.dims.y() << "x" << g.dims.z()
          << " | " << g.dataVoxels << " | " << fmt("%.2f", g.dataBytes / 1048576.0) << " | "
          << g.coeffVoxels << " | " << fmt("%.2f", g.coeffBytes / 1048576.0) << " | "
          << fmt("%.2f", double(g.coeffBytes) / double(g.dataBytes)) << " | "
          << fmt("%.0f", 1e3 * g.coeffSeconds) << " |\n";
}

void realSpeedTable(std::ostringstream& o, const BenchResults& r)
{
    std::vector<std::string> realGrids;
    for (const auto& s : r.speed)
        if (s.grid != kMl41
            && std::find(realGrids.begin(), realGrids.end(), s.grid) == realGrids.end())
            realGrids.push_back(s.grid);
    if (realGrids.empty()) return;
    o << "\n### Speed on real volumes: ns value / ns value+grad (random) / ns value+grad "
         "(rays)\n\n| filter | gradient |";
    for (const auto& g : realGrids) o << " " << g << " |";
    o << "\n|---|---|";
    for (std::size_t i = 0; i < realGrids.size(); ++i) o << "---|";
    o << "\n";
    for (const Method& m : allMethods()) {
        o << "| " << filterName(m.filter) << " | " << gradientName(m.gradient) << " |";
        for (const auto& g : realGrids) {
            const SpeedRow* s = speedOf(r, g, m);
            o << " "
              << (s ? fmt("%.0f", s->nsValueRandom) + " / " + fmt("%.0f", s->nsSampleRandom) + " / "
                          + fmt("%.0f", s->nsSampleRay)
                    : "-")
              << " |";
        }
        o << "\n";
    }
}

void convergenceAndToleranceTables(std::ostringstream& o, const BenchResults& r)
{
    o << "\n### Convergence (RMS error, sine product, h = 1/n, double evaluation)\n\n"
         "| filter | gradient | error of | n | errors | fitted order | theory "
         "|\n|---|---|---|---|---|---|---|\n";
    for (const auto& c : r.convergence) {
        o << "| " << filterName(c.method.filter) << " | "
          << (c.ofValue ? "-" : gradientName(c.method.gradient)) << " | "
          << (c.ofValue ? "value" : "gradient") << (c.oneD ? " (1D field)" : "") << " | ";
        for (std::size_t i = 0; i < c.samplesPerWavelength.size(); ++i)
            o << (i ? "," : "") << c.samplesPerWavelength[i];
        o << " | ";
        for (std::size_t i = 0; i < c.errors.size(); ++i) o << (i ? " " : "") << sci(c.errors[i]);
        o << " | " << fmt("%.2f", c.order) << " | " << (c.theory > 0 ? fmt("%.0f", c.theory) : "-")
          << " |\n";
    }
    o << "\n### Coefficient tolerance sweep (Marschner-Lobb 41^3 block in background 0; error vs "
         "1e-9, relative to "
         "the data range)\n\n| tolerance | halo | active voxels | MB | build ms | max error "
         "|\n|---|---|---|---|---|---|\n";
    for (const auto& t : r.tolerance)
        o << "| " << fmt("%.0e", t.tolerance) << " | " << t.halo << " | " << t.activeVoxels << " | "
          << fmt("%.2f", t.bytes / 1048576.0) << " | " << fmt("%.0f", 1e3 * t.buildSeconds) << " | "
          << sci(t.maxError) << " |\n";
}

} // namespace

std::string markdownReport(const BenchResults& r)
{
    std::ostringstream o;
    mlTable(o, r);
    otherFieldsTable(o, r);
    gridsTable(o, r);
    realSpeedTable(o, r);
    convergenceAndToleranceTables(o, r);
    o << "\n### Fig. 5 of the paper: " << r.figure5.note << "\n\n";
    if (!r.figure5.image.empty()) {
        o << "`" << r.figure5.image
          << "`: central | improved-central | analytic | 4x|central-analytic| | "
             "4x|improved-analytic|. Mean |RGB difference| to analytic over surface pixels: "
             "central "
          << fmt("%.4f", r.figure5.meanDiffCentral) << ", improved-central "
          << fmt("%.4f", r.figure5.meanDiffImproved) << "; render ms";
        for (double ms : r.figure5.renderMs) o << " " << fmt("%.0f", ms);
        o << "\n";
    }
    o << "\nTotal " << fmt("%.1f", r.seconds) << " s" << (r.quick ? " (--quick)" : "") << "\n";
    return o.str();
}

void writeCsv(const BenchResults& r, const std::string& dir)
{
    std::filesystem::create_directories(dir);
    auto open = [&](const char* name) {
        const std::string p = (std::filesystem::path(dir) / name).string();
        std::ofstream f(p);
        if (!f) throw Error(p, "cannot write");
        f.precision(9);
        return f;
    };
    {
        auto f = open("accuracy.csv");
        f << "field,filter,gradient,value_rms,value_max,gradient_rel_rms,angle_mean_deg,angle_p95_"
             "deg,angle_max_deg\n";
        for (const auto& a : r.accuracy)
            f << a.field << "," << filterName(a.method.filter) << ","
              << gradientName(a.method.gradient) << "," << a.valueRms << "," << a.valueMax << ","
              << a.gradientRms << "," << a.angleMean << "," << a.angleP95 << "," << a.angleMax
              << "\n";
    }
    {
        auto f = open("speed.csv");
        f << "grid,filter,gradient,ns_value_random,ns_sample_random,ns_value_ray,ns_sample_ray,"
             "render_ms\n";
        for (const auto& s : r.speed)
            f << s.grid << "," << filterName(s.method.filter) << ","
              << gradientName(s.method.gradient) << "," << s.nsValueRandom << ","
              << s.nsSampleRandom << "," << s.nsValueRay << "," << s.nsSampleRay << ","
              << s.renderMs << "\n";
    }
    {
        auto f = open("precision.csv");
        f << "filter,gradient,value_max_rel,gradient_max_rel\n";
        for (const auto& p : r.precision)
            f << filterName(p.method.filter) << "," << gradientName(p.method.gradient) << ","
              << p.valueMax << "," << p.gradientMax << "\n";
    }
    {
        auto f = open("grids.csv");
        f << "grid,dim_x,dim_y,dim_z,data_voxels,data_bytes,coeff_voxels,coeff_bytes,coeff_"
             "seconds\n";
        for (const auto& g : r.grids)
            f << g.name << "," << g.dims.x() << "," << g.dims.y() << "," << g.dims.z() << ","
              << g.dataVoxels << "," << g.dataBytes << "," << g.coeffVoxels << "," << g.coeffBytes
              << "," << g.coeffSeconds << "\n";
    }
    {
        auto f = open("convergence.csv");
        f << "filter,gradient,quantity,field,n,h,error,fitted_order,theory\n";
        for (const auto& c : r.convergence)
            for (std::size_t i = 0; i < c.errors.size(); ++i)
                f << filterName(c.method.filter) << ","
                  << (c.ofValue ? "none" : gradientName(c.method.gradient)) << ","
                  << (c.ofValue ? "value" : "gradient") << "," << (c.oneD ? "sine-1d" : "sine-3d")
                  << "," << c.samplesPerWavelength[i] << "," << 1.0 / c.samplesPerWavelength[i]
                  << "," << c.errors[i] << "," << c.order << "," << c.theory << "\n";
    }
    {
        auto f = open("tolerance.csv");
        f << "tolerance,halo,active_voxels,bytes,build_seconds,max_error_rel\n";
        for (const auto& t : r.tolerance)
            f << t.tolerance << "," << t.halo << "," << t.activeVoxels << "," << t.bytes << ","
              << t.buildSeconds << "," << t.maxError << "\n";
    }
}

} // namespace bench
} // namespace splinevdb
