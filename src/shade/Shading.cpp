#include <splinevdb/shade/Shading.h>

#include <algorithm>
#include <cmath>

namespace splinevdb {

openvdb::Vec3d surfaceNormal(const openvdb::Vec3d& gradient, NormalConvention convention,
                             const openvdb::Vec3d& rayDir, bool twoSided)
{
    const double len = gradient.length();
    if (!(len > 1e-30) || !std::isfinite(len)) return -rayDir;
    openvdb::Vec3d n = gradient / len;
    if (convention == NormalConvention::NegativeGradient) n = -n;
    if (twoSided && n.dot(rayDir) > 0.0) n = -n;
    return n;
}

LightFrame lightFrame(const openvdb::Vec3d& rayDir, const ShadingOptions& opt)
{
    LightFrame f;
    const openvdb::Vec3d v = -rayDir; // toward the eye
    openvdb::Vec3d l = opt.headlight ? v : opt.lightDir;
    const double ll = l.length();
    f.light = ll > 0.0 && std::isfinite(ll) ? l / ll : v;
    const openvdb::Vec3d h = f.light + v;
    const double hl = h.length();
    if (hl > 1e-12) f.half = h / hl;
    return f;
}

openvdb::Vec3f blinnPhong(const openvdb::Vec3f& base, const openvdb::Vec3d& n,
                          const LightFrame& frame, const ShadingOptions& opt)
{
    const double ndl = n.dot(frame.light);
    double diff = 0.0, spec = 0.0;
    if (ndl > 0.0) {
        diff = ndl;
        if (frame.half != openvdb::Vec3d(0.0))
            spec = detail::powShininess<double>(std::max(0.0, n.dot(frame.half)), opt.shininess);
    }
    const float d = float(opt.ambient + opt.diffuse * diff);
    const float s = float(opt.specular * spec);
    openvdb::Vec3f c(base[0] * d + s, base[1] * d + s, base[2] * d + s);
    for (int i = 0; i < 3; ++i)
        if (!std::isfinite(c[i])) c[i] = 0.0f;
    return c;
}

openvdb::Vec3f blinnPhong(const openvdb::Vec3f& base, const openvdb::Vec3d& n,
                          const openvdb::Vec3d& rayDir, const ShadingOptions& opt)
{
    return blinnPhong(base, n, lightFrame(rayDir, opt), opt);
}

} // namespace splinevdb
