// Point probing for `splinevdb sample`.
#include <splinevdb/probe/PointProbe.h>
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/sample/BatchSampler.h>
#include <splinevdb/util/Error.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <istream>
#include <ostream>

namespace splinevdb {

Space parseSpace(const std::string& name)
{
    if (name == "index") return Space::Index;
    if (name == "world") return Space::World;
    throw Error("unknown space '" + name + "': expected index or world");
}

namespace {

/// readPoints(), also giving the line each point came from in @a lines.
std::vector<openvdb::Vec3d> readPointLines(std::istream& in, const std::string& sourceName, std::vector<std::size_t>& lines)
{
    std::vector<openvdb::Vec3d> pts;
    std::string line;
    std::size_t lineNo = 0;
    while (std::getline(in, line)) {
        ++lineNo;
        const std::size_t hash = line.find('#');
        if (hash != std::string::npos) line.erase(hash);
        for (char& c : line)
            if (c == ',' || c == '\t' || c == '\r') c = ' ';
        double v[3];
        int n = 0;
        const char* p = line.c_str();
        for (;;) {
            while (*p == ' ') ++p;
            if (!*p) break;
            char* end = nullptr;
            errno = 0;
            const double x = std::strtod(p, &end);
            if (end == p || (*end && *end != ' ') || errno == ERANGE || !std::isfinite(x)) {
                const char* tokEnd = p;
                while (*tokEnd && *tokEnd != ' ') ++tokEnd;
                throw Error(sourceName, "line " + std::to_string(lineNo) + ": '" + std::string(p, tokEnd)
                            + "' is not a finite number: expected three numbers x y z");
            }
            if (n == 3)
                throw Error(sourceName, "line " + std::to_string(lineNo)
                            + ": more than three numbers: expected three numbers x y z");
            v[n++] = x;
            p = end;
        }
        if (n == 0) continue;
        if (n != 3)
            throw Error(sourceName, "line " + std::to_string(lineNo) + ": found " + std::to_string(n)
                        + (n == 1 ? " number" : " numbers") + ": expected three numbers x y z");
        pts.emplace_back(v[0], v[1], v[2]);
        lines.push_back(lineNo);
    }
    if (in.bad()) throw Error(sourceName, "read error after line " + std::to_string(lineNo));
    return pts;
}

} // namespace

std::vector<openvdb::Vec3d> readPoints(std::istream& in, const std::string& sourceName)
{
    std::vector<std::size_t> lines;
    return readPointLines(in, sourceName, lines);
}

openvdb::FloatGrid::Ptr selectDataGrid(const openvdb::GridPtrVec& grids, const std::string& name,
                                       const std::string& path)
{
    if (!name.empty()) return selectFloatGrid(grids, name, path);
    CoefficientInfo info;
    for (const auto& g : grids)
        if (auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(g))
            if (!coefficientInfo(*f, info)) return f;
    return selectFloatGrid(grids, name, path); // none: reports what the file holds
}

std::vector<Sample> samplePoints(const Sampler& sampler, const std::vector<openvdb::Vec3d>& points, Space space)
{
    const std::size_t n = points.size();
    std::vector<float> v(n), g(3 * n);
    BatchSampler(sampler).evaluate(points.data(), n, space == Space::World, v.data(), g.data());
    std::vector<Sample> out(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            out[i].value = v[i];
            out[i].gradient = openvdb::Vec3f(g[3 * i], g[3 * i + 1], g[3 * i + 2]);
        }
    });
    return out;
}

void writeSamples(std::ostream& out, const std::vector<openvdb::Vec3d>& points, const std::vector<Sample>& samples)
{
    char buf[256];
    for (std::size_t n = 0; n < points.size() && n < samples.size(); ++n) {
        const Sample& s = samples[n];
        const int len = std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", points[n][0],
                                      points[n][1], points[n][2], double(s.value), double(s.gradient[0]),
                                      double(s.gradient[1]), double(s.gradient[2]));
        out.write(buf, len);
    }
}

ProbeReport probeFile(const std::string& vdbPath, std::istream& points, const std::string& pointsName,
                      std::ostream& out, const ProbeOptions& opt)
{
    if (!isValidPair(opt.filter, opt.gradient))
        throw Error(std::string("gradient '") + gradientName(opt.gradient) + "' is not defined for filter '"
                    + filterName(opt.filter) + "': expected another gradient (e.g. central)");
    if (!(opt.coeffTolerance > 0.0 && opt.coeffTolerance < 1.0))
        throw Error("coefficient tolerance " + std::to_string(opt.coeffTolerance)
                    + " is invalid: expected a relative tolerance between 0 and 1, e.g. 1e-6");
    const openvdb::GridPtrVec grids = readGrids(vdbPath);
    const openvdb::FloatGrid::Ptr data = selectDataGrid(grids, opt.grid, vdbPath);
    ProbeReport rep;
    rep.gridName = data->getName();

    openvdb::FloatGrid::Ptr coeff;
    if (needsCoefficients(opt.filter)) {
        coeff = findCoefficients(grids, data->getName(), opt.coeffTolerance);
        if (coeff) {
            rep.reusedCoefficients = true;
        } else {
            CoefficientOptions co;
            co.relTolerance = opt.coeffTolerance;
            try {
                coeff = buildCoefficients(*data, co);
            } catch (const Error& e) {
                throw Error(vdbPath, "grid '" + data->getName() + "': cannot build its B-spline coefficients: " + e.what());
            }
            rep.builtCoefficients = true;
        }
    }

    std::vector<std::size_t> lines;
    const std::vector<openvdb::Vec3d> pts = readPointLines(points, pointsName, lines);
    rep.points = pts.size();
    Sampler sampler(*data, coeff.get(), opt.filter, opt.gradient, opt.precision);
    std::vector<Sample> samples;
    try {
        samples = samplePoints(sampler, pts, opt.space);
    } catch (const Error&) {
        // Name the line of the first point that fails (the parallel pass does not say which one did).
        Sampler s(sampler);
        for (std::size_t n = 0; n < pts.size(); ++n) {
            try {
                opt.space == Space::Index ? s.sample(pts[n]) : s.sampleWorld(pts[n]);
            } catch (const Error& e) {
                throw Error(pointsName, "line " + std::to_string(lines[n]) + ": " + e.what());
            }
        }
        throw;
    }
    writeSamples(out, pts, samples);
    out.flush();
    if (!out) throw Error("cannot write the samples to the output");
    return rep;
}

} // namespace splinevdb
