#pragma once
// Shape calibration (paper Sec. 5-6): one shared β and a pose per frame, minimizing the lifted
// energy with the projected Levenberg-Marquardt.
#include <span>
#include <vector>

#include <Eigen/Core>

#include "calibrate/lifted_energy.h"

namespace glove {

struct CalibrationOptions {
  LiftedEnergyOptions energy;  // energy terms, finite-difference steps, β box
  LevenbergMarquardtOptions solver = default_solver_options();
  // Coarse to fine finite differences: the LM runs with energy.step_scale × each entry in turn,
  // each run from where the previous stopped (its own max_iterations each). The large steps
  // see past silhouette pixel steps from far; once they stop making progress, halved steps
  // resolve what they blur. {1}: the paper's single scale. A later run gets what is left of
  // solver.time_budget_seconds, its callback sees the iterations counted on from the first run,
  // and none runs after a user abort, a non-finite energy or the time budget.
  std::vector<double> step_scales = {1.0};
  // LevenbergMarquardtOptions{} changed where this energy needs it (reasons in calibrator.cpp):
  // initial_damping 1e-2, max_iterations 60, function_tolerance 1e-4,
  // max_consecutive_rejections 6, damping.min_diagonal 1e-12, gradient_tolerance 0,
  // max_step_expansions 3. The energy is piecewise constant at the pixel scale, so a good fit
  // usually ends in kTooManyRejections ("no progress") rather than by a tolerance:
  // summary.converged() is then false, and that is the normal end, not a failure.
  static LevenbergMarquardtOptions default_solver_options();
};

struct CalibrationResult {
  Eigen::VectorXd beta_initial, beta;  // K entries
  std::vector<Pose> poses_initial, poses;
  std::vector<LiftedEnergy::FrameEnergy> energies_initial, energies_final;
  // The runs' summaries combined: counts and times summed, initial energy of the first, final
  // energy, termination and damping of the last; history concatenated.
  LevenbergMarquardtSummary summary;
  long long tiles_rendered = 0;
};

// Calibrates `model` (its K) to `frames`, starting from β = beta_init (β_mean when empty) and
// each frame's initial_pose. The frames' tiles set the renderer's tile size. Throws glove::Error
// naming the frame (or "calibration") when the frames' tiles differ in size, a start pose has a
// NaN or infinite entry, a frame's camera names the other hand than the model's
// (check_model_hand), beta_init has the wrong size or a non-finite entry, or LiftedEnergy refuses
// a frame (a tile camera or an observed tile that break render/camera.h's and
// render/depth_image.h's conventions). Calls on separate threads may share the model and the
// prior (both are read only; PosePrior::default_prior() is built once, thread-safely); each call
// parallelizes itself with OpenMP (OMP_NUM_THREADS sets how many threads; on a machine busy with
// other work, fewer threads or OMP_WAIT_POLICY=passive can be faster, docs/architecture.md).
CalibrationResult calibrate(const HandModel& model, std::span<const CalibrationFrame> frames,
                            const PosePrior& prior, const CalibrationOptions& options = {},
                            const Eigen::VectorXd& beta_init = {});

}  // namespace glove
