// Point probing for `splinevdb sample`.
#include <splinevdb/probe/PointProbe.h>
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/sample/BatchSampler.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/util/Heap.h>
#include <splinevdb/write/GridFile.h>

#include "PointNpy.h"
#include "PointText.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <istream>
#include <memory>
#include <ostream>

namespace splinevdb {

Space parseSpace(const std::string& name)
{
    if (name == "index") return Space::Index;
    if (name == "world") return Space::World;
    throw Error("unknown space '" + name + "': expected index or world");
}

std::vector<openvdb::Vec3d> readPoints(std::istream& in, const std::string& sourceName)
{
    return pointtext::parsePoints(pointtext::readAll(in, sourceName), sourceName).points;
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

std::vector<Sample> samplePoints(const Sampler& sampler, const std::vector<openvdb::Vec3d>& points,
                                 Space space)
{
    const std::size_t n = points.size();
    std::vector<float> v(n), g(3 * n);
    BatchSampler(sampler).evaluate(points.data(), n, space == Space::World, v.data(), g.data());
    std::vector<Sample> out(n);
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                out[i].value = v[i];
                out[i].gradient = openvdb::Vec3f(g[3 * i], g[3 * i + 1], g[3 * i + 2]);
            }
        });
    return out;
}

void writeSamples(std::ostream& out, const std::vector<openvdb::Vec3d>& points,
                  const std::vector<Sample>& samples)
{
    const std::size_t n = std::min(points.size(), samples.size());
    std::vector<float> v(n), g(3 * n);
    for (std::size_t i = 0; i < n; ++i) {
        v[i] = samples[i].value;
        for (int c = 0; c < 3; ++c) g[3 * i + c] = samples[i].gradient[c];
    }
    pointtext::writeLines(out, points.data(), v.data(), g.data(), n);
}

namespace {

/// Wall time since the last lap.
struct Lap {
    std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
    double operator()()
    {
        const auto t = std::chrono::steady_clock::now();
        const double s = std::chrono::duration<double>(t - t0).count();
        t0 = t;
        return s;
    }
};

/// The data grid of @a vdbPath and, for filters that need them, its coefficients (stored or built).
struct ProbeGrids {
    openvdb::FloatGrid::Ptr data, coeff;
};

ProbeGrids loadGrids(const std::string& vdbPath, const ProbeOptions& opt, ProbeReport& rep)
{
    if (!isValidPair(opt.filter, opt.gradient))
        throw Error(std::string("gradient '") + gradientName(opt.gradient)
                    + "' is not defined for filter '" + filterName(opt.filter)
                    + "': expected another gradient (e.g. central)");
    if (!(opt.coeffTolerance > 0.0 && opt.coeffTolerance < 1.0))
        throw Error("coefficient tolerance " + std::to_string(opt.coeffTolerance)
                    + " is invalid: expected a relative tolerance between 0 and 1, e.g. 1e-6");
    const openvdb::GridPtrVec grids = readGrids(vdbPath);
    ProbeGrids g;
    g.data = selectDataGrid(grids, opt.grid, vdbPath);
    rep.gridName = g.data->getName();
    if (!needsCoefficients(opt.filter)) return g;
    g.coeff = findCoefficients(grids, g.data->getName(), opt.coeffTolerance);
    if (g.coeff) {
        rep.reusedCoefficients = true;
        return g;
    }
    CoefficientOptions co;
    co.relTolerance = opt.coeffTolerance;
    try {
        g.coeff = buildCoefficients(*g.data, co);
    } catch (const Error& e) {
        throw Error(vdbPath, "grid '" + g.data->getName()
                                 + "': cannot build its B-spline coefficients: " + e.what());
    }
    rep.builtCoefficients = true;
    return g;
}

/// Values and gradients of @a pts; a bad point's error is passed to @a name, which rethrows it
/// naming where the point came from.
struct Evaluated {
    std::unique_ptr<LargeBuffer> values, gradients;
    const float* v() const { return values->as<float>(); }
    const float* g() const { return gradients->as<float>(); }
};

template <typename NameBadPoint>
Evaluated evaluate(const ProbeGrids& g, const std::vector<openvdb::Vec3d>& pts,
                   const ProbeOptions& opt, NameBadPoint&& name)
{
    const Sampler sampler(*g.data, g.coeff.get(), opt.filter, opt.gradient, opt.precision);
    Evaluated e;
    e.values = std::make_unique<LargeBuffer>(std::max<std::size_t>(pts.size(), 1) * sizeof(float));
    e.gradients =
        std::make_unique<LargeBuffer>(std::max<std::size_t>(pts.size(), 1) * 3 * sizeof(float));
    try {
        BatchSampler(sampler).evaluate(pts.data(), pts.size(), opt.space == Space::World,
                                       e.values->as<float>(), e.gradients->as<float>());
    } catch (const Error& err) {
        name(sampler, err);
        throw;
    }
    return e;
}

/// Names the text line of the first point that fails (the parallel pass names its index only).
auto nameLine(const std::string& text, const std::vector<openvdb::Vec3d>& pts,
              const std::string& pointsName, Space space)
{
    return [&text, &pts, &pointsName, space](const Sampler& sampler, const Error&) {
        Sampler s(sampler);
        for (std::size_t n = 0; n < pts.size(); ++n) {
            try {
                space == Space::Index ? s.sample(pts[n]) : s.sampleWorld(pts[n]);
            } catch (const Error& e) {
                throw Error(pointsName, "line " + std::to_string(pointtext::lineOfPoint(text, n))
                                            + ": " + e.what());
            }
        }
    };
}

void writeText(std::ostream& out, const std::vector<openvdb::Vec3d>& pts, const Evaluated& e)
{
    pointtext::writeLines(out, pts.data(), e.v(), e.g(), pts.size());
    out.flush();
    if (!out) throw Error("cannot write the samples to the output");
}

} // namespace

