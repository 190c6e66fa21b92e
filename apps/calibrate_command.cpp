// glove calibrate: personalize the hand model to real depth frames (paper Sec. 5-6).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/fit_args.h"
#include "apps/output.h"
#include "apps/prior_json.h"
#include "calibrate/fit_checks.h"
#include "calibrate/frame_preparation.h"
#include "calibrate/personalize.h"
#include "calibrate/pose_init.h"
#include "common/error.h"
#include "io/file.h"
#include "io/frame_manifest.h"
#include "io/hand_glb.h"
#include "io/mesh_io.h"
#include "io/pose_io.h"
#include "model/build_info.h"
#include "report/html_report.h"

namespace glove::cli {
namespace {

struct CalibrateArgs {
  std::string frames, out = "calibrate-out";
  int K = 5;
  FitArgs fit;  // the initializer and the pipeline (calibrate/personalize.h), as eval real's
  double lambda = LiftedEnergyOptions{}.prior_weight;
  std::string prior;  // prior.json; empty: Glove's default prior
};

// A frame's golden energy is at most τ = 0.01 m² (eq. 4-5), a plausible pose's prior term some
// tens: at λ = 1e6 the frames already make less than a billionth of the energy, so the poses are
// the prior's mean whatever the data. Far above it (λ ~ 1e300) the normal equations overflow and
// the solver fails on a non-finite Jacobian.
constexpr double kMaxLambda = 1e6;
const CLI::Validator kLambdaAtMostMax(
    [](std::string& text) -> std::string {
      if (std::strtod(text.c_str(), nullptr) <= kMaxLambda) return {};
      return "must be at most 1e6 (the prior would outweigh the frames a billion times over), "
             "got " +
             text;
    },
    "AT MOST 1e6");

void run_calibrate(const CalibrateArgs& a) {
  namespace fs = std::filesystem;
  const auto run_t0 = std::chrono::steady_clock::now();
  const auto since = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  };
  // Everything that can be wrong with the inputs is found before DIR is touched, so a failed
  // run never leaves a half-written result behind.
  FrameSet set = load_frames_with_warnings(a.frames, "calibrate");
  const PosePrior prior = a.prior.empty() ? PosePrior::default_prior() : read_prior_json(a.prior);
  const Handedness hand = frame_set_handedness(set, "calibrate one hand at a time");
  std::vector<std::string> inputs = frame_set_files(set);
  std::vector<std::string> outputs = {
      "personalized.json", "personalized.glb", "metrics.json",       "report.html",      "rest.ply",
      "rest.obj",          "convergence.png",  "heatmap_signed.png", "heatmap_final.png"};
  inputs.push_back(a.prior);
  const int F = static_cast<int>(set.frames.size());
  for (const char* ext : {".ply", ".obj"})
    for (std::string& n : numbered_names("frame_", F, ext)) outputs.push_back(std::move(n));
  for (std::string& n : report_overlay_names(F)) outputs.push_back(std::move(n));
  check_output_dir(a.out, inputs, outputs);

  const HandModel model = HandModel::load_default(a.K, hand);
  const Eigen::VectorXd beta0 = model.mean_shape();
  // What the frames alone show is said before the minute of fitting, and again at the end.
  const std::vector<std::string> frame_warnings = warn_about_frames(set, "calibrate");
  // A given pose that misses the hand would fit nothing; said before any frame is initialized.
  for (const LoadedFrame& f : set.frames)
    if (f.initial_pose)
      check_pose_sees_hand(f, prepare_calibration_frame(f, a.fit.tile), model, beta0,
                           *f.initial_pose, set.source);
  // Frames without an initial pose get one from the automatic initializer (docs/init.md).
  PoseInitOptions io = a.fit.init();
  io.prior = &prior;
  io.prior_weight = a.lambda;
  int initialized = 0;
  const auto init_t0 = std::chrono::steady_clock::now();
  std::vector<const LoadedFrame*> init_frames;  // those initialized, for the handedness check
  std::vector<double> init_energies;
  for (LoadedFrame& f : set.frames) {
    if (f.initial_pose) continue;
    ++initialized;
    PoseInitReport rep;
    init_frames.push_back(&f);
    f.initial_pose = initialize_pose(f, model, beta0, io, &rep);
    init_energies.push_back(rep.energy);
    std::fprintf(stderr, "calibrate: %s: initialized pose, energy %.4g (%.2f s)\n", f.name.c_str(),
                 rep.energy, rep.seconds);
  }
  const double init_seconds = since(init_t0);
  // Only the initializer's frames: a given pose was chosen for the hand the intrinsics name.
  const HandednessCheck hand_check =
      check_handedness(init_frames, init_energies, a.K, io, a.fit.handedness_check());
  if (hand_check.ran)
    std::fprintf(stderr, "calibrate: %s\n", handedness_check_line(hand_check).c_str());
  const std::string hand_warning = handedness_warning(hand_check);
  if (!hand_warning.empty()) std::fprintf(stderr, "calibrate: warning: %s\n", hand_warning.c_str());
  std::vector<CalibrationFrame> frames;
  for (const LoadedFrame& f : set.frames)
    frames.push_back(prepare_calibration_frame(f, a.fit.tile));
  std::vector<std::string> names, depth_paths;
  for (const LoadedFrame& f : set.frames) {
    names.push_back(f.name);
    depth_paths.push_back(f.depth_path);
  }

