// The pose prior (eq. 7, 9), its fit, and the generated pose corpus.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "common/error.h"
#include "energy/pose_corpus.h"
#include "energy/pose_prior.h"
#include "tests/test_support.h"

#include <Eigen/LU>

namespace glove {
namespace {

TEST(PosePrior, FitRecoversAKnownGaussian) {
  // A known correlated Gaussian over the articulations.
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n01;
  ArticulationMatrix A = ArticulationMatrix::Zero();
  for (int i = 0; i < kArticulationDims; ++i)
    for (int j = 0; j <= i; ++j) A(i, j) = (i == j ? 0.2 : 0.03 * n01(rng));
  const ArticulationMatrix cov = A * A.transpose();
  ArticulationVector mu;
  for (int i = 0; i < kArticulationDims; ++i) mu[i] = 0.3 * n01(rng);
  std::vector<Pose> samples;
  for (int s = 0; s < 40000; ++s) {
    ArticulationVector z;
    for (int i = 0; i < kArticulationDims; ++i) z[i] = n01(rng);
    Pose p = Pose::Zero();
    p.head<6>().setConstant(5.0 * n01(rng));  // global part must not matter
    p.tail<kArticulationDims>() = mu + A * z;
    samples.push_back(p);
  }
  const PosePrior prior = PosePrior::fit(samples, {.diagonal_regularization = 0.0});
  EXPECT_LT((prior.mean() - mu).cwiseAbs().maxCoeff(), 0.01);
  EXPECT_LT((prior.covariance() - cov).cwiseAbs().maxCoeff(), 0.004);
  // E_prior = (θ−μ)ᵀ Σ⁻¹ (θ−μ) and the residual form agree.
  Pose t = samples[5];
  const ArticulationVector d = articulation(t) - prior.mean();
  EXPECT_NEAR(prior.energy(t), d.dot(prior.covariance().inverse() * d), 1e-8);
  EXPECT_NEAR(prior.energy(prior.mean_pose(t)), 0.0, 1e-20);
  // Σ⁻¹ = L Lᵀ with sqrt_information() = Lᵀ.
  const ArticulationMatrix& Lt = prior.sqrt_information();
  EXPECT_LT((Lt.transpose() * Lt - prior.covariance().inverse()).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(PosePrior, RegularizationKeepsADegenerateFitInvertible) {
  std::vector<Pose> same(10, Pose::Zero());  // no joint ever moves
  const PosePrior prior = PosePrior::fit(same);
  EXPECT_TRUE(prior.sqrt_information().allFinite());
  EXPECT_NEAR(prior.covariance()(0, 0), PosePriorFitOptions{}.diagonal_regularization, 1e-12);
  EXPECT_THROW(PosePrior::fit(std::vector<Pose>(1, Pose::Zero())), Error);
  std::vector<Pose> bad(3, Pose::Zero());
  bad[1][10] = std::nan("");
  EXPECT_THROW(PosePrior::fit(bad), Error);
  // LLT would read only the lower triangle of an asymmetric Σ: refused, not half used.
  ArticulationMatrix asym = ArticulationMatrix::Identity();
  asym(0, 1) = 5;
  EXPECT_THROW(PosePrior(ArticulationVector::Zero(), asym), Error);
  asym(1, 0) = 0.5, asym(0, 1) = 0.5;
  EXPECT_NO_THROW(PosePrior(ArticulationVector::Zero(), asym));
}

TEST(PoseCorpus, DeterministicInsideLimitsAndCoupled) {
  const auto a = generate_pose_corpus({.num_poses = 500});
  const auto b = generate_pose_corpus({.num_poses = 500});
  ASSERT_EQ(a.size(), 500u);
  double pip_dip_ratio = 0;
  int n = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i], b[i]);
    EXPECT_TRUE(pose_within_limits(a[i]));
    EXPECT_EQ(a[i].head<6>(), Pose::Zero().head<6>());
    for (int d = kIndex; d <= kPinky; ++d) {
      const double pip = a[i][digit_param(d, kSlotMiddleFlexion)];
      if (pip > 1.0) {
        pip_dip_ratio += a[i][digit_param(d, kSlotDistalFlexion)] / pip;
        ++n;
      }
    }
  }
  ASSERT_GT(n, 20);
  EXPECT_NEAR(pip_dip_ratio / n, 2.0 / 3.0, 0.12);
  EXPECT_GE(key_poses().size(), 10u);
}

TEST(PosePrior, DefaultPriorPrefersPlausiblePoses) {
  const PosePrior& prior = PosePrior::default_prior();
  // Every key pose is far more likely than a contorted pose at alternating joint limits.
  Pose contorted = Pose::Zero();
  for (int i = kWristFlexion; i < kPoseDims; ++i)
    contorted[i] = (i % 2) ? pose_upper_bounds()[i] : pose_lower_bounds()[i];
  for (const auto& k : key_poses())
    EXPECT_LT(prior.energy(k.theta), prior.energy(contorted) / 5) << k.name;
  // Samples stay within limits and are deterministic for a seed.
  std::mt19937_64 r1(5), r2(5);
  for (int i = 0; i < 50; ++i) {
    const Pose s = prior.sample(rest_pose(0, 0, 0.5), r1);
    EXPECT_TRUE(pose_within_limits(s));
    EXPECT_EQ(s, prior.sample(rest_pose(0, 0, 0.5), r2));
    EXPECT_DOUBLE_EQ(s[kTransZ], 0.5);
  }
}

// Σ is the unbiased sample covariance (divided by N − 1, energy/pose_prior.h), plus the diagonal
// regularization: two poses 0.2 rad apart in one joint have variance 0.2² / 2 there, not 0.2² / 4.
TEST(PosePrior, FitDividesByNMinusOne) {
  const int i = kWristFlexion;
  std::vector<Pose> two(2, Pose::Zero());
  two[0][i] = 0.1;
  two[1][i] = -0.1;
  const PosePrior prior = PosePrior::fit(two);
  const double reg = PosePriorFitOptions{}.diagonal_regularization;
  const int a = i - (kPoseDims - kArticulationDims);  // the joint's index among the articulations
  EXPECT_NEAR(prior.mean()[a], 0.0, 1e-15);
  EXPECT_NEAR(prior.covariance()(a, a) - reg, 0.02, 1e-12);
  EXPECT_NEAR(prior.covariance()(a + 1, a + 1), reg, 1e-15);
}

// A symmetric Σ that is not positive definite has no Cholesky factor: refused, not used.
TEST(PosePrior, RefusesACovarianceThatIsNotPositiveDefinite) {
  ArticulationMatrix neg = ArticulationMatrix::Identity();
  neg(3, 3) = -1;
  try {
    PosePrior(ArticulationVector::Zero(), neg);
    ADD_FAILURE() << "no glove::Error for an indefinite covariance";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("positive definite"), std::string::npos) << e.what();
  }
  EXPECT_THROW(PosePrior(ArticulationVector::Zero(), ArticulationMatrix::Zero()), Error);
}

