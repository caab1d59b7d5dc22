// Point probing for `splinevdb sample`.
#include <splinevdb/probe/PointProbe.h>
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/sample/BatchSampler.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/util/Heap.h>

#include "PointText.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <istream>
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

ProbeReport probeFile(const std::string& vdbPath, std::istream& points,
                      const std::string& pointsName, std::ostream& out, const ProbeOptions& opt)
{
    if (!isValidPair(opt.filter, opt.gradient))
        throw Error(std::string("gradient '") + gradientName(opt.gradient)
                    + "' is not defined for filter '" + filterName(opt.filter)
                    + "': expected another gradient (e.g. central)");
    if (!(opt.coeffTolerance > 0.0 && opt.coeffTolerance < 1.0))
        throw Error("coefficient tolerance " + std::to_string(opt.coeffTolerance)
                    + " is invalid: expected a relative tolerance between 0 and 1, e.g. 1e-6");
    auto t0 = std::chrono::steady_clock::now();
    auto lap = [&t0] {
        const auto t = std::chrono::steady_clock::now();
        const double s = std::chrono::duration<double>(t - t0).count();
        t0 = t;
        return s;
    };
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
                throw Error(vdbPath,
                            "grid '" + data->getName()
                                + "': cannot build its B-spline coefficients: " + e.what());
            }
            rep.builtCoefficients = true;
        }
    }

    rep.readSeconds = lap();
    const std::string text = pointtext::readAll(points, pointsName);
    const pointtext::ParsedPoints parsed = pointtext::parsePoints(text, pointsName);
    const std::vector<openvdb::Vec3d>& pts = parsed.points;
    rep.points = pts.size();
    rep.parseSeconds = lap();
    Sampler sampler(*data, coeff.get(), opt.filter, opt.gradient, opt.precision);
    LargeBuffer values(std::max<std::size_t>(pts.size(), 1) * sizeof(float));
    LargeBuffer gradients(std::max<std::size_t>(pts.size(), 1) * 3 * sizeof(float));
    try {
        BatchSampler(sampler).evaluate(pts.data(), pts.size(), opt.space == Space::World,
                                       values.as<float>(), gradients.as<float>());
    } catch (const Error&) {
        // Name the line of the first point that fails (the parallel pass names its index only).
        Sampler s(sampler);
        for (std::size_t n = 0; n < pts.size(); ++n) {
            try {
                opt.space == Space::Index ? s.sample(pts[n]) : s.sampleWorld(pts[n]);
            } catch (const Error& e) {
                throw Error(pointsName, "line " + std::to_string(pointtext::lineOfPoint(text, n))
                                            + ": " + e.what());
            }
        }
        throw;
    }
    rep.sampleSeconds = lap();
    pointtext::writeLines(out, pts.data(), values.as<float>(), gradients.as<float>(), pts.size());
    out.flush();
    if (!out) throw Error("cannot write the samples to the output");
    rep.printSeconds = lap();
    return rep;
}

} // namespace splinevdb
