/// @file Parse.h
/// @brief Strict parsing of numbers and comma-separated triples given as text (command-line
/// values).
/// @par Example
/// @code
/// const double iso = splinevdb::parseDouble("500", "isovalue");           // 500.0
/// const auto dims = splinevdb::parseUnsignedTriple("256,256,128", "dims"); // {256, 256, 128}
/// splinevdb::parseDouble("5O0", "isovalue"); // throws splinevdb::Error naming "isovalue"
/// @endcode
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace splinevdb {

/// @brief Parses a finite floating-point number; throws splinevdb::Error naming @a what when @a
/// text is not one.
double parseDouble(const std::string& text, const std::string& what);
/// @brief Parses a non-negative integer that fits 64 bits; throws splinevdb::Error naming @a what
/// otherwise.
std::uint64_t parseUnsigned(const std::string& text, const std::string& what);
/// @brief Parses "a,b,c" of three finite numbers; throws splinevdb::Error naming @a what otherwise.
std::array<double, 3> parseDoubleTriple(const std::string& text, const std::string& what);
/// @brief Parses "X,Y,Z" of three non-negative 64-bit integers; throws splinevdb::Error naming @a
/// what otherwise.
std::array<std::uint64_t, 3> parseUnsignedTriple(const std::string& text, const std::string& what);

} // namespace splinevdb