// A Σ positive definite in floating point but so near singular that Σ^-1/2 overflows (a variance
// of 1e-320 rad², found by fuzzing the prior file) is refused; one at the bound's safe side is not.
TEST(PosePrior, RefusesACovarianceTooNearSingular) {
  for (const double variance : {1e-320, 1e-100, 1e-13}) {
    SCOPED_TRACE(variance);
    ArticulationMatrix tiny = ArticulationMatrix::Identity();
    tiny(5, 5) = variance;
    testing_support::expect_error([&] { PosePrior(ArticulationVector::Zero(), tiny); },
                                  "pose prior", {"too close to singular", "at most 1e+06"});
  }
  ArticulationMatrix small = ArticulationMatrix::Identity();
  small(5, 5) = 1.1e-12;  // an SD of about 1 µrad
  const PosePrior ok(ArticulationVector::Zero(), small);
  EXPECT_TRUE(std::isfinite(ok.energy(Pose::Constant(0.5))));
  // Nearly collinear joints: every variance is 1, yet one direction is known to 1e-8 rad.
  ArticulationMatrix collinear = ArticulationMatrix::Identity();
  collinear(0, 1) = collinear(1, 0) = 1 - 1e-16;
  EXPECT_THROW(PosePrior(ArticulationVector::Zero(), collinear), Error);
}

}  // namespace
}  // namespace glove
