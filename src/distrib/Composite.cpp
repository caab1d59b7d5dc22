#include <splinevdb/distrib/Composite.h>
#include <splinevdb/util/Error.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace splinevdb {

bool rayInterval(const openvdb::math::Transform& xform, const openvdb::Vec3d& origin,
                 const openvdb::Vec3d& dir, const openvdb::Vec3d& min, const openvdb::Vec3d& max,
                 double& t0, double& t1)
{
    const openvdb::Vec3d oi = xform.worldToIndex(origin);
    openvdb::Vec3d di = xform.baseMap()->applyInverseJacobian(dir);
    for (int a = 0; a < 3; ++a)
        if (std::abs(di[a]) < 1e-15) di[a] = std::signbit(di[a]) ? -1e-15 : 1e-15;
    t0 = 0.0;
    t1 = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
        if (!(min[a] < max[a])) return false;
        double ta = (min[a] - oi[a]) / di[a], tb = (max[a] - oi[a]) / di[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
    }
    return t0 <= t1;
}

std::vector<std::pair<float, float>>
rayOrderKeys(const Camera& camera, const openvdb::math::Transform& xform, const OwnedRegion& owned)
{
    const int w = camera.width(), h = camera.height();
    const float inf = std::numeric_limits<float>::infinity();
    std::vector<std::pair<float, float>> keys(std::size_t(w) * std::size_t(h),
                                              std::make_pair(inf, inf));
    if (owned.voxels.empty()) return keys;
    tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& r) {
        for (int y = r.begin(); y != r.end(); ++y)
            for (int x = 0; x < w; ++x) {
                openvdb::Vec3d o, d;
                camera.pixelRay(x, y, o, d);
                double t0, t1;
                if (!rayInterval(xform, o, d, owned.min, owned.max, t0, t1)) continue;
                keys[std::size_t(y) * std::size_t(w) + std::size_t(x)] =
                    std::make_pair(float(t0), float(t1));
            }
    });
    return keys;
}

RenderImage composite(RenderMode mode, const std::vector<PartialImage>& parts, int width,
                      int height, bool withNormal, bool withDepth)
{
    RenderImage img;
    img.resize(width, height, withNormal, withDepth);
    const std::size_t n = std::size_t(width) * std::size_t(height);
    const std::size_t P = parts.size();
    for (const PartialImage& p : parts) {
        if (!p.rgba) throw Error("composite: a partial image has no colour");
        if (mode == RenderMode::Iso && !p.depth)
            throw Error("composite: iso needs every part's depth");
        if (mode == RenderMode::Dvr && p.order.size() != n)
            throw Error("composite: dvr needs every part's order keys");
    }
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
            std::vector<std::size_t> idx(P);
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                float* out = &img.rgba[4 * i];
                switch (mode) {
                case RenderMode::Iso: {
                    std::size_t best = P;
                    float bd = std::numeric_limits<float>::infinity();
                    for (std::size_t p = 0; p < P; ++p) {
                        const float d = parts[p].depth[i];
                        if (d < bd) {
                            bd = d;
                            best = p;
                        }
                    }
                    if (best == P) break;
                    for (int c = 0; c < 4; ++c) out[c] = parts[best].rgba[4 * i + c];
                    if (withDepth) img.depth[i] = bd;
                    if (withNormal && parts[best].normal)
                        for (int c = 0; c < 3; ++c)
                            img.normal[3 * i + c] = parts[best].normal[3 * i + c];
                    break;
                }
                case RenderMode::Mip:
                    for (std::size_t p = 0; p < P; ++p)
                        for (int c = 0; c < 4; ++c)
                            out[c] = std::max(out[c], parts[p].rgba[4 * i + c]);
                    break;
                case RenderMode::Dvr: {
                    std::iota(idx.begin(), idx.end(), std::size_t(0));
                    std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) {
                        return parts[a].order[i] < parts[b].order[i];
                    });
                    float T = 1.0f;
                    for (std::size_t p : idx) {
                        const float* src = &parts[p].rgba[4 * i];
                        for (int c = 0; c < 3; ++c) out[c] += T * src[c];
                        T *= 1.0f - src[3];
                    }
                    out[3] = 1.0f - T;
                    break;
                }
                }
            }
        });
    return img;
}

void combineParts(RenderMode mode, PartialBuffers& into, const PartialBuffers& other)
{
    const std::size_t n = into.rgba.size() / 4;
    if (other.rgba.size() != into.rgba.size())
        throw Error("combineParts: the partial images differ in size");
    if (mode == RenderMode::Iso && (into.depth.size() != n || other.depth.size() != n))
        throw Error("combineParts: iso needs both parts' depth");
    if (mode == RenderMode::Dvr && (into.order.size() != n || other.order.size() != n))
        throw Error("combineParts: dvr needs both parts' order keys");
    const bool normals = into.normal.size() == 3 * n && other.normal.size() == 3 * n;
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                float* a = &into.rgba[4 * i];
                const float* b = &other.rgba[4 * i];
                switch (mode) {
                case RenderMode::Iso:
                    if (other.depth[i] < into.depth[i]) {
                        for (int c = 0; c < 4; ++c) a[c] = b[c];
                        into.depth[i] = other.depth[i];
                        if (normals)
                            for (int c = 0; c < 3; ++c)
                                into.normal[3 * i + c] = other.normal[3 * i + c];
                    }
                    break;
                case RenderMode::Mip:
                    for (int c = 0; c < 4; ++c) a[c] = std::max(a[c], b[c]);
                    break;
                case RenderMode::Dvr: {
                    const bool otherFirst = other.order[i] < into.order[i];
                    const float* f = otherFirst ? b : a;
                    const float* k = otherFirst ? a : b;
                    const float t = 1.0f - f[3];
                    float o[4];
                    for (int c = 0; c < 3; ++c) o[c] = f[c] + t * k[c];
                    o[3] = 1.0f - t * (1.0f - k[3]);
                    for (int c = 0; c < 4; ++c) a[c] = o[c];
                    // the union's interval (the parts are adjacent along the ray); a miss is (+inf,
                    // +inf)
                    const std::pair<float, float> ia = into.order[i], ib = other.order[i];
                    if (std::isinf(ia.first))
                        into.order[i] = ib;
                    else if (!std::isinf(ib.first))
                        into.order[i] = std::make_pair(std::min(ia.first, ib.first),
                                                       std::max(ia.second, ib.second));
                    break;
                }
                }
            }
        });
}

} // namespace splinevdb
