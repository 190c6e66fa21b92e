// glove synth / glove demo: the synthetic ground-truth experiment (paper Sec. 8, Fig. 6-7).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/fit_args.h"
#include "apps/output.h"
#include "calibrate/synthetic.h"
#include "io/hand_glb.h"
#include "report/html_report.h"

namespace glove::cli {
namespace {

struct SynthArgs {
  int frames = 40;
  int K = 5;
  std::uint64_t seed = 1;
  int tile = 256;
  bool noise = false;
  bool pipeline = false;  // personalize() instead of the paper's single LM run
  double shape_start_sd = PersonalizationOptions{}.shape_start_sd;  // with pipeline
  int max_iterations = CalibrationOptions::default_solver_options().max_iterations;
  std::string out = "synth-out";
};

nlohmann::json vec(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

int run_synth(const SynthArgs& a, bool is_demo) {
  {
    std::vector<std::string> outputs = {
        "metrics.json",        "report.html",       "personalized.glb",  "convergence.png",
        "heatmap_initial.png", "heatmap_final.png", "heatmap_signed.png"};
    for (std::string& n : report_overlay_names(a.frames)) outputs.push_back(std::move(n));
    check_output_dir(a.out, {}, outputs);
  }
  const HandModel model = HandModel::load_default(a.K);
  const PosePrior& prior = PosePrior::default_prior();
  SyntheticOptions so;
  so.frames = a.frames;
  so.shape_dims = a.K;
  so.seed = a.seed;
  so.tile_size = a.tile;
  so.noise.enabled = a.noise;
  const char* label = is_demo ? "demo" : "synth";
  std::fprintf(stderr, "%s: %d synthetic frames, K = %d, seed %llu, %dx%d tiles%s, %s\n", label,
               a.frames, a.K, (unsigned long long)a.seed, a.tile, a.tile,
               a.noise ? ", sensor noise" : "",
               a.pipeline ? "glove calibrate's fitting pipeline" : "the paper's single LM run");
  SyntheticRun run;
  if (a.pipeline) {
    PersonalizationOptions po;
    po.calibration.solver.max_iterations = a.max_iterations;
    po.shape_start_sd = a.shape_start_sd;
    po.search.tile = a.tile;
    po.search.seed = a.seed;
    print_pipeline_progress(po);
    run = run_synthetic_experiment(model, prior, so, po);
  } else {
    CalibrationOptions co;
    co.solver.max_iterations = a.max_iterations;
    co.solver.callback = progress_printer("calibrate");
    run = run_synthetic_experiment(model, prior, so, co);
  }
  finish_progress();
  const auto& r = run.result;
  nlohmann::json m;
  m["frames"] = a.frames;
  m["K"] = a.K;
  m["seed"] = a.seed;
  m["tile_size"] = a.tile;
  m["sensor_noise"] = a.noise;
  m["pipeline"] = a.pipeline;
  m["beta_gt"] = vec(run.subject.beta_gt);
  m["beta_init"] = vec(r.beta_initial);
  m["beta_est"] = vec(r.beta);
  m["beta1_abs_err"] = run.beta1_abs_err;
  m["vertex_err_mm"] = {{"initial_mean", 1e3 * run.vertex_err_initial_mean},
                        {"final_mean", 1e3 * run.vertex_err_final_mean},
                        {"final_max", 1e3 * run.vertex_err_final_max}};
  const auto mean_mm = [](const std::vector<double>& v) {
    double s = 0;
    for (const double x : v) s += x;
    return v.empty() ? 0.0 : 1e3 * s / static_cast<double>(v.size());
  };
  const auto max_mm = [](const std::vector<double>& v) {
    double worst = 0;
    for (const double x : v) worst = std::max(worst, x);
    return 1e3 * worst;
  };
  m["posed_err_mm"] = {{"initial_mean", mean_mm(run.posed_err_initial)},
                       {"final_mean", mean_mm(run.posed_err_final)},
                       {"final_worst_frame", max_mm(run.posed_err_final)}};
  if (run.pipeline_run) {
    m["shape_starts"] = shape_starts_json(run.pipeline);
    m["reinit"] = reinit_json(run.pipeline);
  }
  m["energy_initial"] = r.summary.initial_energy;
  m["energy_final"] = r.summary.final_energy;
  m["iterations"] = r.summary.iterations;
  m["accepted_steps"] = r.summary.accepted_steps;
  m["rejected_steps"] = r.summary.rejected_steps;
  m["seconds"] = run.seconds;
  // Rates of the LM alone (the runs kept), as glove calibrate's: with --pipeline, `seconds`
  // also holds the pose re-search and the polish, which render tiles of their own.
  const double lm = r.summary.seconds_total;
  m["lm_seconds"] = lm;
  m["seconds_per_iteration"] = lm / std::max(1, r.summary.iterations);
  m["tiles_rendered"] = r.tiles_rendered;
  m["tiles_per_second"] = r.tiles_rendered / std::max(1e-9, lm);
  nlohmann::json per_frame = nlohmann::json::array();
  for (size_t f = 0; f < r.energies_final.size(); ++f)
    per_frame.push_back({{"golden_initial", r.energies_initial[f].golden},
                         {"prior_initial", r.energies_initial[f].prior},
                         {"golden_final", r.energies_final[f].golden},
                         {"prior_final", r.energies_final[f].prior},
                         {"posed_err_initial_mm", 1e3 * run.posed_err_initial[f]},
                         {"posed_err_final_mm", 1e3 * run.posed_err_final[f]}});
  m["per_frame"] = per_frame;
  m["stop_reason"] = to_string(r.summary.termination);
  m["stop_message"] = r.summary.message;
  begin_output_dir(a.out, "report.html");
  remove_stale_frame_outputs(a.out, {{"overlay_", ".png"}},
                             report_overlay_names(static_cast<int>(r.energies_final.size())), {});
  write_json(a.out + "/metrics.json", m);
  write_hand_glb(a.out + "/personalized.glb", model, r.beta);
  write_report(a.out, is_demo ? "Glove demo: synthetic calibration" : "Synthetic calibration",
               model, run.subject.frames, r, run.subject.beta_gt, m,
               run.pipeline_run ? run.seconds : 0, {}, {{"personalized.glb", kRiggedHandFileWhat}});
  std::printf("%s\n", r.summary.brief_report().c_str());
  std::printf(
      "beta_gt   %s\nbeta_est  %s\n|beta1 - gt| = %.4f, rest-pose vertex error mean %.2f mm "
      "(initial %.2f mm), max %.2f mm, %.3f s\n"
      "posed model error (pose and shape) mean %.2f mm (initial %.2f mm), worst frame %.2f mm\n",
      format_vector(run.subject.beta_gt).c_str(), format_vector(r.beta).c_str(), run.beta1_abs_err,
      1e3 * run.vertex_err_final_mean, 1e3 * run.vertex_err_initial_mean,
      1e3 * run.vertex_err_final_max, run.seconds, mean_mm(run.posed_err_final),
      mean_mm(run.posed_err_initial), max_mm(run.posed_err_final));
  std::printf(
      "wrote %s/metrics.json, personalized.glb (the calibrated hand, rigged) and report.html\n",
      a.out.c_str());
  return 0;
}

}  // namespace

void add_synth_command(CLI::App& app) {
  auto a = std::make_shared<SynthArgs>();
  auto* c = app.add_subcommand("synth", "Synthetic ground-truth calibration experiment (Sec. 8)");
  c->add_option("--frames", a->frames, "number of frames F")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  c->add_option("--K", a->K, "shape basis size K")
      ->check(CLI::Range(1, kMaxShapeDims))
      ->capture_default_str();
  c->add_option("--seed", a->seed, "random seed (same seed, same result)")
      ->check(kSeed)
      ->capture_default_str();
  c->add_option("--tile", a->tile, "tile size W = H")
      ->check(CLI::Range(16, 1024))
      ->capture_default_str();
  c->add_flag("--noise", a->noise, "apply the sensor-noise model");
  c->add_flag("--pipeline", a->pipeline,
              "fit with glove calibrate's pipeline (coarse-to-fine LM, pose re-search with the "
              "fitted shape, pose polish) instead of the paper's single LM run");
  c->add_option("--shape-starts", a->shape_start_sd,
                std::string("with --pipeline: ") + kShapeStartsHelp)
      ->check(CLI::Range(0.0, 4.0))
      ->capture_default_str();
  c->add_option("--max-iterations", a->max_iterations, "LM iteration cap")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  c->add_option("--out", a->out, "output directory")->check(kPathValue)->capture_default_str();
  c->callback([a] { run_synth(*a, false); });
}

void add_demo_command(CLI::App& app) {
  auto a = std::make_shared<SynthArgs>();
  a->frames = 5;
  a->pipeline = true;
  a->out = "demo-out";
  auto* c = app.add_subcommand(
      "demo",
      "Calibrate the embedded hand to 5 synthetic frames and write a report (no data needed)");
  c->add_option("--seed", a->seed, "random seed")->check(kSeed)->capture_default_str();
  c->add_option("--out", a->out, "output directory")->check(kPathValue)->capture_default_str();
  c->callback([a] { run_synth(*a, true); });
}

}  // namespace glove::cli
