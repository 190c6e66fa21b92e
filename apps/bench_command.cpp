// glove bench: the figures behind the project's targets, measured on this machine.
//   glove bench calibration: the synthetic experiment over seeds (accuracy targets)
//   glove bench speed:       F = 5, 20, 40 calibration times (speed targets)
//   glove bench init:        the initializer's time per frame and its pose error, on synthetic
//                            frames like hadjust-user1's (no user data needed)
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <omp.h>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/output.h"
#include "calibrate/real_eval.h"
#include "calibrate/synthetic.h"
#include "model/build_info.h"
#include "track/synthetic_sequence.h"

namespace glove::cli {
namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct BenchArgs {
  int seeds = 10, frames = 40, K = 5, tile = 256, repeats = 5;
  int max_iterations = CalibrationOptions::default_solver_options().max_iterations;
  std::uint64_t first_seed = 1;
  bool noise = false;
  std::vector<int> frame_counts = {5, 20, 40};
  int init_frames = 5;
  std::string out;
};

void bench_calibration(const BenchArgs& a) {
  check_seed_range(a.first_seed, a.seeds);
  if (!a.out.empty()) check_output_file(a.out, {}, "--json");  // before minutes of runs
  const HandModel model = HandModel::load_default(a.K);
  const PosePrior& prior = PosePrior::default_prior();
  std::printf(
      "Synthetic calibration: F = %d, K = %d, %dx%d tiles, %d seeds from %llu%s, at most %d "
      "iterations, %d threads\n",
      a.frames, a.K, a.tile, a.tile, a.seeds, (unsigned long long)a.first_seed,
      a.noise ? ", sensor noise" : "", a.max_iterations, omp_get_max_threads());
  std::printf("%5s %10s %10s %12s %12s %10s %6s %6s %8s %s\n", "seed", "beta1_gt", "|db1|",
              "vtx_mean_mm", "vtx_max_mm", "E_ratio", "iters", "acc", "seconds", "stop");
  std::vector<double> db1, vmean, vmax, secs;
  int lowered = 0;
  nlohmann::json runs = nlohmann::json::array();
  for (int i = 0; i < a.seeds; ++i) {
    SyntheticOptions so;
    so.frames = a.frames;
    so.shape_dims = a.K;
    so.seed = a.first_seed + i;
    so.tile_size = a.tile;
    so.noise.enabled = a.noise;
    CalibrationOptions co;
    co.solver.max_iterations = a.max_iterations;
    const SyntheticRun run = run_synthetic_experiment(model, prior, so, co);
    const auto& s = run.result.summary;
    db1.push_back(run.beta1_abs_err);
    vmean.push_back(1e3 * run.vertex_err_final_mean);
    vmax.push_back(1e3 * run.vertex_err_final_max);
    secs.push_back(run.seconds);
    lowered += s.final_energy < s.initial_energy;
    std::printf("%5llu %10.4f %10.4f %12.3f %12.3f %10.3f %6d %6d %8.2f %s\n",
                (unsigned long long)so.seed, run.subject.beta_gt[0], run.beta1_abs_err,
                vmean.back(), vmax.back(), s.final_energy / s.initial_energy, s.iterations,
                s.accepted_steps, run.seconds, to_string(s.termination));
    std::fflush(stdout);
    runs.push_back({{"seed", so.seed},
                    {"beta1_abs_err", run.beta1_abs_err},
                    {"vertex_err_final_mean_mm", vmean.back()},
                    {"vertex_err_final_max_mm", vmax.back()},
                    {"vertex_err_initial_mean_mm", 1e3 * run.vertex_err_initial_mean},
                    {"energy_initial", s.initial_energy},
                    {"energy_final", s.final_energy},
                    {"iterations", s.iterations},
                    {"seconds", run.seconds},
                    {"stop_reason", to_string(s.termination)}});
  }
  std::printf("\nmedian |beta1 - gt| = %.4f   (target < 0.005)\n", median(db1));
  std::printf("median final mean vertex error = %.3f mm   (target < 1.0 mm)\n", median(vmean));
  std::printf("median final max vertex error  = %.3f mm   (target < 3 mm)\n", median(vmax));
  std::printf("worst final max vertex error   = %.3f mm\n",
              *std::max_element(vmax.begin(), vmax.end()));
  std::printf("seeds that lowered the energy  = %d of %d   (target: all)\n", lowered, a.seeds);
  std::printf("median calibration time        = %.2f s\n", median(secs));
  if (!a.out.empty()) {
    nlohmann::json j = {
        {"frames", a.frames},
        {"K", a.K},
        {"tile", a.tile},
        {"noise", a.noise},
        {"max_iterations", a.max_iterations},
        {"median_beta1_abs_err", median(db1)},
        {"median_vertex_err_final_mean_mm", median(vmean)},
        {"median_vertex_err_final_max_mm", median(vmax)},
        {"worst_vertex_err_final_max_mm", *std::max_element(vmax.begin(), vmax.end())},
        {"seeds_lowering_energy", lowered},
        {"seeds", a.seeds},
        {"first_seed", a.first_seed},
        {"median_seconds", median(secs)},
        {"runs", runs}};
    write_json(a.out, j);
    std::printf("wrote %s\n", a.out.c_str());
  }
}

// The speed target (docs/benchmarks.md): "well under a second for 5 frames", the median of the
// paper's single LM run at K = 5 and 256x256 tiles.
constexpr double kSpeedTargetSeconds = 1.0;

void bench_speed(const BenchArgs& a) {
  check_seed_range(a.first_seed, a.repeats);
  if (!a.out.empty()) check_output_file(a.out, {}, "--json");
  const HandModel model = HandModel::load_default(a.K);
  const PosePrior& prior = PosePrior::default_prior();
  std::printf("Calibration speed: K = %d, %dx%d tiles, %d runs (seeds %llu..) per F, %d threads\n",
              a.K, a.tile, a.tile, a.repeats, (unsigned long long)a.first_seed,
              omp_get_max_threads());
  std::printf("%5s %12s %12s %12s %14s %14s %8s\n", "F", "median_s", "min_s", "max_s", "s_per_iter",
              "tiles_per_s", "iters");
  nlohmann::json rows = nlohmann::json::array();
  for (int F : a.frame_counts) {
    std::vector<double> t, per_iter, rate, iters;
    for (int r = 0; r < a.repeats; ++r) {
      SyntheticOptions so;
      so.frames = F;
      so.shape_dims = a.K;
      so.seed = a.first_seed + r;
      so.tile_size = a.tile;
      const SyntheticRun run = run_synthetic_experiment(model, prior, so);
      t.push_back(run.seconds);
      per_iter.push_back(run.seconds / std::max(1, run.result.summary.iterations));
      rate.push_back(run.result.tiles_rendered / run.seconds);
      iters.push_back(run.result.summary.iterations);
    }
    std::printf("%5d %12.3f %12.3f %12.3f %14.4f %14.0f %8.1f\n", F, median(t),
                *std::min_element(t.begin(), t.end()), *std::max_element(t.begin(), t.end()),
                median(per_iter), median(rate), median(iters));
    if (F == 5 && a.K == 5 && a.tile == 256)  // the target's setting
      std::printf("      median for F = 5: %.3f s   (target <= %.1f s: %s)\n", median(t),
                  kSpeedTargetSeconds, median(t) <= kSpeedTargetSeconds ? "met" : "NOT met");
    std::fflush(stdout);
    rows.push_back({{"frames", F},
                    {"median_seconds", median(t)},
                    {"min_seconds", *std::min_element(t.begin(), t.end())},
                    {"max_seconds", *std::max_element(t.begin(), t.end())},
                    {"median_seconds_per_iteration", median(per_iter)},
                    {"median_tiles_per_second", median(rate)},
                    {"median_iterations", median(iters)}});
  }
  if (!a.out.empty()) {
    write_json(a.out, {{"K", a.K},
                       {"tile", a.tile},
                       {"repeats", a.repeats},
                       {"first_seed", a.first_seed},
                       {"threads", omp_get_max_threads()},
                       {"instruction_set", library_instruction_set()},
                       {"target_seconds_f5", kSpeedTargetSeconds},
                       {"rows", rows}});
    std::printf("wrote %s\n", a.out.c_str());
  }
}

// The initializer as `glove calibrate` and `glove eval real` run it (RealEvalOptions{}.init:
// 256² scoring tiles, three restarts), on frames of a synthetic sequence at hadjust-user1's
// camera (320 x 240, f = 287 px, sensor noise, the true silhouette as mask), each frame a new
// articulation from the prior (key_frames = 1). The error is the mean 3D distance of the 25
// joints from the true ones: the initializer fits the template (β_mean), the subject has its own
// β, so a few millimetres of it are shape, not pose.
void bench_init(const BenchArgs& a) {
  check_seed_range(a.first_seed, 1);
  if (!a.out.empty()) check_output_file(a.out, {}, "--json");
  const HandModel model = HandModel::load_default(a.K);
  const PosePrior& prior = PosePrior::default_prior();
  SyntheticSequenceOptions so;
  so.frames = a.init_frames;
  so.seed = a.first_seed;
  so.key_frames = 1;
  const SyntheticSequence seq = make_synthetic_sequence(model, prior, so);
  PoseInitOptions io = RealEvalOptions{}.init;
  io.tile = a.tile;
  std::printf(
      "Initializer: %d synthetic frames (seed %llu) at 320x240, K = %d, %dx%d scoring tiles, %d "
      "restarts, %d threads\n",
      a.init_frames, (unsigned long long)a.first_seed, a.K, a.tile, a.tile, io.restarts,
      omp_get_max_threads());
  std::printf("%6s %10s %10s %14s %12s\n", "frame", "seconds", "tiles", "joint_err_mm", "energy");
  std::vector<double> secs, errs;
  nlohmann::json rows = nlohmann::json::array();
  for (int f = 0; f < a.init_frames; ++f) {
    PoseInitReport rep;
    const auto t0 = std::chrono::steady_clock::now();
    const Pose p = initialize_pose(seq.frames[f], model, model.mean_shape(), io, &rep);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const Eigen::Matrix3Xd fit = model.posed_joints(p, model.mean_shape());
    const Eigen::Matrix3Xd truth = model.posed_joints(seq.poses_gt[f], seq.beta_gt);
    const double err = 1e3 * (fit - truth).colwise().norm().mean();
    secs.push_back(s);
    errs.push_back(err);
    std::printf("%6d %10.2f %10d %14.1f %12.4g\n", f + 1, s, rep.hypotheses_rendered, err,
                rep.energy);
    std::fflush(stdout);
    rows.push_back({{"frame", f + 1},
                    {"seconds", s},
                    {"tiles", rep.hypotheses_rendered},
                    {"joint_error_mm", err},
                    {"energy", rep.energy}});
  }
  std::printf("\nmedian %.2f s a frame (min %.2f, max %.2f); median joint error %.1f mm\n",
              median(secs), *std::min_element(secs.begin(), secs.end()),
              *std::max_element(secs.begin(), secs.end()), median(errs));
  if (!a.out.empty()) {
    write_json(a.out, {{"K", a.K},
                       {"tile", a.tile},
                       {"restarts", io.restarts},
                       {"seed", a.first_seed},
                       {"threads", omp_get_max_threads()},
                       {"instruction_set", library_instruction_set()},
                       {"median_seconds", median(secs)},
                       {"median_joint_error_mm", median(errs)},
                       {"frames", rows}});
    std::printf("wrote %s\n", a.out.c_str());
  }
}

}  // namespace

