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
  // λ ten times the default: the searches must score with the calibration's, not their own. One
  // shape start: the tests below but the last ones are about steps 2 and 3.
  PersonalizationOptions options() const {
    PersonalizationOptions o;
    o.shape_start_sd = 0;
    o.calibration.solver.max_iterations = 6;
    o.calibration.energy.prior_weight = 1e-6;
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
  // On this subject every step pays (measured: 2.81e-4 -> 1.98e-4 -> 1.84e-4): the re-search's
  // fit is kept and the polish lowers both frames.
  ASSERT_TRUE(r.reinit_kept);
  EXPECT_LT(r.reinit_energy, r.first_energy);
  EXPECT_EQ(r.lm_energy, r.reinit_energy);
  EXPECT_EQ(r.polished_frames, 2);
  EXPECT_LT(sum(r.fit.energies_final), r.lm_energy);
  EXPECT_NEAR(r.fit.summary.final_energy, sum(r.fit.energies_final), 1e-15);
  EXPECT_LT(r.fit.summary.final_energy, r.fit.summary.initial_energy);
  // The kept fit continues the first: its counts, tiles and start are both runs'.
  EXPECT_EQ(r.fit.summary.iterations, r.first_iterations + r.reinit_iterations);
  EXPECT_GT(r.fit.tiles_rendered, first.tiles_rendered);
  EXPECT_EQ(r.fit.summary.initial_energy, first.summary.initial_energy);
  for (size_t f = 0; f < 2; ++f) {
    EXPECT_EQ(r.fit.poses_initial[f], t.s.frames[f].initial_pose);
    EXPECT_EQ(r.fit.energies_initial[f].golden, first.energies_initial[f].golden);
  }
  // energies_final are the energy of (β, poses) as calibrate() scores it, with its λ.
  CalibrationOptions score = o.calibration;
  score.solver.max_iterations = 0;
  std::vector<CalibrationFrame> at = t.s.frames;
  for (size_t f = 0; f < 2; ++f) at[f].initial_pose = r.fit.poses[f];
  const CalibrationResult here = calibrate(t.model, at, prior, score, r.fit.beta);
  for (size_t f = 0; f < 2; ++f) {
    EXPECT_NEAR(here.energies_initial[f].golden, r.fit.energies_final[f].golden, 1e-12) << f;
    EXPECT_NEAR(here.energies_initial[f].prior, r.fit.energies_final[f].prior, 1e-15) << f;
  }
  // The log names the frames it was given.
  bool named = false;
  int polish_lines = 0;
  for (const std::string& s : lines) {
    named = named || s.rfind("re-init b:", 0) == 0;
    if (s.rfind("polish a:", 0) == 0 || s.rfind("polish b:", 0) == 0) {
      ++polish_lines;
      EXPECT_NE(s.find(", kept,"), std::string::npos) << s;  // both frames were lowered
    }
  }
  EXPECT_TRUE(named);
  EXPECT_EQ(polish_lines, 2);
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

// A re-search that finds nothing better ties the first fit's energy: the first is kept, and the
// result is calibrate()'s alone (no second run appended to its summary or its tile count).
TEST(Personalize, ATieKeepsTheFirstFit) {
  const Small t;
  const PosePrior& prior = PosePrior::default_prior();
  PersonalizationOptions o = t.options();
  o.calibration.solver.max_iterations = 0;  // both calibrations score their start
  o.search.global_rounds = 0;               // and the re-search returns the pose it is given
  o.search.digit_rounds = 0;
  o.search.lm_iterations = 0;
  o.polish_rounds = 0;
  const PersonalizationResult r = personalize(t.model, t.s.frames, prior, o);
  const CalibrationResult c = calibrate(t.model, t.s.frames, prior, o.calibration);
  ASSERT_TRUE(r.reinit_run);
  EXPECT_EQ(r.reinit_energy, r.first_energy);
  EXPECT_FALSE(r.reinit_kept);
  EXPECT_EQ(r.fit.tiles_rendered, c.tiles_rendered);
  EXPECT_EQ(r.fit.summary.history.size(), c.summary.history.size());
  EXPECT_EQ(r.fit.summary.final_energy, c.summary.final_energy);
}

// The polish keeps a pose only when strictly lower: polishing its own converged result again
// changes nothing and counts no frame.
TEST(Personalize, APolishedPoseThatCannotBeLoweredIsNotCounted) {
  const Small t;
  const PosePrior& prior = PosePrior::default_prior();
  PersonalizationOptions o = t.options();
  o.polish_rounds = 200;  // to where no move lowers the energy
  CalibrationResult fit = calibrate(t.model, t.s.frames, prior, o.calibration);
  const int first = polish_poses(fit, t.model, t.s.frames, prior, o);
  EXPECT_GT(first, 0);
  const std::vector<Pose> poses = fit.poses;
  const std::vector<LiftedEnergy::FrameEnergy> energies = fit.energies_final;
  std::vector<std::string> lines;
  o.log = [&](const std::string& s) { lines.push_back(s); };
  EXPECT_EQ(polish_poses(fit, t.model, t.s.frames, prior, o), 0);
  for (size_t f = 0; f < 2; ++f) {
    EXPECT_EQ(fit.poses[f], poses[f]) << f;
    EXPECT_EQ(fit.energies_final[f].golden, energies[f].golden) << f;
  }
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_NE(lines[0].find("not lower"), std::string::npos) << lines[0];
}

// A first fit that ends on a user abort is the result: no re-search, no polish.
TEST(Personalize, AnAbortedFirstFitEndsThePipeline) {
  const Small t;
  PersonalizationOptions o = t.options();
  o.calibration.solver.callback = [](const IterationRecord& rec) { return rec.iteration < 2; };
  const PersonalizationResult r = personalize(t.model, t.s.frames, PosePrior::default_prior(), o);
  EXPECT_EQ(r.fit.summary.termination, TerminationReason::kUserAbort);
  EXPECT_FALSE(r.reinit_run);
  EXPECT_EQ(r.polished_frames, 0);
  EXPECT_EQ(r.fit.summary.iterations, 2);
}

// A first fit that spends the time budget ends the pipeline too: the budget is the pipeline's.
TEST(Personalize, ASpentTimeBudgetEndsThePipeline) {
  const Small t;
  PersonalizationOptions o = t.options();
  o.calibration.solver.time_budget_seconds = 1e-9;
  const PersonalizationResult r = personalize(t.model, t.s.frames, PosePrior::default_prior(), o);
  EXPECT_EQ(r.fit.summary.termination, TerminationReason::kTimeBudget);
  EXPECT_FALSE(r.reinit_run);
  EXPECT_EQ(r.polished_frames, 0);
}

// eval real's template fit: the same pipeline with the shape held.
TEST(Personalize, AFixedShapeStaysFixedThroughEveryStep) {
  const Small t;
  const PosePrior& prior = PosePrior::default_prior();
  PersonalizationOptions o = t.options();
  o.calibration.energy.optimize_shape = false;
  const Eigen::VectorXd beta = Eigen::Vector2d(1.03, 0.4);
  o.shape_start_sd = 1;  // no shape to start elsewhere: one start
  const PersonalizationResult r = personalize(t.model, t.s.frames, prior, o, beta);
  EXPECT_EQ(r.fit.beta, beta);
  EXPECT_LT(r.fit.summary.final_energy, r.fit.summary.initial_energy);
  ASSERT_EQ(r.shape_starts.size(), 1u);
  EXPECT_EQ(r.shape_starts[0], beta);
}

// With step 2, the path from the lowest step-1 start competes with start 1's own: the result is
// never above the one-start pipeline's LM energy, and equals it when start 1's path is kept.
TEST(Personalize, ShapeStartsNeverEndAboveTheOneStartPipeline) {
  const Small t;
  const PosePrior& prior = PosePrior::default_prior();
  PersonalizationOptions o = t.options();
  o.polish_rounds = 0;
  const PersonalizationResult one = personalize(t.model, t.s.frames, prior, o);
  o.shape_start_sd = 1;
  std::vector<std::string> lines;
  o.log = [&](const std::string& s) { lines.push_back(s); };
  const PersonalizationResult r = personalize(t.model, t.s.frames, prior, o);
  ASSERT_EQ(r.shape_start_energies.size(), 3u);
  std::printf("one start %.6e; shape starts %.6e %.6e %.6e -> %.6e, kept %d\n", one.lm_energy,
              r.shape_start_energies[0], r.shape_start_energies[1], r.shape_start_energies[2],
              r.lm_energy, r.shape_start_kept);
  EXPECT_LE(r.lm_energy, one.lm_energy);
  EXPECT_TRUE(r.reinit_run);
  if (r.shape_start_kept == 0) {
    EXPECT_EQ(r.fit.beta, one.fit.beta);
    EXPECT_EQ(r.lm_energy, one.lm_energy);
  } else {
    EXPECT_LT(r.lm_energy, one.lm_energy);
  }
  // Step 1's lowest is a moved start here, so step 2 ran twice and said which path won (start
  // 1's, measured: its re-search ends lower).
  bool both = false;
  for (const std::string& s : lines) both = both || s.rfind("after step 2: ", 0) == 0;
  EXPECT_TRUE(both);
}

TEST(Personalize, ShapeStartsMoveEachGlobalComponentBothWays) {
  const HandModel k5 = HandModel::load_default(5), k25 = HandModel::load_default(25);
  const std::vector<Eigen::VectorXd> s = shape_starts(k5, {}, 1.5);
  ASSERT_EQ(s.size(), 9u);
  EXPECT_EQ(s[0], k5.mean_shape());
  for (int k = 1; k < 5; ++k)
    for (int side = 0; side < 2; ++side) {
      Eigen::VectorXd want = k5.mean_shape();
      want[k] += side == 0 ? -1.5 : 1.5;
      EXPECT_EQ(s[size_t(2 * k - 1 + side)], want) << k << " " << side;
    }
  // The local components (K > 5) keep the start's value: 9 starts at K = 25 too.
  const Eigen::VectorXd b = Eigen::VectorXd::Constant(25, 0.25);
  const std::vector<Eigen::VectorXd> l = shape_starts(k25, b, 1);
  ASSERT_EQ(l.size(), 9u);
  for (const Eigen::VectorXd& x : l) EXPECT_EQ(x.tail(20), b.tail(20));
  EXPECT_EQ(l[8][4], 1.25);
  EXPECT_EQ(shape_starts(k5, {}, 0).size(), 1u);
  EXPECT_EQ(shape_starts(HandModel::load_default(1), {}, 1).size(), 1u);
}

// Step 1 from β_mean and from β_2 -/+ 1 SD: each start's energy is what calibrate() from it
// gives, and the lowest one's fit is kept.
TEST(Personalize, ShapeStartsKeepTheLowestEnergy) {
  const Small t;
  const PosePrior& prior = PosePrior::default_prior();
  PersonalizationOptions o = t.options();
  o.shape_start_sd = 1;
  o.reinit = false;
  o.polish_rounds = 0;
  std::vector<std::string> lines;
  o.log = [&](const std::string& s) { lines.push_back(s); };
  const PersonalizationResult r = personalize(t.model, t.s.frames, prior, o);
  ASSERT_EQ(r.shape_starts.size(), 3u);
  ASSERT_EQ(r.shape_start_energies.size(), 3u);
  size_t lowest = 0;
  for (size_t s = 0; s < 3; ++s) {
    const CalibrationResult c =
        calibrate(t.model, t.s.frames, prior, o.calibration, r.shape_starts[s]);
    EXPECT_EQ(r.shape_start_energies[s], c.summary.final_energy) << s;
    if (c.summary.final_energy < r.shape_start_energies[lowest]) lowest = s;
  }
  std::printf("shape starts: %.6e %.6e %.6e, kept %d\n", r.shape_start_energies[0],
              r.shape_start_energies[1], r.shape_start_energies[2], r.shape_start_kept);
  // The starts end apart here, so which is kept is a real choice.
  EXPECT_NE(r.shape_start_energies[0], r.shape_start_energies[1]);
  EXPECT_EQ(r.shape_start_kept, static_cast<int>(lowest));
  EXPECT_EQ(r.fit.summary.final_energy, r.shape_start_energies[lowest]);
  EXPECT_EQ(r.lm_energy, r.shape_start_energies[lowest]);
  const CalibrationResult kept =
      calibrate(t.model, t.s.frames, prior, o.calibration, r.shape_starts[lowest]);
  EXPECT_EQ(r.fit.beta, kept.beta);
  for (size_t f = 0; f < 2; ++f) EXPECT_EQ(r.fit.poses[f], kept.poses[f]);
  // The result starts where the pipeline did, and its summary is start 1's run and the kept one.
  ASSERT_NE(lowest, 0u) << "on this subject a moved start ends lower (measured)";
  const CalibrationResult one = calibrate(t.model, t.s.frames, prior, o.calibration);
  EXPECT_EQ(r.fit.beta_initial, t.model.mean_shape());
  EXPECT_EQ(r.fit.summary.initial_energy, one.summary.initial_energy);
  EXPECT_EQ(r.fit.summary.iterations, one.summary.iterations + kept.summary.iterations);
  EXPECT_EQ(r.fit.tiles_rendered, one.tiles_rendered + kept.tiles_rendered);
  for (size_t f = 0; f < 2; ++f) {
    EXPECT_EQ(r.fit.poses_initial[f], t.s.frames[f].initial_pose);
    EXPECT_EQ(r.fit.energies_initial[f].golden, one.energies_initial[f].golden);
  }
  EXPECT_EQ(r.shape_starts[1][1], t.model.mean_shape()[1] - 1);
  EXPECT_EQ(r.shape_starts[2][1], t.model.mean_shape()[1] + 1);
  // A line per start.
  int start_lines = 0;
  for (const std::string& s : lines) start_lines += s.rfind("shape start ", 0) == 0;
  EXPECT_EQ(start_lines, 3);
}

}  // namespace
}  // namespace glove
