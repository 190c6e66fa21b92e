// The fitting pipeline of `glove calibrate` and `glove eval real` (calibrate/personalize.h).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "calibrate/personalize.h"
#include "calibrate/synthetic.h"

namespace glove {
namespace {

double sum(const std::vector<LiftedEnergy::FrameEnergy>& e) {
  double s = 0;
  for (const auto& f : e) s += f.golden + f.prior;
  return s;
}

// Two 64 x 64 frames of a K = 2 subject whose poses start perturbed, and short LM runs: the small
// problem of the calibration tests.
struct Small {
  HandModel model = HandModel::load_default(2);
  SyntheticSubject s = [this] {
    SyntheticOptions so;
    so.frames = 2;
    so.shape_dims = 2;
    so.tile_size = 64;
    so.seed = 5;
    return make_synthetic_subject(model, PosePrior::default_prior(), so);
  }();
  PersonalizationOptions options() const {
    PersonalizationOptions o;
    o.calibration.solver.max_iterations = 6;
    o.polish_rounds = 3;
    return o;
  }
};

TEST(Personalize, EachStepOnlyLowersTheEnergy) {
  const Small t;
  const PosePrior& prior = PosePrior::default_prior();
  std::vector<std::string> lines;
  PersonalizationOptions o = t.options();
  o.log = [&](const std::string& s) { lines.push_back(s); };
  const std::vector<std::string> names = {"a", "b"};
  const PersonalizationResult r = personalize(t.model, t.s.frames, prior, o, {}, names);
  ASSERT_TRUE(r.reinit_run);
  std::printf("first %.6e (%d it), re-initialized %.6e (%d it, %s), polished %d, result %.6e\n",
              r.first_energy, r.first_iterations, r.reinit_energy, r.reinit_iterations,
              r.reinit_kept ? "kept" : "not kept", r.polished_frames, r.fit.summary.final_energy);
  // The first calibration is what calibrate() alone gives.
  const CalibrationResult first = calibrate(t.model, t.s.frames, prior, o.calibration);
  EXPECT_DOUBLE_EQ(r.first_energy, first.summary.final_energy);
  EXPECT_EQ(r.first_iterations, first.summary.iterations);
  // The re-initialized fit is kept exactly when it is lower; the polish never raises a frame.
  EXPECT_EQ(r.reinit_kept, r.reinit_energy < r.first_energy);
  const double lm_last = r.reinit_kept ? r.reinit_energy : r.first_energy;
  EXPECT_LE(sum(r.fit.energies_final), lm_last * (1 + 1e-12));
  EXPECT_NEAR(r.fit.summary.final_energy, sum(r.fit.energies_final), 1e-15);
  EXPECT_LT(r.fit.summary.final_energy, r.fit.summary.initial_energy);
  if (r.reinit_kept) EXPECT_EQ(r.fit.summary.iterations, r.first_iterations + r.reinit_iterations);
  EXPECT_GE(r.polished_frames, 0);
  EXPECT_LE(r.polished_frames, 2);
  // The fit's start is the frames' own, whichever run was kept.
  EXPECT_EQ(r.fit.poses_initial[1], t.s.frames[1].initial_pose);
  // The log names the frames it was given.
  bool named = false;
  for (const std::string& s : lines) named = named || s.rfind("re-init b:", 0) == 0;
  EXPECT_TRUE(named);
  // Deterministic.
  o.log = nullptr;
  const PersonalizationResult again = personalize(t.model, t.s.frames, prior, o);
  EXPECT_EQ(again.fit.beta, r.fit.beta);
  for (size_t f = 0; f < 2; ++f) EXPECT_EQ(again.fit.poses[f], r.fit.poses[f]);
}

TEST(Personalize, WithoutReinitAndPolishItIsCalibrate) {
  const Small t;
  const PosePrior& prior = PosePrior::default_prior();
  PersonalizationOptions o = t.options();
  o.reinit = false;
  o.polish_rounds = 0;
  const PersonalizationResult r = personalize(t.model, t.s.frames, prior, o);
  const CalibrationResult c = calibrate(t.model, t.s.frames, prior, o.calibration);
  EXPECT_FALSE(r.reinit_run);
  EXPECT_EQ(r.polished_frames, 0);
  EXPECT_EQ(r.fit.beta, c.beta);
  EXPECT_EQ(r.fit.summary.final_energy, c.summary.final_energy);
  for (size_t f = 0; f < 2; ++f) EXPECT_EQ(r.fit.poses[f], c.poses[f]);
}

// eval real's template fit: the same pipeline with the shape held.
TEST(Personalize, AFixedShapeStaysFixedThroughEveryStep) {
  const Small t;
  const PosePrior& prior = PosePrior::default_prior();
  PersonalizationOptions o = t.options();
  o.calibration.energy.optimize_shape = false;
  const Eigen::VectorXd beta = Eigen::Vector2d(1.03, 0.4);
  const PersonalizationResult r = personalize(t.model, t.s.frames, prior, o, beta);
  EXPECT_EQ(r.fit.beta, beta);
  EXPECT_LT(r.fit.summary.final_energy, r.fit.summary.initial_energy);
}

}  // namespace
}  // namespace glove
