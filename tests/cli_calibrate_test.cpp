// `glove calibrate` end to end: a tiny valid manifest, and bad inputs that must fail before
// anything is written.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>
#include "tests/cli_run.h"
#include "tests/test_support.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/depth_io.h"
#include "io/intrinsics_io.h"
#include "io/mesh_io.h"
#include "io/pose_io.h"
#include "model/hand_model.h"
#include "render/tile_renderer.h"

namespace glove {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using testing_cli::RunResult;
using testing_cli::slurp;

Intrinsics small_camera() {
  Intrinsics K;
  K.width = 160;
  K.height = 120;
  K.fx = K.fy = 150.0;
  K.cx = 79.5;
  K.cy = 59.5;
  return K;
}

Pose true_pose(int f) {
  Pose p = rest_pose(0.005 * f, -0.005 * f, 0.45 + 0.03 * f);
  p[digit_param(kIndex, kSlotProximalFlexion)] = 0.3 * f;
  return p;
}

class CliCalibrate : public testing_support::TempDirTest {
 protected:
  CliCalibrate() : TempDirTest("glove_cli_calibrate_") {}
  void SetUp() override {
    TempDirTest::SetUp();
    fs::create_directories(dir_ / "1");
    fs::create_directories(dir_ / "2");
    // Two frames of a 0.95-scaled hand, rendered; initial poses a few mm off.
    const HandModel model = HandModel::load_default(2);
    Eigen::VectorXd beta = model.mean_shape();
    beta[0] = 0.95;
    const Intrinsics K = small_camera();
    const TileRenderer renderer(model.triangles(), {}, K.width, K.height);
    write_intrinsics_json(path("cam.json"), K);
    for (int f = 0; f < 2; ++f) {
      const DepthImage d = renderer.render(model.upsilon(true_pose(f), beta), K);
      write_depth_png_mm(path(std::to_string(f + 1) + "/depth.png"), d);
      if (f == 0) write_mask_png(path("1/mask.png"), coverage_mask(d));
    }
    Pose p0 = true_pose(0);
    p0[kTransX] += 0.004;
    write_pose_json(path("1/pose.json"), p0);
    Pose p1 = true_pose(1);
    p1[kTransZ] -= 0.004;
    manifest_ = {{"intrinsics", "cam.json"},
                 {"frames",
                  {{{"depth", "1/depth.png"}, {"mask", "1/mask.png"}, {"pose", "1/pose.json"}},
                   {{"depth", "2/depth.png"}, {"pose", json::parse(pose_to_json(p1))}}}}};
    write_manifest(manifest_);
  }

  void write_manifest(const json& j) const { write_text("manifest.json", j.dump(2)); }

  RunResult run(const std::string& args) const {
    return testing_cli::run_glove(args, path("stdout"), path("stderr"));
  }
  // A small calibration. The tests of what the command reads and writes run the paper's single
  // LM (fast); `pipeline` runs the whole default pipeline (calibrate/personalize.h).
  std::string calibrate_args(const std::string& frames, const std::string& out,
                             bool pipeline = false) const {
    return "calibrate --frames '" + frames + "' --K 2 --tile 64 --max-iterations 3 --out '" + out +
           "'" +
           (pipeline ? ""
                     : " --step-scales 1 --shape-starts 0 --no-reinit --polish-rounds 0 "
                       "--init-restarts 1");
  }
  // Runs a calibration that must fail naming `subject`, and must leave no result behind.
  void expect_refused(const std::string& subject, const std::string& problem) const {
    const std::string out = path("out");
    const RunResult r = run(calibrate_args(path("manifest.json"), out));
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(subject), std::string::npos) << "stderr: " << r.err;
    EXPECT_NE(r.err.find(problem), std::string::npos) << "stderr: " << r.err;
    EXPECT_FALSE(fs::exists(out + "/personalized.json"));
    EXPECT_FALSE(fs::exists(out)) << "the output folder was created for a failed run";
  }

  json manifest_;
};

