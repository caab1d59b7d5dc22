/// @file PointText.h
/// @brief Text in and out of `splinevdb sample`: points parsed from a whole buffer in parallel
/// (std::from_chars), result lines formatted in parallel (std::to_chars) and written in order.
///
/// @code
/// const std::string text = pointtext::readAll(in, "pts.txt");
/// pointtext::ParsedPoints p = pointtext::parsePoints(text, "pts.txt");
/// pointtext::writeLines(std::cout, p.points.data(), values, gradients, p.points.size());
/// @endcode
#pragma once

#include <openvdb/openvdb.h>

#include <cstddef>
#include <iosfwd>
#include <string>
#include <vector>

namespace splinevdb {
namespace pointtext {

/// @brief Points read from text.
struct ParsedPoints {
    std::vector<openvdb::Vec3d> points;
};

/// @brief All of @a in; throws splinevdb::Error naming @a sourceName on a read error.
std::string readAll(std::istream& in, const std::string& sourceName);

/// @brief The points of @a text: three numbers per line (spaces, tabs or commas between them);
/// blank lines and text from '#' (or a NUL) to the end of a line are skipped. Every number
/// reads as std::strtod reads it (from_chars, with strtod itself for the forms from_chars
/// does not take: a leading '+', hexadecimal, zeros and subnormals).
/// @throws splinevdb::Error naming @a sourceName and the first malformed line.
ParsedPoints parsePoints(const std::string& text, const std::string& sourceName);

/// @brief The (1-based) line of point @a n of the text parsePoints() read without error; 0 if none.
std::size_t lineOfPoint(const std::string& text, std::size_t n);

/// @brief Writes @a x as printf's "%.9g" does, at @a p; returns the end.
char* formatG9(char* p, double x);

/// @brief Writes "x y z value gx gy gz\n" per point (every number "%.9g"), formatted in parallel.
void writeLines(std::ostream& out, const openvdb::Vec3d* points, const float* values,
                const float* gradients, std::size_t n);

} // namespace pointtext
} // namespace splinevdb
