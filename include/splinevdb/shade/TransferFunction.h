/// @file TransferFunction.h
/// @brief Piecewise-linear transfer functions (value -> colour, opacity): presets, CSV and ParaView
/// JSON files.
///
/// Opacity convention: the alpha of a point is the opacity of a slab one voxel
/// thick; the ray marcher corrects it for its step s (in voxels) with
/// 1 - (1 - a)^s. Presets are defined on the normalised range [0,1] and are
/// rescaled to the data's value range before rendering; points read from files
/// are absolute data values.
/// @par Example
/// @code
/// // a preset, or a file such as "map.json"
/// splinevdb::TransferFunction tf = splinevdb::TransferFunction::load("ct-skin-bone");
/// if (tf.normalized()) tf = tf.rescaled(-1024.0, 3071.0); // a preset onto the data's range
/// const openvdb::Vec4f rgba = tf(500.0f); // colour and one-voxel opacity at a value
/// @endcode
#pragma once

#include <openvdb/Types.h>

#include <string>
#include <utility>
#include <vector>

namespace splinevdb {

/// @brief One control point of a transfer function.
struct TFPoint {
    float value = 0.0f; ///< data value (or normalised value for presets)
    float r = 0.0f;     ///< red in [0,1]
    float g = 0.0f;     ///< green in [0,1]
    float b = 0.0f;     ///< blue in [0,1]
    float a = 0.0f;     ///< opacity per voxel of path length, in [0,1]
};

/// @brief A piecewise-linear transfer function, constant beyond its first and last points.
class TransferFunction
{
public:
    /// @brief An empty (fully transparent) transfer function.
    TransferFunction() = default;
    /// @brief From control points (sorted by value here); @a normalized marks points on [0,1] of
    /// the data range.
    /// @throws splinevdb::Error for non-finite values or components outside [0,1].
    explicit TransferFunction(std::vector<TFPoint> points, bool normalized = false,
                              std::string name = "");

    /// @brief A built-in preset: "fog", "grey", "ct-soft", "ct-bone", "ct-skin-bone", "fire".
    /// @throws splinevdb::Error listing the presets for an unknown name.
    static TransferFunction preset(const std::string& name);
    /// @brief Names of the built-in presets.
    static std::vector<std::string> presetNames();
    /// @brief A preset name, or else a file (.csv or .json) read with fromFile().
    static TransferFunction load(const std::string& presetOrFile);
    /// @brief Reads a CSV (value,r,g,b,a lines) or ParaView JSON colour map, chosen by the file's
    /// extension and content.
    /// @throws splinevdb::Error naming the file (and line) on any problem.
    static TransferFunction fromFile(const std::string& path);
    /// @brief Parses CSV text: lines "value,r,g,b,a"; '#' comments, blank lines and one header line
    /// allowed.
    static TransferFunction parseCsv(const std::string& text,
                                     const std::string& fileName = "<csv>");
    /// @brief Parses a ParaView colour map JSON (object or array of objects; "RGBPoints", optional
    /// "Points" opacity).
    /// @details Without "Points" the opacity ramps linearly from 0 at the first to 1 at the last
    /// RGB point.
    static TransferFunction parseParaViewJson(const std::string& text,
                                              const std::string& fileName = "<json>");

    /// @brief Colour (rgb) and opacity (a) at value @a v.
    openvdb::Vec4f operator()(float v) const;
    /// @brief Largest opacity over the closed value interval [@a lo, @a hi] (exact for the
    /// piecewise-linear function).
    float maxOpacity(float lo, float hi) const;
    /// @brief False only when the opacity is zero on all of [@a lo, @a hi]: a test against closed
    /// intervals holding every value of non-zero opacity (a superset of maxOpacity(lo, hi) > 0, in
    /// a comparison or two; for skipping empty space).
    bool mayBeVisible(float lo, float hi) const;
    /// @brief True when the points are on the normalised range [0,1].
    bool normalized() const { return mNormalized; }
    /// @brief A copy whose normalised points are mapped to [@a lo, @a hi] (no-op for absolute
    /// points).
    TransferFunction rescaled(double lo, double hi) const;
    /// @brief The control points, sorted by value.
    const std::vector<TFPoint>& points() const { return mPoints; }
    /// @brief Preset or file name it came from.
    const std::string& name() const { return mName; }
    /// @brief True when it has no points.
    bool empty() const { return mPoints.empty(); }

private:
    std::vector<TFPoint> mPoints;
    std::vector<std::pair<float, float>>
        mVisible; // disjoint closed intervals, ascending, holding all values of non-zero opacity
    bool mNormalized = false;
    std::string mName;
};

} // namespace splinevdb
