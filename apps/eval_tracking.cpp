// glove eval tracking: the paper's template-vs-personalized tracking experiment on synthetic
// subjects with ground truth (issue 5, §4; track/tracking_experiment.h, docs/track.md).
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/output.h"
#include "common/error.h"
#include "report/tracking_report.h"
#include "track/tracking_experiment.h"

namespace glove::cli {
namespace {

struct EvalTrackingArgs {
  TrackingExperimentOptions options;
  std::string out = "tracking-out";
  bool no_oracle = false;
};

void run_eval_tracking(EvalTrackingArgs a) {
  check_output_dir(a.out, {},
                   {"metrics.json", "report.html", "marker_curves.png", "part_accuracy.png"});
  TrackingExperimentOptions& o = a.options;
  o.oracle = !a.no_oracle;
  if (o.calibration_frames > o.frames)
    throw Error("--calibration-frames", std::to_string(o.calibration_frames) +
                                            " is more than the " + std::to_string(o.frames) +
                                            " frames per subject (--frames)");
  for (size_t i = 0; i < o.part_K.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (o.part_K[j] == o.part_K[i])
        throw Error("--part-K", std::to_string(o.part_K[i]) + " is given twice");
  o.log = [](const std::string& s) {
    std::fprintf(stderr, "%s\n", s.c_str());
    std::fflush(stderr);
  };
  std::printf(
      "Tracking experiment: %d subject%s x %d frames, seed %llu, tracker tile %d, "
      "calibration on F = %d frames at %d^2\n",
      o.subjects, o.subjects == 1 ? "" : "s", o.frames, (unsigned long long)o.seed, o.tracker.tile,
      o.calibration_frames, o.calibration_tile);
  const TrackingExperimentResult r = run_tracking_experiment(PosePrior::default_prior(), o);
  nlohmann::json settings = nlohmann::json::object();
  std::printf("%-8s %18s %14s %14s %10s %8s %8s\n", "setting", "marker_mean_mm", "held_out_mm",
              "part_accuracy", "frames/s", "refined", "re-init");
  for (const PooledSetting& p : r.pooled) {
    std::printf("%-8s %18.2f %14.2f %14.4f %10.1f %8d %8d\n", p.setting.c_str(), p.marker_mean_mm,
                p.marker_held_out_mean_mm, p.part_accuracy, p.frames_per_second, p.refinements,
                p.reinitializations);
    settings[p.setting] = {{"marker_mean_mm", p.marker_mean_mm},
                           {"marker_held_out_mean_mm", p.marker_held_out_mean_mm},
                           {"part_accuracy", p.part_accuracy},
                           {"frames_per_second", p.frames_per_second},
                           {"reinitializations", p.reinitializations},
                           {"refinements", p.refinements},
                           {"d_mm", p.d_mm},
                           {"fraction_below", p.fraction}};
  }
  nlohmann::json subjects = nlohmann::json::array();
  for (const SubjectTracking& st : r.subjects) {
    nlohmann::json runs = nlohmann::json::object();
    for (const TrackingRun& run : st.runs)
      runs[run.setting] = {
          {"K", run.K},
          {"beta", std::vector<double>(run.beta.data(), run.beta.data() + run.beta.size())},
          {"frames", run.frames.size()},
          {"marker_mean_mm", run.markers.mean_m * 1000},
          {"marker_held_out_mean_mm", run.markers.held_out_mean_m * 1000},
          {"part_accuracy", run.parts.accuracy()},
          {"frames_per_second", run.frames_per_second()},
          {"reinitializations", run.reinitializations},
          {"refinements", run.refinements}};
    subjects.push_back(
        {{"beta_gt", std::vector<double>(st.beta_gt.data(), st.beta_gt.data() + st.beta_gt.size())},
         {"runs", runs}});
  }
  nlohmann::json targets = nlohmann::json::object();
  const PooledSetting *s3 = r.setting("S3"), *s4 = r.setting("S4");
  if (s3 && s4 && s3->marker_mean_mm > 0) {
    const double ratio = s4->marker_mean_mm / s3->marker_mean_mm;
    targets["S4_over_S3_marker_error"] = ratio;
    targets["S4_marker_error_le_0.7x_template"] = ratio <= 0.7;
    std::printf("S4 / S3 mean marker error: %.3f (target <= 0.7)\n", ratio);
    if (s3->marker_held_out_mean_mm > 0) {
      // The same ratio without the frames the markers were fitted on (not the paper's target).
      const double held = s4->marker_held_out_mean_mm / s3->marker_held_out_mean_mm;
      targets["S4_over_S3_held_out_marker_error"] = held;
      std::printf("S4 / S3 on held-out frames only: %.3f\n", held);
    }
  }
  std::vector<double> acc;
  for (int K = 1; K <= 5; ++K) {
    const PooledSetting* p = r.setting(K == 5 ? std::string("S4") : "K" + std::to_string(K));
    if (p) acc.push_back(p->part_accuracy);
  }
  if (acc.size() >= 2) {
    bool rising = true;
    for (size_t i = 1; i < acc.size(); ++i) rising = rising && acc[i] >= acc[i - 1];
    targets["part_accuracy_by_K"] = acc;
    targets["part_accuracy_rises_with_K"] = rising;
    std::printf("part accuracy by K:");
    for (double v : acc) std::printf(" %.4f", v);
    std::printf(" (%s)\n", rising ? "rising" : "not monotone");
  }
  nlohmann::json m = {{"subjects", o.subjects},
                      {"frames", o.frames},
                      {"seed", o.seed},
                      {"calibration_frames", o.calibration_frames},
                      {"calibration_rounds", o.calibration_rounds},
                      {"calibration_tile", o.calibration_tile},
                      {"part_K", o.part_K},
                      {"oracle", o.oracle},
                      {"independent_stride", o.independent_stride},
                      {"tracker_tile", o.tracker.tile},
                      {"marker_names", r.marker_names},
                      {"marker_fraction", o.marker_fraction},
                      {"seconds", r.seconds},
                      {"settings", settings},
                      {"targets", targets},
                      {"per_subject", subjects}};
  begin_output_dir(a.out, "metrics.json");
  write_tracking_report(a.out, r, {{"targets", targets}, {"seconds", r.seconds}});
  write_json(a.out + "/metrics.json", m);
  std::printf("%.1f s; wrote %s/metrics.json, marker_curves.png, part_accuracy.png, report.html\n",
              r.seconds, a.out.c_str());
}

}  // namespace

void add_eval_tracking_subcommand(CLI::App& eval) {
  auto a = std::make_shared<EvalTrackingArgs>();
  TrackingExperimentOptions& o = a->options;
  auto* c = eval.add_subcommand(
      "tracking", "Template vs personalized tracking on synthetic subjects (paper Sec. 8)");
  c->add_option("--subjects", o.subjects, "synthetic subjects")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  // As synth-sequence's: every frame of a subject is made in memory first (~0.5 MB each).
  c->add_option("--frames", o.frames, "frames per subject (at most 2000)")
      ->check(CLI::Range(2, 2000))
      ->capture_default_str();
  c->add_option("--seed", o.seed, "random seed")->check(kSeed)->capture_default_str();
  c->add_option("--calibration-frames", o.calibration_frames,
                "F of the personalization (at most --frames, and 1000)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  c->add_option("--independent-stride", o.independent_stride,
                "S1/S2 on every n-th frame (0: skip them)")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  c->add_option("--calibration-rounds", o.calibration_rounds,
                "track -> calibrate rounds of the personalization (1: calibrate on S3's track)")
      ->check(CLI::Range(1, 10))
      ->capture_default_str();
  // A plain flag: CLI11's "!--no-oracle" form would print the negated default as "{false}".
  c->add_flag("--no-oracle", a->no_oracle, "skip the run with the subjects' true shape (GT)");
  c->add_option("--calibration-tile", o.calibration_tile, "tile size of the personalization")
      ->check(CLI::Range(16, 1024))
      ->capture_default_str();
  c->add_option("--part-K", o.part_K,
                "K values of the personalized runs (5: S4; 1..4: the part-accuracy curve)")
      ->delimiter(',')
      ->check(CLI::Range(1, 5))
      ->capture_default_str();
  c->add_option("--tile", o.tracker.tile, "tracker tile size")
      ->check(CLI::Range(16, 1024))
      ->capture_default_str();
  c->add_option("--out", a->out, "output directory")->check(kPathValue)->capture_default_str();
  c->callback([a] { run_eval_tracking(*a); });
}

}  // namespace glove::cli
