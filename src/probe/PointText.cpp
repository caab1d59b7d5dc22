// Parallel parsing of point files and formatting of sample lines (PointText.h).
#include "PointText.h"

#include <splinevdb/util/Error.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <istream>
#include <limits>
#include <memory>
#include <optional>
#include <ostream>

namespace splinevdb {
namespace pointtext {

namespace {

constexpr std::size_t kParseChunk = std::size_t(1) << 20; // bytes of text per parallel task
constexpr std::size_t kPrintChunk = 4096;                 // lines per parallel task
// Tasks formatted before they are written.
constexpr std::size_t kPrintBatch = 16;
// The longest line: 7 numbers of at most 16 characters and 7 separators (32 each, with room).
constexpr std::size_t kMaxLine = 7 * 32;

inline bool isSeparator(char c) { return c == ' ' || c == ',' || c == '\t' || c == '\r'; }

/// A number as the reader takes it: from_chars where it reads what strtod reads, else strtod.
bool parseNumber(const char* b, const char* e, double& x)
{
    if (*b != '+') {
        const std::from_chars_result r = std::from_chars(b, e, x);
        if (r.ec == std::errc() && r.ptr == e && std::isfinite(x)
            && std::abs(x) >= std::numeric_limits<double>::min())
            return true;
    }
    // Zeros, subnormals, '+', hexadecimal and errors: strtod's own verdict.
    const std::string token(b, e);
    char* end = nullptr;
    errno = 0;
    x = std::strtod(token.c_str(), &end);
    return !(end == token.c_str() || *end || errno == ERANGE || !std::isfinite(x));
}

/// What one chunk of lines gave: its points, their lines within the chunk, its line count,
/// and its first error (the line within the chunk and the message after "line N: ").
struct Chunk {
    std::vector<openvdb::Vec3d> points;
    std::size_t lineCount = 0;
    std::optional<std::pair<std::size_t, std::string>> error;
};

/// Parses the line [b, e) (without its newline), numbered @a line; false (and c.error) when
/// malformed.
bool parseLine(const char* b, const char* e, std::size_t line, Chunk& c)
{
    double v[3];
    int n = 0;
    for (const char* p = b;;) {
        while (p != e && isSeparator(*p)) ++p;
        if (p == e || *p == '#' || *p == '\0') break;
        const char* tokEnd = p;
        while (tokEnd != e && !isSeparator(*tokEnd) && *tokEnd != '#' && *tokEnd != '\0') ++tokEnd;
        double x;
        if (!parseNumber(p, tokEnd, x)) {
            c.error.emplace(line, "'" + std::string(p, tokEnd)
                                      + "' is not a finite number: expected three numbers x y z");
            return false;
        }
        if (n == 3) {
            c.error.emplace(line, "more than three numbers: expected three numbers x y z");
            return false;
        }
        v[n++] = x;
        p = tokEnd;
    }
    if (n == 0) return true;
    if (n != 3) {
        c.error.emplace(line, "found " + std::to_string(n) + (n == 1 ? " number" : " numbers")
                                  + ": expected three numbers x y z");
        return false;
    }
    c.points.emplace_back(v[0], v[1], v[2]);
    return true;
}

void parseChunk(const char* b, const char* e, Chunk& c)
{
    c.points.reserve(std::size_t(e - b) / 16); // lines of three short numbers: rarely regrown
    while (b != e) {
        const char* nl = static_cast<const char*>(std::memchr(b, '\n', std::size_t(e - b)));
        const char* lineEnd = nl ? nl : e;
        if (!parseLine(b, lineEnd, c.lineCount, c)) return;
        ++c.lineCount;
        b = nl ? nl + 1 : e;
    }
}

} // namespace

std::string readAll(std::istream& in, const std::string& sourceName)
{
    std::string text;
    std::size_t size = 0;
    // A file: its size at once (one read, no regrowth); a pipe: blocks of doubling size.
    const std::istream::pos_type here = in.tellg();
    std::size_t block = std::size_t(1) << 20;
    if (here != std::istream::pos_type(-1) && in.seekg(0, std::ios::end)) {
        const std::istream::pos_type end = in.tellg();
        in.seekg(here);
        if (end != std::istream::pos_type(-1) && end >= here) block = std::size_t(end - here) + 1;
    }
    in.clear(in.rdstate() & ~std::ios::failbit);
    for (;; block = std::min<std::size_t>(block * 2, std::size_t(64) << 20)) {
        text.resize(size + block);
        in.read(&text[size], std::streamsize(block));
        size += std::size_t(in.gcount());
        if (!in) break;
    }
    text.resize(size);
    if (in.bad()) throw Error(sourceName, "read error after " + std::to_string(size) + " bytes");
    return text;
}

ParsedPoints parsePoints(const std::string& text, const std::string& sourceName)
{
    // Chunks of about kParseChunk bytes, each ending after a newline.
    std::vector<std::size_t> cut{0};
    while (cut.back() < text.size()) {
        std::size_t at = std::min(text.size(), cut.back() + kParseChunk);
        const std::size_t nl = at < text.size() ? text.find('\n', at) : std::string::npos;
        cut.push_back(nl == std::string::npos ? text.size() : nl + 1);
    }
    std::vector<Chunk> chunks(cut.size() - 1);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, chunks.size(), 1),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t c = r.begin(); c != r.end(); ++c)
                              parseChunk(text.data() + cut[c], text.data() + cut[c + 1], chunks[c]);
                      });
    ParsedPoints out;
    std::vector<std::size_t> firstLine(chunks.size() + 1, 1), firstPoint(chunks.size() + 1, 0);
    for (std::size_t c = 0; c < chunks.size(); ++c) {
        if (chunks[c].error)
            throw Error(sourceName, "line " + std::to_string(firstLine[c] + chunks[c].error->first)
                                        + ": " + chunks[c].error->second);
        firstLine[c + 1] = firstLine[c] + chunks[c].lineCount;
        firstPoint[c + 1] = firstPoint[c] + chunks[c].points.size();
    }
    if (chunks.size() == 1) {
        out.points = std::move(chunks[0].points);
        return out;
    }
    out.points.resize(firstPoint.back());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, chunks.size(), 1),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t c = r.begin(); c != r.end(); ++c)
                              std::copy(chunks[c].points.begin(), chunks[c].points.end(),
                                        out.points.begin() + std::ptrdiff_t(firstPoint[c]));
                      });
    return out;
}

