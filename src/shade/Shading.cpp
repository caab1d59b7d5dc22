#include <splinevdb/shade/Shading.h>

#include <algorithm>
#include <cmath>

namespace splinevdb {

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

openvdb::Vec3f blinnPhong(const openvdb::Vec3f& base, const openvdb::Vec3d& n, const openvdb::Vec3d& rayDir,
                          const ShadingOptions& opt)
{
    return blinnPhong(base, n, lightFrame(rayDir, opt), opt);
}

} // namespace splinevdb
