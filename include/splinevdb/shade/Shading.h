/// @file Shading.h
/// @brief Surface normals from reconstructed gradients and Blinn-Phong lighting.
///
/// Normal conventions: for a level set (signed distance, negative inside) the
/// outward normal is the gradient direction. For density (fog, CT) the value
/// grows into the object, so the outward normal is the negative gradient.
/// Isosurfaces of scalar fields are shaded two-sided (the normal is flipped to
/// face the viewer); level sets are one-sided. A zero or non-finite gradient
/// gives the normal facing the viewer, so no NaN can reach a pixel.
/// @par Example
/// @code
/// splinevdb::ShadingOptions light;
/// const openvdb::Vec3d n = splinevdb::surfaceNormal(
///     gradientWorld, splinevdb::NormalConvention::Gradient, rayDir, /*twoSided=*/false);
/// const openvdb::Vec3f colour = splinevdb::blinnPhong(light.surfaceColor, n, rayDir, light);
/// @endcode
#pragma once

#include <openvdb/Types.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace splinevdb {

/// @brief How a gradient maps to an outward surface normal.
enum class NormalConvention {
    Gradient,        ///< normal = +gradient (level sets)
    NegativeGradient ///< normal = -gradient (fog, CT and other densities)
};

/// @brief Lighting parameters.
struct ShadingOptions {
    bool headlight = true; ///< light travels along the view ray (from the eye)
    /// direction from the surface toward the light, world space (when !headlight)
    openvdb::Vec3d lightDir{0.0, 0.0, 1.0};
    float ambient = 0.12f;                            ///< ambient term
    float diffuse = 0.78f;                            ///< Lambert weight
    float specular = 0.30f;                           ///< Blinn-Phong specular weight
    float shininess = 40.0f;                          ///< Blinn-Phong exponent
    openvdb::Vec3f surfaceColor{0.92f, 0.90f, 0.86f}; ///< base colour of isosurfaces
};

/// @brief Unit outward normal from a world-space gradient; @a rayDir is the unit view ray
/// direction.
/// @param twoSided flip the normal to face the viewer (isosurfaces of scalar fields).
/// @details Zero, tiny or non-finite gradients return -rayDir.
openvdb::Vec3d surfaceNormal(const openvdb::Vec3d& gradient, NormalConvention convention,
                             const openvdb::Vec3d& rayDir, bool twoSided);

/// @brief Blinn-Phong colour of @a base lit with unit normal @a n seen along unit ray direction @a
/// rayDir.
/// @details Back-facing light gives only the ambient term; the result is finite and in [0,
/// 1+specular].
openvdb::Vec3f blinnPhong(const openvdb::Vec3f& base, const openvdb::Vec3d& n,
                          const openvdb::Vec3d& rayDir, const ShadingOptions& opt);

/// @brief The unit light and half vectors of one view ray, for shading many samples along it.
struct LightFrame {
    openvdb::Vec3d light{0.0}; ///< unit direction toward the light
    openvdb::Vec3d half{
        0.0}; ///< unit half vector between light and eye (zero when they are opposite)
};

/// @brief The LightFrame of unit ray direction @a rayDir under @a opt.
LightFrame lightFrame(const openvdb::Vec3d& rayDir, const ShadingOptions& opt);

namespace detail {
/// @brief x^e for x in [0, 1]: by squaring for a whole exponent up to 1024 (a few products, within
/// a few ulps of std::pow, which is a library call per shaded sample), else std::pow.
template <typename T> inline T powShininess(T x, float e)
{
    const T ed = T(e);
    if (ed >= T(0) && ed <= T(1024) && ed == std::floor(ed)) {
        unsigned n = unsigned(ed);
        T r = T(1), b = x;
        while (n) {
            if (n & 1u) r *= b;
            b *= b;
            n >>= 1;
        }
        return r;
    }
    return std::pow(x, ed);
}
} // namespace detail

/// @brief blinnPhong() with the ray's light and half vectors computed once (the same result).
openvdb::Vec3f blinnPhong(const openvdb::Vec3f& base, const openvdb::Vec3d& n,
                          const LightFrame& frame, const ShadingOptions& opt);