TEST_F(CliCalibrate, CalibratesATinyManifest) {
  const std::string out = path("out");
  const RunResult r = run(calibrate_args(path("manifest.json"), out, true));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"personalized.json", "personalized.glb", "rest.ply", "rest.obj",
                        "frame_0.ply", "frame_1.obj", "metrics.json", "report.html"})
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  // The meshes carry the template's UV layout: OBJ's `f v/vt` faces over one vt per UV.
  const std::string obj = slurp(out + "/rest.obj");
  EXPECT_NE(obj.find("\nvt "), std::string::npos);
  EXPECT_NE(obj.find("\nf 1/1 "), std::string::npos) << obj.substr(0, 200);
  // The PLY meshes hold the same UVs per face corner, over the model's own vertices.
  const HandModel model = HandModel::load_default(2);
  const Eigen::Matrix2Xd& uv = model.corner_uv();
  for (const char* f : {"rest.ply", "frame_0.ply"}) {
    const PlyMesh ply = read_ply(out + "/" + f);
    EXPECT_EQ(ply.vertices.cols(), model.num_vertices()) << f;
    ASSERT_EQ(ply.corner_uv.cols(), uv.cols()) << f;
    EXPECT_LT((ply.corner_uv - uv).cwiseAbs().maxCoeff(), 1e-6) << f;
  }
  const json p = json::parse(slurp(out + "/personalized.json"));
  EXPECT_EQ(p.at("K"), 2);
  ASSERT_EQ(p.at("beta").size(), 2u);
  // The report links it.
  EXPECT_NE(slurp(out + "/report.html").find("<a href=\"personalized.glb\">"), std::string::npos);
  // The rigged hand holds the fitted shape: its joints are L(β) (docs/io.md, "Rigged hand").
  const Eigen::VectorXd beta{{p.at("beta")[0].get<double>(), p.at("beta")[1].get<double>()}};
  EXPECT_LT((load_hand_glb(out + "/personalized.glb").joints -
             HandModel::load_default(2).shape_basis().joints(beta))
                .cwiseAbs()
                .maxCoeff(),
            1e-9);
  ASSERT_EQ(p.at("poses").size(), 2u);
  ASSERT_EQ(p.at("energies").size(), 2u);
  // The whole pipeline ran (calibrate/personalize.h): three step scales of at most three
  // iterations each, up to three times (the first shape start's run, the kept one's, and the
  // re-initialized fit, each continuing the last when kept).
  EXPECT_LE(p.at("summary").at("iterations").get<int>(), 3 * 3 * 3);
  const json m = json::parse(slurp(out + "/metrics.json"));
  // Shape starts at K = 2: β_mean and β_2 -/+ 1 SD, the lowest kept.
  const json& starts = m.at("shape_starts").at("starts");
  ASSERT_EQ(starts.size(), 3u);
  EXPECT_EQ(starts[0].at("beta"), json::array({1.0, 0.0}));
  EXPECT_EQ(starts[1].at("beta"), json::array({1.0, -1.0}));
  EXPECT_EQ(starts[2].at("beta"), json::array({1.0, 1.0}));
  // The kept path is start 1's or the lowest start's (step 2 runs from both when they differ).
  const int kept = m.at("shape_starts").at("kept").get<int>();
  ASSERT_TRUE(kept >= 0 && kept < 3) << kept;
  if (kept != 0) {
    for (const json& s : starts)
      EXPECT_LE(starts[kept].at("energy").get<double>(), s.at("energy").get<double>());
  }
  EXPECT_EQ(m.at("reinit").at("first_energy").get<double>(),
            starts[kept].at("energy").get<double>());
  EXPECT_TRUE(m.at("reinit").at("run").get<bool>());
  EXPECT_EQ(m.at("step_scales").size(), 3u);
  // Every pose was given: nothing initialized, so no handedness check.
  EXPECT_EQ(m.at("handedness_check"), json({{"ran", false}}));
  // The polish only ever lowers the energy, so the result is at most the LM's last.
  const double lm_last = m.at("reinit").at("kept").get<bool>()
                             ? m.at("reinit").at("reinit_energy").get<double>()
                             : m.at("reinit").at("first_energy").get<double>();
  EXPECT_LE(p.at("summary").at("energy_final").get<double>(), lm_last);
  EXPECT_EQ(m.at("energy_lm_final").get<double>(), lm_last);
  // energy_final is the result's: the frames' final energies summed, after the polish.
  double frames_sum = 0;
  for (const json& e : p.at("energies"))
    frames_sum += e.at("golden_final").get<double>() + e.at("prior_final").get<double>();
  EXPECT_NEAR(p.at("summary").at("energy_final").get<double>(), frames_sum, 1e-15);
  // The fit moves: E below half its start (measured 5.5e-4 -> 1.5e-4 with the LM alone) and
  // β_1 from the template's 1.0 most of the way to the data's 0.95 (measured 0.962).
  EXPECT_LT(p.at("summary").at("energy_final").get<double>(),
            0.5 * p.at("summary").at("energy_initial").get<double>());
  EXPECT_NEAR(p.at("beta")[0].get<double>(), 0.95, 0.025);
  // Each pose is a pose file of its own, as `glove render --pose` reads it.
  const Pose back = parse_pose_json(p.at("poses")[1].dump(), "poses[1]");
  EXPECT_TRUE(pose_within_limits(back));
  EXPECT_EQ(p.at("frames")[0].at("name"), "frame 1");
  // Each step of the pipeline reports every frame.
  for (const char* line :
       {"calibrate: re-init frame 2:", "calibrate: polish frame 1:", "calibrate: polish frame 2:"})
    EXPECT_NE(r.err.find(line), std::string::npos) << line << "\n" << r.err;
}

