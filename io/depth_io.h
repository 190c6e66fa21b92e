#pragma once
// Depth frames and hand masks on disk. In memory depth is float metres (render/depth_image.h);
// on disk it is an integer count of K.depth_unit (usually millimetres), 0 = no measurement.
#include <cstdint>
#include <string>

#include "render/camera.h"
#include "render/depth_image.h"

namespace glove {

// Value of a hand pixel in masks read by read_mask_png (non-hand pixels are 0). Deliberately not
// a HandPart value, so a mask is never mistaken for a part-label image.
inline constexpr std::uint8_t kMaskHand = 255;

// A 16-bit greyscale PNG as metres: depth = value * K.depth_unit, 0 stays 0 (missing).
// The image must be K.width x K.height.
DepthImage read_depth_png(const std::string& path, const Intrinsics& K);

// The NYU hand dataset's encoding: 8-bit RGB with depth = (G << 8) | B in K.depth_unit
// (millimetres for NYU); R is ignored. Size checked against K as above.
DepthImage read_depth_nyu_png(const std::string& path, const Intrinsics& K);

// 16-bit greyscale PNG in counts of `unit` metres (what read_depth_png reads back with
// K.depth_unit = unit), rounded to nearest. 0, kBackgroundDepth, negative and non-finite depths
// are written as 0 (no measurement); depths beyond 65535 units clamp to 65535. Throws on a unit
// that is not a positive finite number.
void write_depth_png(const std::string& path, const DepthImage& depth, double unit);
// The same in millimetres (unit 0.001).
void write_depth_png_mm(const std::string& path, const DepthImage& depth);

// An 8-bit (or 1/2/4-bit) greyscale mask: non-zero = hand, returned as kMaskHand, else 0.
// The image must be width x height.
LabelImage read_mask_png(const std::string& path, int width, int height);
// Writes non-zero labels as 255, zero as 0.
void write_mask_png(const std::string& path, const LabelImage& mask);

}  // namespace glove
