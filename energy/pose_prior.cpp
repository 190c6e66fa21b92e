#include "energy/pose_prior.h"

#include <cstdio>

#include <Eigen/Cholesky>

#include "common/error.h"
#include "energy/pose_corpus.h"

namespace glove {

namespace {
constexpr double kMaxSqrtInformation = 1e6;  // 1 / rad
}  // namespace

PosePrior::PosePrior() : PosePrior(ArticulationVector::Zero(), ArticulationMatrix::Identity()) {}

PosePrior::PosePrior(const ArticulationVector& mean, const ArticulationMatrix& covariance)
    : mean_(mean), covariance_(covariance) {
  if (!mean.allFinite() || !covariance.allFinite())
    throw Error("pose prior", "mean or covariance holds NaN or infinity");
  // LLT reads only the lower triangle: an asymmetric Σ would be stored as one matrix and used
  // as another.
  if (!covariance.isApprox(covariance.transpose(), 1e-9))
    throw Error("pose prior", "covariance is not symmetric");
  Eigen::LLT<ArticulationMatrix> llt(covariance_);
  if (llt.info() != Eigen::Success)
    throw Error("pose prior", "covariance is not symmetric positive definite");
  cov_sqrt_ = llt.matrixL();
  // Σ = C Cᵀ  =>  Σ⁻¹ = C⁻ᵀ C⁻¹, so with L = C⁻ᵀ: Σ⁻¹ = L Lᵀ and r = Lᵀ(θ − μ) = C⁻¹(θ − μ).
  sqrt_info_ = cov_sqrt_.triangularView<Eigen::Lower>().solve(ArticulationMatrix::Identity());
  // A Σ that is positive definite in floating point can still be so near singular (a variance of
  // 1e-320 rad²) that its inverse overflows and every prior energy is infinite. The bound is a
  // direction known to 1 µrad; the default prior's largest entry is about 13.
  const double largest = sqrt_info_.cwiseAbs().maxCoeff();
  if (!(largest <= kMaxSqrtInformation)) {
    char what[160];
    std::snprintf(what, sizeof what,
                  "covariance is too close to singular: its inverse square root reaches %g per "
                  "radian (at most %g, a direction known to 1 microradian)",
                  largest, kMaxSqrtInformation);
    throw Error("pose prior", what);
  }
}

PosePrior PosePrior::fit(std::span<const Pose> poses, const PosePriorFitOptions& options) {
  if (poses.size() < 2) throw Error("pose prior", "need at least two poses to fit a prior");
  ArticulationVector mean = ArticulationVector::Zero();
  for (const Pose& p : poses) {
    if (!p.allFinite()) throw Error("pose prior", "a training pose holds NaN or infinity");
    mean += articulation(p);
  }
  mean /= static_cast<double>(poses.size());
  ArticulationMatrix cov = ArticulationMatrix::Zero();
  for (const Pose& p : poses) {
    const ArticulationVector d = articulation(p) - mean;
    cov.noalias() += d * d.transpose();
  }
  cov /= static_cast<double>(poses.size() - 1);
  cov.diagonal().array() += options.diagonal_regularization;
  return PosePrior(mean, cov);
}

const PosePrior& PosePrior::default_prior() {
  static const PosePrior prior = [] {
    const std::vector<Pose> corpus = generate_pose_corpus();
    return fit(corpus);
  }();
  return prior;
}

ArticulationVector PosePrior::residuals(const Pose& theta) const {
  return sqrt_info_ * (articulation(theta) - mean_);
}

double PosePrior::energy(const Pose& theta) const { return residuals(theta).squaredNorm(); }

Pose PosePrior::mean_pose(const Pose& global) const {
  Pose p = global;
  p.tail<kArticulationDims>() = mean_;
  return p;
}

Pose PosePrior::sample(const Pose& global, std::mt19937_64& rng) const {
  std::normal_distribution<double> n01(0.0, 1.0);
  ArticulationVector z;
  for (int i = 0; i < kArticulationDims; ++i) z[i] = n01(rng);
  Pose p = global;
  p.tail<kArticulationDims>() = mean_ + cov_sqrt_ * z;
  return project_pose(p);
}

}  // namespace glove
