#pragma once
// Colour maps for debug and report images, and PNG writers for scalar fields and depth tiles.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "render/depth_image.h"

namespace glove {

struct Rgb8 {
  std::uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb8&) const = default;
};

enum class Colormap {
  kTurbo,    // Google's Turbo rainbow (polynomial fit); high contrast for depth
  kViridis,  // perceptually uniform, colour-blind safe; for magnitudes
  kGrey,     // black to white
  // Blue through light grey to red, symmetric about t = 0.5: for signed values (0 at the middle).
  kDiverging,
};

inline constexpr Rgb8 kInvalidGrey{128, 128, 128};
inline constexpr Rgb8 kBlack{0, 0, 0};

// Colour of t in [0, 1] (clamped; NaN gives the map's 0 colour).
Rgb8 colormap(Colormap map, double t);

// values[i] -> rgb_out[3 i .. 3 i + 2], t = (v - vmin) / (vmax - vmin). Non-finite values, and
// pixels whose `valid` entry is 0 when `valid` is given (w * h bytes), get `invalid`.
void colormap_image(const float* values, int width, int height, float vmin, float vmax,
                    Colormap map, std::uint8_t* rgb_out, Rgb8 invalid = kInvalidGrey,
                    const std::uint8_t* valid = nullptr);

// The same, written as an 8-bit RGB PNG (atomic).
void write_colormapped_png(const std::string& path, const float* values, int width, int height,
                           float vmin, float vmax, Colormap map = Colormap::kViridis,
                           Rgb8 invalid = kInvalidGrey, const std::uint8_t* valid = nullptr);

// A depth image as RGB with Turbo, near = blue .. far = red; 0 (missing) and kBackgroundDepth
// are black. near >= far picks the range of the valid depths.
std::vector<std::uint8_t> depth_to_rgb(const DepthImage& depth, float near = 0, float far = 0);
void write_depth_visualization_png(const std::string& path, const DepthImage& depth, float near = 0,
                                   float far = 0);

}  // namespace glove
