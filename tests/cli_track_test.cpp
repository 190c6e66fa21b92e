// glove track and glove eval markers end to end on a short synthetic sequence written to disk
// in the folder layout (depth PNGs in mm, masks, intrinsics, a first pose, ground-truth joints),
// and their bad inputs: a non-zero exit, a message naming the file, no output file.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "io/depth_io.h"
#include "io/frame_manifest.h"
#include "io/intrinsics_io.h"
#include "io/model_file.h"
#include "io/pose_io.h"
#include "tests/cli_run.h"
#include "tests/test_support.h"
#include "track/synthetic_sequence.h"

namespace glove {
namespace {

namespace fs = std::filesystem;
using testing_cli::RunResult;
using testing_cli::slurp;

constexpr int kFrames = 5;

class CliTrack : public testing_support::TempDirTest {
 protected:
  CliTrack() : TempDirTest("glove_cli_track_") {}
  void SetUp() override {
    TempDirTest::SetUp();
    fs::create_directories(dir_ / "seq");
    const HandModel model = HandModel::load_default(5);
    SyntheticSequenceOptions o;
    o.frames = kFrames;
    o.seed = 3;
    const SyntheticSequence s = make_synthetic_sequence(model, PosePrior::default_prior(), o);
    poses_gt_ = s.poses_gt;
    beta_gt_ = s.beta_gt;
    write_intrinsics_json((dir_ / "seq/intrinsics.json").string(), o.sensor);
    std::ofstream joints(dir_ / "joints.txt");
    for (const std::string& n : s.marker_names) joints << n << ' ';
    joints << '\n';
    for (int f = 0; f < kFrames; ++f) {
      const fs::path fd = dir_ / "seq" / std::to_string(f + 1);
      fs::create_directories(fd);
      write_depth_png_mm((fd / "depth.png").string(), s.frames[f].depth);
      write_mask_png((fd / "mask.png").string(), *s.frames[f].mask);
      if (f == 0) write_pose_json((fd / "pose.json").string(), s.poses_gt[0]);
      for (int t = 0; t < s.markers_gt[f].cols(); ++t)
        for (int c = 0; c < 3; ++c) joints << 1000 * s.markers_gt[f](c, t) << ' ';
      joints << '\n';
    }
  }
  RunResult run(const std::string& args) {
    return testing_cli::run_glove(args, (dir_ / "out.txt").string(), (dir_ / "err.txt").string());
  }
  std::vector<Pose> poses_gt_;
  Eigen::VectorXd beta_gt_;
};

double mean_joint_error(const HandModel& m, const Pose& a, const Pose& b,
                        const Eigen::VectorXd& beta) {
  return (m.posed_joints(a, beta) - m.posed_joints(b, beta)).colwise().norm().mean();
}

TEST_F(CliTrack, TrackThenEvalMarkers) {
  const auto t0 = std::chrono::steady_clock::now();
  const RunResult t =
      run("track --frames '" + path("seq") + "' --tile 64 --out '" + path("trk") + "'");
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(t.exit_code, 0) << t.err;
  const nlohmann::json file = nlohmann::json::parse(slurp(path("trk/poses.json")));
  const nlohmann::json& poses = file["frames"];
  ASSERT_EQ(poses.size(), size_t(kFrames));
  // The shape the poses were tracked with: the template's.
  EXPECT_EQ(file["model_file"], "template");
  EXPECT_EQ(file["model"]["K"], 5);
  EXPECT_EQ(file["model"]["handedness"], "right");
  EXPECT_EQ(file["model"]["beta"], nlohmann::json::parse("[1.0, 0.0, 0.0, 0.0, 0.0]"));
  // Each frame names what the lost and suspect tests compared it with: the median E_gold of the
  // frames before it (15 at most; here fewer), 0 for the first.
  std::vector<double> before;
  for (const nlohmann::json& f : poses) {
    if (before.empty() || (f["initialized"].get<bool>() && !f["lost"].get<bool>())) {
      EXPECT_EQ(f["reference_golden"], 0.0) << f["name"];
    } else {
      std::vector<double> sorted = before;
      std::sort(sorted.begin(), sorted.end());
      EXPECT_EQ(f["reference_golden"].get<double>(), sorted[sorted.size() / 2]) << f["name"];
    }
    before.push_back(f["golden"].get<double>());
  }
  EXPECT_TRUE(fs::exists(path("trk/report.html")));
  const nlohmann::json sum = nlohmann::json::parse(slurp(path("trk/summary.json")));
  // A sequence: each frame shares most of its hand with the one before, and no warning.
  EXPECT_GT(sum["consecutive_mask_iou_min"].get<double>(), 0.5);
  EXPECT_LE(sum["consecutive_mask_iou_min"].get<double>(),
            sum["consecutive_mask_iou_median"].get<double>());
  EXPECT_TRUE(sum["warnings"].empty());
  EXPECT_EQ(t.err.find("warning"), std::string::npos) << t.err;
  // The rate is the frames over the tracking's time, which the run's wall time bounds.
  const double seconds = sum["seconds"].get<double>();
  EXPECT_GT(seconds, 0);
  EXPECT_LE(seconds, wall);
  EXPECT_EQ(sum["frames"], kFrames);
  EXPECT_NEAR(sum["frames_per_second"].get<double>(), kFrames / seconds, 1e-9 * kFrames / seconds);
  EXPECT_EQ(sum["mode"], "temporal coherence");
  EXPECT_TRUE(sum["temporal_coherence"].get<bool>());
  EXPECT_EQ(sum["prior"], "built-in");
  EXPECT_EQ(sum["later_frames_from_manifest_pose"], 0);
  EXPECT_TRUE(poses[0]["from_manifest_pose"].get<bool>());
  EXPECT_FALSE(poses[1]["from_manifest_pose"].get<bool>());
  // The report has a row per frame saying where its LM started.
  const std::string html = slurp(path("trk/report.html"));
  auto count = [&](const std::string& needle) {
    int n = 0;
    for (size_t at = html.find(needle); at != std::string::npos; at = html.find(needle, at + 1))
      ++n;
    return n;
  };
  EXPECT_EQ(count("<tr><td class=\"l\">frame "), kFrames);
  EXPECT_EQ(count("<td class=\"l\">manifest pose</td>"), 1);
  EXPECT_EQ(count("<td class=\"l\">previous frame</td>"), kFrames - 1);
  const RunResult e =
      run("eval markers --frames '" + path("seq") + "' --joints '" + path("joints.txt") +
          "' --poses '" + path("trk/poses.json") + "' --fraction 0.4 --out '" + path("mk") + "'");
  ASSERT_EQ(e.exit_code, 0) << e.err;
  const nlohmann::json m = nlohmann::json::parse(slurp(path("mk/metrics.json")));
  EXPECT_EQ(m["markers"], 10);
  // Template shape, a tracked sequence, markers fitted on 2 of 5 frames: within a centimetre.
  // (The template's poses are off the true ones by its shape error, about 16 mm of mean joint
  // error here; how closely the track follows is tested with the true shape below.)
  EXPECT_LT(m["mean_marker_error_mm"].get<double>(), 10.0);
  // The three frames the markers were not fitted on have a mean of their own.
  const double held = m["held_out_mean_marker_error_mm"].get<double>();
  EXPECT_LT(held, 10.0);
  EXPECT_NE(held, m["mean_marker_error_mm"].get<double>());
  EXPECT_TRUE(fs::exists(path("mk/marker_curve.png")));
  // The same poses in reverse order would score each frame against another's joints: refused,
  // naming the frame whose name disagrees, with nothing written.
  nlohmann::json reversed = nlohmann::json::parse(slurp(path("trk/poses.json")));
  std::reverse(reversed["frames"].begin(), reversed["frames"].end());
  { std::ofstream(path("reversed.json")) << reversed.dump(); }
  const RunResult rev = run("eval markers --frames '" + path("seq") + "' --joints '" +
                            path("joints.txt") + "' --poses '" + path("reversed.json") +
                            "' --fraction 0.4 --out '" + path("mk_rev") + "'");
  EXPECT_EQ(rev.exit_code, 2) << rev.err;
  EXPECT_NE(rev.err.find("frame 1 is named 'frame " + std::to_string(kFrames) + "'"),
            std::string::npos)
      << rev.err;
  EXPECT_FALSE(fs::exists(path("mk_rev")));
}

// --prior is the one the tracker fits with: the built-in prior written out tracks as the default
// does; another prior gives other prior energies. eval markers takes it for its own tracking
// and refuses it beside --poses, which tracks nothing.
TEST_F(CliTrack, TracksWithTheGivenPrior) {
  const std::string base = "track --frames '" + path("seq") + "' --tile 48 --max-iterations 3 ";
  ASSERT_EQ(run("prior default --out '" + path("builtin.json") + "'").exit_code, 0);
  std::ofstream csv(path("poses.csv"));
  for (int i = 0; i < 12; ++i) {
    for (int j = 0; j < 28; ++j) csv << (j ? "," : "") << (j < 6 ? 0.0 : 1.0 * ((i * 7 + j) % 11));
    csv << '\n';
  }
  csv.close();
  ASSERT_EQ(run("prior fit --poses '" + path("poses.csv") + "' --out '" + path("other.json") + "'")
                .exit_code,
            0);
  auto priors = [&](const std::string& extra, const std::string& out) {
    const RunResult r = run(base + extra + " --out '" + path(out) + "'");
    EXPECT_EQ(r.exit_code, 0) << r.err;
    std::vector<double> p;
    const nlohmann::json file = nlohmann::json::parse(slurp(path(out + "/poses.json")));
    for (const auto& f : file.at("frames")) p.push_back(f.at("prior").get<double>());
    return p;
  };
  const std::vector<double> def = priors("", "t_default");
  ASSERT_EQ(def.size(), size_t(kFrames));
  EXPECT_EQ(priors("--prior '" + path("builtin.json") + "'", "t_builtin"), def);
  EXPECT_NE(priors("--prior '" + path("other.json") + "'", "t_other"), def);
  const RunResult e = run("eval markers --frames '" + path("seq") + "' --joints '" +
                          path("joints.txt") + "' --poses '" + path("t_default/poses.json") +
                          "' --prior '" + path("other.json") + "' --out '" + path("mk") + "'");
  EXPECT_EQ(e.exit_code, 2);
  EXPECT_NE(e.err.find("--prior: is the tracking's"), std::string::npos) << e.err;
  EXPECT_FALSE(fs::exists(path("mk")));
}

// With the subject's own shape from a model file (what `glove calibrate` writes), the track
// follows the true joints, and its markers come closer than a frame-0 pose held still.
TEST_F(CliTrack, TracksWithAPersonalizedModel) {
  {
    nlohmann::json m = {{"K", 5},
                        {"beta", std::vector<double>(beta_gt_.data(), beta_gt_.data() + 5)},
                        {"handedness", "right"}};
    std::ofstream(path("model.json")) << m.dump();
  }
  const RunResult t = run("track --frames '" + path("seq") + "' --model '" + path("model.json") +
                          "' --tile 64 --out '" + path("trk") + "'");
  ASSERT_EQ(t.exit_code, 0) << t.err;
  const std::vector<Pose> tracked = read_pose_sequence_json(path("trk/poses.json"));
  ASSERT_EQ(tracked.size(), size_t(kFrames));
  const HandModel model = HandModel::load_default(5);
  // Measured: 0.9-2.7 mm of mean joint error (64 px tile); frame 0's pose held still is 5.4 mm
  // off by the last frame.
  for (int f = 0; f < kFrames; ++f)
    EXPECT_LT(mean_joint_error(model, tracked[f], poses_gt_[f], beta_gt_), 0.004) << "frame " << f;
  EXPECT_LT(mean_joint_error(model, tracked[kFrames - 1], poses_gt_[kFrames - 1], beta_gt_),
            0.6 * mean_joint_error(model, poses_gt_[0], poses_gt_[kFrames - 1], beta_gt_));
  const RunResult e = run("eval markers --frames '" + path("seq") + "' --joints '" +
                          path("joints.txt") + "' --model '" + path("model.json") + "' --poses '" +
                          path("trk/poses.json") + "' --fraction 0.4 --out '" + path("mk") + "'");
  ASSERT_EQ(e.exit_code, 0) << e.err;
  const nlohmann::json m = nlohmann::json::parse(slurp(path("mk/metrics.json")));
  EXPECT_EQ(m["K"], 5);
  EXPECT_LT(m["mean_marker_error_mm"].get<double>(), 4.0);  // measured 2.4
  // Without --model the poses are scored with the shape poses.json records (the same figures);
  // with another shape than theirs they are refused, not scored on the template.
  const RunResult own = run("eval markers --frames '" + path("seq") + "' --joints '" +
                            path("joints.txt") + "' --poses '" + path("trk/poses.json") +
                            "' --fraction 0.4 --out '" + path("mk_own") + "'");
  ASSERT_EQ(own.exit_code, 0) << own.err;
  EXPECT_NE(own.err.find("scored with the shape " + path("trk/poses.json") + " records"),
            std::string::npos)
      << own.err;
  const nlohmann::json mo = nlohmann::json::parse(slurp(path("mk_own/metrics.json")));
  EXPECT_EQ(mo["mean_marker_error_mm"], m["mean_marker_error_mm"]);
  EXPECT_EQ(mo["model"], path("trk/poses.json"));
  const RunResult other = run("eval markers --frames '" + path("seq") + "' --joints '" +
                              path("joints.txt") + "' --poses '" + path("trk/poses.json") +
                              "' --model template --fraction 0.4 --out '" + path("mk_t") + "'");
  EXPECT_EQ(other.exit_code, 2);
  EXPECT_NE(other.err.find(path("trk/poses.json") + ": its poses were fitted with another shape"),
            std::string::npos)
      << other.err;
  EXPECT_FALSE(fs::exists(path("mk_t")));
  EXPECT_LT(m["held_out_mean_marker_error_mm"].get<double>(), 4.0);
}

// `glove synth-sequence`: a sequence in the folder layout with its truth, which eval markers
// scores at (almost) zero error; a rerun with fewer frames leaves exactly those; a folder of
// someone else's frames is refused and left alone.
TEST_F(CliTrack, SynthSequenceWritesASequenceAndItsTruth) {
  RunResult r = run("synth-sequence --frames 4 --seed 2 --out '" + path("gen") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  FrameSet set = load_frames(path("gen"));
  ASSERT_EQ(set.frames.size(), 4u);
  for (const LoadedFrame& f : set.frames) {
    ASSERT_TRUE(f.mask.has_value()) << f.name;
    EXPECT_FALSE(f.initial_pose.has_value()) << f.name;  // the truth is not a start pose
  }
  const PersonalizedModel subject = read_personalized_model(path("gen/truth/subject.json"));
  EXPECT_EQ(subject.K, 5);
  const PoseSequence truth = read_pose_sequence(path("gen/truth/poses.json"));
  ASSERT_EQ(truth.poses.size(), 4u);
  // The true poses carry the true shape: eval markers needs no --model to score them with it.
  ASSERT_TRUE(truth.model.has_value());
  EXPECT_EQ(truth.model->beta, subject.beta);
  r = run("eval markers --frames '" + path("gen") + "' --joints '" + path("gen/truth/joints.txt") +
          "' --poses '" + path("gen/truth/poses.json") + "' --fraction 0.5 --out '" + path("mk") +
          "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json m = nlohmann::json::parse(slurp(path("mk/metrics.json")));
  EXPECT_EQ(m["markers"], 10);
  EXPECT_LT(m["mean_marker_error_mm"].get<double>(), 0.05);  // the truth against itself
  // The same seed, two frames: the first two again, and frames 3 and 4 gone.
  r = run("synth-sequence --frames 2 --seed 2 --out '" + path("gen") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const FrameSet two = load_frames(path("gen"));
  ASSERT_EQ(two.frames.size(), 2u);
  EXPECT_EQ(two.frames[1].depth.depth, set.frames[1].depth.depth);
  EXPECT_FALSE(fs::exists(path("gen/3")));
  // A folder of frames this command did not write.
  r = run("synth-sequence --frames 2 --out '" + path("seq") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("synth-sequence did not write"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(path("seq/5/depth.png")));
  EXPECT_TRUE(fs::exists(path("seq/intrinsics.json")));
  EXPECT_FALSE(fs::exists(path("seq/truth")));
  // More frames than it makes in memory: refused as an option value, before any work.
  r = run("synth-sequence --frames 2001 --out '" + path("big") + "'");
  EXPECT_EQ(r.exit_code, testing_cli::kExitOptionValue);
  EXPECT_NE(r.err.find("--frames"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("2000"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("big")));
}

// eval markers' figures are millimetres of the quantities they name: the held-out mean is of the
// same size as the overall one, the per-marker means average to it (every marker seen in every
// frame), and the same joints given in metres (--unit 1) or with y up (--y-up) score the same.
TEST_F(CliTrack, EvalMarkersFiguresAreMillimetresWhateverTheJointsUnit) {
  {
    std::ofstream ps(path("gt_poses.json"));
    ps << "[";
    for (int f = 0; f < kFrames; ++f)
      ps << (f ? ", " : "") << "{\"pose\": " << pose_to_json(poses_gt_[f]) << "}";
    ps << "]";
  }
  // The same joints in metres, y up.
  {
    std::ifstream in(path("joints.txt"));
    std::ofstream out(path("joints_m_yup.txt"));
    std::string header;
    std::getline(in, header);
    out << header << '\n';
    for (int f = 0; f < kFrames; ++f) {
      for (int t = 0; t < 10; ++t)
        for (int c = 0; c < 3; ++c) {
          double v;
          in >> v;
          out << (c == 1 ? -v : v) / 1000 << ' ';
        }
      out << '\n';
    }
  }
  auto metrics = [&](const std::string& joints, const std::string& flags, const std::string& out) {
    const RunResult e =
        run("eval markers --frames '" + path("seq") + "' --joints '" + joints + "' --poses '" +
            path("gt_poses.json") + "' --fraction 0.4 " + flags + " --out '" + path(out) + "'");
    EXPECT_EQ(e.exit_code, 0) << e.err;
    return nlohmann::json::parse(slurp(path(out + "/metrics.json")));
  };
  const nlohmann::json m = metrics(path("joints.txt"), "", "mk");
  const double mean = m["mean_marker_error_mm"].get<double>();
  EXPECT_GT(mean, 0.5);  // the template's shape against the true one: millimetres off
  const double held = m["held_out_mean_marker_error_mm"].get<double>();
  EXPECT_GT(held, 0.5 * mean);
  EXPECT_LT(held, 2 * mean);
  double sum = 0;
  for (const auto& [name, v] : m["per_marker_mean_mm"].items()) sum += v.get<double>();
  EXPECT_NEAR(sum / 10, mean, 1e-6 * mean);
  const nlohmann::json mm = metrics(path("joints_m_yup.txt"), "--unit 1 --y-up", "mk2");
  EXPECT_NEAR(mm["mean_marker_error_mm"].get<double>(), mean, 1e-3 * mean);
  EXPECT_NEAR(mm["held_out_mean_marker_error_mm"].get<double>(), held, 1e-3 * held);
}

// Frames of both hands in one sequence are refused before the first is tracked.
TEST_F(CliTrack, RefusesASequenceOfBothHands) {
  Intrinsics left = read_intrinsics_json(path("seq/intrinsics.json"));
  left.handedness = Handedness::kLeft;
  nlohmann::json manifest = {{"intrinsics", path("seq/intrinsics.json")},
                             {"frames", nlohmann::json::array()}};
  for (int f = 1; f <= 2; ++f) {
    nlohmann::json e = {{"depth", path("seq/" + std::to_string(f) + "/depth.png")},
                        {"mask", path("seq/" + std::to_string(f) + "/mask.png")}};
    if (f == 1) e["pose"] = path("seq/1/pose.json");
    if (f == 2) e["intrinsics"] = nlohmann::json::parse(intrinsics_to_json(left));
    manifest["frames"].push_back(e);
  }
  std::ofstream(path("both.json")) << manifest.dump(2);
  const RunResult t = run("track --frames '" + path("both.json") +
                          "' --tile 32 --max-iterations 1 --out '" + path("trk") + "'");
  EXPECT_EQ(t.exit_code, 2);
  EXPECT_NE(t.err.find("frame 2's intrinsics say a different hand (left) than frame 1's (right); "
                       "track one hand at a time"),
            std::string::npos)
      << t.err;
  EXPECT_FALSE(fs::exists(path("trk")));
  // eval markers refuses them too, before the joints file (of another length) is read.
  const RunResult e = run("eval markers --frames '" + path("both.json") + "' --joints '" +
                          path("joints.txt") + "' --out '" + path("mk") + "'");
  EXPECT_EQ(e.exit_code, 2);
  EXPECT_NE(e.err.find("frame 2's intrinsics say a different hand (left)"), std::string::npos)
      << e.err;
  EXPECT_FALSE(fs::exists(path("mk")));
}

// --select and --skip-columns are option values, checked as such (CLI11's 105): an empty list
// read as joint 0 alone and "0,,3" dropped its gap before.
TEST_F(CliTrack, EvalMarkersChecksItsJointOptions) {
  const std::string base = "eval markers --frames '" + path("seq") + "' --joints '" +
                           path("joints.txt") + "' --out '" + path("mk") + "' ";
  for (const char* bad : {"--select ''", "--select 0,,3", "--select ,3", "--select 1.5",
                          "--select -1", "--skip-columns -1"}) {
    SCOPED_TRACE(bad);
    const RunResult r = run(base + bad);
    EXPECT_EQ(r.exit_code, 105) << r.err;
    EXPECT_NE(r.err.find(std::string(bad).substr(0, std::string(bad).find(' '))), std::string::npos)
        << r.err;
  }
  EXPECT_FALSE(fs::exists(path("mk")));
}

// A dangling symbolic link in --out is no output of these commands: it neither fails the run
// after the work (it did, when it was the last entry listed) nor goes away.
TEST_F(CliTrack, ADanglingLinkInTheOutputFolderIsLeftAlone) {
  for (const char* out : {"trk", "gen"}) {
    fs::create_directories(path(out));
    fs::create_symlink(path("nowhere"), path(std::string(out) + "/dangling"));
  }
  const RunResult t = run("track --frames '" + path("seq") +
                          "' --tile 32 --max-iterations 1 --out '" + path("trk") + "'");
  EXPECT_EQ(t.exit_code, 0) << t.err;
  EXPECT_TRUE(fs::exists(path("trk/poses.json")));
  const RunResult g = run("synth-sequence --frames 1 --out '" + path("gen") + "'");
  EXPECT_EQ(g.exit_code, 0) << g.err;
  EXPECT_TRUE(fs::exists(path("gen/1/depth.png")));
  for (const char* out : {"trk", "gen"})
    EXPECT_TRUE(fs::is_symlink(fs::symlink_status(path(std::string(out) + "/dangling")))) << out;
}

// --no-noise writes the noise-free frames of the same subject and motion.
TEST_F(CliTrack, SynthSequenceNoNoiseWritesCleanFrames) {
  const RunResult r =
      run("synth-sequence --frames 1 --seed 2 --no-noise --out '" + path("gen") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  SyntheticSequenceOptions o;
  o.frames = 1;
  o.seed = 2;
  o.noise.enabled = false;
  const SyntheticSequence s =
      make_synthetic_sequence(HandModel::load_default(5), PosePrior::default_prior(), o);
  const FrameSet set = load_frames(path("gen"));
  ASSERT_EQ(set.frames.size(), 1u);
  const DepthImage& got = set.frames[0].depth;
  const DepthImage& want = s.frames[0].depth;
  ASSERT_EQ(got.depth.size(), want.depth.size());
  for (size_t i = 0; i < got.depth.size(); ++i)
    ASSERT_NEAR(got.depth[i], want.depth[i], 0.0005 + 1e-6) << i;
}

TEST_F(CliTrack, RefusesAModelOfTheOtherHand) {
  std::ofstream(path("left.json")) << R"({"K": 2, "beta": [1.0, 0.0], "handedness": "left"})";
  const RunResult t = run("track --frames '" + path("seq") + "' --model '" + path("left.json") +
                          "' --tile 64 --out '" + path("trk") + "'");
  EXPECT_EQ(t.exit_code, 2);
  for (const char* part :
       {"left.json", "is a left hand but", "the intrinsics of", "name a right hand"})
    EXPECT_NE(t.err.find(part), std::string::npos) << t.err;
  EXPECT_FALSE(fs::exists(path("trk/poses.json")));
}

// --K is the template's; a model file brings its own K, so both together are refused.
TEST_F(CliTrack, RefusesKWithAModelFile) {
  std::ofstream(path("m.json")) << R"({"K": 2, "beta": [1.0, 0.0], "handedness": "right"})";
  const RunResult t = run("track --frames '" + path("seq") + "' --model '" + path("m.json") +
                          "' --K 3 --out '" + path("trk") + "'");
  EXPECT_EQ(t.exit_code, 2);
  EXPECT_NE(t.err.find("--K: the model file " + path("m.json") + " sets K"), std::string::npos)
      << t.err;
  EXPECT_FALSE(fs::exists(path("trk")));
}

// A later frame with a pose in the manifest starts from it, not from the previous frame: the
// run says so instead of calling itself temporally coherent.
TEST_F(CliTrack, SaysWhichFramesStartFromTheManifest) {
  fs::copy_file(path("seq/1/pose.json"), path("seq/3/pose.json"));
  const RunResult t = run("track --frames '" + path("seq") +
                          "' --tile 64 --max-iterations 2 --out '" + path("trk") + "'");
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_NE(t.err.find("temporal coherence, but 1 later frame from its manifest pose"),
            std::string::npos)
      << t.err;
  const nlohmann::json sum = nlohmann::json::parse(slurp(path("trk/summary.json")));
  EXPECT_EQ(sum["later_frames_from_manifest_pose"], 1);
  const nlohmann::json poses = nlohmann::json::parse(slurp(path("trk/poses.json")))["frames"];
  for (int f = 0; f < kFrames; ++f)
    EXPECT_EQ(poses[f]["from_manifest_pose"].get<bool>(), f == 0 || f == 2) << f;
  EXPECT_NE(slurp(path("trk/report.html")).find("1 later frame from its manifest pose"),
            std::string::npos);
  // Frames on their own (S1) say so too: a later frame still starts from its manifest pose
  // (two frames, both with a pose: no initializer runs).
  const nlohmann::json two = {
      {"intrinsics", path("seq/intrinsics.json")},
      {"frames",
       {{{"depth", path("seq/1/depth.png")}, {"pose", path("seq/1/pose.json")}},
        {{"depth", path("seq/3/depth.png")}, {"pose", path("seq/3/pose.json")}}}}};
  std::ofstream(path("two.json")) << two.dump();
  const RunResult i =
      run("track --frames '" + path("two.json") +
          "' --independent --tile 32 --max-iterations 1 --out '" + path("ind") + "'");
  ASSERT_EQ(i.exit_code, 0) << i.err;
  EXPECT_EQ(nlohmann::json::parse(slurp(path("ind/summary.json")))["mode"],
            "every frame on its own, but 1 later frame from its manifest pose");
  // Every frame from its manifest pose: no frame follows another, whatever the mode asked for.
  const RunResult m = run("track --frames '" + path("two.json") +
                          "' --tile 32 --max-iterations 1 --out '" + path("man") + "'");
  ASSERT_EQ(m.exit_code, 0) << m.err;
  const nlohmann::json man = nlohmann::json::parse(slurp(path("man/summary.json")));
  EXPECT_EQ(man["mode"], "every frame from its manifest pose (no temporal coherence)");
  EXPECT_FALSE(man["temporal_coherence"].get<bool>());
}

// Frames that do not follow one another (the hand jumps past its own width between them) are
// tracked with a warning that says so, on stderr, in summary.json and in the report; the same
// frames each from a manifest pose are not tracked frame to frame and get none.
TEST_F(CliTrack, WarnsWhenTheFramesDoNotLookLikeASequence) {
  const Intrinsics K = read_intrinsics_json(path("seq/intrinsics.json"));
  nlohmann::json frames = nlohmann::json::array(), posed = nlohmann::json::array();
  for (int i = 0; i < 4; ++i) {
    // Frames 1-4 of the sequence, the second and fourth moved right past the hand's width.
    const std::string n = std::to_string(i + 1);
    LoadedFrame f;
    f.camera = K;
    f.depth = read_depth_png(path("seq/" + n + "/depth.png"), K);
    f.mask = read_mask_png(path("seq/" + n + "/mask.png"), K.width, K.height);
    Pose pose = poses_gt_[i];
    if (i % 2) {
      const auto [first, last] = testing_support::mask_columns(*f.mask);
      std::vector<float> z;
      for (size_t p = 0; p < f.mask->label.size(); ++p)
        if (f.mask->label[p]) z.push_back(f.depth.depth[p]);
      const int shift = last - first + 5;
      ASSERT_LT(last + shift, K.width - 5) << "the moved hand must stay in the image";
      testing_support::shift_frame_right(f, shift, 1.0f);
      std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
      pose[0] += shift * z[z.size() / 2] / K.fx;  // global_tx: the same shift at the hand's depth
    }
    const std::string d = path("jump_" + n + ".png"), m = path("jump_mask_" + n + ".png"),
                      q = path("jump_pose_" + n + ".json");
    write_depth_png_mm(d, f.depth);
    write_mask_png(m, *f.mask);
    write_pose_json(q, pose);
    frames.push_back({{"depth", d}, {"mask", m}});
    posed.push_back({{"depth", d}, {"mask", m}, {"pose", q}});
  }
  frames[0]["pose"] = posed[0]["pose"];  // no initializer: the first frame has its pose
  // Frame 1, frame 2, frame 2 moved: one pair of two below half, which is not most of them.
  const nlohmann::json half = {
      frames[0], {{"depth", path("seq/2/depth.png")}, {"mask", path("seq/2/mask.png")}}, frames[1]};
  const auto manifest = [&](const std::string& name, const nlohmann::json& fr) {
    std::ofstream(path(name)) << nlohmann::json{
        {"intrinsics", path("seq/intrinsics.json")},
        {"frames", fr}}.dump();
    return path(name);
  };
  const std::string args = "' --tile 32 --max-iterations 1 --refine-every 0 --lost-factor 0 ";
  const RunResult t = run("track --frames '" + manifest("jump.json", frames) + args + "--out '" +
                          path("jump") + "'");
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_NE(t.err.find("track: warning: 3 of the 3 frames tracked from the previous frame's pose "
                       "share less than half of their hand pixels with it (mask IoU; lowest 0.00"),
            std::string::npos)
      << t.err;
  const nlohmann::json sum = nlohmann::json::parse(slurp(path("jump/summary.json")));
  EXPECT_EQ(sum["consecutive_mask_iou_min"], 0.0);
  EXPECT_EQ(sum["consecutive_mask_iou_median"], 0.0);
  ASSERT_EQ(sum["warnings"].size(), 1u);
  EXPECT_NE(sum["warnings"][0].get<std::string>().find("--independent"), std::string::npos);
  EXPECT_NE(slurp(path("jump/report.html")).find("<div class=\"warnings\">"), std::string::npos);
  const RunResult h =
      run("track --frames '" + manifest("half.json", half) + args + "--out '" + path("half") + "'");
  ASSERT_EQ(h.exit_code, 0) << h.err;
  EXPECT_EQ(h.err.find("warning"), std::string::npos) << h.err;
  EXPECT_EQ(nlohmann::json::parse(slurp(path("half/summary.json")))["consecutive_mask_iou_min"],
            0.0);
  // The frame checks' warnings (here a frame given twice) join the list and the report's box.
  fs::copy_file(path("jump_1.png"), path("copy_1.png"));
  fs::copy_file(path("jump_mask_1.png"), path("copy_mask_1.png"));
  const nlohmann::json copy = {{"depth", path("copy_1.png")}, {"mask", path("copy_mask_1.png")}};
  const RunResult c = run("track --frames '" + manifest("copied.json", {frames[0], copy}) + args +
                          "--out '" + path("copied") + "'");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  const nlohmann::json copied = nlohmann::json::parse(slurp(path("copied/summary.json")));
  ASSERT_EQ(copied["warnings"].size(), 1u) << copied.dump();
  EXPECT_NE(copied["warnings"][0].get<std::string>().find("a copied frame?"), std::string::npos);
  EXPECT_EQ(copied["consecutive_mask_iou_min"], 1.0);
  EXPECT_NE(slurp(path("copied/report.html")).find("a copied frame?"), std::string::npos);
  // Each frame from its own pose: none follows another, so nothing to warn about.
  const RunResult p = run("track --frames '" + manifest("posed.json", posed) + args + "--out '" +
                          path("posed") + "'");
  ASSERT_EQ(p.exit_code, 0) << p.err;
  EXPECT_EQ(p.err.find("warning"), std::string::npos) << p.err;
  const nlohmann::json posed_sum = nlohmann::json::parse(slurp(path("posed/summary.json")));
  EXPECT_TRUE(posed_sum["warnings"].empty());
  EXPECT_EQ(posed_sum["consecutive_mask_iou_min"], 0.0);
}

// `glove eval tracking` at its smallest: the personalization may use every frame of the track
// (--calibration-frames = --frames), the per-subject figures are in mm like the pooled ones, and
// --part-K / --calibration-tile choose what runs (here S3 and S4 only, on 64^2 tiles).
TEST_F(CliTrack, EvalTrackingOnEveryFrameReportsMillimetres) {
  const std::string base =
      "eval tracking --subjects 1 --frames 2 --independent-stride 0 "
      "--no-oracle --tile 64 --calibration-rounds 1 --calibration-tile 64 ";
  const RunResult twice =
      run(base + "--calibration-frames 2 --part-K 5,2,5 --out '" + path("e") + "'");
  EXPECT_EQ(twice.exit_code, 2);
  EXPECT_NE(twice.err.find("--part-K: 5 is given twice"), std::string::npos) << twice.err;
  EXPECT_FALSE(fs::exists(path("e")));
  const RunResult r = run(base + "--calibration-frames 2 --part-K 5 --out '" + path("e") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json m = nlohmann::json::parse(slurp(path("e/metrics.json")));
  EXPECT_EQ(m["calibration_frames"], 2);
  EXPECT_EQ(m["calibration_tile"], 64);
  EXPECT_EQ(m["part_K"], nlohmann::json::array({5}));
  EXPECT_EQ(m["settings"].size(), 2u) << m["settings"].dump();
  for (const char* name : {"S3", "S4"}) {
    SCOPED_TRACE(name);
    const nlohmann::json& pooled = m["settings"][name];
    const nlohmann::json& own = m["per_subject"][0]["runs"][name];
    // One subject: its run is the pool.
    EXPECT_DOUBLE_EQ(own["marker_mean_mm"].get<double>(), pooled["marker_mean_mm"].get<double>());
    EXPECT_DOUBLE_EQ(own["marker_held_out_mean_mm"].get<double>(),
                     pooled["marker_held_out_mean_mm"].get<double>());
    // Millimetres: a tracked hand's markers are off by some mm, not by some metres or microns.
    EXPECT_GT(own["marker_mean_mm"].get<double>(), 0.5);
    EXPECT_LT(own["marker_mean_mm"].get<double>(), 50.0);
  }
  EXPECT_EQ(m["per_subject"][0]["runs"]["S4"]["K"], 5);
}

TEST_F(CliTrack, BadInputsAreClearErrors) {
  // `glove init`'s default output is poses.json, track's own result file: tracking it into its
  // own folder would replace the manifest with the results. Refused before any work.
  {
    std::ofstream m(path("seq/poses.json"));
    m << R"({"intrinsics": "intrinsics.json", "frames": [{"depth": "1/depth.png"}]})";
  }
  const std::string before = slurp(path("seq/poses.json"));
  RunResult t = run("track --frames '" + path("seq/poses.json") + "' --out '" + path("seq") + "'");
  EXPECT_EQ(t.exit_code, 2);
  EXPECT_NE(t.err.find("is an input, and --out"), std::string::npos) << t.err;
  EXPECT_EQ(slurp(path("seq/poses.json")), before);
  fs::remove(path("seq/poses.json"));
  // Joints for fewer frames than the sequence.
  {
    std::ofstream j(path("short.txt"));
    for (int f = 0; f < kFrames - 1; ++f) j << "1 2 3\n";
  }
  RunResult r = run("eval markers --frames '" + path("seq") + "' --joints '" + path("short.txt") +
                    "' --out '" + path("mk") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("short.txt"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("mk/metrics.json")));
  // A personalized model with a NaN in beta.
  {
    std::ofstream m(path("bad.json"));
    m << R"({"K": 2, "beta": [1.0, "nan"]})";
  }
  r = run("track --frames '" + path("seq") + "' --model '" + path("bad.json") + "' --out '" +
          path("trk") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bad.json"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("trk/poses.json")));
  // A pose file with the wrong number of entries: two valid poses for five frames.
  {
    const std::string p = pose_to_json(rest_pose(0, 0, 0.5));
    std::ofstream ps(path("poses.json"));
    ps << "[{\"pose\": " << p << "}, {\"pose\": " << p << "}]";
  }
  r = run("eval markers --frames '" + path("seq") + "' --joints '" + path("joints.txt") +
          "' --poses '" + path("poses.json") + "' --out '" + path("mk") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("poses.json: 2 poses but 5 frames"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("mk/metrics.json")));
  // A manifest pose behind the camera: refused before the first frame is tracked.
  Pose behind = poses_gt_[0];
  behind[kTransZ] = -0.5;
  write_pose_json(path("seq/1/pose.json"), behind);
  r = run("track --frames '" + path("seq") + "' --out '" + path("trk") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(path("seq/1/pose.json")), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("covers none of the frame's hand pixels"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("tracking 5 frames"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("trk/poses.json")));
  // A frame without a usable hand, late in the sequence: refused before the first is tracked.
  write_pose_json(path("seq/1/pose.json"), poses_gt_[0]);
  // (Four pixels of depth and no mask: it loads, and the segmentation finds no hand in it.)
  const Intrinsics K = read_intrinsics_json(path("seq/intrinsics.json"));
  DepthImage speck(K.width, K.height);
  for (int y = 100; y < 102; ++y)
    for (int x = 150; x < 152; ++x) speck.at(x, y) = 0.5f;
  write_depth_png_mm(path("seq/4/depth.png"), speck);
  fs::remove(path("seq/4/mask.png"));
  r = run("track --frames '" + path("seq") + "' --out '" + path("trk") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(path("seq/4/depth.png")), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("tracking 5 frames"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace glove
