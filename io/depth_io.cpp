#include "io/depth_io.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "io/png.h"

namespace glove {
namespace {

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

void check_size(const std::string& path, int w, int h, int want_w, int want_h,
                const char* against) {
  if (w != want_w || h != want_h)
    throw Error(
        path, "image is " + size_text(w, h) + " but " + against + " " + size_text(want_w, want_h));
}

void check_depth_unit(const std::string& path, const Intrinsics& K) {
  if (!(K.depth_unit > 0) || !std::isfinite(K.depth_unit))
    throw Error(path, "intrinsics have an invalid depth_unit " + std::to_string(K.depth_unit));
}

}  // namespace

DepthImage read_depth_png(const std::string& path, const Intrinsics& K) {
  check_depth_unit(path, K);
  Png16 png;
  try {
    png = read_png_grey16(path);
  } catch (const Error& e) {
    // 8-bit RGB is what the NYU hand dataset stores depth as: say how to read it.
    if (e.problem().ends_with("got 8-bit RGB"))
      throw Error(path, e.problem() +
                            "; if it is NYU depth (G << 8 | B), set \"depth_format\": \"nyu\" "
                            "in the frame manifest (docs/cli.md)");
    throw;
  }
  check_size(path, png.width, png.height, K.width, K.height, "the intrinsics say");
  DepthImage depth(png.width, png.height);
  const float unit = static_cast<float>(K.depth_unit);
  for (size_t i = 0; i < depth.depth.size(); ++i) depth.depth[i] = png.pixels[i] * unit;
  return depth;
}

DepthImage read_depth_nyu_png(const std::string& path, const Intrinsics& K) {
  check_depth_unit(path, K);
  const Png8 png = read_png_rgb8(path);
  check_size(path, png.width, png.height, K.width, K.height, "the intrinsics say");
  DepthImage depth(png.width, png.height);
  const float unit = static_cast<float>(K.depth_unit);
  for (size_t i = 0; i < depth.depth.size(); ++i) {
    const unsigned g = png.pixels[3 * i + 1], b = png.pixels[3 * i + 2];
    depth.depth[i] = static_cast<float>((g << 8) | b) * unit;
  }
  return depth;
}

void write_depth_png(const std::string& path, const DepthImage& depth, double unit) {
  if (!(unit > 0) || !std::isfinite(unit))
    throw Error(path,
                "depth unit must be a positive number of metres, got " + std::to_string(unit));
  if (depth.depth.size() != size_t(depth.width) * depth.height)
    throw Error(path, "depth image has " + std::to_string(depth.depth.size()) + " values for " +
                          size_text(depth.width, depth.height));
  const double per_metre = 1.0 / unit;  // exactly 1000 for millimetres
  std::vector<std::uint16_t> counts(depth.depth.size());
  for (size_t i = 0; i < counts.size(); ++i) {
    const float d = depth.depth[i];
    // !(d > 0) also catches NaN.
    if (!(d > 0) || d == kBackgroundDepth || !std::isfinite(d)) {
      counts[i] = 0;
    } else {
      counts[i] = static_cast<std::uint16_t>(std::min(65535.0, std::round(double(d) * per_metre)));
    }
  }
  write_png_grey16(path, depth.width, depth.height, counts.data());
}

void write_depth_png_mm(const std::string& path, const DepthImage& depth) {
  write_depth_png(path, depth, 0.001);
}

LabelImage read_mask_png(const std::string& path, int width, int height) {
  const Png8 png = read_png_grey8(path);
  check_size(path, png.width, png.height, width, height, "the expected size is");
  LabelImage mask(png.width, png.height);
  for (size_t i = 0; i < mask.label.size(); ++i) mask.label[i] = png.pixels[i] ? kMaskHand : 0;
  return mask;
}

void write_mask_png(const std::string& path, const LabelImage& mask) {
  if (mask.label.size() != size_t(mask.width) * mask.height)
    throw Error(path, "mask has " + std::to_string(mask.label.size()) + " values for " +
                          size_text(mask.width, mask.height));
  std::vector<std::uint8_t> px(mask.label.size());
  for (size_t i = 0; i < px.size(); ++i) px[i] = mask.label[i] ? 255 : 0;
  write_png_grey8(path, mask.width, mask.height, px.data());
}

}  // namespace glove