// The paper's schedule alone: one LM run at Table 1's steps, no re-initialization, no polish.
TEST_F(CliCalibrate, RunsThePapersScheduleAlone) {
  const std::string out = path("out");
  const RunResult r = run(calibrate_args(path("manifest.json"), out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json p = json::parse(slurp(out + "/personalized.json"));
  const json m = json::parse(slurp(out + "/metrics.json"));
  EXPECT_LE(p.at("summary").at("iterations").get<int>(), 3);
  EXPECT_FALSE(m.at("reinit").at("run").get<bool>());
  EXPECT_EQ(m.at("polished_frames"), 0);
  EXPECT_EQ(r.err.find("re-init"), std::string::npos) << r.err;
  EXPECT_LT(p.at("summary").at("energy_final").get<double>(),
            0.5 * p.at("summary").at("energy_initial").get<double>());
  EXPECT_NEAR(p.at("beta")[0].get<double>(), 0.95, 0.025);
}

// A mask mostly over pixels without depth (another frame's, say) is named as soon as the frames
// are loaded, before the fit, and again with the result.
TEST_F(CliCalibrate, WarnsOfAWrongMaskBeforeTheFit) {
  const Intrinsics K = small_camera();
  LabelImage everywhere(K.width, K.height);
  std::fill(everywhere.label.begin(), everywhere.label.end(), kMaskHand);
  write_mask_png(path("2/mask.png"), everywhere);
  manifest_["frames"][1]["mask"] = "2/mask.png";
  write_manifest(manifest_);
  const std::string out = path("out");
  const RunResult r = run(calibrate_args(path("manifest.json"), out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const size_t warning = r.err.find("calibrate: warning: ");
  const size_t fit = r.err.find("calibrate: 2 frames from");
  ASSERT_NE(warning, std::string::npos) << r.err;
  ASSERT_NE(fit, std::string::npos) << r.err;
  EXPECT_LT(warning, fit) << r.err;
  EXPECT_NE(r.err.find("have no depth"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("calibrate: warning: ", fit), std::string::npos) << r.err;
  const json m = json::parse(slurp(out + "/metrics.json"));
  ASSERT_GE(m.at("warnings").size(), 1u);
  EXPECT_NE(m.at("warnings")[0].get<std::string>().find("have no depth"), std::string::npos);
  // And at the top of the report, for whoever reads it and not the terminal.
  const std::string html = slurp(out + "/report.html");
  const size_t box = html.find("<div class=\"warnings\">");
  ASSERT_NE(box, std::string::npos);
  EXPECT_NE(html.find("have no depth", box), std::string::npos);
}

// Given relative paths, personalized.json still names the depth files absolutely, as `glove
// init` does, so it is valid from any folder.
TEST_F(CliCalibrate, NamesTheFramesAbsolutely) {
  const RunResult r = testing_cli::run_glove(
      "calibrate --frames manifest.json --K 2 --tile 64 --max-iterations 1 --out rel",
      path("stdout"), path("stderr"), dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json p = json::parse(slurp(path("rel/personalized.json")));
  const fs::path depth = p.at("frames")[1].at("depth").get<std::string>();
  EXPECT_TRUE(depth.is_absolute()) << depth;
  EXPECT_TRUE(fs::equivalent(depth, path("2/depth.png"))) << depth;
}

// `glove synth` (the demo's experiment): the same seed gives the same subject, frames and fit,
// on one thread or two; another seed gives another subject. Only the timings differ.
TEST_F(CliCalibrate, SynthIsDeterministicForASeed) {
  auto metrics = [&](const std::string& out, const std::string& env) {
    const RunResult r = testing_cli::run_glove(
        "synth --frames 3 --K 2 --tile 48 " + out + " --out '" + path("syn_" + env) + "'",
        path("stdout"), path("stderr"));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    json m = json::parse(slurp(path("syn_" + env + "/metrics.json")));
    for (const char* t : {"seconds", "lm_seconds", "seconds_per_iteration", "tiles_per_second"})
      m.erase(t);
    return m;
  };
  const json a = metrics("--seed 5", "a");
  ASSERT_TRUE(a.contains("beta_est"));
  EXPECT_EQ(metrics("--seed 5", "b"), a);
  // On one thread and on three, whatever the machine's cores or the environment say.
  const char* threads = std::getenv("OMP_NUM_THREADS");
  const std::string saved = threads ? threads : "";
  for (const char* n : {"1", "3"}) {
    setenv("OMP_NUM_THREADS", n, 1);
    EXPECT_EQ(metrics("--seed 5", std::string("threads") + n), a) << n << " threads";
  }
  if (threads) {
    setenv("OMP_NUM_THREADS", saved.c_str(), 1);
  } else {
    unsetenv("OMP_NUM_THREADS");
  }
  const json other = metrics("--seed 6", "c");
  EXPECT_NE(other["beta_gt"], a["beta_gt"]);
  // The rigged hand of the calibrated β too, byte for byte; another subject's differs.
  const std::string glb = slurp(path("syn_a/personalized.glb"));
  EXPECT_GT(glb.size(), 100000u);
  for (const char* run : {"b", "threads1", "threads3"})
    EXPECT_TRUE(slurp(path(std::string("syn_") + run + "/personalized.glb")) == glb) << run;
  EXPECT_FALSE(slurp(path("syn_c/personalized.glb")) == glb);
}

// `glove synth --pipeline` (what `glove demo` runs): calibrate's pipeline on the same subject,
// its steps and the posed-model errors in metrics.json, deterministic, and no higher an energy
// than the paper's single run from the same start.
TEST_F(CliCalibrate, SynthPipelineRecordsItsStepsAndEndsNoHigher) {
  auto metrics = [&](const std::string& flags, const std::string& name) {
    const RunResult r = testing_cli::run_glove(
        "synth --frames 2 --K 2 --tile 48 --seed 5 " + flags + " --out '" + path(name) + "'",
        path("stdout"), path("stderr"));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    json m = json::parse(slurp(path(name + "/metrics.json")));
    // The rates are the LM's, which is part of the fit (the pipeline's searches are not).
    const double lm = m["lm_seconds"].get<double>();
    EXPECT_GT(lm, 0);
    EXPECT_LE(lm, m["seconds"].get<double>());
    EXPECT_NEAR(m["tiles_per_second"].get<double>() * lm, m["tiles_rendered"].get<double>(),
                1e-6 * m["tiles_rendered"].get<double>());
    for (const char* t : {"seconds", "lm_seconds", "seconds_per_iteration", "tiles_per_second"})
      m.erase(t);
    return m;
  };
  const json single = metrics("", "one");
  const json a = metrics("--pipeline", "pa");
  EXPECT_EQ(metrics("--pipeline", "pb"), a);
  EXPECT_FALSE(single["pipeline"].get<bool>());
  EXPECT_FALSE(single.contains("reinit"));
  ASSERT_TRUE(a["pipeline"].get<bool>());
  EXPECT_TRUE(a["reinit"]["run"].get<bool>());
  EXPECT_EQ(a["beta_gt"], single["beta_gt"]);
  EXPECT_LE(a["energy_final"].get<double>(), single["energy_final"].get<double>());
  for (const json* m : {&single, &a}) {
    const json& e = (*m)["posed_err_mm"];
    EXPECT_LT(e["final_mean"].get<double>(), e["initial_mean"].get<double>());
    EXPECT_GE(e["final_worst_frame"].get<double>(), e["final_mean"].get<double>());
    ASSERT_EQ((*m)["per_frame"].size(), 2u);
    EXPECT_GT((*m)["per_frame"][0]["posed_err_initial_mm"].get<double>(), 0);
  }
  // The report names both times: the LM's and the whole fit's.
  const std::string html = slurp(path("pa/report.html"));
  EXPECT_NE(html.find("LM time"), std::string::npos);
  EXPECT_NE(html.find("fit time (LM and pose searches)"), std::string::npos);
  EXPECT_EQ(slurp(path("one/report.html")).find("fit time"), std::string::npos);
}

// What synth's metrics.json says is in millimetres and of the quantity it names: the same seed's
// run through bench calibration gives the same rest-pose vertex errors, the worst frame is the
// largest final per-frame error, and the initial mean is the per-frame initial errors' mean.
// An LM that takes no step lowers no energy. The report knows the true shape.
TEST_F(CliCalibrate, SynthMetricsAgreeWithBenchAndPerFrame) {
  const std::string common = "--frames 2 --K 2 --tile 48 --max-iterations 2";
  RunResult r = run("synth " + common + " --seed 5 --out '" + path("syn") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json m = json::parse(slurp(path("syn/metrics.json")));
  r = run("bench calibration --seeds 1 --first-seed 5 " + common + " --json '" + path("b.json") +
          "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json b = json::parse(slurp(path("b.json")));
  ASSERT_EQ(b["runs"].size(), 1u);
  const json& run0 = b["runs"][0];
  const json& v = m["vertex_err_mm"];
  EXPECT_DOUBLE_EQ(v["initial_mean"].get<double>(),
                   run0["vertex_err_initial_mean_mm"].get<double>());
  EXPECT_DOUBLE_EQ(v["final_mean"].get<double>(), run0["vertex_err_final_mean_mm"].get<double>());
  EXPECT_DOUBLE_EQ(v["final_max"].get<double>(), run0["vertex_err_final_max_mm"].get<double>());
  EXPECT_DOUBLE_EQ(b["median_vertex_err_final_mean_mm"].get<double>(),
                   v["final_mean"].get<double>());
  // --json holds what stdout prints: the worst max error, the time, the seeds.
  EXPECT_DOUBLE_EQ(b["worst_vertex_err_final_max_mm"].get<double>(), v["final_max"].get<double>());
  EXPECT_DOUBLE_EQ(b["median_seconds"].get<double>(), run0["seconds"].get<double>());
  EXPECT_EQ(b["seeds"], 1);
  EXPECT_EQ(b["first_seed"], 5);
  EXPECT_GT(v["initial_mean"].get<double>(), 0.1);  // millimetres: a template is that far off
  double worst = 0, initial_sum = 0;
  for (const json& f : m["per_frame"]) {
    worst = std::max(worst, f["posed_err_final_mm"].get<double>());
    initial_sum += f["posed_err_initial_mm"].get<double>();
  }
  const json& e = m["posed_err_mm"];
  EXPECT_NEAR(e["final_worst_frame"].get<double>(), worst, 1e-9);
  EXPECT_NEAR(e["initial_mean"].get<double>(), initial_sum / 2, 1e-9);
  EXPECT_NE(slurp(path("syn/report.html")).find("<th>ground truth</th>"), std::string::npos);
  r = run("bench calibration --seeds 1 --frames 1 --K 1 --tile 16 --max-iterations 0 --json '" +
          path("b0.json") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(slurp(path("b0.json")))["seeds_lowering_energy"], 0);
}

// A folder where one of synth's outputs goes is refused before the experiment, whichever output.
TEST_F(CliCalibrate, SynthRefusesAFolderInTheWayOfAnyOutput) {
  for (const char* name : {"heatmap_signed.png", "convergence.png", "report.html"}) {
    SCOPED_TRACE(name);
    fs::remove_all(path("syn"));
    fs::create_directories(path("syn") + "/" + name + "/x");
    const RunResult r = run("synth --frames 1 --K 1 --tile 16 --out '" + path("syn") + "'");
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(path("syn") + "/" + name), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("synth: 1 synthetic frames"), std::string::npos)
        << "refused only after the work: " << r.err;
  }
}

// The step scales' bounds are in the range, as the help says ("each in [0.01, 100]").
TEST_F(CliCalibrate, AcceptsStepScalesAtTheirBounds) {
  const RunResult r = run("calibrate --frames '" + path("manifest.json") +
                          "' --K 2 --tile 32 --max-iterations 0 --step-scales 0.01,100 "
                          "--no-reinit --polish-rounds 0 --init-restarts 1 --out '" +
                          path("out") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(slurp(path("out/metrics.json")))["step_scales"].size(), 2u);
}

TEST_F(CliCalibrate, RefusesAMissingManifest) {
  const std::string out = path("out");
  const RunResult r = run(calibrate_args(path("absent.json"), out));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(path("absent.json") + ": cannot open for reading"), std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliCalibrate, RefusesANaNPose) {
  json pose = json::parse(pose_to_json(true_pose(0)));
  pose["pose"]["global_tx"] = "NaN";
  write_text("1/pose.json", pose.dump());
  expect_refused(path("1/pose.json"), "global_tx");
}

TEST_F(CliCalibrate, RefusesAnOutOfLimitPose) {
  json pose = json::parse(pose_to_json(true_pose(0)));
  pose["pose"]["index_pip_flexion"] = 400;
  write_text("1/pose.json", pose.dump());
  expect_refused(path("1/pose.json"), "outside its limits");
}

// A start pose that puts the hand behind the camera (or anywhere off the hand) would fit
// nothing: refused before any work, naming the pose file, or the frame for an inline pose.
TEST_F(CliCalibrate, RefusesAPoseThatMissesTheHand) {
  Pose behind = true_pose(0);
  behind[kTransZ] = -0.4;
  write_pose_json(path("1/pose.json"), behind);
  expect_refused(path("1/pose.json"), "covers none of the frame's hand pixels");
  write_pose_json(path("1/pose.json"), true_pose(0));
  Pose aside = true_pose(1);
  aside[kTransX] += 0.5;  // half a metre to the side
  manifest_["frames"][1]["pose"] = json::parse(pose_to_json(aside));
  write_manifest(manifest_);
  expect_refused(path("manifest.json"), "frame 2's inline pose: the model at this pose");
}

// Option values that would run without error to a meaningless result.
TEST_F(CliCalibrate, RefusesMeaninglessStepScalesAndSeeds) {
  const std::string base = calibrate_args(path("manifest.json"), path("out"), true);
  for (const auto& [flag, problem] : std::vector<std::pair<std::string, std::string>>{
           {"--step-scales 1,,2", "entry 2 is empty"},
           {"--step-scales 1e-300", "a step scale is in [0.01, 100]"},
           {"--step-scales 1,x", "entry 2 \"x\" is not a number"},
           {"--seed 99999999999999999999", "a seed is at most"}}) {
    const RunResult r = run(base + " " + flag);
    EXPECT_EQ(r.exit_code, testing_cli::kExitOptionValue) << flag;
    EXPECT_NE(r.err.find(problem), std::string::npos) << flag << ": " << r.err;
    EXPECT_FALSE(fs::exists(path("out"))) << flag;
  }
  const RunResult r = run("calibrate --frames '' --out '" + path("out") + "'");
  EXPECT_EQ(r.exit_code, testing_cli::kExitOptionValue);
  EXPECT_NE(r.err.find("--frames"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("a path, not \"\""), std::string::npos) << r.err;
}

// A folder where an output file goes would fail its rename after the work: said before it.
TEST_F(CliCalibrate, RefusesAnOutputFolderWithAFolderInTheWay) {
  fs::create_directories(dir_ / "out" / "report.html");
  const RunResult r = run(calibrate_args(path("manifest.json"), path("out")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(path("out/report.html") + ": is in the way of an output file"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find("calibrate: 2 frames"), std::string::npos) << "it calibrated first";
  EXPECT_FALSE(fs::exists(path("out/personalized.json")));
  EXPECT_FALSE(fs::exists(path("out/rest.ply")));
}

// A rerun that fails while writing (a full disk, here a file-size limit) leaves the previous run's
// files as they were, byte for byte, and no temporary: the outputs are put in place together
// when the command succeeds (io/file.h, OutputBatch). The failure exits 3, not 2: the input was
// fine. `glove synth` writes metrics.json first and larger files after it (personalized.glb,
// then the figures), so the limit lets the first write through and stops a later one.
TEST_F(CliCalibrate, AFailedWriteLeavesThePreviousResultAsItWas) {
  const std::string out = path("out");
  const auto synth = [&](int seed) {
    return "synth --frames 2 --K 2 --tile 48 --seed " + std::to_string(seed) + " --out '" + out +
           "'";
  };
  const auto files = [&] {
    std::map<std::string, std::string> bytes;
    for (const auto& e : fs::directory_iterator(out))
      bytes[e.path().filename().string()] = slurp(e.path());
    return bytes;
  };
  ASSERT_EQ(run(synth(5)).exit_code, 0);
  const std::map<std::string, std::string> before = files();
  size_t largest = 0;
  for (const auto& [name, bytes] : before) largest = std::max(largest, bytes.size());
  const size_t first = before.at("metrics.json").size();
  ASSERT_GT(largest, 4 * first);
  // ulimit -f counts 512-byte blocks; XFSZ ignored, so the write fails instead of killing.
  const size_t blocks = (first + largest) / 2 / 512;
  const RunResult r =
      testing_cli::run_glove(synth(6), path("stdout"), path("stderr"), "",
                             "ulimit -f " + std::to_string(blocks) + " && trap '' XFSZ && ");
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("write failed"), std::string::npos) << r.err;
  const std::map<std::string, std::string> after = files();
  EXPECT_EQ(after.size(), before.size());
  for (const auto& [name, bytes] : after) {
    const auto it = before.find(name);
    ASSERT_NE(it, before.end()) << name << " is new";
    EXPECT_TRUE(it->second == bytes) << name << " changed";
  }
  // Without the limit the same rerun replaces them.
  ASSERT_EQ(run(synth(6)).exit_code, 0);
  EXPECT_NE(slurp(out + "/metrics.json"), before.at("metrics.json"));
}

TEST_F(CliCalibrate, RefusesAWrongPoseLength) {
  write_text("1/pose.json", json{{"theta", std::vector<double>(27, 0.0)}}.dump());
  expect_refused(path("1/pose.json"), "27 entries");
}

TEST_F(CliCalibrate, RefusesMissingIntrinsics) {
  json j = manifest_;
  j.erase("intrinsics");
  write_manifest(j);
  expect_refused(path("manifest.json"), "no intrinsics");
  j["intrinsics"] = "gone.json";
  write_manifest(j);
  expect_refused(path("gone.json"), "cannot open");
}

TEST_F(CliCalibrate, RefusesACorruptPng) {
  // The signature, an IHDR chunk's length and type, then not an IHDR.
  const char bytes[] = "\x89PNG\r\n\x1a\n\0\0\0\rIHDRgarbage";
  write_text("2/depth.png", std::string(bytes, sizeof bytes - 1));
  expect_refused(path("2/depth.png"), "corrupt PNG");
}

TEST_F(CliCalibrate, InitializesFramesWithoutPoses) {
  json j = manifest_;
  j["frames"][1].erase("pose");
  write_manifest(j);
  const RunResult r = run(calibrate_args(path("manifest.json"), path("out")));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("frame 2: initialized pose"), std::string::npos) << r.err;
  EXPECT_TRUE(std::filesystem::exists(path("out") + "/personalized.json"));
  const json m = json::parse(slurp(path("out") + "/metrics.json"));
  EXPECT_EQ(m.at("init").at("frames_initialized"), 1);
  EXPECT_EQ(m.at("init").at("restarts"), 1);  // --init-restarts 1 of calibrate_args
  // The run's seconds are all of it: the initialization, the handedness check and the fit.
  const double init_s = m.at("init").at("seconds").get<double>();
  EXPECT_GT(init_s, 0);
  EXPECT_GE(m.at("seconds").get<double>(),
            init_s + m.at("handedness_check").at("seconds").get<double>() +
                m.at("fit_seconds").get<double>());
  EXPECT_GE(m.at("fit_seconds").get<double>(), m.at("lm_seconds").get<double>());
  // The initialized frame alone is checked against the other hand (a given pose is the user's).
  const json& hc = m.at("handedness_check");
  EXPECT_TRUE(hc.at("ran").get<bool>());
  EXPECT_EQ(hc.at("frames"), json::array({"frame 2"}));
  EXPECT_EQ(hc.at("given_energy").size(), 1u);
  EXPECT_FALSE(hc.at("other_fits_better").get<bool>());
  EXPECT_EQ(m.at("warnings"), json::array());
  EXPECT_NE(r.err.find("calibrate: handedness check: the left hand's initializer energy is "),
            std::string::npos)
      << r.err;
  // --handedness-check 0: the frame is initialized, not checked.
  const RunResult off =
      run("calibrate --frames '" + path("manifest.json") + "' --out '" + path("off") +
          "' --K 2 --tile 32 --max-iterations 0 --step-scales 1 --no-reinit --polish-rounds 0 "
          "--init-restarts 1 --handedness-check 0");
  ASSERT_EQ(off.exit_code, 0) << off.err;
  EXPECT_EQ(off.err.find("handedness check"), std::string::npos) << off.err;
  EXPECT_EQ(json::parse(slurp(path("off") + "/metrics.json")).at("handedness_check"),
            json({{"ran", false}}));
}

// CLI11's number checks let "nan" through; every floating-point option refuses it.
TEST_F(CliCalibrate, RefusesANaNLambda) {
  const RunResult r = run(calibrate_args(path("manifest.json"), path("out")) + " --lambda nan");
  EXPECT_EQ(r.exit_code, testing_cli::kExitOptionValue);
  EXPECT_NE(r.err.find("--lambda"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("finite"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out")));
}

// A negative weight is refused in one short line (CLI11's own check printed DBL_MAX in full).
TEST_F(CliCalibrate, RefusesANegativeLambdaInOneLine) {
  const RunResult r = run(calibrate_args(path("manifest.json"), path("out")) + " --lambda -1");
  EXPECT_EQ(r.exit_code, testing_cli::kExitOptionValue);
  EXPECT_NE(r.err.find("--lambda: must be at least 0, got -1"), std::string::npos) << r.err;
  EXPECT_LT(r.err.size(), 200u) << r.err;
  EXPECT_FALSE(fs::exists(path("out")));
}

// A weight so large that the frames no longer count (1e308 used to fail inside the solver on a
// non-finite Jacobian, then write the template as the result) is refused up front.
TEST_F(CliCalibrate, RefusesALambdaThatDrownsTheFrames) {
  const RunResult r = run(calibrate_args(path("manifest.json"), path("out")) + " --lambda 1e308");
  EXPECT_EQ(r.exit_code, testing_cli::kExitOptionValue);
  EXPECT_NE(r.err.find("--lambda: must be at most 1e6"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out")));
}

// A prior whose mean lies outside the joint limits would make the energy overflow: refused
// naming the file, before any work.
TEST_F(CliCalibrate, RefusesANonsensePrior) {
  ASSERT_EQ(run("prior default --out '" + path("prior.json") + "'").exit_code, 0);
  json p = json::parse(slurp(path("prior.json")));
  p["mean"][0] = 1e300;
  write_text("prior.json", p.dump());
  const RunResult r = run(calibrate_args(path("manifest.json"), path("out")) + " --prior '" +
                          path("prior.json") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(path("prior.json")), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("outside the joint's limits"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out")));
  // A file in degrees, or one with a misspelt key, would be misread: refused.
  ASSERT_EQ(run("prior default --out '" + path("prior.json") + "'").exit_code, 0);
  for (const auto& [key, value, words] : std::vector<std::tuple<std::string, json, std::string>>{
           {"units", "degrees", "'units' is \"degrees\"; a prior file is in radians"},
           {"covariances", json::array(), "unknown field 'covariances'"}}) {
    json bad = json::parse(slurp(path("prior.json")));
    bad[key] = value;
    write_text("bad_prior.json", bad.dump());
    const RunResult b = run(calibrate_args(path("manifest.json"), path("out")) + " --prior '" +
                            path("bad_prior.json") + "'");
    EXPECT_EQ(b.exit_code, 2) << key;
    EXPECT_NE(b.err.find(path("bad_prior.json") + ": " + words), std::string::npos) << b.err;
  }
  EXPECT_FALSE(fs::exists(path("out")));
}

// --out below a file cannot be created: said before the calibration runs, not after.
TEST_F(CliCalibrate, RefusesAnOutputBelowAFile) {
  write_text("afile", "not a folder");
  const RunResult r = run(calibrate_args(path("manifest.json"), path("afile/sub")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("cannot create --out"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("calibrate: 2 frames"), std::string::npos) << "it calibrated first";
}

// A folder where an output's temporary goes (the atomic write of frame_0.obj would fail) is
// refused before the fit, and the finished folder of the earlier run stays as it was.
TEST_F(CliCalibrate, AFolderInTheWayOfATemporaryIsRefusedFirst) {
  const std::string out = path("out");
  ASSERT_EQ(run(calibrate_args(path("manifest.json"), out)).exit_code, 0);
  const std::string finished = slurp(out + "/personalized.json");
  fs::create_directories(out + "/frame_0.obj.tmp");
  const RunResult r = run(calibrate_args(path("manifest.json"), out));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(out + "/frame_0.obj.tmp: is in the way of an output's temporary file"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find("calibrate: 2 frames"), std::string::npos) << "it calibrated first";
  EXPECT_EQ(slurp(out + "/personalized.json"), finished);
  // So is a symbolic link there: the writer creates the temporary itself, never through a link.
  fs::remove(out + "/frame_0.obj.tmp");
  write_text("target.txt", "the link's target");
  fs::create_symlink(path("target.txt"), out + "/report.html.tmp");
  const RunResult l = run(calibrate_args(path("manifest.json"), out));
  EXPECT_EQ(l.exit_code, 2);
  EXPECT_NE(l.err.find(out + "/report.html.tmp: is in the way of an output's temporary file (a "
                             "symbolic link)"),
            std::string::npos)
      << l.err;
  EXPECT_EQ(l.err.find("calibrate: 2 frames"), std::string::npos) << "it calibrated first";
  EXPECT_EQ(slurp(path("target.txt")), "the link's target");
  EXPECT_EQ(slurp(out + "/personalized.json"), finished);
}

// The per-frame outputs (frame_<i>.ply/.obj, overlay_<i>.png) are checked against every file
// the frames were read from, not only against the manifest: here frame 1's mask is named like
// the overlay the report would draw over it, in the folder the run would write to.
TEST_F(CliCalibrate, RefusesAnOutputThatWouldOverwriteAFrameFile) {
  fs::create_directories(path("out"));
  fs::copy_file(path("1/mask.png"), path("out/overlay_0.png"));
  manifest_["frames"][0]["mask"] = "out/overlay_0.png";
  write_manifest(manifest_);
  const std::string mask = slurp(path("out/overlay_0.png"));
  const RunResult r = run(calibrate_args(path("manifest.json"), path("out")));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("would overwrite it with overlay_0.png"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("out/overlay_0.png"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(path("out/overlay_0.png")), mask);
  EXPECT_FALSE(fs::exists(path("out/personalized.json")));
  // Into another folder the same frames calibrate.
  EXPECT_EQ(run(calibrate_args(path("manifest.json"), path("out2"))).exit_code, 0);
}

// A rerun into a folder of an earlier run with more frames leaves none of its per-frame files
// behind; files of other names, and inputs, stay.
TEST_F(CliCalibrate, ARerunRemovesTheEarlierRunsFrameFiles) {
  const std::string out = path("out");
  ASSERT_EQ(run(calibrate_args(path("manifest.json"), out)).exit_code, 0);
  for (const char* f : {"frame_7.ply", "frame_7.obj", "overlay_12.png", "frame_x.ply", "notes.png",
                        "heatmap_initial.png"})
    write_text(std::string("out/") + f, "old");
  fs::copy_file(path("1/mask.png"), path("out/overlay_5.png"));  // an input, named like a figure
  manifest_["frames"][0]["mask"] = "out/overlay_5.png";
  write_manifest(manifest_);
  const RunResult r = run(calibrate_args(path("manifest.json"), out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // heatmap_initial.png: an earlier version's map, which a report without ground truth no longer
  // draws.
  for (const char* f : {"frame_7.ply", "frame_7.obj", "overlay_12.png", "heatmap_initial.png"})
    EXPECT_FALSE(fs::exists(out + "/" + f)) << f;
  for (const char* f :
       {"frame_x.ply", "notes.png", "overlay_5.png", "frame_1.ply", "overlay_1.png"})
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
}

TEST_F(CliCalibrate, RefusesAnOutputThatIsAFile) {
  write_text("out", "not a folder");
  const RunResult r = run(calibrate_args(path("manifest.json"), path("out")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("not a directory"), std::string::npos) << r.err;
}

// personalized.json's initial figures are of the start point: the frames' initial energies sum to
// the summary's energy_initial (calibrate/calibrator.cpp), as the final ones do to energy_final.
TEST_F(CliCalibrate, InitialFrameEnergiesSumToTheInitialEnergy) {
  const std::string out = path("out");
  const RunResult r = run(calibrate_args(path("manifest.json"), out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json p = json::parse(slurp(out + "/personalized.json"));
  ASSERT_EQ(p.at("energies").size(), 2u);
  double initial = 0;
  for (const json& e : p.at("energies"))
    initial += e.at("golden_initial").get<double>() + e.at("prior_initial").get<double>();
  EXPECT_NEAR(p.at("summary").at("energy_initial").get<double>(), initial, 1e-15);
  EXPECT_GT(p.at("summary").at("energy_initial").get<double>(),
            p.at("summary").at("energy_final").get<double>());
}

}  // namespace
}  // namespace glove
