#pragma once
// The whole fit of prepared frames, as `glove calibrate` and `glove eval real` run it
// (docs/calibrate.md, "The fitting pipeline"):
//   1. calibrate() from the frames' initial poses (coarse-to-fine steps by default), from
//      several shapes, the lowest lifted energy kept;
//   2. re-search every frame's pose with the fitted β (refine_pose: the global and the digit
//      search and a pose-only LM, from the fitted pose), calibrate() again from there, and keep
//      that fit when its lifted energy is lower: the initializer chose the fingers for β_mean;
//   3. polish every pose derivatively free (polish_pose) where the LM stopped on a silhouette
//      step, each kept only when its energy is lower.
// With calibration.energy.optimize_shape = false it is the same pipeline for a fixed shape:
// `glove eval real`'s template fit, so both fits get the same searches.
#include <functional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibrate/calibrator.h"
#include "calibrate/pose_init.h"

namespace glove {

struct PersonalizationOptions {
  // The LM at the paper's finite-difference steps, then at 1/2 and 1/4 of them, each from where
  // the last stopped: on hadjust-user1 the lifted energy 1.885e-3 -> 1.853e-3 and the depth MAE
  // 6.37 -> 6.07 mm against {1} alone, the IoU within ±0.006 per frame (docs/init.md).
  CalibrationOptions calibration = [] {
    CalibrationOptions c;
    c.step_scales = {1.0, 0.5, 0.25};
    return c;
  }();
  // Step 1 from several shapes, the lowest lifted energy kept: beta_init, then beta_init ± this
  // many SDs on each global component β_2..β_5 the model has (K = 5: 9 starts), each projected
  // onto the box. When a start other than the first is kept, step 2 runs from both it and start
  // 1's fit, and the lower LM energy after step 2 is kept (a tie keeps start 1's), so the result
  // is never above the one-start pipeline's before the polish. 0: beta_init alone, the paper's
  // one start. The LM ends where the pixel-step energy rejects its steps, and from β_mean it
  // ends early: on hadjust-user1 each of the eight other starts ended lower (1.745e-3 to
  // 1.787e-3 against 1.813e-3), their shapes up to 0.6 SD apart (docs/calibrate.md).
  double shape_start_sd = 1.0;
  // Step 2 (false: the first calibration is the result).
  bool reinit = true;
  // Rounds of polish_pose per frame in step 3 (0: off).
  int polish_rounds = 10;
  // Settings of the searches in steps 2 and 3 (refine_pose, polish_pose): their tile is the
  // frames', and their prior, λ and truncation are calibrate()'s, so every energy compared is
  // one energy.
  PoseInitOptions search;
  // Called with a line of progress ("re-init frame 3: ...", "polish frame 3: ..."), if set.
  std::function<void(const std::string&)> log;
};

struct PersonalizationResult {
  // The fit kept. When a shape start other than the first is kept, its summary (iterations,
  // steps, history) is start 1's run followed by the kept one's, and its start (beta_initial,
  // poses_initial, energies_initial) start 1's: β_init and the frames' poses. When the
  // re-initialized run is kept, its summary and its start are likewise step 1's followed by
  // step 2's, so a report shows the LM effort from the pipeline's start. energies_final and
  // summary.final_energy are the result's, after the polish (the LM's own last energies are
  // first_energy and reinit_energy).
  CalibrationResult fit;
  // Step 1's starts (before the projection), the lifted energy each one's calibrate() ended at,
  // and the index of the one whose path is the result (0: beta_init; ties keep the earlier).
  std::vector<Eigen::VectorXd> shape_starts;
  std::vector<double> shape_start_energies;
  int shape_start_kept = 0;
  // Step 2: whether it ran, whether its fit was kept, the lifted energy at the end of each
  // calibration (before the polish) and each one's LM iterations.
  bool reinit_run = false, reinit_kept = false;
  double first_energy = 0, reinit_energy = 0;
  int first_iterations = 0, reinit_iterations = 0;
  // The kept LM fit's lifted energy, before the polish.
  double lm_energy = 0;
  int polished_frames = 0;  // frames whose pose the polish changed
};

// Runs steps 1-3 on `frames` (tiles of one size with initial poses), from β = beta_init (β_mean
// when empty) and the shape starts around it. `names` name the frames in the log lines (frame
// numbers from 1 when empty). When step 1 ends on a non-finite start energy, a user abort or the
// time budget, that fit is the result. Throws glove::Error as calibrate() does.
//
// `glove calibrate`'s result from a program (apps/fit_args.cpp does this; the calibrate and
// eval real settings are RealEvalOptions{}'s): for each loaded frame, pose = initialize_pose(
// frame, model, model.mean_shape(), RealEvalOptions{}.init) and tile = prepare_calibration_frame(
// frame, pose, RealEvalOptions{}.tile); then personalize() with
// PersonalizationOptions{} whose `search` is RealEvalOptions{}.init. λ is read from
// calibration.energy.prior_weight here and from PoseInitOptions::prior_weight by the
// initializer: change both, or the initializer scores another energy than the fit.
PersonalizationResult personalize(const HandModel& model, std::span<const CalibrationFrame> frames,
                                  const PosePrior& prior, const PersonalizationOptions& options,
                                  const Eigen::VectorXd& beta_init = {},
                                  std::span<const std::string> names = {});

// Step 1's starts: beta_init (β_mean when empty), then beta_init - sd e_k and + sd e_k for
// k = 2..min(K, 5) (β_1 is the size, which the LM finds from any start). sd = 0: beta_init alone.
std::vector<Eigen::VectorXd> shape_starts(const HandModel& model, const Eigen::VectorXd& beta_init,
                                          double sd);

// Step 3 alone: polish_pose on every pose of `fit` with its β; energies_final follows. Logs a
// line per frame through options.log (named by `names` as in personalize()). Returns the number
// of poses it changed.
int polish_poses(CalibrationResult& fit, const HandModel& model,
                 std::span<const CalibrationFrame> frames, const PosePrior& prior,
                 const PersonalizationOptions& options, std::span<const std::string> names = {});

}  // namespace glove
