#include "energy/residual_image.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "common/error.h"

namespace glove {
namespace {

// Moreland's cool-warm diverging map ("Diverging Color Maps for Scientific Visualization",
// 2009), sampled at s = −1, −0.75, ..., 1; linear in between.
constexpr std::array<std::array<float, 3>, 9> kCoolWarm = {{{59, 76, 192},
                                                            {98, 130, 234},
                                                            {141, 176, 254},
                                                            {184, 208, 249},
                                                            {221, 221, 221},
                                                            {245, 196, 173},
                                                            {244, 154, 123},
                                                            {222, 96, 77},
                                                            {180, 4, 38}}};

}  // namespace

void signed_residuals(const float* observed, const float* rendered, int n, float truncation,
                      float* out) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int i = 0; i < n; ++i) {
    const float e = observed[i] - rendered[i];
    // NaN rendered depth: full penalty, drawn as a protrusion.
    const float s = std::isnan(e) ? truncation : std::clamp(e, -truncation, truncation);
    out[i] = observed[i] > 0.0f ? s : nan;
  }
}

void diverging_colour(float s, float truncation, std::uint8_t rgb[3]) {
  // A NaN ratio (s NaN, or 0/0) would index the map at INT_MIN: draw it as agreement.
  const float q = s / truncation;
  const float t = std::isnan(q) ? 0.0f : std::clamp(q, -1.0f, 1.0f);  // −1 .. 1
  const float x = (t + 1.0f) * 0.5f * (kCoolWarm.size() - 1);
  const int i = std::min(static_cast<int>(x), static_cast<int>(kCoolWarm.size()) - 2);
  const float f = x - i;
  for (int k = 0; k < 3; ++k)
    rgb[k] = static_cast<std::uint8_t>(
        std::lround(kCoolWarm[i][k] + f * (kCoolWarm[i + 1][k] - kCoolWarm[i][k])));
}

void residual_rgb(const float* observed, const float* rendered, int n, float truncation,
                  ResidualView view, std::uint8_t* rgb_out) {
  if (!(truncation > 0.0f) || !std::isfinite(truncation))
    throw Error("residual image", "the truncation sqrt(tau) must be a positive finite depth, got " +
                                      std::to_string(truncation));
  for (int i = 0; i < n; ++i) {
    std::uint8_t* px = rgb_out + 3 * size_t(i);
    if (!(observed[i] > 0.0f)) {
      px[0] = px[1] = px[2] = kIgnoredGrey;
      continue;
    }
    const float e = observed[i] - rendered[i];
    float s = std::isnan(e) ? truncation : std::clamp(e, -truncation, truncation);
    // Magnitude: the red half of the same map, light grey (0) to red (√τ).
    if (view == ResidualView::kMagnitude) s = std::fabs(s);
    diverging_colour(s, truncation, px);
  }
}

std::vector<std::uint8_t> residual_rgb(const DepthImage& observed, const DepthImage& rendered,
                                       const GoldenEnergyOptions& options, ResidualView view) {
  if (observed.width != rendered.width || observed.height != rendered.height ||
      observed.depth.size() != rendered.depth.size())
    throw Error("residual image", "observed tile is " + std::to_string(observed.width) + "x" +
                                      std::to_string(observed.height) + " but rendered tile is " +
                                      std::to_string(rendered.width) + "x" +
                                      std::to_string(rendered.height));
  std::vector<std::uint8_t> rgb(3 * observed.depth.size());
  residual_rgb(observed.depth.data(), rendered.depth.data(),
               static_cast<int>(observed.depth.size()), static_cast<float>(options.truncation),
               view, rgb.data());
  return rgb;
}

}  // namespace glove
