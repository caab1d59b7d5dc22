// Strict number parsing for command-line values.
#include <splinevdb/util/Parse.h>
#include <splinevdb/util/Error.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <vector>

namespace splinevdb {

namespace {

std::string trim(const std::string& s)
{
    std::size_t b = 0, e = s.size();
    while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
    while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
    return s.substr(b, e - b);
}

std::vector<std::string> splitCommas(const std::string& text)
{
    std::vector<std::string> parts;
    std::size_t start = 0;
    for (;;) {
        const std::size_t c = text.find(',', start);
        parts.push_back(text.substr(start, c == std::string::npos ? std::string::npos : c - start));
        if (c == std::string::npos) break;
        start = c + 1;
    }
    return parts;
}

} // namespace

double parseDouble(const std::string& text, const std::string& what)
{
    const std::string t = trim(text);
    char* end = nullptr;
    errno = 0;
    const double v = t.empty() ? 0.0 : std::strtod(t.c_str(), &end);
    if (t.empty() || end != t.c_str() + t.size() || errno == ERANGE || !std::isfinite(v))
        throw Error(what + ": '" + text + "' is not a finite number");
    return v;
}

std::uint64_t parseUnsigned(const std::string& text, const std::string& what)
{
    const std::string t = trim(text);
    if (t.empty() || !std::isdigit(static_cast<unsigned char>(t[0])))
        throw Error(what + ": '" + text + "' is not a non-negative integer");
    char* end = nullptr;
    errno = 0;
    const unsigned long long v = std::strtoull(t.c_str(), &end, 10);
    if (end != t.c_str() + t.size())
        throw Error(what + ": '" + text + "' is not a non-negative integer");
    if (errno == ERANGE) throw Error(what + ": '" + text + "' does not fit 64 bits");
    return std::uint64_t(v);
}

std::array<double, 3> parseDoubleTriple(const std::string& text, const std::string& what)
{
    const auto parts = splitCommas(text);
    if (parts.size() != 3)
        throw Error(what + ": '" + text + "': expected three comma-separated numbers a,b,c");
    return {
        {parseDouble(parts[0], what), parseDouble(parts[1], what), parseDouble(parts[2], what)}};
}

std::array<std::uint64_t, 3> parseUnsignedTriple(const std::string& text, const std::string& what)
{
    const auto parts = splitCommas(text);
    if (parts.size() != 3)
        throw Error(what + ": '" + text + "': expected three comma-separated integers X,Y,Z");
    return {{parseUnsigned(parts[0], what), parseUnsigned(parts[1], what),
             parseUnsigned(parts[2], what)}};
}

} // namespace splinevdb
