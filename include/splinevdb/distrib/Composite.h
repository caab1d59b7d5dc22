/// @file Composite.h
/// @brief Sort-last compositing of the partial images of bricks (no MPI here): iso by the nearest
/// hit, MIP by the maximum, DVR by premultiplied "over" front to back in the order each pixel's ray
/// meets the bricks.
/// @details A brick's part of a ray is its owned region (Bricks.h); the regions are disjoint convex
/// boxes, so along one ray their parameter intervals do not overlap and sorting them by the
/// interval's entry (then exit, for an empty interval on a shared face) is the front-to-back order
/// (docs/distributed.md).
/// @code
/// #include <splinevdb/distrib/Composite.h>
///
/// std::vector<splinevdb::PartialImage> parts = ...; // one per brick, same size
/// for (std::size_t b = 0; b < parts.size(); ++b)
///     parts[b].order = splinevdb::rayOrderKeys(camera, grid.transform(), owned[b]);
/// splinevdb::RenderImage img =
///     splinevdb::composite(splinevdb::RenderMode::Dvr, parts, w, h, false, false);
/// @endcode
#pragma once

#include <splinevdb/distrib/Bricks.h>
#include <splinevdb/march/Camera.h>
#include <splinevdb/march/RayMarcher.h>
#include <splinevdb/march/RenderImage.h>

#include <openvdb/openvdb.h>

#include <utility>
#include <vector>

namespace splinevdb {

/// @brief The world distance interval [t0, t1] (t >= 0) of the ray @a origin + t @a dir (unit)
/// inside the continuous index box [@a min, @a max] of @a xform, parameterised as the marcher does;
/// false if it misses.
bool rayInterval(const openvdb::math::Transform& xform, const openvdb::Vec3d& origin,
                 const openvdb::Vec3d& dir, const openvdb::Vec3d& min, const openvdb::Vec3d& max,
                 double& t0, double& t1);

/// @brief Per pixel of @a camera, its ray's interval [entry, exit] in @a owned (+inf where it
/// misses or the region is empty).
std::vector<std::pair<float, float>>
rayOrderKeys(const Camera& camera, const openvdb::math::Transform& xform, const OwnedRegion& owned);

/// @brief One brick's partial image (views into its buffers, width * height pixels).
struct PartialImage {
    const float* rgba = nullptr;   ///< 4 per pixel, premultiplied
    const float* depth = nullptr;  ///< 1 per pixel, world distance of the hit (+inf none); Iso
    const float* normal = nullptr; ///< 3 per pixel or null; Iso
    std::vector<std::pair<float, float>>
        order; ///< 1 per pixel: front-to-back key (rayOrderKeys); Dvr
};

/// @brief Composites @a parts into one image: Iso takes the part with the nearest finite depth
/// (rgba, depth, normal), MIP the per-channel maximum (the MIP mapping is monotone, so this is the
/// mapping of the maximum), DVR C = sum_i (prod_{j<i} (1 - a_j)) C_i in increasing order. @a
/// withNormal and
/// @a withDepth size the output's AOVs (Iso only fills them from the parts).
RenderImage composite(RenderMode mode, const std::vector<PartialImage>& parts, int width,
                      int height, bool withNormal, bool withDepth);

/// @brief A partial image owned by its holder, as the tree reduction passes it on.
struct PartialBuffers {
    std::vector<float> rgba;   ///< 4 per pixel, premultiplied
    std::vector<float> depth;  ///< Iso: 1 per pixel
    std::vector<float> normal; ///< Iso with normals: 3 per pixel
    std::vector<std::pair<float, float>>
        order; ///< Dvr: the ray's interval in the part's region (rayOrderKeys)
};

/// @brief Combines @a other into @a into: Iso keeps the nearer hit, MIP the maximum, DVR puts the
/// part the ray meets first in front ("over") and keeps the interval of the union.
/// @details Exact for DVR only when the two parts' regions are adjacent along every ray, as two
/// sibling nodes of the k-d tree are (their union is convex): a reduction along the tree is then
/// the front-to-back composite of all bricks.
void combineParts(RenderMode mode, PartialBuffers& into, const PartialBuffers& other);

} // namespace splinevdb
