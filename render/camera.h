#pragma once
// Pinhole camera model. Camera frame: x right, y down, z forward (along the optical axis);
// pixel (u, v) has its centre at integer coordinates, 0-based: u = fx x / z + cx, v = fy y / z +
// cy.
#include <string>

#include <Eigen/Core>

#include "common/handedness.h"

#include "render/depth_image.h"

namespace glove {

struct Intrinsics {
  int width = 0;              // pixels
  int height = 0;             // pixels
  double fx = 0, fy = 0;      // focal lengths, pixels
  double cx = 0, cy = 0;      // principal point, pixels, 0-based
  double depth_unit = 0.001;  // metres per stored depth unit (0.001: depth images in millimetres)
  Handedness handedness = Handedness::kRight;  // which hand the frames show

  Eigen::Vector2d project(const Eigen::Vector3d& p) const {
    return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy};
  }
  Eigen::Vector3d unproject(double u, double v, double z) const {
    return {(u - cx) / fx * z, (v - cy) / fy * z, z};
  }
};

// A window [u0, u0 + w) x [v0, v0 + h) of the full image, in pixels (may be fractional and may
// reach outside the image), that is resampled to a W x H tile.
struct CropWindow {
  double u0 = 0, v0 = 0, w = 0, h = 0;
};

// Throws glove::Error naming `what` unless K is a usable camera: a size of 1..kMaxImageSide
// (common/limits.h) pixels a side, finite positive focal lengths, a finite principal point and a
// finite positive depth unit.
void check_intrinsics(const Intrinsics& K, const std::string& what);

// Intrinsics of the tile that shows `window` of `full` at tile_w x tile_h pixels.
// Window coordinates are pixel-edge coordinates: pixel u covers [u, u + 1), so the window
// [0, width) x [0, height) is the whole image. With s = tile_w / w:
//   fx' = s fx,  cx' = (cx - u0 + 0.5) s - 0.5   (and the same for y with tile_h / h).
Intrinsics tile_intrinsics(const Intrinsics& full, const CropWindow& window, int tile_w,
                           int tile_h);

// The window of aspect w / h = `aspect` centred on, and just covering, the image of a sphere of
// `radius_m` around `centre_m` (camera coordinates, metres), e.g. 0.12 m around the hand centre.
// Throws glove::Error if the sphere reaches behind the camera.
CropWindow crop_window_around(const Intrinsics& full, const Eigen::Vector3d& centre_m,
                              double radius_m, double aspect = 1.0);

// The window around the non-zero pixels of `mask`, grown by `pad_fraction` of its size on every
// side, then widened to aspect w / h = `aspect` about its centre. Throws if the mask is empty.
CropWindow crop_window_from_mask_bbox(const LabelImage& mask, double pad_fraction = 0.1,
                                      double aspect = 1.0);
CropWindow crop_window_from_mask_bbox(const std::uint8_t* mask, int width, int height,
                                      double pad_fraction = 0.1, double aspect = 1.0);

// The tile_w x tile_h tile showing `window` of `full` (whose size must match full_K), by
// nearest-neighbour sampling at tile pixel centres: depths are never blended across silhouettes,
// 0 (missing) and kBackgroundDepth pass through unchanged, and samples outside the image are 0.
DepthImage resample_to_tile(const DepthImage& full, const Intrinsics& full_K,
                            const CropWindow& window, int tile_w, int tile_h);
// The same for label images and masks; samples outside the image are 0.
LabelImage resample_to_tile(const LabelImage& full, const Intrinsics& full_K,
                            const CropWindow& window, int tile_w, int tile_h);

}  // namespace glove
