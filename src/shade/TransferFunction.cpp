#include <splinevdb/shade/TransferFunction.h>
#include <splinevdb/util/Error.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <sstream>

namespace splinevdb {

namespace {

std::string fmt(double v)
{
    std::ostringstream s;
    s << v;
    return s.str();
}

void checkPoint(const TFPoint& p, const std::string& where)
{
    if (!std::isfinite(p.value) || !std::isfinite(p.r) || !std::isfinite(p.g) || !std::isfinite(p.b)
        || !std::isfinite(p.a))
        throw Error(where + ": non-finite number in transfer function point");
    for (float c : {p.r, p.g, p.b, p.a}) {
        if (c < 0.0f || c > 1.0f)
            throw Error(where + ": colour and opacity must be in [0,1], found " + fmt(c)
                        + (c > 1.0f && c <= 255.0f ? " (scale 0-255 colours by 1/255)" : ""));
    }
}

// ------------------------------------------------------------------ ParaView JSON
using Json = nlohmann::json;

/// Nesting limit: a colour map is two levels deep; deeper input is refused before it is built.
constexpr int kMaxJsonDepth = 64;

/// The JSON document of @a text; throws Error naming @a file, the line and column, and what the
/// parser expected.
Json parseJson(const std::string& text, const std::string& file)
{
    try {
        return Json::parse(text, [&file](int depth, Json::parse_event_t, Json&) {
            if (depth > kMaxJsonDepth)
                throw Error(file, "invalid JSON: nested deeper than "
                                      + std::to_string(kMaxJsonDepth)
                                      + " levels: expected a ParaView colour map (two levels)");
            return true;
        });
    } catch (const Json::parse_error& e) {
        // "[json.exception.parse_error.101] parse error at line 4, column 2: syntax error ..."
        std::string what = e.what();
        const auto at = what.find(" at line ");
        if (at != std::string::npos)
            what = what.substr(at + 4);
        else if (what.find("] ") != std::string::npos)
            what = what.substr(what.find("] ") + 2);
        throw Error(file, "invalid JSON at " + what);
    }
}

/// The numbers of the array @a v, the value of @a key in @a where.
std::vector<double> numbers(const Json& v, const std::string& file, const std::string& where,
                            const char* key)
{
    if (!v.is_array())
        throw Error(file, where + ": \"" + key + "\" must be an array of numbers, found "
                              + v.type_name());
    std::vector<double> out;
    out.reserve(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
        if (!v[i].is_number())
            throw Error(file, where + ": \"" + key + "\" must contain only numbers, element "
                                  + std::to_string(i + 1) + " is " + v[i].type_name());
        out.push_back(v[i].get<double>());
    }
    return out;
}

// Piecewise-linear evaluation of (x, y...) samples.
template <int N>
std::array<double, N> lerpAt(const std::vector<std::array<double, N + 1>>& pts, double x)
{
    std::array<double, N> r{};
    if (pts.empty()) return r;
    auto it =
        std::upper_bound(pts.begin(), pts.end(), x,
                         [](double v, const std::array<double, N + 1>& p) { return v < p[0]; });
    if (it == pts.begin()) {
        for (int i = 0; i < N; ++i) r[i] = pts.front()[i + 1];
        return r;
    }
    if (it == pts.end()) {
        for (int i = 0; i < N; ++i) r[i] = pts.back()[i + 1];
        return r;
    }
    const auto& b = *it;
    const auto& a = *(it - 1);
    const double u = (x - a[0]) / (b[0] - a[0]);
    for (int i = 0; i < N; ++i) r[i] = a[i + 1] + u * (b[i + 1] - a[i + 1]);
    return r;
}

} // namespace

TransferFunction::TransferFunction(std::vector<TFPoint> points, bool normalized, std::string name)
    : mPoints(std::move(points)), mNormalized(normalized), mName(std::move(name))
{
    for (std::size_t i = 0; i < mPoints.size(); ++i)
        checkPoint(mPoints[i], (mName.empty() ? std::string("transfer function") : mName)
                                   + " point " + std::to_string(i + 1));
    std::stable_sort(mPoints.begin(), mPoints.end(),
                     [](const TFPoint& a, const TFPoint& b) { return a.value < b.value; });
    // Where the opacity can be non-zero: the segments with a non-zero end, and the constant
    // continuations beyond a first or last point of non-zero opacity (merged where they touch).
    // Elsewhere both ends of the segment are 0, and so is every interpolated value.
    constexpr float inf = std::numeric_limits<float>::infinity();
    auto hull = [this](float l, float r) {
        if (!mVisible.empty() && mVisible.back().second >= l)
            mVisible.back().second = std::max(mVisible.back().second, r);
        else
            mVisible.emplace_back(l, r);
    };
    if (!mPoints.empty()) {
        if (mPoints.front().a > 0.0f) hull(-inf, mPoints.front().value);
        for (std::size_t i = 0; i + 1 < mPoints.size(); ++i)
            if (mPoints[i].a > 0.0f || mPoints[i + 1].a > 0.0f)
                hull(mPoints[i].value, mPoints[i + 1].value);
        if (mPoints.back().a > 0.0f) hull(mPoints.back().value, inf);
    }
}

bool TransferFunction::mayBeVisible(float lo, float hi) const
{
    if (!(lo <= hi)) {
        if (lo != lo || hi != hi)
            return !mVisible.empty(); // NaN: no claim but "nothing visible at all"
        std::swap(lo, hi);
    }
    for (const auto& iv : mVisible)
        if (hi >= iv.first && lo <= iv.second) return true;
    return false;
}

std::vector<std::string> TransferFunction::presetNames()
{
    return {"fog", "grey", "ct-soft", "ct-bone", "ct-skin-bone", "fire"};
}

TransferFunction TransferFunction::preset(const std::string& name)
{
    // Values on [0,1] of the data range; opacity per voxel of path length.
    static const std::map<std::string, std::vector<TFPoint>> presets = {
        {"fog", {{0.0f, 1, 1, 1, 0}, {0.02f, 1, 1, 1, 0}, {1.0f, 1, 1, 1, 0.25f}}},
        {"grey", {{0.0f, 0, 0, 0, 0}, {1.0f, 1, 1, 1, 0.5f}}},
        {"ct-soft",
         {{0.0f, 0, 0, 0, 0},
          {0.12f, 0.55f, 0.25f, 0.15f, 0},
          {0.2f, 0.85f, 0.5f, 0.4f, 0.03f},
          {0.35f, 0.9f, 0.65f, 0.55f, 0.06f},
          {0.5f, 0.95f, 0.85f, 0.75f, 0.12f},
          {1.0f, 1, 1, 0.95f, 0.4f}}},
        {"ct-bone",
         {{0.0f, 0, 0, 0, 0},
          {0.42f, 0.85f, 0.75f, 0.6f, 0},
          {0.55f, 0.95f, 0.9f, 0.8f, 0.5f},
          {1.0f, 1, 1, 1, 0.95f}}},
        {"ct-skin-bone",
         {{0.0f, 0, 0, 0, 0},
          {0.1f, 0.8f, 0.5f, 0.4f, 0},
          {0.16f, 0.9f, 0.6f, 0.5f, 0.04f},
          {0.3f, 0.9f, 0.6f, 0.5f, 0.02f},
          {0.42f, 0.9f, 0.85f, 0.75f, 0.02f},
          {0.55f, 0.97f, 0.94f, 0.88f, 0.6f},
          {1.0f, 1, 1, 1, 0.95f}}},
        {"fire",
         {{0.0f, 0, 0, 0, 0},
          {0.03f, 0.3f, 0.02f, 0, 0},
          {0.3f, 0.9f, 0.25f, 0.02f, 0.08f},
          {0.7f, 1.0f, 0.75f, 0.2f, 0.2f},
          {1.0f, 1, 1, 0.9f, 0.35f}}},
    };
    auto it = presets.find(name);
    if (it == presets.end()) {
        std::string list;
        for (const auto& n : presetNames()) list += (list.empty() ? "" : ", ") + n;
        throw Error("unknown transfer function preset '" + name + "' (presets: " + list + ")");
    }
    return TransferFunction(it->second, true, name);
}

TransferFunction TransferFunction::load(const std::string& presetOrFile)
{
    for (const auto& n : presetNames())
        if (n == presetOrFile) return preset(n);
    std::ifstream probe(presetOrFile);
    if (!probe) {
        std::string list;
        for (const auto& n : presetNames()) list += (list.empty() ? "" : ", ") + n;
        throw Error("transfer function '" + presetOrFile + "' is neither a preset (" + list
                    + ") nor a readable file");
    }
    return fromFile(presetOrFile);
}

TransferFunction TransferFunction::fromFile(const std::string& path)
{
    std::ifstream f(path, std::ios::binary);
    if (!f) throw Error(path, "cannot open transfer function file");
    std::ostringstream s;
    s << f.rdbuf();
    const std::string text = s.str();
    std::string ext;
    const auto dot = path.find_last_of('.');
    if (dot != std::string::npos) ext = path.substr(dot + 1);
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    const auto first = text.find_first_not_of(" \t\r\n");
    const bool looksJson = first != std::string::npos && (text[first] == '[' || text[first] == '{');
    if (ext == "json" || (ext != "csv" && looksJson)) return parseParaViewJson(text, path);
    return parseCsv(text, path);
}

TransferFunction TransferFunction::parseCsv(const std::string& text, const std::string& file)
{
    std::vector<TFPoint> pts;
    std::istringstream in(text);
    std::string line;
    int lineNo = 0;
    bool sawData = false;
    while (std::getline(in, line)) {
        ++lineNo;
        const auto hash = line.find('#');
        if (hash != std::string::npos) line.erase(hash);
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
        std::vector<std::string> fields;
        std::string field;
        std::istringstream ls(line);
        while (std::getline(ls, field, ',')) fields.push_back(field);
        std::vector<double> v;
        bool ok = true;
        for (const auto& fs : fields) {
            const char* b = fs.c_str();
            char* e = nullptr;
            const double d = std::strtod(b, &e);
            if (e == b || std::string(e).find_first_not_of(" \t\r") != std::string::npos) {
                ok = false;
                break;
            }
            v.push_back(d);
        }
        if (!ok) {
            if (!sawData && pts.empty()) {
                sawData = true;
                continue;
            } // one header line
            throw Error(file, "line " + std::to_string(lineNo)
                                  + ": expected numbers value,r,g,b,a, got '" + line + "'");
        }
        sawData = true;
        if (v.size() != 5)
            throw Error(file, "line " + std::to_string(lineNo)
                                  + ": expected 5 comma-separated numbers value,r,g,b,a, got "
                                  + std::to_string(v.size()));
        TFPoint p{float(v[0]), float(v[1]), float(v[2]), float(v[3]), float(v[4])};
        checkPoint(p, file + ": line " + std::to_string(lineNo));
        pts.push_back(p);
    }
    if (pts.empty())
        throw Error(file, "no transfer function points (expected lines value,r,g,b,a)");
    return TransferFunction(std::move(pts), false, file);
}

TransferFunction TransferFunction::parseParaViewJson(const std::string& text,
                                                     const std::string& file)
{
    const Json root = parseJson(text, file);
    const Json* map = &root;
    std::string where = "the colour map";
    if (root.is_array()) {
        if (root.empty())
            throw Error(file, "empty JSON array: expected a ParaView colour map object");
        map = &root.front();
        where = "the first colour map of the array";
    }
    if (!map->is_object())
        throw Error(file, where + " is " + std::string(map->type_name())
                              + ": expected a ParaView colour map object with \"RGBPoints\"");
    const auto nameIt = map->find("Name");
    if (nameIt != map->end() && nameIt->is_string())
        where += " \"" + nameIt->get<std::string>() + "\"";
    const auto rgbIt = map->find("RGBPoints");
    if (rgbIt == map->end())
        throw Error(file,
                    where + " has no \"RGBPoints\": expected \"RGBPoints\": [x, r, g, b, ...]");
    const std::vector<double> rgb = numbers(*rgbIt, file, where, "RGBPoints");
    if (rgb.size() < 4 || rgb.size() % 4 != 0)
        throw Error(file, where + ": \"RGBPoints\" must hold groups of 4 numbers x,r,g,b (found "
                              + std::to_string(rgb.size()) + " numbers)");
    std::vector<std::array<double, 4>> cpts;
    for (std::size_t i = 0; i < rgb.size(); i += 4)
        cpts.push_back({rgb[i], rgb[i + 1], rgb[i + 2], rgb[i + 3]});
    std::vector<std::array<double, 2>> opts;
    const auto pIt = map->find("Points");
    if (pIt != map->end()) {
        const std::vector<double> p = numbers(*pIt, file, where, "Points");
        if (p.size() < 4 || p.size() % 4 != 0)
            throw Error(file, where
                                  + ": \"Points\" must hold groups of 4 numbers "
                                    "x,opacity,midpoint,sharpness (found "
                                  + std::to_string(p.size()) + " numbers)");
        for (std::size_t i = 0; i < p.size(); i += 4) opts.push_back({p[i], p[i + 1]});
    } else {
        opts.push_back({cpts.front()[0], 0.0});
        opts.push_back({cpts.back()[0], 1.0});
    }
    auto byX = [](const auto& a, const auto& b) { return a[0] < b[0]; };
    std::stable_sort(cpts.begin(), cpts.end(), byX);
    std::stable_sort(opts.begin(), opts.end(), byX);
    std::vector<double> xs;
    for (const auto& c : cpts) xs.push_back(c[0]);
    for (const auto& o : opts) xs.push_back(o[0]);
    std::sort(xs.begin(), xs.end());
    xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
    std::vector<TFPoint> pts;
    const std::string name =
        nameIt != map->end() && nameIt->is_string() ? nameIt->get<std::string>() : file;
    for (double x : xs) {
        const auto c = lerpAt<3>(cpts, x);
        const auto o = lerpAt<1>(opts, x);
        TFPoint p{float(x), float(c[0]), float(c[1]), float(c[2]), float(o[0])};
        checkPoint(p, file + ": point at x=" + fmt(x));
        pts.push_back(p);
    }
    return TransferFunction(std::move(pts), false, name);
}

openvdb::Vec4f TransferFunction::operator()(float v) const
{
    if (mPoints.empty()) return openvdb::Vec4f(0.0f);
    auto it = std::upper_bound(mPoints.begin(), mPoints.end(), v,
                               [](float x, const TFPoint& p) { return x < p.value; });
    auto vec = [](const TFPoint& p) { return openvdb::Vec4f(p.r, p.g, p.b, p.a); };
    if (it == mPoints.begin()) return vec(mPoints.front());
    if (it == mPoints.end() || !(v == v)) return vec(mPoints.back());
    const TFPoint& a = *(it - 1);
    const TFPoint& b = *it;
    const float u = (v - a.value) / (b.value - a.value);
    return vec(a) + (vec(b) - vec(a)) * u;
}

float TransferFunction::maxOpacity(float lo, float hi) const
{
    if (mPoints.empty()) return 0.0f;
    if (lo > hi) std::swap(lo, hi);
    float m = std::max((*this)(lo)[3], (*this)(hi)[3]);
    for (const TFPoint& p : mPoints)
        if (p.value >= lo && p.value <= hi) m = std::max(m, p.a);
    return m;
}

TransferFunction TransferFunction::rescaled(double lo, double hi) const
{
    if (!mNormalized) return *this;
    if (!(hi > lo)) hi = lo + 1.0;
    std::vector<TFPoint> pts = mPoints;
    for (TFPoint& p : pts) p.value = float(lo + (hi - lo) * double(p.value));
    return TransferFunction(std::move(pts), false, mName);
}

} // namespace splinevdb