std::size_t lineOfPoint(const std::string& text, std::size_t n)
{
    Chunk c;
    std::size_t line = 0;
    for (const char *b = text.data(), *e = b + text.size(); b != e;) {
        const char* nl = static_cast<const char*>(std::memchr(b, '\n', std::size_t(e - b)));
        const char* lineEnd = nl ? nl : e;
        ++line;
        if (!parseLine(b, lineEnd, line, c)) break;
        if (c.points.size() > n) return line;
        b = nl ? nl + 1 : e;
    }
    return 0;
}

char* formatG9(char* p, double x)
{
    // to_chars with a precision is printf's conversion ("%.9g" for chars_format::general).
    return std::to_chars(p, p + 32, x, std::chars_format::general, 9).ptr;
}

void writeLines(std::ostream& out, const openvdb::Vec3d* points, const float* values,
                const float* gradients, std::size_t n)
{
    // Buffers made once and reused batch after batch (fresh memory costs a page fault per page).
    const std::size_t tasksMax = std::min(kPrintBatch, (n + kPrintChunk - 1) / kPrintChunk);
    std::vector<std::unique_ptr<char[]>> text(tasksMax);
    std::vector<std::size_t> length(tasksMax);
    for (auto& t : text) t.reset(new char[kPrintChunk * kMaxLine]);
    for (std::size_t b0 = 0; b0 < n; b0 += kPrintBatch * kPrintChunk) {
        const std::size_t tasks = std::min(kPrintBatch, (n - b0 + kPrintChunk - 1) / kPrintChunk);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, tasks, 1),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                              for (std::size_t t = r.begin(); t != r.end(); ++t) {
                                  const std::size_t i0 = b0 + t * kPrintChunk,
                                                    i1 = std::min(n, i0 + kPrintChunk);
                                  char* p = text[t].get();
                                  for (std::size_t i = i0; i < i1; ++i) {
                                      const double num[7] = {points[i][0],
                                                             points[i][1],
                                                             points[i][2],
                                                             double(values[i]),
                                                             double(gradients[3 * i]),
                                                             double(gradients[3 * i + 1]),
                                                             double(gradients[3 * i + 2])};
                                      for (int k = 0; k < 7; ++k) {
                                          p = formatG9(p, num[k]);
                                          *p++ = k < 6 ? ' ' : '\n';
                                      }
                                  }
                                  length[t] = std::size_t(p - text[t].get());
                              }
                          });
        for (std::size_t t = 0; t < tasks; ++t)
            out.write(text[t].get(), std::streamsize(length[t]));
    }
}

} // namespace pointtext
} // namespace splinevdb
