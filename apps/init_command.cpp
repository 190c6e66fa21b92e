// glove init: automatic per-frame pose initialization from depth frames (issue 4, §3).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/fit_args.h"
#include "apps/output.h"
#include "calibrate/pose_init.h"
#include "calibrate/real_eval.h"
#include "common/error.h"
#include "io/file.h"
#include "io/frame_manifest.h"
#include "io/intrinsics_io.h"
#include "io/pose_io.h"

namespace glove::cli {
namespace {

struct InitArgs {
  std::string frames, out = "poses.json";
  int K = 5;
  // The initializer's settings of `glove calibrate` and `glove eval real` (RealEvalOptions::init:
  // three restarts, scored in 256² tiles), so `glove init` then `glove calibrate` starts the fit
  // where `glove calibrate` alone would.
  std::uint64_t seed = RealEvalOptions{}.init.seed;
  int tile = RealEvalOptions{}.init.tile;
  int restarts = RealEvalOptions{}.init.restarts;
  int handedness_frames = HandednessCheckOptions{}.max_frames;
};

void run_init(const InitArgs& a) {
  namespace fs = std::filesystem;
  // Before any work: a folder to write into, and not the manifest being read.
  check_output_file(a.out, {a.frames});
  const FrameSet set = load_frames_with_warnings(a.frames, "init");
  check_output_file(a.out, frame_set_files(set));
  (void)warn_about_frames(set, "init");
  // init estimates every pose from the depth alone; a pose the manifest gives is neither a start
  // nor kept (calibrate takes given poses as they are), which the user should hear.
  long given = 0;
  for (const LoadedFrame& f : set.frames) given += f.initial_pose.has_value();
  if (given > 0)
    std::fprintf(stderr,
                 "init: note: %ld of the %zu frames give a pose in %s; init replaces them with "
                 "its own estimates (glove calibrate --frames %s uses them as they are)\n",
                 given, set.frames.size(), set.source.c_str(), set.source.c_str());
  PoseInitOptions o = RealEvalOptions{}.init;
  o.seed = a.seed;
  o.tile = a.tile;
  o.restarts = a.restarts;
  // The output is itself a frame manifest (absolute paths, inline intrinsics and poses), so
  // `glove calibrate --frames poses.json` takes the initialized poses as they are.
  nlohmann::ordered_json manifest;
  // The depth files are referenced, not rewritten: keep how they are decoded.
  if (set.depth_format == DepthFormat::kNyu) manifest["depth_format"] = "nyu";
  manifest["frames"] = nlohmann::ordered_json::array();
  std::vector<double> energies;
  for (const LoadedFrame& f : set.frames) {
    const HandModel model = HandModel::load_default(a.K, f.camera.handedness);
    PoseInitReport rep;
    const Pose p = initialize_pose(f, model, model.mean_shape(), o, &rep);
    energies.push_back(rep.energy);
    std::fprintf(stderr, "init: %s: energy %.4g (golden %.4g), %d hypotheses, %.2f s\n",
                 f.name.c_str(), rep.energy, rep.golden, rep.hypotheses_rendered, rep.seconds);
    nlohmann::ordered_json e;
    e["name"] = f.name;
    e["depth"] = fs::absolute(f.depth_path).string();
    if (f.mask) {
      if (f.mask_path.empty())
        throw Error(set.source, f.name + ": an inline mask cannot be written to the manifest");
      e["mask"] = fs::absolute(f.mask_path).string();
    }
    e["intrinsics"] = nlohmann::ordered_json::parse(intrinsics_to_json(f.camera));
    e["pose"] = nlohmann::ordered_json::parse(pose_to_json(p));
    manifest["frames"].push_back(e);
  }
  // Frames of both hands are the user's evident choice; one hand's are checked against the other.
  const bool one_hand =
      std::all_of(set.frames.begin(), set.frames.end(), [&](const LoadedFrame& f) {
        return f.camera.handedness == set.frames.front().camera.handedness;
      });
  if (one_hand) {
    HandednessCheckOptions ho;
    ho.max_frames = a.handedness_frames;
    const HandednessCheck c = check_handedness(set.frames, energies, a.K, o, ho);
    if (c.ran) std::fprintf(stderr, "init: %s\n", handedness_check_line(c).c_str());
    if (const std::string w = handedness_warning(c); !w.empty())
      std::fprintf(stderr, "init: warning: %s\n", w.c_str());
  }
  write_file_atomic(a.out, manifest.dump(2) + "\n");
  std::printf("wrote %s (%s; usable as --frames for glove calibrate)\n", a.out.c_str(),
              count_of(static_cast<long long>(set.frames.size()), "pose").c_str());
}

}  // namespace

void add_init_command(CLI::App& app) {
  auto a = std::make_shared<InitArgs>();
  auto* c = app.add_subcommand(
      "init", "Estimate an initial hand pose per depth frame (point cloud, hypotheses, LM)");
  c->add_option("--frames", a->frames,
                "frame manifest JSON, or a folder with intrinsics.json and N/depth.png")
      ->required()
      ->check(kNonEmptyPath);
  c->add_option("--out", a->out, "output: a frame manifest with the poses")
      ->check(kPathValue)
      ->capture_default_str();
  c->add_option("--K", a->K, "shape basis size K (beta = beta_mean)")
      ->check(CLI::Range(1, kMaxShapeDims))
      ->capture_default_str();
  c->add_option("--seed", a->seed, "random seed of the hypothesis search")
      ->check(kSeed)
      ->capture_default_str();
  c->add_option("--tile", a->tile, "tile size of the scoring")
      ->check(CLI::Range(16, 1024))
      ->capture_default_str();
  c->add_option("--restarts", a->restarts,
                "independent runs of the search per frame, the lowest energy kept")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  add_handedness_check_option(c, a->handedness_frames);
  c->callback([a] { run_init(*a); });
}

}  // namespace glove::cli