  PersonalizationOptions po = a.fit.fit();
  po.calibration.energy.prior_weight = a.lambda;
  print_pipeline_progress(po);
  std::fprintf(stderr, "calibrate: %zu frames from %s, K = %d, %dx%d tiles, %s, lambda %.3g\n",
               frames.size(), set.source.c_str(), a.K, a.fit.tile, a.fit.tile,
               a.prior.empty() ? "the built-in prior" : ("prior " + a.prior).c_str(), a.lambda);
  const auto t0 = std::chrono::steady_clock::now();
  const PersonalizationResult pr = personalize(model, frames, prior, po, beta0, names);
  const CalibrationResult& r = pr.fit;
  const double seconds = since(t0);  // the fit's
  finish_progress();
  if (r.summary.termination == TerminationReason::kNonFiniteEnergy) {
    char lambda[32];  // %g: a huge lambda in 300 digits would bury the message
    std::snprintf(lambda, sizeof lambda, "%g", a.lambda);
    throw Error(set.source,
                "the lifted energy at the start is not finite (" +
                    (a.prior.empty() ? std::string("the built-in prior") : "the prior " + a.prior) +
                    ", lambda " + lambda + "): nothing written");
  }

  const nlohmann::ordered_json personalized =
      personalized_model_json(r, a.K, hand, names, depth_paths, "frame_", seconds);
  const nlohmann::ordered_json& energies = personalized["energies"];

  nlohmann::json m;
  m["source"] = set.source;
  m["frames"] = frames.size();
  m["K"] = a.K;
  m["tile_size"] = a.fit.tile;
  m["instruction_set"] = library_instruction_set();
  m["prior"] = a.prior.empty() ? std::string("built-in") : a.prior;
  m["prior_weight"] = a.lambda;
  m["beta_init"] =
      std::vector<double>(r.beta_initial.data(), r.beta_initial.data() + r.beta_initial.size());
  m["beta_est"] = std::vector<double>(r.beta.data(), r.beta.data() + r.beta.size());
  m["energy_initial"] = r.summary.initial_energy;
  m["energy_final"] = r.summary.final_energy;
  m["iterations"] = r.summary.iterations;
  m["accepted_steps"] = r.summary.accepted_steps;
  m["rejected_steps"] = r.summary.rejected_steps;
  // All of it (loading, initialization, the handedness check, the fit), the fit's, and the LM's.
  m["seconds"] = since(run_t0);
  m["fit_seconds"] = seconds;
  // The LM's own time and tiles (the runs kept), apart from the searches around it.
  m["lm_seconds"] = r.summary.seconds_total;
  m["seconds_per_iteration"] = r.summary.seconds_total / std::max(1, r.summary.iterations);
  m["tiles_rendered"] = r.tiles_rendered;
  m["energy_lm_final"] = pr.lm_energy;
  m["per_frame"] = nlohmann::json::parse(energies.dump());
  m["init"] = {{"frames_initialized", initialized},
               {"restarts", io.restarts},
               {"seed", io.seed},
               {"seconds", init_seconds}};
  m["handedness_check"] = handedness_check_json(hand_check);
  m["step_scales"] = po.calibration.step_scales;
  m["shape_starts"] = shape_starts_json(pr);
  m["reinit"] = reinit_json(pr);
  m["polish_rounds"] = po.polish_rounds;
  m["polished_frames"] = pr.polished_frames;
  m["stop_reason"] = to_string(r.summary.termination);
  m["stop_message"] = r.summary.message;
  std::vector<std::string> warnings = frame_warnings;
  if (!hand_warning.empty()) warnings.push_back(hand_warning);
  for (std::string& w : check_fit(r, names)) warnings.push_back(std::move(w));
  for (std::string& w : check_fit_silhouettes(model, frames, r, names))
    warnings.push_back(std::move(w));
  m["warnings"] = warnings;