/// @brief Two-sided Blinn-Phong of many gradient samples along one ray, in float (the DVR
/// shading): the model of surfaceNormal(M g, convention, rayDir, true) + blinnPhong(), with the
/// normal's dot products taken from the world gradient M g directly.
/// @details In the renderer it costs about half as much per sample as the double-precision pair,
/// and its colours are within 1e-5 of the pair's.
/// A gradient whose world length is below 1e-19 (its square underflows float's normal range)
/// or not finite counts as zero, which gives the normal facing the viewer as in surfaceNormal().
class GradientShader
{
public:
    /// @brief For unit ray direction @a rayDir, gradients of @a convention and the index-to-world
    /// gradient matrix @a m (world gradient = m * index gradient; Sampler::gradientMatrix()).
    GradientShader(const openvdb::Vec3d& rayDir, NormalConvention convention,
                   const openvdb::Mat3d& m, const ShadingOptions& opt)
        : GradientShader(rayDir, lightFrame(rayDir, opt), convention, m, opt)
    {}
    /// @brief The same, with the ray's LightFrame @a f already computed.
    GradientShader(const openvdb::Vec3d& rayDir, const LightFrame& f, NormalConvention convention,
                   const openvdb::Mat3d& m, const ShadingOptions& opt)
        : mOpt(opt), mSign(convention == NormalConvention::NegativeGradient ? -1.0f : 1.0f)
    {
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) mM[i][j] = float(m(i, j));
            mDir[i] = float(rayDir[i]);
            mLight[i] = float(f.light[i]);
            mHalf[i] = float(f.half[i]);
        }
        mHasHalf = f.half != openvdb::Vec3d(0.0);
        // The normal facing the viewer, -rayDir, of a zero gradient.
        mZeroNdl = float(-rayDir.dot(f.light));
        mZeroNdh = float(-rayDir.dot(f.half));
    }

    /// @brief The Blinn-Phong colour of @a base at index-space gradient @a g (finite, in [0,
    /// 1+specular] for base in [0, 1]).
    openvdb::Vec3f operator()(const openvdb::Vec3f& base, const openvdb::Vec3f& g) const
    {
        float w[3];
        for (int i = 0; i < 3; ++i) w[i] = mM[i][0] * g[0] + mM[i][1] * g[1] + mM[i][2] * g[2];
        const float l2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
        float ndl = mZeroNdl, ndh = mZeroNdh;
        if (l2 >= std::numeric_limits<float>::min() && l2 <= std::numeric_limits<float>::max()) {
            // n = s g_w / |g_w| with s the convention's sign, flipped to face the viewer (n . d <=
            // 0).
            const float q = mSign * (w[0] * mDir[0] + w[1] * mDir[1] + w[2] * mDir[2]);
            const float sigma = (q > 0.0f ? -mSign : mSign) / std::sqrt(l2);
            ndl = sigma * (w[0] * mLight[0] + w[1] * mLight[1] + w[2] * mLight[2]);
            ndh = sigma * (w[0] * mHalf[0] + w[1] * mHalf[1] + w[2] * mHalf[2]);
        }
        float diff = 0.0f, spec = 0.0f;
        if (ndl > 0.0f) {
            diff = ndl;
            if (mHasHalf) spec = detail::powShininess<float>(std::max(0.0f, ndh), mOpt.shininess);
        }
        const float d = mOpt.ambient + mOpt.diffuse * diff;
        const float s = mOpt.specular * spec;
        openvdb::Vec3f c(base[0] * d + s, base[1] * d + s, base[2] * d + s);
        for (int i = 0; i < 3; ++i)
            if (!std::isfinite(c[i])) c[i] = 0.0f;
        return c;
    }

private:
    ShadingOptions mOpt;
    float mSign;
    float mM[3][3], mDir[3], mLight[3], mHalf[3];
    bool mHasHalf = false;
    float mZeroNdl = 0.0f, mZeroNdh = 0.0f;
};

} // namespace splinevdb
