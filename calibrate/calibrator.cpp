#include "calibrate/calibrator.h"

#include <optional>

#include "common/error.h"

namespace glove {

LevenbergMarquardtOptions CalibrationOptions::default_solver_options() {
  LevenbergMarquardtOptions o;
  o.initial_damping = 1e-2;
  o.max_iterations = 60;  // F = 40 runs are still improving β at 40 (glove bench calibration)
  // The energy is piecewise constant at the pixel scale: below ~1e-4 relative decrease the
  // steps only shuffle silhouette pixels.
  o.function_tolerance = 1e-4;
  o.max_consecutive_rejections = 6;
  // E_gold is a per-pixel mean (≈1e-6 at a good fit), so the solver's absolute scales shrink
  // with it: a damping floor far below the prior's diagonal, and no absolute gradient stop.
  o.damping.min_diagonal = 1e-12;
  o.gradient_tolerance = 0;
  // A frame's linearization renders 2(28 + K) + 1 tiles, an evaluation one: lengthening a good
  // step costs ~1/67 of another iteration, and the large-step Jacobian makes steps short.
  o.max_step_expansions = 3;
  return o;
}

CalibrationResult calibrate(const HandModel& model, std::span<const CalibrationFrame> frames,
                            const PosePrior& prior, const CalibrationOptions& options,
                            const Eigen::VectorXd& beta_init) {
  if (frames.empty()) throw Error("calibration", "no frames to calibrate on");
  const int w = frames[0].observed.width, h = frames[0].observed.height;
  for (const auto& f : frames) {
    if (f.observed.width != w || f.observed.height != h)
      throw Error(f.name, "all frames must have the same tile size");
    // A NaN start would draw nothing and leave that frame out of the fit without a word; an
    // infinite one would be clamped to its limit.
    check_pose_finite(f.initial_pose, f.name + " (initial pose)");
    check_model_hand(model, f.camera.handedness, f.name);
  }
  if (!beta_init.allFinite())
    throw Error("calibration", "the initial beta has a NaN or infinite entry");
  if (options.step_scales.empty())
    throw Error("calibration", "step_scales is empty; {1} is the paper's single scale");
  for (double s : options.step_scales)
    if (!(s > 0)) throw Error("calibration", "step_scales must be positive");
  const TileRenderer renderer(model.triangles(), model.triangle_parts(), w, h);
  LiftedEnergy energy(model, renderer, frames, prior, options.energy);
  CalibrationResult out;
  out.beta_initial = beta_init.size() ? beta_init : model.mean_shape();
  if (out.beta_initial.size() != model.num_shape_params())
    throw Error("calibration",
                "initial beta has " + std::to_string(out.beta_initial.size()) +
                    " entries, the model has K = " + std::to_string(model.num_shape_params()));
  energy.set_fixed_shape(out.beta_initial);
  for (const auto& f : frames) out.poses_initial.push_back(f.initial_pose);
  Eigen::VectorXd x = energy.pack(out.poses_initial, out.beta_initial);
  // The solver starts from the start point projected onto the box (eq. 10's Π); the initial
  // figures are of that point, so they match summary.initial_energy.
  x = x.cwiseMax(energy.lower_bounds()).cwiseMin(energy.upper_bounds());
  out.beta_initial = energy.beta(x);
  for (int f = 0; f < energy.num_frames(); ++f) out.poses_initial[f] = energy.pose(x, f);
  out.energies_initial = energy.frame_energies(x);
  for (size_t i = 0; i < options.step_scales.size(); ++i) {
    LiftedEnergyOptions eo = options.energy;
    eo.step_scale *= options.step_scales[i];
    std::optional<LiftedEnergy> scaled;
    if (options.step_scales[i] != 1.0) {
      scaled.emplace(model, renderer, frames, prior, eo);
      scaled->set_fixed_shape(out.beta_initial);
    }
    LiftedEnergy& e = scaled ? *scaled : energy;
    // Later runs continue the first one: what is left of the time budget, and a callback that
    // sees one iteration count and clock (not iteration 0 again).
    LevenbergMarquardtOptions so = options.solver;
    const int it0 = i == 0 ? 0 : out.summary.iterations;
    const double sec0 = i == 0 ? 0 : out.summary.seconds_total;
    if (i > 0 && so.time_budget_seconds > 0) {
      so.time_budget_seconds -= sec0;
      if (so.time_budget_seconds <= 0) break;
    }
    if (i > 0 && so.callback) {
      so.callback = [cb = options.solver.callback, it0, sec0](const IterationRecord& r) {
        if (r.iteration == 0) return true;
        IterationRecord shifted = r;
        shifted.iteration += it0;
        shifted.seconds += sec0;
        return cb(shifted);
      };
    }
    LevenbergMarquardtSummary s = solve_projected_lm(e, x, so);
    if (scaled) out.tiles_rendered += scaled->tiles_rendered();
    const bool stop = s.termination == TerminationReason::kUserAbort ||
                      s.termination == TerminationReason::kNonFiniteEnergy ||
                      s.termination == TerminationReason::kTimeBudget;
    if (i == 0)
      out.summary = std::move(s);
    else
      out.summary.append(s);
    if (stop) break;
  }
  out.beta = energy.beta(x);
  for (int f = 0; f < energy.num_frames(); ++f) out.poses.push_back(energy.pose(x, f));
  out.energies_final = energy.frame_energies(x);
  out.tiles_rendered += energy.tiles_rendered();
  return out;
}

}  // namespace glove