  begin_output_dir(a.out, "personalized.json");
  // heatmap_initial.png: what a report without ground truth showed before heatmap_signed.png.
  remove_stale_frame_outputs(a.out, {{"frame_", ".ply"}, {"frame_", ".obj"}, {"overlay_", ".png"}},
                             outputs, inputs, {"heatmap_initial.png"});
  const std::string dir = a.out;
  const Eigen::Matrix3Xf rest = model.upsilon(rest_pose(), r.beta);
  write_ply(dir + "/rest.ply", rest, model.triangles(), {}, model.corner_uv());
  write_obj(dir + "/rest.obj", rest, model.triangles(), model.corner_uv());
  write_hand_glb(dir + "/personalized.glb", model, r.beta);
  for (size_t f = 0; f < frames.size(); ++f) {
    const Eigen::Matrix3Xf mesh = model.upsilon(r.poses[f], r.beta);
    const std::string stem = dir + "/frame_" + std::to_string(f);
    write_ply(stem + ".ply", mesh, model.triangles(), {}, model.corner_uv());
    write_obj(stem + ".obj", mesh, model.triangles(), model.corner_uv());
  }
  write_json(dir + "/metrics.json", m);
  write_report(dir, "Calibration of " + set.source, model, frames, r, Eigen::VectorXd(), m, seconds,
               warnings,
               {{"personalized.glb", kRiggedHandFileWhat},
                {"personalized.json",
                 "Glove's model file: K, \u03b2 and the poses, for glove track --model"},
                {"rest.ply", "the rest-pose mesh; also rest.obj"}});
  // Last, so that its presence means the run finished.
  write_file_atomic(dir + "/personalized.json", personalized.dump(2) + "\n");

  std::printf("%s\n", r.summary.brief_report().c_str());
  if (po.polish_rounds > 0 && pr.polished_frames > 0)
    std::printf("  of which the pose polish: E' %.6e -> %.6e (%d of %zu poses)\n", pr.lm_energy,
                r.summary.final_energy, pr.polished_frames, frames.size());
  for (const std::string& w : warnings) std::fprintf(stderr, "calibrate: warning: %s\n", w.c_str());
  std::printf("beta  %s  (%s, %.3f s)\n", format_vector(r.beta).c_str(),
              count_of(static_cast<long long>(frames.size()), "frame").c_str(), seconds);
  const std::string meshes =
      frames.size() == 1
          ? "frame_0.ply/.obj"
          : "frame_0.ply/.obj .. frame_" + std::to_string(frames.size() - 1) + ".ply/.obj";
  std::printf(
      "wrote %s/personalized.json, personalized.glb (the rigged hand), rest.ply/.obj, %s, "
      "metrics.json and report.html\n",
      dir.c_str(), meshes.c_str());
}

}  // namespace

void add_calibrate_command(CLI::App& app) {
  auto a = std::make_shared<CalibrateArgs>();
  auto* c = app.add_subcommand(
      "calibrate", "Personalize the hand model (shape beta and per-frame poses) to depth frames");
  c->add_option("--frames", a->frames,
                "frame manifest JSON, or a folder with intrinsics.json and N/depth.png")
      ->required()
      ->check(kNonEmptyPath);
  c->add_option("--K", a->K, "shape basis size K")
      ->check(CLI::Range(1, kMaxShapeDims))
      ->capture_default_str();
  c->add_option("--out", a->out, "output directory")->check(kPathValue)->capture_default_str();
  add_fit_options(c, a->fit);
  c->footer(
      "The defaults run the whole pipeline (docs/calibrate.md, \"The fitting pipeline\"; about "
      "70 s for 8 frames at 320x240 on two cores, most of it the initializer). The paper's "
      "single LM run alone, in about a second: --step-scales 1 --no-reinit --polish-rounds 0 "
      "(and --init-restarts 1 for frames without poses).");
  c->add_option("--prior", a->prior, "pose prior JSON from `glove prior fit` (default: built in)")
      ->check(kNonEmptyPath);
  c->add_option("--lambda", a->lambda, "pose prior weight lambda_prior of eq. (8), 0 to 1e6")
      ->check(kFiniteNumber)
      ->check(kNonNegativeNumber)
      ->check(kLambdaAtMostMax)
      ->capture_default_str();
  c->callback([a] { run_calibrate(*a); });
}

}  // namespace glove::cli
