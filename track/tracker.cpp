#include "track/tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "calibrate/calibrator.h"
#include "common/error.h"
#include "common/limits.h"
#include "common/option_checks.h"

namespace glove {
namespace {

using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

PoseInitOptions default_refinement_options() {
  PoseInitOptions o;
  o.digit_rounds = 1;
  o.global_rounds = 0;
  o.global_branches = 0;
  o.lm_iterations = 5;
  return o;
}

PoseInitOptions default_tracker_init_options() {
  PoseInitOptions o;
  o.restarts = 2;
  return o;
}

Tracker::Tracker(const HandModel& model, const Eigen::VectorXd& beta, const PosePrior& prior,
                 const TrackerOptions& options)
    : model_(model),
      beta_(beta),
      prior_(prior),
      options_((check_options(options), options)),  // before the renderer takes the tile
      renderer_(model.triangles(), {}, options.tile, options.tile) {
  if (beta.size() != model.num_shape_params())
    throw Error("tracker", "beta has " + std::to_string(beta.size()) + " entries, the model K = " +
                               std::to_string(model.num_shape_params()));
  if (!beta.allFinite()) throw Error("tracker", "beta has a NaN or infinite entry");
}

void check_options(const TrackerOptions& o, const std::string& what) {
  // A NaN factor or floor fails every comparison: the lost and suspect tests would never fire,
  // silently.
  const OptionChecks c(what, "TrackerOptions");
  const double inf = std::numeric_limits<double>::infinity();
  c.count(o.tile, 8, kMaxImageSide, "tile");
  c.count(o.max_iterations, 1, 1 << 16, "max_iterations");
  c.number(o.function_tolerance, 0, inf, "function_tolerance");
  c.number(o.prior_weight, 0, 1e30, "prior_weight");
  c.number(o.lost_factor, -inf, inf, "lost_factor");
  c.number(o.lost_floor, 0, inf, "lost_floor");
  c.count(o.lost_window, 1, 1 << 20, "lost_window");
  c.number(o.refine_factor, -inf, inf, "refine_factor");
  c.count(o.refine_every, 0, 1 << 30, "refine_every");
  // Their own λ is replaced by prior_weight (checked above) when they run.
  PoseInitOptions refinement = o.refinement, init = o.init;
  refinement.prior_weight = init.prior_weight = o.prior_weight;
  check_options(refinement, what + " (TrackerOptions::refinement)");
  check_options(init, what + " (TrackerOptions::init)");
  check_options(o.preparation.segmentation, what);
  // The fit, the refinement and the initializer are compared by their energies (keep the lower,
  // the lost test's median): all three must truncate the residuals alike.
  if (!(o.init.golden.truncation == o.refinement.golden.truncation))
    c.fail(o.init.golden.truncation, "init.golden.truncation",
           "not refinement.golden.truncation, and the tracker compares their energies");
}

void Tracker::reset() {
  previous_.reset();
  recent_golden_.clear();
  frames_since_refine_ = 0;
}

TrackedFrame Tracker::fit(const LoadedFrame& frame, const Pose& start) const {
  TrackedFrame out;
  out.name = frame.name;
  const Pose p0 = project_pose(start);
  out.tile = prepare_calibration_frame(frame, p0, options_.tile, options_.preparation);
  LiftedEnergyOptions eo;
  eo.prior_weight = options_.prior_weight;
  eo.golden = options_.refinement.golden;  // = init.golden (check_options): energies compared
  eo.optimize_shape = false;
  LiftedEnergy energy(model_, renderer_, std::span(&out.tile, 1), prior_, eo);
  energy.set_fixed_shape(beta_);
  Eigen::VectorXd x = energy.pack(std::span(&p0, 1), beta_);
  LevenbergMarquardtOptions lm = CalibrationOptions::default_solver_options();
  lm.max_iterations = options_.max_iterations;
  lm.function_tolerance = options_.function_tolerance;
  lm.record_history = false;
  const LevenbergMarquardtSummary s = solve_projected_lm(energy, x, lm);
  out.pose = energy.pose(x, 0);
  const LiftedEnergy::FrameEnergy e = energy.frame_energies(x)[0];
  out.golden = e.golden;
  out.prior = e.prior;
  out.iterations = s.iterations;
  return out;
}

TrackedFrame Tracker::step(const LoadedFrame& frame) {
  const Clock::time_point t0 = Clock::now();
  check_loaded_frame(frame);
  check_model_hand(model_, frame.camera.handedness, frame.name);
  auto initialized_fit = [&] {
    // The initializer scores with the tracker's own prior and weight, as the refinement does.
    PoseInitOptions io = options_.init;
    io.prior = &prior_;
    io.prior_weight = options_.prior_weight;
    TrackedFrame f = fit(frame, initialize_pose(frame, model_, beta_, io));
    f.initialized = true;
    return f;
  };
  TrackedFrame out;
  if (frame.initial_pose)
    out = fit(frame, *frame.initial_pose);
  else if (options_.temporal_coherence && previous_)
    out = fit(frame, *previous_);
  else
    out = initialized_fit();
  const bool have_reference = !out.initialized && !recent_golden_.empty();
  const double reference = have_reference ? median(recent_golden_) : 0;
  out.reference_golden = reference;
  // Suspect track: worse than the frames before. A local search from the fitted pose.
  const bool suspect =
      have_reference && options_.refine_factor > 0 &&
      out.golden > std::max(options_.lost_floor, options_.refine_factor * reference);
  const bool periodic = !out.initialized && options_.refine_every > 0 &&
                        frames_since_refine_ + 1 >= options_.refine_every;
  if (suspect || periodic) {
    PoseInitOptions io = options_.refinement;
    io.prior = &prior_;
    io.prior_weight = options_.prior_weight;
    PoseInitReport report;
    const Pose p = refine_pose(out.tile, model_, beta_, out.pose, io, &report);
    if (report.energy < out.golden + out.prior) {
      out.pose = p;
      out.golden = report.golden;
      out.prior = report.energy - report.golden;
    }
    out.refined = true;
  }
  frames_since_refine_ = out.refined ? 0 : frames_since_refine_ + 1;
  // Lost track: far worse than the frames before. The initializer's fit replaces it only when
  // it explains the frame better.
  if (have_reference && options_.lost_factor > 0 &&
      out.golden > std::max(options_.lost_floor, options_.lost_factor * reference)) {
    TrackedFrame again = initialized_fit();
    const bool refined = out.refined;  // the refinement ran on this frame either way
    if (again.golden + again.prior < out.golden + out.prior) out = std::move(again);
    out.refined = refined;
    out.reference_golden = reference;
    out.lost = true;
  }
  previous_ = out.pose;
  recent_golden_.push_back(out.golden);
  if (static_cast<int>(recent_golden_.size()) > std::max(1, options_.lost_window))
    recent_golden_.erase(recent_golden_.begin());
  out.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return out;
}

TrackingInputReport check_tracking_inputs(const HandModel& model, const Eigen::VectorXd& beta,
                                          std::span<const LoadedFrame> frames,
                                          const TrackerOptions& options,
                                          const std::string& source) {
  TrackingInputReport report;
  LabelImage previous;  // one mask held at a time, not the sequence's
  for (size_t i = 0; i < frames.size(); ++i) {
    const LoadedFrame& f = frames[i];
    PreparedImage image = prepare_image(f, options.preparation);
    if (i > 0)  // frames of other sizes are not compared (per-frame intrinsics)
      report.consecutive_mask_iou.push_back(previous.width == image.mask.width &&
                                                    previous.height == image.mask.height
                                                ? mask_iou(previous, image.mask)
                                                : std::numeric_limits<double>::quiet_NaN());
    const CalibrationFrame tile =
        prepare_calibration_frame(f, image, f.initial_pose.value_or(rest_pose()), options.tile);
    if (f.initial_pose) check_pose_sees_hand(f, tile, model, beta, *f.initial_pose, source);
    previous = std::move(image.mask);
  }
  return report;
}

namespace {
std::vector<double> compared(const std::vector<double>& v) {
  std::vector<double> c;
  for (const double x : v)
    if (std::isfinite(x)) c.push_back(x);
  return c;
}
}  // namespace

double TrackingInputReport::min_iou() const {
  const std::vector<double> c = compared(consecutive_mask_iou);
  return c.empty() ? std::numeric_limits<double>::quiet_NaN()
                   : *std::min_element(c.begin(), c.end());
}

double TrackingInputReport::median_iou() const {
  const std::vector<double> c = compared(consecutive_mask_iou);
  return c.empty() ? std::numeric_limits<double>::quiet_NaN() : median(c);
}

std::string not_a_sequence_warning(std::span<const LoadedFrame> frames,
                                   const TrackingInputReport& input, bool temporal_coherence) {
  if (input.consecutive_mask_iou.size() + 1 != frames.size() && !frames.empty())
    throw Error("not_a_sequence_warning",
                "the report has " + std::to_string(input.consecutive_mask_iou.size()) +
                    " pairs for " + std::to_string(frames.size()) + " frames");
  if (!temporal_coherence) return "";
  int followed = 0, below = 0;
  size_t lowest = 0;
  for (size_t i = 0; i < input.consecutive_mask_iou.size(); ++i) {
    const double v = input.consecutive_mask_iou[i];
    if (frames[i + 1].initial_pose || !std::isfinite(v)) continue;
    ++followed;
    if (v >= kSequenceMaskIou) continue;
    if (below++ == 0 || v < input.consecutive_mask_iou[lowest]) lowest = i;
  }
  if (followed == 0 || 2 * below <= followed) return "";
  char iou[32];
  std::snprintf(iou, sizeof iou, "%.2f", input.consecutive_mask_iou[lowest]);
  return std::to_string(below) + " of the " + std::to_string(followed) +
         (followed == 1 ? " frame" : " frames") + " tracked from the previous frame's pose " +
         (below == 1 ? "shares less than half of its" : "share less than half of their") +
         " hand pixels with it (mask IoU; lowest " + iou + ", " + frames[lowest].name + " to " +
         frames[lowest + 1].name +
         "): the frames do not look like a sequence, and most start far from their hand. "
         "Unrelated frames are tracked better with --independent (docs/track.md).";
}

TrackingResult track_sequence(const HandModel& model, const Eigen::VectorXd& beta,
                              std::span<const LoadedFrame> frames, const PosePrior& prior,
                              const TrackerOptions& options,
                              const std::function<void(int, const TrackedFrame&)>& progress) {
  if (frames.empty()) throw Error("tracking", "no frames to track");
  const Clock::time_point t0 = Clock::now();
  Tracker tracker(model, beta, prior, options);
  TrackingResult r;
  for (size_t i = 0; i < frames.size(); ++i) {
    r.frames.push_back(tracker.step(frames[i]));
    r.reinitializations += r.frames.back().lost;
    r.refinements += r.frames.back().refined;
    if (progress) progress(static_cast<int>(i), r.frames.back());
    if (!options.keep_tiles) r.frames.back().tile = CalibrationFrame{};
  }
  r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return r;
}

}  // namespace glove
