#include "io/colormap.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "common/error.h"
#include "io/png.h"

namespace glove {
namespace {

std::uint8_t to_byte(double x) {
  return static_cast<std::uint8_t>(std::lround(std::clamp(x, 0.0, 1.0) * 255.0));
}

// Turbo, polynomial approximation by Ruofei Du of Anton Mikhailov's LUT (Google, 2019,
// Apache-2.0): each channel is a degree-5 polynomial in t.
Rgb8 turbo(double t) {
  static constexpr double kCoef[3][6] = {
      {0.13572138, 4.61539260, -42.66032258, 132.13108234, -152.94239396, 59.28637943},
      {0.09140261, 2.19418839, 4.84296658, -14.18503333, 4.27729857, 2.82956604},
      {0.10667330, 12.64194608, -60.58204836, 110.36276771, -89.90310912, 27.34824973}};
  double c[3];
  for (int k = 0; k < 3; ++k) {
    double v = 0;
    for (int p = 5; p >= 0; --p) v = v * t + kCoef[k][p];  // Horner
    c[k] = v;
  }
  return {to_byte(c[0]), to_byte(c[1]), to_byte(c[2])};
}

// Viridis (matplotlib, CC0) sampled at t = 0, 1/8, ..., 1; linear in between.
Rgb8 viridis(double t) {
  static constexpr std::array<Rgb8, 9> kLut = {{{68, 1, 84},
                                                {71, 44, 122},
                                                {59, 81, 139},
                                                {44, 113, 142},
                                                {33, 144, 141},
                                                {39, 173, 129},
                                                {92, 200, 99},
                                                {170, 220, 50},
                                                {253, 231, 37}}};
  const double x = t * (kLut.size() - 1);
  const int i = std::min(static_cast<int>(x), static_cast<int>(kLut.size()) - 2);
  const double f = x - i;
  const auto mix = [f](std::uint8_t a, std::uint8_t b) {
    return static_cast<std::uint8_t>(std::lround(a + f * (b - a)));
  };
  const Rgb8 a = kLut[i], b = kLut[i + 1];
  return {mix(a.r, b.r), mix(a.g, b.g), mix(a.b, b.b)};
}

// Three stops, linear in RGB between them: the end colours of Moreland's cool-warm map and a
// light grey at the middle, so 0 reads as "no change" on a white page and the two signs as the
// two hues at equal lightness steps.
Rgb8 diverging(double t) {
  static constexpr Rgb8 kLow{59, 76, 192}, kMid{221, 221, 221}, kHigh{180, 4, 38};
  const Rgb8 a = t < 0.5 ? kLow : kMid, b = t < 0.5 ? kMid : kHigh;
  const double f = t < 0.5 ? 2 * t : 2 * t - 1;
  const auto mix = [f](std::uint8_t x, std::uint8_t y) {
    return static_cast<std::uint8_t>(std::lround(x + f * (y - x)));
  };
  return {mix(a.r, b.r), mix(a.g, b.g), mix(a.b, b.b)};
}

}  // namespace

Rgb8 colormap(Colormap map, double t) {
  t = std::isnan(t) ? 0.0 : std::clamp(t, 0.0, 1.0);
  switch (map) {
    case Colormap::kTurbo:
      return turbo(t);
    case Colormap::kViridis:
      return viridis(t);
    case Colormap::kGrey: {
      const std::uint8_t v = to_byte(t);
      return {v, v, v};
    }
    case Colormap::kDiverging:
      return diverging(t);
  }
  return {};
}

void colormap_image(const float* values, int width, int height, float vmin, float vmax,
                    Colormap map, std::uint8_t* rgb_out, Rgb8 invalid, const std::uint8_t* valid) {
  const size_t n = size_t(std::max(width, 0)) * std::max(height, 0);
  const double range = double(vmax) - vmin;
  // A 256-entry table: one colour map evaluation per level instead of per pixel.
  std::array<Rgb8, 256> lut;
  for (int k = 0; k < 256; ++k) lut[k] = colormap(map, k / 255.0);
  for (size_t i = 0; i < n; ++i) {
    const float v = values[i];
    Rgb8 c = invalid;
    if (std::isfinite(v) && (!valid || valid[i])) {
      const double t = range > 0 ? (v - vmin) / range : 0.5;
      c = lut[static_cast<int>(std::lround(std::clamp(t, 0.0, 1.0) * 255.0))];
    }
    rgb_out[3 * i] = c.r;
    rgb_out[3 * i + 1] = c.g;
    rgb_out[3 * i + 2] = c.b;
  }
}

void write_colormapped_png(const std::string& path, const float* values, int width, int height,
                           float vmin, float vmax, Colormap map, Rgb8 invalid,
                           const std::uint8_t* valid) {
  if (width <= 0 || height <= 0)
    throw Error(
        path, "cannot write a " + std::to_string(width) + "x" + std::to_string(height) + " image");
  std::vector<std::uint8_t> rgb(size_t(width) * height * 3);
  colormap_image(values, width, height, vmin, vmax, map, rgb.data(), invalid, valid);
  write_png_rgb8(path, width, height, rgb.data());
}

std::vector<std::uint8_t> depth_to_rgb(const DepthImage& depth, float near, float far) {
  const size_t n = depth.depth.size();
  std::vector<float> values(n, std::numeric_limits<float>::quiet_NaN());
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (size_t i = 0; i < n; ++i) {
    const float d = depth.depth[i];
    if (d > 0 && d != kBackgroundDepth && std::isfinite(d)) {
      values[i] = d;
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
  }
  if (!(near < far)) {
    near = lo;
    far = hi;
  }
  std::vector<std::uint8_t> rgb(3 * n);
  colormap_image(values.data(), depth.width, depth.height, near, far, Colormap::kTurbo, rgb.data(),
                 kBlack);
  return rgb;
}

void write_depth_visualization_png(const std::string& path, const DepthImage& depth, float near,
                                   float far) {
  if (depth.width <= 0 || depth.height <= 0 ||
      depth.depth.size() != size_t(depth.width) * depth.height)
    throw Error(path, "depth image is empty or inconsistent (" + std::to_string(depth.width) + "x" +
                          std::to_string(depth.height) + ", " + std::to_string(depth.depth.size()) +
                          " values)");
  const std::vector<std::uint8_t> rgb = depth_to_rgb(depth, near, far);
  write_png_rgb8(path, depth.width, depth.height, rgb.data());
}

}  // namespace glove
