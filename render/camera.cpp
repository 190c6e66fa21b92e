#include "render/camera.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/limits.h"

namespace glove {
namespace {

void check_tile_size(int tile_w, int tile_h) {
  if (tile_w <= 0 || tile_h <= 0 || tile_w > kMaxImageSide || tile_h > kMaxImageSide)
    throw Error("tile", "size " + std::to_string(tile_w) + "x" + std::to_string(tile_h) +
                            " is not 1.." + std::to_string(kMaxImageSide) + " pixels a side");
}

void check_window(const CropWindow& w) {
  if (!(w.w > 0 && w.h > 0 && std::isfinite(w.u0) && std::isfinite(w.v0) && std::isfinite(w.w) &&
        std::isfinite(w.h)))
    throw Error("crop window", "must be finite with positive size");
}

// Extent [lo, hi] of the image of a sphere along one image axis: the planes through the camera
// that contain the other image axis and touch the sphere. `a` is the centre's coordinate along
// the axis, z its depth, f and c the focal length and principal point.
void sphere_extent(double a, double z, double r, double f, double c, double* lo, double* hi) {
  const double d = std::hypot(a, z);
  const double mid = std::atan2(a, z);
  const double half = std::asin(r / d);
  if (!(r < d) || mid - half <= -M_PI / 2 || mid + half >= M_PI / 2)
    throw Error("crop window", "the sphere reaches behind the camera");
  *lo = f * std::tan(mid - half) + c;
  *hi = f * std::tan(mid + half) + c;
}

// Grows [lo_u, hi_u) x [lo_v, hi_v) (edge coordinates) about its centre to aspect w / h.
CropWindow with_aspect(double lo_u, double hi_u, double lo_v, double hi_v, double aspect) {
  if (!(aspect > 0)) throw Error("crop window", "aspect must be positive");
  const double h = std::max(hi_v - lo_v, (hi_u - lo_u) / aspect);
  const double w = aspect * h;
  CropWindow out;
  out.u0 = 0.5 * (lo_u + hi_u) - 0.5 * w;
  out.v0 = 0.5 * (lo_v + hi_v) - 0.5 * h;
  out.w = w;
  out.h = h;
  return out;
}

// Full-image pixel index nearest to the centre of tile pixel i: the centre maps to
// (i + 0.5) w / tile_w + u0 in edge coordinates, which lies in pixel floor(.).
std::vector<int> source_indices(int tile_n, double u0, double w, int full_n) {
  std::vector<int> idx(tile_n);
  for (int i = 0; i < tile_n; ++i) {
    const double e = (i + 0.5) * w / tile_n + u0;
    const double k = std::floor(e);
    idx[i] = (k >= 0 && k < full_n) ? int(k) : -1;
  }
  return idx;
}

template <typename Image, typename Pixels>
Image resample(const Image& full, Pixels Image::*pixels, const Intrinsics& full_K,
               const CropWindow& window, int tile_w, int tile_h) {
  check_tile_size(tile_w, tile_h);
  check_window(window);
  check_image_buffer(full, "resample_to_tile: the image");
  if (full.width != full_K.width || full.height != full_K.height)
    throw Error("resample_to_tile", "image is " + std::to_string(full.width) + "x" +
                                        std::to_string(full.height) + " but the camera is " +
                                        std::to_string(full_K.width) + "x" +
                                        std::to_string(full_K.height));
  Image tile(tile_w, tile_h);
  const std::vector<int> us = source_indices(tile_w, window.u0, window.w, full.width);
  const std::vector<int> vs = source_indices(tile_h, window.v0, window.h, full.height);
  const auto& src = full.*pixels;
  auto& dst = tile.*pixels;
  for (int j = 0; j < tile_h; ++j) {
    auto* row = dst.data() + size_t(j) * tile_w;
    if (vs[j] < 0) {
      std::fill(row, row + tile_w, 0);
      continue;
    }
    const auto* src_row = src.data() + size_t(vs[j]) * full.width;
    for (int i = 0; i < tile_w; ++i) row[i] = us[i] < 0 ? 0 : src_row[us[i]];
  }
  return tile;
}

}  // namespace

void check_intrinsics(const Intrinsics& K, const std::string& what) {
  if (K.width < 1 || K.height < 1 || K.width > kMaxImageSide || K.height > kMaxImageSide)
    throw Error(what, "camera size " + std::to_string(K.width) + "x" + std::to_string(K.height) +
                          " is not 1.." + std::to_string(kMaxImageSide) + " pixels a side");
  if (!(std::isfinite(K.fx) && std::isfinite(K.fy) && K.fx > 0 && K.fy > 0))
    throw Error(what, "focal lengths fx = " + std::to_string(K.fx) +
                          ", fy = " + std::to_string(K.fy) + " must be finite and positive");
  if (!(std::isfinite(K.cx) && std::isfinite(K.cy)))
    throw Error(what, "principal point (" + std::to_string(K.cx) + ", " + std::to_string(K.cy) +
                          ") must be finite");
  if (!(std::isfinite(K.depth_unit) && K.depth_unit > 0))
    throw Error(what,
                "depth_unit " + std::to_string(K.depth_unit) + " must be finite and positive");
}

Intrinsics tile_intrinsics(const Intrinsics& full, const CropWindow& window, int tile_w,
                           int tile_h) {
  check_tile_size(tile_w, tile_h);
  check_window(window);
  const double sx = tile_w / window.w;
  const double sy = tile_h / window.h;
  Intrinsics t = full;
  t.width = tile_w;
  t.height = tile_h;
  t.fx = full.fx * sx;
  t.fy = full.fy * sy;
  t.cx = (full.cx - window.u0 + 0.5) * sx - 0.5;
  t.cy = (full.cy - window.v0 + 0.5) * sy - 0.5;
  return t;
}

CropWindow crop_window_around(const Intrinsics& full, const Eigen::Vector3d& centre_m,
                              double radius_m, double aspect) {
  check_intrinsics(full, "crop window");
  if (!(radius_m > 0) || !centre_m.allFinite())
    throw Error("crop window", "needs a finite centre and a positive radius");
  double u_lo, u_hi, v_lo, v_hi;
  sphere_extent(centre_m.x(), centre_m.z(), radius_m, full.fx, full.cx, &u_lo, &u_hi);
  sphere_extent(centre_m.y(), centre_m.z(), radius_m, full.fy, full.cy, &v_lo, &v_hi);
  // Pixel-centre coordinates to edge coordinates.
  return with_aspect(u_lo + 0.5, u_hi + 0.5, v_lo + 0.5, v_hi + 0.5, aspect);
}

CropWindow crop_window_from_mask_bbox(const std::uint8_t* mask, int width, int height,
                                      double pad_fraction, double aspect) {
  if (!(std::isfinite(pad_fraction) && pad_fraction >= 0))
    throw Error("crop window", "the mask's padding fraction must be a finite number >= 0, got " +
                                   std::to_string(pad_fraction));
  int u_lo = width, u_hi = -1, v_lo = height, v_hi = -1;
  for (int v = 0; v < height; ++v) {
    const std::uint8_t* row = mask + size_t(v) * width;
    for (int u = 0; u < width; ++u) {
      if (row[u] == 0) continue;
      u_lo = std::min(u_lo, u);
      u_hi = std::max(u_hi, u);
      v_lo = std::min(v_lo, v);
      v_hi = std::max(v_hi, v);
    }
  }
  if (u_hi < 0) throw Error("crop window", "the mask has no non-zero pixels");
  // Pixels [u_lo, u_hi] cover edge coordinates [u_lo, u_hi + 1).
  const double pu = pad_fraction * (u_hi + 1 - u_lo);
  const double pv = pad_fraction * (v_hi + 1 - v_lo);
  return with_aspect(u_lo - pu, u_hi + 1 + pu, v_lo - pv, v_hi + 1 + pv, aspect);
}

CropWindow crop_window_from_mask_bbox(const LabelImage& mask, double pad_fraction, double aspect) {
  if (mask.label.size() != size_t(mask.width) * mask.height)
    throw Error("crop window", "mask size does not match its pixels");
  return crop_window_from_mask_bbox(mask.label.data(), mask.width, mask.height, pad_fraction,
                                    aspect);
}

DepthImage resample_to_tile(const DepthImage& full, const Intrinsics& full_K,
                            const CropWindow& window, int tile_w, int tile_h) {
  return resample(full, &DepthImage::depth, full_K, window, tile_w, tile_h);
}

LabelImage resample_to_tile(const LabelImage& full, const Intrinsics& full_K,
                            const CropWindow& window, int tile_w, int tile_h) {
  return resample(full, &LabelImage::label, full_K, window, tile_w, tile_h);
}

}  // namespace glove
