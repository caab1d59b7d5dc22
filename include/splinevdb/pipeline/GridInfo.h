/// @file GridInfo.h
/// @brief The report behind `splinevdb info`: what a .vdb file holds, grid by grid.
/// @details
/// @code
/// #include <splinevdb/pipeline/GridInfo.h>
///
/// std::cout << splinevdb::formatSummary(splinevdb::summarizeFile("ct.vdb"));
/// @endcode
#pragma once

#include <splinevdb/coeff/SparseCoefficients.h>

#include <openvdb/openvdb.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace splinevdb {

/// @brief Name/value pairs of metadata, values as text.
using MetadataList = std::vector<std::pair<std::string, std::string>>;

/// @brief Summary of one grid.
struct GridSummary {
    std::string name;                  ///< grid name
    std::string gridClass;             ///< "fog volume", "level set", ...
    std::string valueType;             ///< "float", "vec3s", ...
    openvdb::Index64 activeVoxels = 0; ///< active voxel count (tiles included)
    openvdb::CoordBBox bbox; ///< bounding box of the active voxels, index space (empty when none)
    openvdb::Vec3d voxelSize{1.0, 1.0, 1.0}; ///< world size of a voxel along i, j, k
    std::string mapType;                     ///< OpenVDB map type, e.g. "ScaleTranslateMap"
    bool linear = true;                      ///< true when index-to-world is affine
    openvdb::Mat3d matrix = openvdb::Mat3d::identity(); ///< column form: world = matrix * ijk +
                                                        ///< translation (linear maps)
    openvdb::Vec3d translation{0.0, 0.0, 0.0}; ///< world position of index (0,0,0) (linear maps)
    openvdb::Index64 memoryBytes = 0;          ///< in-memory size of the grid
    std::string background;                    ///< background value as text
    bool isCoefficients = false;               ///< true for a splinevdb coefficient grid
    CoefficientInfo coefficients;              ///< its metadata, when isCoefficients
    MetadataList metadata;  ///< other grid metadata (name, class and file_* statistics excluded)
    bool treeLoaded = true; ///< false when the tree was not read (kMetaTreeNotLoaded); counts then
                            ///< come from the file's statistics
};

/// @brief Summary of a .vdb file.
struct FileSummary {
    std::string path;               ///< file path
    std::uint64_t fileBytes = 0;    ///< size on disk
    MetadataList metadata;          ///< file-level metadata
    std::vector<GridSummary> grids; ///< one per grid, in file order
};

/// @brief Text of a metadata value (numbers with full precision).
std::string metadataText(const openvdb::Metadata& m);
/// @brief Summarises one grid.
GridSummary summarizeGrid(const openvdb::GridBase& grid);
/// @brief Reads @a path and summarises it; throws splinevdb::Error naming the file when it cannot
/// be read.
FileSummary summarizeFile(const std::string& path);
/// @brief The human-readable report printed by `splinevdb info` (dims shown as x,y,z).
std::string formatSummary(const FileSummary& s);

} // namespace splinevdb
