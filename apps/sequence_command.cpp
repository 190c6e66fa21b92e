// glove synth-sequence: a synthetic depth sequence with its ground truth, written in the folder
// layout `glove track` and `glove eval markers` read, so both can be tried without a sensor.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/output.h"
#include "common/error.h"
#include "io/depth_io.h"
#include "io/file.h"
#include "io/intrinsics_io.h"
#include "io/pose_io.h"
#include "track/synthetic_sequence.h"

namespace glove::cli {
namespace {

namespace fs = std::filesystem;

struct SequenceArgs {
  SyntheticSequenceOptions options;
  bool no_noise = false;
  std::string out = "sequence-out";
};

// The file whose presence says an earlier run of this command wrote the folder; the last one
// written is intrinsics.json, without which the folder is no frame set.
constexpr const char* kSubjectFile = "truth/subject.json";

bool all_digits(const std::string& s) {
  return !s.empty() && s.find_first_not_of("0123456789") == std::string::npos;
}

// Numbered frame folders already in dir: refused unless this command wrote them; with `remove`,
// those beyond `frames` are removed, so the folder holds exactly the new sequence. A user's own
// sequence is never overwritten or thinned: the check runs before anything is written.
void clear_old_frames(const std::string& dir, int frames, bool remove) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  const bool ours = fs::exists(fs::path(dir) / kSubjectFile, ec);
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    std::error_code entry_ec;  // a dangling link here is not a folder, and no listing error
    if (!e.is_directory(entry_ec) || !all_digits(name)) continue;
    if (!ours)
      throw Error(dir, "holds frame folders (" + name +
                           "/) that glove synth-sequence did not write; choose an empty --out");
    if (remove && (name.size() > 9 || std::stol(name) > frames)) {
      for (const char* f : {"depth.png", "mask.png"}) remove_output((e.path() / f).string());
      // Only when empty: anything else the user put there stays.
      remove_output(e.path().string(), /*may_fail=*/true);
    }
  }
  if (ec) throw Error(dir, "cannot clear the previous sequence: " + ec.message());
}

void run_sequence(SequenceArgs a) {
  {
    std::vector<std::string> outputs = {"intrinsics.json", "truth/poses.json", "truth/joints.txt",
                                        kSubjectFile};
    for (int f = 1; f <= a.options.frames; ++f)
      for (const char* file : {"/depth.png", "/mask.png"})
        outputs.push_back(std::to_string(f) + file);
    check_output_dir(a.out, {}, outputs);
  }
  clear_old_frames(a.out, a.options.frames, false);
  SyntheticSequenceOptions& o = a.options;
  o.noise.enabled = !a.no_noise;
  const HandModel model = HandModel::load_default(5, o.sensor.handedness);
  std::fprintf(stderr, "synth-sequence: %d frames of a synthetic subject, seed %llu%s\n", o.frames,
               static_cast<unsigned long long>(o.seed), a.no_noise ? "" : ", sensor noise");
  const SyntheticSequence s = make_synthetic_sequence(model, PosePrior::default_prior(), o);

  begin_output_dir(a.out, "intrinsics.json");
  clear_old_frames(a.out, o.frames, true);
  const fs::path dir(a.out);
  // Folders too are the run's outputs: a failed run removes those it made (io/file.h).
  create_output_directories((dir / "truth").string());
  nlohmann::ordered_json poses = nlohmann::ordered_json::array();
  std::string joints;
  for (const std::string& n : s.marker_names) joints += n + ' ';
  joints.back() = '\n';
  for (int f = 0; f < o.frames; ++f) {
    const fs::path fd = dir / std::to_string(f + 1);
    create_output_directories(fd.string());
    write_depth_png_mm((fd / "depth.png").string(), s.frames[f].depth);
    write_mask_png((fd / "mask.png").string(), *s.frames[f].mask);
    // As glove track's poses.json names and holds them.
    poses.push_back({{"name", "frame " + std::to_string(f + 1)},
                     {"pose", nlohmann::ordered_json::parse(pose_to_json(s.poses_gt[f]))}});
    for (int t = 0; t < s.markers_gt[f].cols(); ++t)
      for (int c = 0; c < 3; ++c) {
        char v[32];
        std::snprintf(v, sizeof v, "%.4f%c", 1000 * s.markers_gt[f](c, t),
                      t + 1 == s.markers_gt[f].cols() && c == 2 ? '\n' : ' ');
        joints += v;
      }
  }
  const nlohmann::ordered_json subject = model_file_json(s.beta_gt, o.sensor.handedness);
  // The true poses with the true shape they belong to, as glove track writes its poses.
  const nlohmann::ordered_json truth = {{"model", subject}, {"frames", poses}};
  write_file_atomic((dir / "truth/poses.json").string(), truth.dump(2) + "\n");
  write_file_atomic((dir / "truth/joints.txt").string(), joints);
  write_file_atomic((dir / kSubjectFile).string(), subject.dump(2) + "\n");
  // Last: without it the folder is not a frame set, so a run cut short leaves nothing trackable.
  write_intrinsics_json((dir / "intrinsics.json").string(), o.sensor);
  std::printf(
      "wrote %s (N/depth.png in mm, N/mask.png) and intrinsics.json to %s, and the ground "
      "truth to %s/truth: poses.json, joints.txt (%zu markers, mm), subject.json (the true shape, "
      "for glove track --model)\n",
      count_of(o.frames, "frame").c_str(), a.out.c_str(), a.out.c_str(), s.marker_names.size());
}

}  // namespace

void add_sequence_command(CLI::App& app) {
  auto a = std::make_shared<SequenceArgs>();
  auto* c = app.add_subcommand(
      "synth-sequence",
      "Write a synthetic depth sequence with its ground truth (poses, joints, shape) for glove "
      "track and glove eval markers");
  // The sequence is made in memory before it is written (~0.5 MB a frame with its labels).
  c->add_option("--frames", a->options.frames, "number of frames (at most 2000)")
      ->check(CLI::Range(1, 2000))
      ->capture_default_str();
  c->add_option("--seed", a->options.seed, "random seed: the subject, its motion and the noise")
      ->check(kSeed)
      ->capture_default_str();
  c->add_option("--key-frames", a->options.key_frames,
                "frames between new finger articulations (eased in between)")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  c->add_flag("--no-noise", a->no_noise, "no sensor noise (depth noise, silhouette dropout)");
  c->add_option("--out", a->out, "output folder")->check(kNonEmptyPath)->capture_default_str();
  c->callback([a] { run_sequence(*a); });
}

}  // namespace glove::cli