void add_bench_command(CLI::App& app) {
  auto a = std::make_shared<BenchArgs>();
  auto* bench = app.add_subcommand("bench", "Measure accuracy and speed against Glove's targets");
  bench->require_subcommand(1);
  auto* cal = bench->add_subcommand("calibration", "Synthetic experiment over several seeds");
  cal->add_option("--seeds", a->seeds, "number of seeds")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cal->add_option("--first-seed", a->first_seed, "first seed")->check(kSeed)->capture_default_str();
  cal->add_option("--frames", a->frames, "frames F per run")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cal->add_option("--K", a->K, "shape basis size")
      ->check(CLI::Range(1, kMaxShapeDims))
      ->capture_default_str();
  cal->add_option("--tile", a->tile, "tile size")
      ->check(CLI::Range(16, 1024))
      ->capture_default_str();
  cal->add_flag("--noise", a->noise, "apply the sensor-noise model");
  cal->add_option("--max-iterations", a->max_iterations, "LM iteration cap of each run")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  cal->add_option("--json", a->out, "also write the figures to this JSON file")
      ->check(kNonEmptyPath);
  cal->callback([a] { bench_calibration(*a); });
  auto* speed = bench->add_subcommand("speed", "Calibration time for several frame counts");
  speed->add_option("--frames", a->frame_counts, "frame counts F")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  speed->add_option("--repeats", a->repeats, "runs per F (median reported)")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  speed->add_option("--first-seed", a->first_seed, "first seed")
      ->check(kSeed)
      ->capture_default_str();
  speed->add_option("--K", a->K, "shape basis size")
      ->check(CLI::Range(1, kMaxShapeDims))
      ->capture_default_str();
  speed->add_option("--tile", a->tile, "tile size")
      ->check(CLI::Range(16, 1024))
      ->capture_default_str();
  speed->add_option("--json", a->out, "also write the figures to this JSON file")
      ->check(kNonEmptyPath);
  speed->callback([a] { bench_speed(*a); });

  auto* init = bench->add_subcommand(
      "init", "Initializer time per frame and pose error on synthetic 320x240 frames");
  init->add_option("--frames", a->init_frames, "frames (each a new articulation)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  init->add_option("--seed", a->first_seed, "seed of the synthetic frames")
      ->check(kSeed)
      ->capture_default_str();
  init->add_option("--K", a->K, "shape basis size")
      ->check(CLI::Range(1, kMaxShapeDims))
      ->capture_default_str();
  init->add_option("--tile", a->tile, "scoring tile size")
      ->check(CLI::Range(16, 1024))
      ->capture_default_str();
  init->add_option("--json", a->out, "also write the figures to this JSON file")
      ->check(kNonEmptyPath);
  init->callback([a] { bench_init(*a); });
}

}  // namespace glove::cli
