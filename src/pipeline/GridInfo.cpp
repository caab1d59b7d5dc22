// Summaries of .vdb files for `splinevdb info`.
#include <splinevdb/pipeline/GridInfo.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/util/Error.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <type_traits>

namespace splinevdb {

namespace {

std::string num(double v)
{
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    return buf;
}

std::string vec3(const openvdb::Vec3d& v)
{
    return num(v[0]) + ", " + num(v[1]) + ", " + num(v[2]);
}

std::string bytesText(openvdb::Index64 b)
{
    const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
    double v = double(b);
    int u = 0;
    while (v >= 1024.0 && u < 4) {
        v /= 1024.0;
        ++u;
    }
    char buf[64];
    if (u == 0)
        std::snprintf(buf, sizeof buf, "%llu B", static_cast<unsigned long long>(b));
    else
        std::snprintf(buf, sizeof buf, "%.1f %s (%llu bytes)", v, units[u],
                      static_cast<unsigned long long>(b));
    return buf;
}

template <typename T> std::string valueText(const T& v)
{
    if constexpr (std::is_floating_point<T>::value) {
        return num(double(v));
    } else if constexpr (std::is_same<T, bool>::value) {
        return v ? "true" : "false";
    } else if constexpr (std::is_arithmetic<T>::value) {
        return std::to_string(v);
    } else if constexpr (std::is_same<T, openvdb::ValueMask>::value) {
        return "(mask)";
    } else {
        std::ostringstream s;
        s.precision(9);
        s << v;
        return s.str();
    }
}

} // namespace

std::string metadataText(const openvdb::Metadata& m)
{
    if (auto d = dynamic_cast<const openvdb::DoubleMetadata*>(&m)) return num(d->value());
    if (auto f = dynamic_cast<const openvdb::FloatMetadata*>(&m)) return num(f->value());
    if (auto s = dynamic_cast<const openvdb::StringMetadata*>(&m)) return s->value();
    return m.str();
}

GridSummary summarizeGrid(const openvdb::GridBase& grid)
{
    GridSummary g;
    g.name = grid.getName();
    g.gridClass = openvdb::GridBase::gridClassToString(grid.getGridClass());
    g.valueType = grid.valueType();
    g.treeLoaded = !grid[kMetaTreeNotLoaded];
    if (g.treeLoaded) {
        g.activeVoxels = grid.activeVoxelCount();
        g.bbox = grid.evalActiveVoxelBoundingBox();
    } else {
        // The statistics io::File writes with every grid.
        if (auto n =
                grid.getMetadata<openvdb::Int64Metadata>(openvdb::GridBase::META_FILE_VOXEL_COUNT))
            g.activeVoxels = openvdb::Index64(std::max<openvdb::Int64>(0, n->value()));
        auto lo = grid.getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MIN);
        auto hi = grid.getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MAX);
        if (lo && hi)
            g.bbox = openvdb::CoordBBox(openvdb::Coord(lo->value()), openvdb::Coord(hi->value()));
    }
    if (g.activeVoxels == 0) g.bbox = openvdb::CoordBBox();
    const openvdb::math::Transform& xf = grid.transform();
    g.voxelSize = xf.voxelSize();
    g.mapType = xf.mapType();
    g.linear = xf.isLinear();
    if (g.linear) {
        const openvdb::Mat4d m = xf.baseMap()->getAffineMap()->getMat4();
        g.matrix = m.getMat3().transpose(); // OpenVDB stores the row-vector form
        g.translation = m.getTranslation();
    }
    g.memoryBytes = grid.memUsage();
    grid.apply<openvdb::GridTypes>(
        [&g](const auto& typed) { g.background = valueText(typed.background()); });
    if (g.background.empty()) g.background = "(unknown value type)";
    g.isCoefficients = coefficientInfo(grid, g.coefficients);
    for (auto it = grid.beginMeta(); it != grid.endMeta(); ++it) {
        const std::string& key = it->first;
        if (key == openvdb::GridBase::META_GRID_NAME || key == openvdb::GridBase::META_GRID_CLASS
            || key == openvdb::GridBase::META_FILE_BBOX_MIN
            || key == openvdb::GridBase::META_FILE_BBOX_MAX
            || key == openvdb::GridBase::META_FILE_MEM_BYTES
            || key == openvdb::GridBase::META_FILE_VOXEL_COUNT || key == kMetaTreeNotLoaded)
            continue;
        if (it->second) g.metadata.emplace_back(key, metadataText(*it->second));
    }
    return g;
}

