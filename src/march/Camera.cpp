#include <splinevdb/march/Camera.h>
#include <splinevdb/util/Error.h>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include <cmath>

namespace splinevdb {

namespace {

glm::dvec3 toGlm(const openvdb::Vec3d& v) { return glm::dvec3(v[0], v[1], v[2]); }
openvdb::Vec3d fromGlm(const glm::dvec3& v) { return openvdb::Vec3d(v.x, v.y, v.z); }
bool finite(const openvdb::Vec3d& v)
{
    return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

} // namespace

Camera::Camera(const CameraOptions& opt, const openvdb::BBoxd& worldBox)
    : mProjection(opt.projection), mFovY(opt.fovY), mFrameWidth(opt.frameWidth), mWidth(opt.width),
      mHeight(opt.height)
{
    if (mWidth <= 0 || mHeight <= 0)
        throw Error("camera: the image size must be positive, got " + std::to_string(mWidth) + "x"
                    + std::to_string(mHeight));
    if (!(mFovY > 0.0 && mFovY < 180.0)) throw Error("camera: --fov must be in (0,180) degrees");
    if (mFrameWidth < 0.0 || !std::isfinite(mFrameWidth))
        throw Error("camera: --frame must be positive");
    const double aspect = double(mWidth) / double(mHeight);

    glm::dvec3 bmin(0.0), bmax(0.0);
    if (worldBox.isSorted() && finite(worldBox.min()) && finite(worldBox.max())) {
        bmin = toGlm(worldBox.min());
        bmax = toGlm(worldBox.max());
    }
    const glm::dvec3 centre = 0.5 * (bmin + bmax);
    const double radius = std::max(0.5 * glm::length(bmax - bmin), 1e-6);

    const double tanHalf = std::tan(glm::radians(mFovY) * 0.5);
    // Distance at which the bounding sphere fits both the vertical and the horizontal field of
    // view.
    const double fitTan = std::min(tanHalf, tanHalf * aspect);
    const double dist = radius / std::sin(std::atan(fitTan)) * 1.02;

    glm::dvec3 lookat = opt.lookat ? toGlm(*opt.lookat) : centre;
    glm::dvec3 eye;
    if (opt.eye) {
        eye = toGlm(*opt.eye);
    } else {
        eye = lookat
              + glm::dvec3(0.0, 0.0, 1.0)
                    * (mProjection == Projection::Orthographic ? dist + radius : dist);
    }
    if (!finite(fromGlm(eye)) || !finite(fromGlm(lookat)))
        throw Error("camera: non-finite eye or lookat");
    glm::dvec3 fwd = lookat - eye;
    const double fl = glm::length(fwd);
    if (!(fl > 0.0)) throw Error("camera: --eye and --lookat are the same point");
    fwd /= fl;
    glm::dvec3 upHint = toGlm(opt.up);
    if (!(glm::length(upHint) > 0.0) || !finite(opt.up)) upHint = glm::dvec3(0, 1, 0);
    upHint = glm::normalize(upHint);
    if (std::abs(glm::dot(upHint, fwd)) > 0.999) {
        upHint = std::abs(fwd.y) < 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(0, 0, 1);
    }
    // The camera basis from GLM's view matrix (rows are right, up, -forward).
    const glm::dmat4 view = glm::lookAt(eye, lookat, upHint);
    const glm::dvec3 right(view[0][0], view[1][0], view[2][0]);
    const glm::dvec3 up(view[0][1], view[1][1], view[2][1]);

    mEye = fromGlm(eye);
    mLookat = fromGlm(lookat);
    mForward = fromGlm(fwd);
    mRight = fromGlm(glm::normalize(right));
    mUp = fromGlm(glm::normalize(up));
    mTanHalf = tanHalf;
    if (mFrameWidth == 0.0) {
        mFrameWidth = mProjection == Projection::Orthographic
                          ? 2.0 * radius * std::max(aspect, 1.0) * 1.02
                          : 2.0 * fl * tanHalf * aspect;
    }
}

void Camera::ray(double px, double py, openvdb::Vec3d& origin, openvdb::Vec3d& dir) const
{
    // Normalised device coordinates: x in [-1,1] left to right, y in [-1,1] bottom to top.
    const double nx = 2.0 * px / mWidth - 1.0;
    const double ny = 1.0 - 2.0 * py / mHeight;
    const double aspect = double(mWidth) / double(mHeight);
    if (mProjection == Projection::Orthographic) {
        const double halfW = 0.5 * mFrameWidth, halfH = halfW / aspect;
        origin = mEye + mRight * (nx * halfW) + mUp * (ny * halfH);
        dir = mForward;
    } else {
        origin = mEye;
        openvdb::Vec3d d = mForward + mRight * (nx * mTanHalf * aspect) + mUp * (ny * mTanHalf);
        dir = d / d.length();
    }
}

} // namespace splinevdb
