/// @file Camera.h
/// @brief Perspective and orthographic pinhole cameras that generate world-space rays.
///
/// Pixel (0,0) is the top-left corner of the image; pixel centres are at
/// (px + 0.5, py + 0.5). Right-handed: the camera looks along forward(),
/// right() = forward x up, the image's vertical is up().
/// @par Example
/// @code
/// splinevdb::CameraOptions opt;
/// opt.eye = openvdb::Vec3d(0, -700, 0);
/// opt.up = openvdb::Vec3d(0, 0, 1);
/// opt.width = opt.height = 512;
/// splinevdb::Camera cam(opt, worldBox);        // unset fields frame worldBox
/// openvdb::Vec3d origin, dir;
/// cam.pixelRay(256, 256, origin, dir);        // the centre pixel's unit ray
/// @endcode
#pragma once

#include <openvdb/Types.h>

#include <optional>

namespace splinevdb {

/// @brief Camera projection.
enum class Projection {
    Perspective, ///< pinhole, vertical field of view fovY
    Orthographic ///< parallel rays, view width frameWidth
};

/// @brief What the user asked for; unset fields are derived by framing a bounding box.
struct CameraOptions {
    Projection projection = Projection::Perspective; ///< projection
    std::optional<openvdb::Vec3d> eye;    ///< eye position (default: in front of the box along +Z)
    std::optional<openvdb::Vec3d> lookat; ///< point looked at (default: the box centre)
    openvdb::Vec3d up{0.0, 1.0, 0.0};     ///< up hint (replaced when parallel to the view)
    double fovY = 40.0;                   ///< vertical field of view in degrees (perspective)
    double frameWidth = 0.0; ///< orthographic view width in world units; 0 frames the box
    int width = 1024;        ///< image width in pixels
    int height = 1024;       ///< image height in pixels
};

/// @brief A camera ready to generate rays.
class Camera
{
public:
    /// @brief Builds the camera, framing @a worldBox (its bounding sphere fills the view) for unset
    /// fields.
    /// @throws splinevdb::Error for a zero-size image, fov outside (0,180), eye == lookat or
    /// non-finite input.
    Camera(const CameraOptions& opt, const openvdb::BBoxd& worldBox);

    /// @brief World-space ray through image position (@a px, @a py) in pixels; @a dir is unit
    /// length.
    void ray(double px, double py, openvdb::Vec3d& origin, openvdb::Vec3d& dir) const;
    /// @brief Ray through the centre of pixel (@a ix, @a iy).
    void pixelRay(int ix, int iy, openvdb::Vec3d& origin, openvdb::Vec3d& dir) const
    {
        ray(ix + 0.5, iy + 0.5, origin, dir);
    }

    /// @brief Eye position.
    const openvdb::Vec3d& eye() const { return mEye; }
    /// @brief Point looked at.
    const openvdb::Vec3d& lookat() const { return mLookat; }
    /// @brief Unit view direction.
    const openvdb::Vec3d& forward() const { return mForward; }
    /// @brief Unit right vector of the image plane.
    const openvdb::Vec3d& right() const { return mRight; }
    /// @brief Unit up vector of the image plane (orthogonal to forward).
    const openvdb::Vec3d& up() const { return mUp; }
    /// @brief Vertical field of view in degrees.
    double fovY() const { return mFovY; }
    /// @brief Orthographic view width in world units (also set for perspective: width of the view
    /// at the lookat distance).
    double frameWidth() const { return mFrameWidth; }
    /// @brief Image width in pixels.
    int width() const { return mWidth; }
    /// @brief Image height in pixels.
    int height() const { return mHeight; }
    /// @brief Projection.
    Projection projection() const { return mProjection; }

private:
    Projection mProjection;
    openvdb::Vec3d mEye, mLookat, mForward, mRight, mUp;
    double mFovY, mFrameWidth, mTanHalf;
    int mWidth, mHeight;
};

} // namespace splinevdb
