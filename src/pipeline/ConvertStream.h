// Private to convert: the value transforms and the slab-streamed grid build that convertToVdb()
// (Convert.cpp) orchestrates; defined in ConvertStream.cpp.
#pragma once

#include <splinevdb/pipeline/Convert.h>

#include "../read/ArrayDecode.h"

#include <openvdb/openvdb.h>
#include <openvdb/util/NullInterrupter.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace splinevdb {
namespace detail {

/// @a x for messages: 10 significant digits, "inf"/"-inf" for infinities.
inline std::string num(double x)
{
    if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
    std::ostringstream s;
    s.precision(10);
    s << x;
    return s.str();
}

/// Gives @a g (built with background 0 over the index box [0, dims)) the background @a b, in place:
/// voxels within @a tol of @a b and those on in @a marks become inactive @a b, every other voxel of
/// the box (the stored zeros included) is active with its value; wholly inactive blocks are pruned.
void setBackground(openvdb::FloatGrid& g, const std::array<std::size_t, 3>& dims, float b,
                   float tol, const openvdb::MaskGrid* marks);

/// The range of the values @a g holds anywhere: its active values and its background (and, for a
/// level set, the negated background of its inside).
void gridValueRange(const openvdb::FloatGrid& g, double& lo, double& hi);

/// Value options that need no global pass over the samples, so each slab can be transformed alone.
bool valuesStreamable(const ValueOptions& v);

/// Reads the x-fastest block @a p in z slabs of a few MB into the grid. @a meta is the volume (no
/// values) readVolume would give; fills the range of @a res.
openvdb::FloatGrid::Ptr streamToGrid(const std::string& input, const RawPayload& p,
                                     const ConvertOptions& opt, const GridOptions& gopt,
                                     const DenseVolume& meta, ConvertResult& res, bool& hasRange,
                                     std::string& desc, bool autoBackground,
                                     openvdb::util::NullInterrupter* interrupter);

/// Builds the grid of @a meta (dims, geometry; no values) from z slabs that @a read fills in order:
/// read(k0, nk, dst) writes slices k0 .. k0+nk-1, nx*ny*nk floats x fastest, of about 16 MB.
openvdb::FloatGrid::Ptr
streamSlabsToGrid(const std::string& input, const DenseVolume& meta,
                  const std::function<void(std::size_t, std::size_t, float*)>& read,
                  const ConvertOptions& opt, const GridOptions& gopt, ConvertResult& res,
                  bool& hasRange, std::string& desc, bool autoBackground,
                  openvdb::util::NullInterrupter* interrupter);

/// Whether readVolume would read @a input as a TIFF stack without complaint about the options.
bool tiffStreamable(const std::string& input, const ReadOptions& r);

/// Reads a TIFF stack slice by slice, handing slabs of a few MB to the grid.
openvdb::FloatGrid::Ptr streamTiffToGrid(const std::string& input, const ConvertOptions& opt,
                                         const GridOptions& gopt, DenseVolume& meta,
                                         ConvertResult& res, bool& hasRange, std::string& desc,
                                         bool autoBackground,
                                         openvdb::util::NullInterrupter* interrupter);

} // namespace detail
} // namespace splinevdb
