#pragma once
// The golden energy of paper eq. (4)-(5): a truncated L2 render-and-compare cost between an
// observed depth tile I and a rendered one R,
//   r_ij = ρ(I_ij − R_ij),  ρ(e) = min(√τ, |e|),   E_gold = 1/(W H) Σ_ij r_ij².
// Depth conventions (render/depth_image.h) decide what each pixel contributes:
//   observed 0 (missing)                       -> r = 0: no measurement, no information;
//   observed kBackgroundDepth, rendered no-hit -> r = 0: both say free space;
//   observed kBackgroundDepth, rendered z      -> r = √τ: the model protrudes into free space;
//   observed z, rendered no-hit                -> r = √τ: a hand pixel the model fails to cover;
//   observed z, rendered z'                    -> r = min(√τ, |z − z'|).
// See docs/energy.md.
#include <cstddef>  // render/depth_image.h uses size_t without including it
#include <vector>

#include "render/depth_image.h"

namespace glove {

struct GoldenEnergyOptions {
  // √τ of ρ, metres: the largest residual a pixel can have. Paper Sec. 8: 10 cm.
  double truncation = 0.10;
};

// r_out[i] = r_i for n pixels (r ≥ 0). Hot path: branch-free, vectorizes, never allocates.
// r_out may alias neither input. A NaN rendered depth costs √τ; a NaN or negative observed depth
// counts as missing.
void golden_residuals(const float* observed, const float* rendered, int n, float truncation,
                      float* r_out);

// Signed form for Gauss-Newton: r_out[i] = clamp(I − R, −√τ, √τ), 0 where ignored, so
// r² is exactly eq. (5)'s ρ². A central difference across the fit (I − R changing sign) keeps
// its slope, where one of |I − R| would fold to ~0. Same conventions as golden_residuals.
void golden_residuals_signed(const float* observed, const float* rendered, int n, float truncation,
                             float* r_out);

// (1/n) Σ r_i² with n = W H (eq. 4), accumulated in double. 0 for n ≤ 0.
double golden_energy(const float* observed, const float* rendered, int n,
                     const GoldenEnergyOptions& options = {});

// Image forms; the two images must have the same size (else glove::Error).
double golden_energy(const DepthImage& observed, const DepthImage& rendered,
                     const GoldenEnergyOptions& options = {});
void golden_residuals(const DepthImage& observed, const DepthImage& rendered,
                      const GoldenEnergyOptions& options, std::vector<float>& r_out);

// The energy with its options fixed, as the solvers hold it.
class GoldenEnergy {
 public:
  // Throws glove::Error unless options.truncation is finite and > 0.
  explicit GoldenEnergy(const GoldenEnergyOptions& options = {});
  const GoldenEnergyOptions& options() const { return options_; }
  float truncation() const { return static_cast<float>(options_.truncation); }

  double operator()(const float* observed, const float* rendered, int n) const {
    return golden_energy(observed, rendered, n, options_);
  }
  double operator()(const DepthImage& observed, const DepthImage& rendered) const {
    return golden_energy(observed, rendered, options_);
  }
  void residuals(const float* observed, const float* rendered, int n, float* r_out) const {
    golden_residuals(observed, rendered, n, truncation(), r_out);
  }

 private:
  GoldenEnergyOptions options_;
};

}  // namespace glove