FileSummary summarizeFile(const std::string& path)
{
    const VdbFileContents contents = readVdbFile(path);
    FileSummary s;
    s.path = path;
    std::error_code ec;
    s.fileBytes = std::uint64_t(std::filesystem::file_size(path, ec));
    for (auto it = contents.metadata->beginMeta(); it != contents.metadata->endMeta(); ++it)
        if (it->second) s.metadata.emplace_back(it->first, metadataText(*it->second));
    for (const auto& grid : contents.grids) s.grids.push_back(summarizeGrid(*grid));
    return s;
}

std::string formatSummary(const FileSummary& s)
{
    std::ostringstream o;
    o << "file: " << s.path << " (" << bytesText(s.fileBytes) << ", " << s.grids.size()
      << (s.grids.size() == 1 ? " grid" : " grids") << ")\n";
    if (!s.metadata.empty()) {
        o << "file metadata:\n";
        for (const auto& kv : s.metadata) o << "  " << kv.first << ": " << kv.second << "\n";
    }
    for (std::size_t n = 0; n < s.grids.size(); ++n) {
        const GridSummary& g = s.grids[n];
        o << "grid " << n << ": " << g.name << "\n";
        o << "  class:          " << g.gridClass << "\n";
        o << "  value type:     " << g.valueType << "\n";
        o << "  active voxels:  " << g.activeVoxels
          << (g.treeLoaded ? "" : " (from the file's statistics)") << "\n";
        if (!g.treeLoaded)
            o << "  tree:           not read (splinevdb checks and reads only the standard tree "
                 "types)\n";
        if (g.bbox.empty()) {
            o << "  active bbox:    empty\n";
            o << "  dims (x,y,z):   0 x 0 x 0\n";
        } else {
            const openvdb::Coord d = g.bbox.dim();
            o << "  active bbox:    [" << g.bbox.min().x() << ", " << g.bbox.min().y() << ", "
              << g.bbox.min().z() << "] .. [" << g.bbox.max().x() << ", " << g.bbox.max().y()
              << ", " << g.bbox.max().z() << "] (index, inclusive)\n";
            o << "  dims (x,y,z):   " << d.x() << " x " << d.y() << " x " << d.z() << "\n";
        }
        o << "  voxel size:     " << vec3(g.voxelSize) << "\n";
        o << "  transform:      " << g.mapType << (g.linear ? "" : " (not linear)") << "\n";
        if (g.linear) {
            o << "    world = M * (i, j, k) + t\n";
            for (int r = 0; r < 3; ++r)
                o << "    M row " << r << ":    " << num(g.matrix(r, 0)) << ", "
                  << num(g.matrix(r, 1)) << ", " << num(g.matrix(r, 2)) << "\n";
            o << "    t:          " << vec3(g.translation) << "\n";
        }
        o << "  memory:         " << bytesText(g.memoryBytes) << "\n";
        o << "  background:     " << g.background << "\n";
        if (g.isCoefficients) {
            const CoefficientInfo& c = g.coefficients;
            o << "  coefficients:   " << c.kind << " coefficients of grid '" << c.sourceGrid
              << "', relative tolerance " << num(c.relTolerance) << ", halo " << c.halo
              << " voxels, data range " << num(c.dataRange) << "\n";
        }
        if (!g.metadata.empty()) {
            o << "  metadata:\n";
            for (const auto& kv : g.metadata) o << "    " << kv.first << ": " << kv.second << "\n";
        }
    }
    return o.str();
}

} // namespace splinevdb
