#include "calibrate/personalize.h"

#include <chrono>
#include <cstdio>

namespace glove {
namespace {

// The searches score with calibrate()'s prior, λ and truncation, so their energies compare with
// the fit's.
PoseInitOptions search_options(const PosePrior& prior, const PersonalizationOptions& o) {
  PoseInitOptions s = o.search;
  s.prior = &prior;
  s.prior_weight = o.calibration.energy.prior_weight;
  s.golden = o.calibration.energy.golden;
  return s;
}

double lifted(const LiftedEnergy::FrameEnergy& e) { return e.golden + e.prior; }

std::string frame_name(std::span<const std::string> names, size_t f) {
  return f < names.size() ? names[f] : "frame " + std::to_string(f + 1);
}

// "<step> <frame>: energy <before> -> <after> (<change> %)<tail>": one frame's progress line.
std::string energy_line(const char* step, const std::string& frame, double before, double after,
                        const std::string& tail) {
  char line[256];
  std::snprintf(line, sizeof line, "%s %s: energy %.6g -> %.6g (%+.2f %%)%s", step, frame.c_str(),
                before, after, 100.0 * (after - before) / before, tail.c_str());
  return line;
}

std::string seconds_text(double s) {
  char t[32];
  std::snprintf(t, sizeof t, ", %.2f s", s);
  return t;
}

}  // namespace

int polish_poses(CalibrationResult& fit, const HandModel& model,
                 std::span<const CalibrationFrame> frames, const PosePrior& prior,
                 const PersonalizationOptions& o, std::span<const std::string> names) {
  if (o.polish_rounds <= 0) return 0;
  const PoseInitOptions po = search_options(prior, o);
  int changed = 0;
  for (size_t f = 0; f < frames.size(); ++f) {
    const auto t0 = std::chrono::steady_clock::now();
    const double before = lifted(fit.energies_final[f]);
    double e = 0;
    const Pose p = polish_pose(frames[f], model, fit.beta, fit.poses[f], o.polish_rounds, po, &e);
    // Kept only when strictly lower; never over a frame whose energy is not finite.
    const bool kept = e < before;
    if (o.log)
      o.log(energy_line(
          "polish", frame_name(names, f), before, e,
          (kept ? ", kept" : ", not lower") +
              seconds_text(
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count())));
    if (!kept) continue;
    const double pri = po.prior_weight * prior.energy(p);
    fit.poses[f] = p;
    fit.energies_final[f] = {e - pri, pri};
    ++changed;
  }
  return changed;
}

PersonalizationResult personalize(const HandModel& model, std::span<const CalibrationFrame> frames,
                                  const PosePrior& prior, const PersonalizationOptions& o,
                                  const Eigen::VectorXd& beta_init,
                                  std::span<const std::string> names) {
  auto log = [&](const std::string& s) {
    if (o.log) o.log(s);
  };
  PersonalizationResult r;
  r.fit = calibrate(model, frames, prior, o.calibration, beta_init);
  r.lm_energy = r.fit.summary.final_energy;
  // A start with no finite energy, a user abort or a spent time budget ends the pipeline there,
  // as it ends calibrate().
  const TerminationReason t = r.fit.summary.termination;
  if (t == TerminationReason::kNonFiniteEnergy || t == TerminationReason::kUserAbort ||
      t == TerminationReason::kTimeBudget)
    return r;
  if (o.reinit) {
    log("first fit: " + r.fit.summary.brief_report());
    const CalibrationResult& first = r.fit;
    const PoseInitOptions so = search_options(prior, o);
    std::vector<CalibrationFrame> re(frames.begin(), frames.end());
    for (size_t f = 0; f < re.size(); ++f) {
      PoseInitReport rep;
      re[f].initial_pose = refine_pose(frames[f], model, first.beta, first.poses[f], so, &rep);
      log(energy_line("re-init", frame_name(names, f), lifted(first.energies_final[f]), rep.energy,
                      seconds_text(rep.seconds)));
    }
    CalibrationResult second = calibrate(model, re, prior, o.calibration, first.beta);
    r.reinit_run = true;
    r.first_energy = first.summary.final_energy;
    r.reinit_energy = second.summary.final_energy;
    r.first_iterations = first.summary.iterations;
    r.reinit_iterations = second.summary.iterations;
    r.reinit_kept = r.reinit_energy < r.first_energy;
    log("re-initialized fit: " + second.summary.brief_report() +
        (r.reinit_kept ? "; kept" : "; the first kept"));
    if (r.reinit_kept) {
      LevenbergMarquardtSummary both = first.summary;
      both.append(second.summary);
      second.summary = std::move(both);
      second.beta_initial = first.beta_initial;
      second.poses_initial = first.poses_initial;
      second.energies_initial = first.energies_initial;
      second.tiles_rendered += first.tiles_rendered;
      r.fit = std::move(second);
      r.lm_energy = r.reinit_energy;
    }
  }
  r.polished_frames = polish_poses(r.fit, model, frames, prior, o, names);
  if (r.polished_frames > 0) {
    r.fit.summary.final_energy = 0;
    for (const auto& e : r.fit.energies_final) r.fit.summary.final_energy += lifted(e);
  }
  if (o.polish_rounds > 0)
    log("polish: " + std::to_string(r.polished_frames) + " of " + std::to_string(frames.size()) +
        " poses lowered");
  return r;
}

}  // namespace glove
