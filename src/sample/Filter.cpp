#include <splinevdb/sample/Filter.h>
#include <splinevdb/util/Error.h>

namespace splinevdb {

namespace {
struct FilterEntry {
    Filter f;
    const char* name;
};
constexpr FilterEntry kFilters[] = {{Filter::Nearest, "nearest"},
                                    {Filter::Trilinear, "trilinear"},
                                    {Filter::CatmullRom, "catmull-rom"},
                                    {Filter::Mitchell, "mitchell"},
                                    {Filter::BSplineApprox, "bspline-approx"},
                                    {Filter::BSplineInterp, "bspline-interp"}};
struct GradientEntry {
    Gradient g;
    const char* name;
};
constexpr GradientEntry kGradients[] = {{Gradient::None, "none"},
                                        {Gradient::Central, "central"},
                                        {Gradient::ImprovedCentral, "improved-central"},
                                        {Gradient::Analytic, "analytic"}};
} // namespace

const char* filterName(Filter f)
{
    for (const auto& e : kFilters)
        if (e.f == f) return e.name;
    return "?";
}

const char* gradientName(Gradient g)
{
    for (const auto& e : kGradients)
        if (e.g == g) return e.name;
    return "?";
}

Filter parseFilter(const std::string& name)
{
    std::string valid;
    for (const auto& e : kFilters) {
        if (name == e.name) return e.f;
        valid += (valid.empty() ? "" : ", ") + std::string(e.name);
    }
    throw Error("unknown filter '" + name + "': expected one of " + valid);
}

Gradient parseGradient(const std::string& name)
{
    std::string valid;
    for (const auto& e : kGradients) {
        if (name == e.name) return e.g;
        valid += (valid.empty() ? "" : ", ") + std::string(e.name);
    }
    throw Error("unknown gradient '" + name + "': expected one of " + valid);
}

std::vector<Filter> allFilters()
{
    std::vector<Filter> v;
    for (const auto& e : kFilters) v.push_back(e.f);
    return v;
}

std::vector<Gradient> allGradients()
{
    return {Gradient::Central, Gradient::ImprovedCentral, Gradient::Analytic};
}

} // namespace splinevdb
