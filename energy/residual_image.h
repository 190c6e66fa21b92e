#pragma once
// Golden-energy residuals as pictures, for debugging fits and for reports. This layer only
// computes pixels (8-bit RGB, row-major, 3 bytes per pixel); io/png.h writes them
// (write_png_rgb8), since energy does not link io.
//
// Signed view: I − R clamped to ±√τ on a blue–grey–red diverging map (Moreland's cool-warm,
// light grey (221, 221, 221) at 0). Red (+) means the
// observation is behind the model, e.g. the model protrudes into free space; blue (−) means the
// model is behind the observation or missing there (an uncovered hand pixel); light grey:
// agreement. Magnitude view: r = ρ(I − R) from 0 (light grey) to √τ (red).
// Pixels the energy ignores (observed depth missing) are grey in both.
#include <cstdint>
#include <vector>

#include "energy/golden_energy.h"
#include "render/depth_image.h"

namespace glove {

enum class ResidualView { kSigned, kMagnitude };

inline constexpr std::uint8_t kIgnoredGrey = 128;  // R = G = B of ignored pixels

// clamp(I − R, −√τ, √τ) per pixel; NaN where the observation is missing (ignored).
void signed_residuals(const float* observed, const float* rendered, int n, float truncation,
                      float* out);

// Colour of a signed residual s in [−√τ, √τ] (clamped) on the diverging map; NaN (s or s/√τ)
// is drawn as agreement.
void diverging_colour(float s, float truncation, std::uint8_t rgb[3]);

// rgb_out: 3 n bytes. Throws glove::Error unless truncation is positive and finite.
void residual_rgb(const float* observed, const float* rendered, int n, float truncation,
                  ResidualView view, std::uint8_t* rgb_out);
// Image form; sizes must match (glove::Error otherwise). Returns 3 W H bytes.
std::vector<std::uint8_t> residual_rgb(const DepthImage& observed, const DepthImage& rendered,
                                       const GoldenEnergyOptions& options = {},
                                       ResidualView view = ResidualView::kSigned);

}  // namespace glove
