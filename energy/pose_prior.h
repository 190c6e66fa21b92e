#pragma once
// The pose prior of paper eq. (7) and (9): a multivariate normal N(μ, Σ) over the 22
// articulation parameters (infinite variance, i.e. no prior, on the 6 global ones).
// E_prior(θ) = (θ_a − μ)ᵀ Σ⁻¹ (θ_a − μ) = ‖Lᵀ(θ_a − μ)‖² with Σ⁻¹ = L Lᵀ (Cholesky), so the
// prior contributes 22 residuals r = Lᵀ(θ_a − μ) whose Jacobian is the constant Lᵀ.
#include <random>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "model/pose.h"

namespace glove {

using ArticulationVector = Eigen::Matrix<double, kArticulationDims, 1>;
using ArticulationMatrix = Eigen::Matrix<double, kArticulationDims, kArticulationDims>;

struct PosePriorFitOptions {
  // Added to the diagonal of the sample covariance so Σ stays invertible even when the poses
  // never move a joint: (1°)², i.e. no joint is believed to be known to better than ~1°.
  double diagonal_regularization = 3.0462e-4;  // rad²
};

class PosePrior {
 public:
  PosePrior();  // a standard normal (μ = 0, Σ = I): a placeholder until fitted or loaded
  PosePrior(const ArticulationVector& mean, const ArticulationMatrix& covariance);

  // Sample mean μ and unbiased covariance Σ (divided by N − 1) from poses (their global parts are
  // ignored), Σ regularized.
  static PosePrior fit(std::span<const Pose> poses, const PosePriorFitOptions& options = {});
  // The prior shipped with Glove: fitted by `fit` to the generated corpus of docs/prior.md.
  static const PosePrior& default_prior();

  const ArticulationVector& mean() const { return mean_; }
  const ArticulationMatrix& covariance() const { return covariance_; }
  // Lᵀ with Σ⁻¹ = L Lᵀ: residuals are sqrt_information() * (θ_a − μ).
  const ArticulationMatrix& sqrt_information() const { return sqrt_info_; }

  double energy(const Pose& theta) const;
  ArticulationVector residuals(const Pose& theta) const;
  // The prior's mean articulation with the given global part.
  Pose mean_pose(const Pose& global) const;
  // θ with its articulation drawn from N(μ, Σ) and projected into the box limits; the global
  // part copied from `global`.
  Pose sample(const Pose& global, std::mt19937_64& rng) const;

 private:
  ArticulationVector mean_;
  ArticulationMatrix covariance_;
  ArticulationMatrix sqrt_info_;
  ArticulationMatrix cov_sqrt_;  // lower Cholesky factor of Σ, for sampling
};

// The articulation part θ[6..27] of a pose, and back.
inline ArticulationVector articulation(const Pose& theta) {
  return theta.tail<kArticulationDims>();
}

}  // namespace glove
