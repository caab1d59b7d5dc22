/// @file Shading.h
/// @brief Surface normals from reconstructed gradients and Blinn-Phong lighting.
///
/// Normal conventions: for a level set (signed distance, negative inside) the
/// outward normal is the gradient direction. For density (fog, CT) the value
/// grows into the object, so the outward normal is the negative gradient.
/// Isosurfaces of scalar fields are shaded two-sided (the normal is flipped to
/// face the viewer); level sets are one-sided. A zero or non-finite gradient
/// gives the normal facing the viewer, so no NaN can reach a pixel.
#pragma once

#include <openvdb/Types.h>

namespace splinevdb {

/// @brief How a gradient maps to an outward surface normal.
enum class NormalConvention {
    Gradient,        ///< normal = +gradient (level sets)
    NegativeGradient ///< normal = -gradient (fog, CT and other densities)
};

/// @brief Lighting parameters.
struct ShadingOptions {
    bool headlight = true;                     ///< light travels along the view ray (from the eye)
    openvdb::Vec3d lightDir{0.0, 0.0, 1.0};    ///< direction from the surface toward the light, world space (when !headlight)
    float ambient = 0.12f;                     ///< ambient term
    float diffuse = 0.78f;                     ///< Lambert weight
    float specular = 0.30f;                    ///< Blinn-Phong specular weight
    float shininess = 40.0f;                   ///< Blinn-Phong exponent
    openvdb::Vec3f surfaceColor{0.92f, 0.90f, 0.86f}; ///< base colour of isosurfaces
};

/// @brief Unit outward normal from a world-space gradient; @a rayDir is the unit view ray direction.
/// @param twoSided flip the normal to face the viewer (isosurfaces of scalar fields).
/// @details Zero, tiny or non-finite gradients return -rayDir.
openvdb::Vec3d surfaceNormal(const openvdb::Vec3d& gradient, NormalConvention convention,
                             const openvdb::Vec3d& rayDir, bool twoSided);

/// @brief Blinn-Phong colour of @a base lit with unit normal @a n seen along unit ray direction @a rayDir.
/// @details Back-facing light gives only the ambient term; the result is finite and in [0, 1+specular].
openvdb::Vec3f blinnPhong(const openvdb::Vec3f& base, const openvdb::Vec3d& n, const openvdb::Vec3d& rayDir,
                          const ShadingOptions& opt);

/// @brief The unit light and half vectors of one view ray, for shading many samples along it.
struct LightFrame {
    openvdb::Vec3d light{0.0};   ///< unit direction toward the light
    openvdb::Vec3d half{0.0};    ///< unit half vector between light and eye (zero when they are opposite)
};

/// @brief The LightFrame of unit ray direction @a rayDir under @a opt.
LightFrame lightFrame(const openvdb::Vec3d& rayDir, const ShadingOptions& opt);

/// @brief blinnPhong() with the ray's light and half vectors computed once (the same result).
openvdb::Vec3f blinnPhong(const openvdb::Vec3f& base, const openvdb::Vec3d& n, const LightFrame& frame,
                          const ShadingOptions& opt);

} // namespace splinevdb
