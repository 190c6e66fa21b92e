#include "calibrate/personalize.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <optional>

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

std::vector<Eigen::VectorXd> shape_starts(const HandModel& model, const Eigen::VectorXd& beta_init,
                                          double sd) {
  const Eigen::VectorXd b0 = beta_init.size() ? beta_init : model.mean_shape();
  std::vector<Eigen::VectorXd> starts = {b0};
  if (!(sd > 0)) return starts;
  const int global = std::min<int>(static_cast<int>(b0.size()), 5);
  for (int k = 1; k < global; ++k)
    for (const double s : {-sd, sd}) {
      starts.push_back(b0);
      starts.back()[k] += s;
    }
  return starts;
}

PersonalizationResult personalize(const HandModel& model, std::span<const CalibrationFrame> frames,
                                  const PosePrior& prior, const PersonalizationOptions& o,
                                  const Eigen::VectorXd& beta_init,
                                  std::span<const std::string> names) {
  auto log = [&](const std::string& s) {
    if (o.log) o.log(s);
  };
  PersonalizationResult r;
  // A start with no finite energy, a user abort or a spent time budget ends the pipeline there,
  // as it ends calibrate().
  const auto ends_pipeline = [](const CalibrationResult& c) {
    const TerminationReason t = c.summary.termination;
    return t == TerminationReason::kNonFiniteEnergy || t == TerminationReason::kUserAbort ||
           t == TerminationReason::kTimeBudget;
  };
  const auto t0 = std::chrono::steady_clock::now();
  r.shape_starts =
      shape_starts(model, beta_init, o.calibration.energy.optimize_shape ? o.shape_start_sd : 0.0);
  r.fit = calibrate(model, frames, prior, o.calibration, beta_init);
  std::optional<CalibrationResult> first_start;  // start 1's fit, set aside once another wins
  bool halted = false;                           // an abort or the time budget ended the starts
  r.lm_energy = r.fit.summary.final_energy;
  r.shape_start_energies = {r.lm_energy};
  if (ends_pipeline(r.fit)) return r;
  if (r.shape_starts.size() > 1)
    log("shape start 1 of " + std::to_string(r.shape_starts.size()) +
        " (beta_init): " + r.fit.summary.brief_report());
  for (size_t s = 1; s < r.shape_starts.size(); ++s) {
    // The starts share the time budget: each gets what the ones before left.
    CalibrationOptions co = o.calibration;
    if (co.solver.time_budget_seconds > 0) {
      co.solver.time_budget_seconds -=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (co.solver.time_budget_seconds <= 0) {
        halted = true;
        break;
      }
    }
    CalibrationResult c = calibrate(model, frames, prior, co, r.shape_starts[s]);
    const double e = c.summary.final_energy;
    r.shape_start_energies.push_back(e);
    char line[160];
    std::snprintf(line, sizeof line, "shape start %zu of %zu (beta_%d %+g SD): energy %.6g%s",
                  s + 1, r.shape_starts.size(), static_cast<int>((s + 1) / 2) + 1,
                  r.shape_starts[s][(s + 1) / 2] - r.shape_starts[0][(s + 1) / 2], e,
                  e < r.fit.summary.final_energy ? ", lowest so far" : "");
    log(line);
    halted = ends_pipeline(c) && c.summary.termination != TerminationReason::kNonFiniteEnergy;
    if (e < r.fit.summary.final_energy) {
      if (!first_start) first_start = std::move(r.fit);
      r.fit = std::move(c);
      r.shape_start_kept = static_cast<int>(s);
      r.lm_energy = e;
    }
    if (halted) break;
  }
  if (first_start) {
    // The result starts where the pipeline did (β_init, the frames' poses: a report's "before"
    // is the template), and its summary is start 1's run followed by the kept one's, as step 2
    // appends its run; the other starts' runs are in shape_start_energies alone.
    LevenbergMarquardtSummary both = first_start->summary;
    both.append(r.fit.summary);
    r.fit.summary = std::move(both);
    r.fit.beta_initial = first_start->beta_initial;
    r.fit.poses_initial = first_start->poses_initial;
    r.fit.energies_initial = first_start->energies_initial;
    r.fit.tiles_rendered += first_start->tiles_rendered;
  }
  if (halted || ends_pipeline(r.fit)) return r;
  // Step 2 on x.fit, the step-1 fit of one start: x's reinit fields and lm_energy follow.
  const auto reinit = [&](PersonalizationResult& x) {
    log("first fit: " + x.fit.summary.brief_report());
    const CalibrationResult& first = x.fit;
    const PoseInitOptions so = search_options(prior, o);
    std::vector<CalibrationFrame> re(frames.begin(), frames.end());
    for (size_t f = 0; f < re.size(); ++f) {
      PoseInitReport rep;
      re[f].initial_pose = refine_pose(frames[f], model, first.beta, first.poses[f], so, &rep);
      log(energy_line("re-init", frame_name(names, f), lifted(first.energies_final[f]), rep.energy,
                      seconds_text(rep.seconds)));
    }
    CalibrationResult second = calibrate(model, re, prior, o.calibration, first.beta);
    x.reinit_run = true;
    x.first_energy = first.summary.final_energy;
    x.reinit_energy = second.summary.final_energy;
    x.first_iterations = first.summary.iterations;
    x.reinit_iterations = second.summary.iterations;
    x.reinit_kept = x.reinit_energy < x.first_energy;
    log("re-initialized fit: " + second.summary.brief_report() +
        (x.reinit_kept ? "; kept" : "; the first kept"));
    if (x.reinit_kept) {
      LevenbergMarquardtSummary both = first.summary;
      both.append(second.summary);
      second.summary = std::move(both);
      second.beta_initial = first.beta_initial;
      second.poses_initial = first.poses_initial;
      second.energies_initial = first.energies_initial;
      second.tiles_rendered += first.tiles_rendered;
      x.fit = std::move(second);
      x.lm_energy = x.reinit_energy;
    }
  };
  if (o.reinit) {
    reinit(r);
    if (first_start) {
      // The re-search can move the energy more than the shape starts did (on the demo's frames
      // it takes E' from 4.7e-4 to 5e-5), so step 1's lowest is no promise of the lowest after
      // step 2: step 2 runs from start 1's fit too, and the lower of the two is kept (a tie keeps
      // start 1's). The pipeline so never ends above its one-start path before the polish.
      PersonalizationResult one;
      one.fit = std::move(*first_start);
      one.lm_energy = one.fit.summary.final_energy;
      log("step 2 again, from shape start 1's fit:");
      reinit(one);
      const bool keep_one = one.lm_energy <= r.lm_energy;
      char line[160];
      std::snprintf(
          line, sizeof line,
          "after step 2: shape start %d's path %.6g, shape start 1's %.6g; shape start %d's kept",
          r.shape_start_kept + 1, r.lm_energy, one.lm_energy,
          keep_one ? 1 : r.shape_start_kept + 1);
      log(line);
      if (keep_one) {
        one.shape_starts = std::move(r.shape_starts);
        one.shape_start_energies = std::move(r.shape_start_energies);
        one.shape_start_kept = 0;
        r = std::move(one);
      }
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