ProbeReport probeFile(const std::string& vdbPath, std::istream& points,
                      const std::string& pointsName, std::ostream& out, const ProbeOptions& opt)
{
    Lap lap;
    ProbeReport rep;
    const ProbeGrids g = loadGrids(vdbPath, opt, rep);
    rep.readSeconds = lap();
    const std::string text = pointtext::readAll(points, pointsName);
    const std::vector<openvdb::Vec3d> pts = pointtext::parsePoints(text, pointsName).points;
    rep.points = pts.size();
    rep.parseSeconds = lap();
    const Evaluated e = evaluate(g, pts, opt, nameLine(text, pts, pointsName, opt.space));
    rep.sampleSeconds = lap();
    writeText(out, pts, e);
    rep.printSeconds = lap();
    return rep;
}

ProbeReport probeFiles(const std::string& vdbPath, const std::string& pointsPath,
                       const std::string& outputPath, const ProbeOptions& opt, std::istream& in,
                       std::ostream& out)
{
    const bool fromStdin = pointsPath.empty() || pointsPath == "-";
    if (!fromStdin) {
        std::error_code ec;
        if (!std::filesystem::exists(pointsPath, ec))
            throw Error(
                pointsPath,
                "no such file: expected a file of points x y z (text or an (N, 3) .npy array)");
        if (std::filesystem::is_directory(pointsPath, ec))
            throw Error(pointsPath, "is a directory: expected a file of points");
    }
    Lap lap;
    ProbeReport rep;
    const ProbeGrids g = loadGrids(vdbPath, opt, rep);
    rep.readSeconds = lap();
    std::string text;
    std::vector<openvdb::Vec3d> pts;
    const std::string pointsName = fromStdin ? std::string("<stdin>") : pointsPath;
    const bool npyIn = !fromStdin && pointnpy::isNpyPath(pointsPath);
    if (npyIn) {
        pts = pointnpy::readPoints(pointsPath);
    } else if (fromStdin) {
        text = pointtext::readAll(in, pointsName);
        pts = pointtext::parsePoints(text, pointsName).points;
    } else {
        std::ifstream file(pointsPath, std::ios::binary);
        if (!file)
            throw Error(pointsPath,
                        std::string("cannot open for reading: ") + std::strerror(errno));
        text = pointtext::readAll(file, pointsName);
        pts = pointtext::parsePoints(text, pointsName).points;
    }
    rep.points = pts.size();
    rep.parseSeconds = lap();
    const auto nameRow = [&pointsName](const Sampler&, const Error& e) {
        throw Error(pointsName, e.what());
    };
    const Evaluated e = npyIn ? evaluate(g, pts, opt, nameRow)
                              : evaluate(g, pts, opt, nameLine(text, pts, pointsName, opt.space));
    rep.sampleSeconds = lap();
    if (outputPath.empty() || outputPath == "-")
        writeText(out, pts, e);
    else if (pointnpy::isNpyPath(outputPath))
        pointnpy::writeSamples(outputPath, e.v(), e.g(), pts.size());
    else
        writeFileAtomic(outputPath, [&](std::ostream& os) { writeText(os, pts, e); });
    rep.printSeconds = lap();
    return rep;
}

} // namespace splinevdb
