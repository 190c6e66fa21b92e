// `glove init` and `glove eval real` end to end on a one-frame rendered manifest, and bad inputs.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>
#include "tests/cli_run.h"
#include "tests/test_support.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "io/depth_io.h"
#include "io/intrinsics_io.h"
#include "io/model_file.h"
#include "io/png.h"
#include "io/pose_io.h"
#include "model/hand_model.h"
#include "render/tile_renderer.h"

namespace glove {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using testing_cli::RunResult;
using testing_cli::slurp;

// The hand facing the camera, fingers up, 45 cm away.
Pose facing_pose(const HandModel& model) {
  const HandTemplate& t = model.hand_template();
  const Eigen::Vector3d length = t.joints.col(digit_joint(kMiddle, 1)).normalized();
  Eigen::Vector3d volar = -t.dorsal.col(kWristJoint);
  volar = (volar - volar.dot(length) * length).normalized();
  Eigen::Matrix3d hand_axes, cam_axes;
  hand_axes << length, volar, length.cross(volar);
  const Eigen::Vector3d up(0, -1, 0), towards(0, 0, -1);
  cam_axes << up, towards, up.cross(towards);
  const Eigen::Matrix3d R = cam_axes * hand_axes.transpose();
  Pose p = rest_pose(0.0, 0.06, 0.45);
  const Eigen::Vector3d cba = R.eulerAngles(2, 1, 0);
  p.segment<3>(kRotX) = Eigen::Vector3d(cba[2], cba[1], cba[0]);
  p[digit_param(kIndex, kSlotProximalFlexion)] = 0.3;
  return p;
}

class CliEval : public testing_support::TempDirTest {
 protected:
  CliEval() : TempDirTest("glove_cli_eval_") {}
  void SetUp() override {
    TempDirTest::SetUp();
    fs::create_directories(dir_ / "1");
    const HandModel model = HandModel::load_default(2);
    const Intrinsics K{320, 240, 287.26, 287.26, 159.0, 119.0, 0.001, Handedness::kRight};
    const TileRenderer renderer(model.triangles(), {}, K.width, K.height);
    const DepthImage d = renderer.render(model.upsilon(facing_pose(model), model.mean_shape()), K);
    write_intrinsics_json(path("cam.json"), K);
    write_depth_png_mm(path("1/depth.png"), d);
    write_mask_png(path("1/mask.png"), coverage_mask(d));
    std::ofstream(path("manifest.json"))
        << json{{"intrinsics", "cam.json"},
                {"frames", {{{"depth", "1/depth.png"}, {"mask", "1/mask.png"}}}}}
               .dump(2);
  }

  RunResult run(const std::string& args) const {
    return testing_cli::run_glove(args, path("stdout"), path("stderr"));
  }
};

TEST_F(CliEval, InitWritesAManifestThatCalibrateTakes) {
  const RunResult r = run("init --frames '" + path("manifest.json") + "' --out '" +
                          path("poses.json") + "' --restarts 1 --tile 128");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The per-frame line is progress (stderr); stdout has the result.
  EXPECT_NE(r.err.find("init: frame 1: energy"), std::string::npos) << r.err;
  // The right hand, checked against the left: no warning.
  EXPECT_NE(r.err.find("init: handedness check: the left hand's initializer energy is "),
            std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("wrote " + path("poses.json")), std::string::npos) << r.out;
  const json j = json::parse(slurp(path("poses.json")));
  ASSERT_EQ(j.at("frames").size(), 1u);
  const Pose p = parse_pose_json(j.at("frames")[0].at("pose").dump(), "pose");
  EXPECT_TRUE(pose_within_limits(p));
  // The rendered hand's wrist is at (0, 6, 45) cm.
  EXPECT_LT((p.head<3>() - Eigen::Vector3d(0.0, 0.06, 0.45)).norm(), 0.02);
  // The output is a manifest: calibration starts from the initialized pose.
  const RunResult c = run("calibrate --frames '" + path("poses.json") +
                          "' --K 2 --tile 64 --max-iterations 2 --out '" + path("cal") + "'");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_TRUE(fs::exists(path("cal/personalized.json")));
  // init on frames that give poses estimates its own, and says so (the first run gave none).
  EXPECT_EQ(r.err.find("init: note"), std::string::npos) << r.err;
  const RunResult again = run("init --frames '" + path("poses.json") + "' --out '" +
                              path("again.json") + "' --restarts 1 --tile 64");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.err.find("init: note: 1 of the 1 frames give a pose in " + path("poses.json") +
                           "; init replaces them"),
            std::string::npos)
      << again.err;
}

// A manifest of NYU-format depth (8-bit RGB, G << 8 | B mm): init's manifest keeps the format,
// so calibrate decodes the same files the same way.
TEST_F(CliEval, InitKeepsTheDepthFormat) {
  const DepthImage d = read_depth_png(path("1/depth.png"), read_intrinsics_json(path("cam.json")));
  std::vector<std::uint8_t> rgb(3 * d.depth.size(), 0);
  for (size_t i = 0; i < d.depth.size(); ++i) {
    const int mm = static_cast<int>(std::lround(d.depth[i] * 1000));
    rgb[3 * i + 1] = static_cast<std::uint8_t>(mm >> 8);
    rgb[3 * i + 2] = static_cast<std::uint8_t>(mm & 255);
  }
  write_png_rgb8(path("1/nyu.png"), d.width, d.height, rgb.data());
  std::ofstream(path("nyu.json")) << json{
      {"intrinsics", "cam.json"},
      {"depth_format", "nyu"},
      {"frames",
       {{{"depth", "1/nyu.png"},
         {"mask", "1/mask.png"}}}}}.dump(2);
  RunResult r = run("init --frames '" + path("nyu.json") + "' --out '" + path("nyu_init.json") +
                    "' --restarts 1 --tile 128 --handedness-check 0");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err.find("handedness check"), std::string::npos) << r.err;  // off
  EXPECT_EQ(json::parse(slurp(path("nyu_init.json"))).at("depth_format"), "nyu");
  r = run("calibrate --frames '" + path("nyu_init.json") +
          "' --K 2 --tile 32 --max-iterations 1 --out '" + path("cal") + "'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  // Reading the manifest it writes back in place would replace it: refused before any work.
  r = run("init --frames '" + path("nyu.json") + "' --out '" + path("nyu.json") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("is an input"), std::string::npos) << r.err;
  // Nor the intrinsics file the frames were read with.
  const std::string cam = slurp(path("cam.json"));
  r = run("init --frames '" + path("nyu.json") + "' --out '" + path("cam.json") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(path("cam.json") + ": is an input"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(path("cam.json")), cam);
  // Nor a frame's own depth file.
  const std::string depth = slurp(path("1/nyu.png"));
  r = run("init --frames '" + path("nyu.json") + "' --out '" + path("1/nyu.png") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(path("1/nyu.png") + ": is an input"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(path("1/nyu.png")), depth);
  r = run("init --frames '" + path("nyu.json") + "' --out '" + path("absent/x.json") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("not an existing folder"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("energy"), std::string::npos) << "refused only after the work: " << r.out;
}

TEST_F(CliEval, InitRefusesAMissingFolder) {
  const RunResult r =
      run("init --frames '" + path("absent") + "' --out '" + path("poses.json") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(path("absent") + ": cannot open for reading"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("poses.json")));
}

TEST_F(CliEval, EvalRealWritesMetrics) {
  const RunResult r =
      run("eval real --frames '" + path("manifest.json") +
          "' --K 2 --tile 64 --max-iterations 2 --init-restarts 2 --out '" + path("eval") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json m = json::parse(slurp(path("eval/metrics.json")));
  EXPECT_EQ(m.at("init").at("restarts").get<int>(), 2);
  // The right hand read as the right hand: checked against the left, no warning.
  const json& hc = m.at("handedness_check");
  EXPECT_TRUE(hc.at("ran").get<bool>());
  EXPECT_EQ(hc.at("given"), "right");
  EXPECT_EQ(hc.at("frames"), json::array({"frame 1"}));
  EXPECT_GT(hc.at("energy_ratio").get<double>(), 1.0);
  EXPECT_FALSE(hc.at("other_fits_better").get<bool>());
  EXPECT_EQ(r.err.find("model fits"), std::string::npos) << r.err;  // no handedness warning
  EXPECT_NE(r.err.find("eval real: handedness check: the left hand's initializer energy is "),
            std::string::npos)
      << r.err;
  for (const char* model : {"template", "personalized"}) {
    const json& t = m.at(model).at("total");
    EXPECT_GT(t.at("iou").get<double>(), 0.7) << model;
    EXPECT_EQ(m.at(model).at("frames").size(), 1u);
    // One frame: the minimum IoU is its IoU; the MAE is in millimetres (a fit of a few
    // iterations is off by a millimetre or more, not by a thousandth of one).
    EXPECT_EQ(t.at("iou_min"), m.at(model).at("frames").at(0).at("iou")) << model;
    EXPECT_GT(t.at("depth_mae_mm").get<double>(), 0.05) << model;
    EXPECT_LT(t.at("depth_mae_mm").get<double>(), 30) << model;
    EXPECT_EQ(m.at(model).at("beta").size(), 2u);
    // The silhouette errors by part, per frame and in total: with one frame the two are equal.
    const json& e = m.at(model).at("frames").at(0).at("silhouette_errors");
    EXPECT_EQ(e.at("model_over_free_space_by_part").size(), 7u);
    EXPECT_EQ(e.at("mask_missed_by_nearest_part").size(), 8u);
    // Those touching the mask's edge are some of all the error pixels.
    long errors = e.at("model_over_unknown").get<long>();
    for (const char* k : {"model_over_free_space_by_part", "mask_missed_by_nearest_part"})
      for (const auto& [part, n] : e.at(k).items()) errors += n.get<long>();
    EXPECT_GT(e.at("at_mask_edge").get<long>(), 0) << model;
    EXPECT_LE(e.at("at_mask_edge").get<long>(), errors) << model;
    // The frame's largest patch of one kind: some of its errors, inside the frame, and the IoU
    // without it no lower than the IoU.
    const json& p = e.at("largest_patch");
    EXPECT_GT(p.at("pixels").get<long>(), 0) << model;
    EXPECT_LE(p.at("pixels").get<long>(), errors) << model;
    EXPECT_TRUE(p.at("kind") == "model over free space" || p.at("kind") == "mask missed" ||
                p.at("kind") == "model over unknown")
        << p.at("kind");
    const std::vector<int> box = p.at("box_x0_y0_x1_y1").get<std::vector<int>>();
    ASSERT_EQ(box.size(), 4u);
    EXPECT_LE(0, box[0]);
    EXPECT_LE(box[0], box[2]);
    EXPECT_LE(0, box[1]);
    EXPECT_LE(box[1], box[3]);
    EXPECT_GE(e.at("iou_without_largest_patch").get<double>(),
              m.at(model).at("frames").at(0).at("iou").get<double>())
        << model;
    // The total has the per-frame counts, summed (here: one frame), and no patch.
    json counts = e;
    counts.erase("largest_patch");
    counts.erase("iou_without_largest_patch");
    EXPECT_EQ(t.at("silhouette_errors"), counts) << model;
  }
  // The personalized fit as a model file that `glove track --model` reads: metrics.json's β.
  const json pm = json::parse(slurp(path("eval/personalized.json")));
  EXPECT_EQ(pm.at("K"), 2);
  EXPECT_EQ(pm.at("beta"), m.at("personalized").at("beta"));
  EXPECT_EQ(pm.at("poses").size(), 1u);
  EXPECT_EQ(parse_personalized_model(pm.dump(), "personalized.json").K, 2);
  // And as the rigged hand, which the report links: joints at L(β) of that β.
  EXPECT_NE(slurp(path("eval/report.html")).find("<a href=\"personalized.glb\">"),
            std::string::npos);
  const Eigen::VectorXd beta{{pm.at("beta")[0].get<double>(), pm.at("beta")[1].get<double>()}};
  EXPECT_LT((load_hand_glb(path("eval/personalized.glb")).joints -
             HandModel::load_default(2).shape_basis().joints(beta))
                .cwiseAbs()
                .maxCoeff(),
            1e-9);
  // The report shows the per-frame figures and the targets, with the values metrics.json has.
  const std::string html = slurp(path("eval/report.html"));
  EXPECT_NE(html.find("Template and personalized fit, per frame"), std::string::npos);
  char iou[16];
  std::snprintf(iou, sizeof iou, "%.3f", m.at("personalized").at("total").at("iou").get<double>());
  EXPECT_NE(html.find(std::string("<td>") + iou + "</td>"), std::string::npos) << iou;
  EXPECT_NE(html.find("personalized IoU &gt;= 0.90 on every frame"), std::string::npos);
  EXPECT_NE(html.find("E\u2032 template \u2192 personalized"), std::string::npos);
  // The personalized fit's iterations are those of the runs that made it: both when the
  // re-initialized run was kept (it continues the first), the first alone otherwise.
  const json& re = m.at("personalized").at("reinit");
  ASSERT_TRUE(re.at("run").get<bool>());
  const int first = re.at("first_iterations"), second = re.at("reinit_iterations");
  EXPECT_GT(first, 0);
  EXPECT_EQ(m.at("personalized").at("iterations").get<int>(),
            re.at("kept").get<bool>() ? first + second : first);
  // The template fit gets the same steps (calibrate/personalize.h), its shape held.
  const json& tre = m.at("template").at("reinit");
  EXPECT_TRUE(tre.at("run").get<bool>());
  EXPECT_GT(tre.at("first_iterations").get<int>(), 0);
  EXPECT_EQ(m.at("template").at("beta"), json::array({1.0, 0.0}));
}

// The project's claim on real sensor data: the personalized shape explains three of
// hadjust-user1's frames (1, 5 and 8, read from ../shared) better than the template does, in
// silhouette and in energy, with every step of the pipeline but the costly re-search. Measured
// with these options: IoU 0.895 -> 0.911, E' 7.76e-4 -> 6.61e-4, MAE 4.8 -> 4.5 mm.
TEST_F(CliEval, PersonalizedFitsRealFramesBetterThanTheTemplate) {
  if (const std::string why = testing_support::hadjust_absent(); !why.empty()) GTEST_SKIP() << why;
  const std::string H = testing_support::kHadjustDir;
  json frames = json::array();
  for (const char* f : {"1", "5", "8"})
    frames.push_back({{"depth", H + "/" + f + "/depth.png"}, {"mask", H + "/" + f + "/mask.png"}});
  std::ofstream(path("real.json"))
      << json{{"intrinsics", H + "/intrinsics.json"}, {"frames", frames}}.dump(2);
  const RunResult r = run("eval real --frames '" + path("real.json") +
                          "' --init-restarts 1 --handedness-check 0 --tile 160 --max-iterations 20 "
                          "--polish-rounds 0 --no-reinit --out '" +
                          path("real") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json m = json::parse(slurp(path("real/metrics.json")));
  const json &T = m.at("template").at("total"), &P = m.at("personalized").at("total");
  EXPECT_GT(P.at("iou").get<double>(), T.at("iou").get<double>() + 0.005);
  EXPECT_LT(P.at("energy").get<double>(), 0.95 * T.at("energy").get<double>());
  EXPECT_LE(P.at("depth_mae_mm").get<double>(), 8.0);
  for (const json& f : m.at("personalized").at("frames"))
    EXPECT_GT(f.at("iou").get<double>(), 0.88);
  // The shape moved, and stayed a plausible hand (no fit warning).
  EXPECT_NE(m.at("personalized").at("beta"), json::array({1.0, 0.0, 0.0, 0.0, 0.0}));
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
}

// A right hand whose intrinsics say "left": init, and eval real in its report too, say that the
// right hand's model fits better and what to set.
TEST_F(CliEval, WarnsWhenTheOtherHandFitsBetter) {
  Intrinsics K = read_intrinsics_json(path("cam.json"));
  K.handedness = Handedness::kLeft;
  write_intrinsics_json(path("left.json"), K);
  std::ofstream(path("left_manifest.json"))
      << json{{"intrinsics", "left.json"},
              {"frames", {{{"depth", "1/depth.png"}, {"mask", "1/mask.png"}}}}}
             .dump(2);
  const std::string warning =
      "warning: the right hand's model fits frame 1 better than the left hand's, which the "
      "intrinsics name";
  RunResult r = run("init --frames '" + path("left_manifest.json") + "' --out '" +
                    path("poses.json") + "' --restarts 1 --tile 64");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("init: " + warning), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("set \"handedness\": \"right\""), std::string::npos) << r.err;
  // Frames of both hands, each named by its intrinsics: the user's evident choice, not checked.
  fs::create_directories(path("2"));
  fs::copy_file(path("1/depth.png"), path("2/depth.png"));
  fs::copy_file(path("1/mask.png"), path("2/mask.png"));
  std::ofstream(path("both_manifest.json"))
      << json{{"frames",
               {{{"depth", "1/depth.png"}, {"mask", "1/mask.png"}, {"intrinsics", "cam.json"}},
                {{"depth", "2/depth.png"}, {"mask", "2/mask.png"}, {"intrinsics", "left.json"}}}}}
             .dump(2);
  r = run("init --frames '" + path("both_manifest.json") + "' --out '" + path("both.json") +
          "' --restarts 1 --tile 32");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err.find("handedness check"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("hand's model fits"), std::string::npos) << r.err;
  // (Frame 2 is frame 1's depth copied, which the loader notes.)
  EXPECT_NE(r.err.find("warning: frame 2's depth image is frame 1's"), std::string::npos) << r.err;

  r = run("eval real --frames '" + path("left_manifest.json") +
          "' --K 2 --tile 64 --max-iterations 1 --init-restarts 1 --polish-rounds 0 --no-reinit "
          "--out '" +
          path("eval") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("eval real: " + warning), std::string::npos) << r.err;
  const json hc = json::parse(slurp(path("eval/metrics.json"))).at("handedness_check");
  EXPECT_EQ(hc.at("given"), "left");
  EXPECT_EQ(hc.at("other"), "right");
  // Measured 0.62 in these 64² tiles (a lighter search in 64² tiles can come near 0.9:
  // docs/init.md, "Which hand").
  std::printf("right over left initializer energy: %.3f\n", hc.at("energy_ratio").get<double>());
  EXPECT_LT(hc.at("energy_ratio").get<double>(), 0.8);
  EXPECT_EQ(hc.at("warn_below_ratio").get<double>(), 0.9);
  EXPECT_TRUE(hc.at("other_fits_better").get<bool>());
  const std::string html = slurp(path("eval/report.html"));
  EXPECT_NE(html.find("<div class=\"warnings\">"), std::string::npos);
  EXPECT_NE(html.find("set &quot;handedness&quot;: &quot;right&quot;"), std::string::npos);
}

// Leave one out on two frames of a larger hand than the template, in two poses: each frame is
// fitted with the β of the other (so the two folds differ), and metrics.json says so beside the
// template's figures.
TEST_F(CliEval, EvalRealHoldoutFitsEachFrameWithTheOthersShape) {
  const HandModel model = HandModel::load_default(2);
  const Intrinsics K{320, 240, 287.26, 287.26, 159.0, 119.0, 0.001, Handedness::kRight};
  const TileRenderer renderer(model.triangles(), {}, K.width, K.height);
  Eigen::VectorXd beta = model.mean_shape();
  beta[0] = 1.08;
  json frames = json::array();
  for (int f = 0; f < 2; ++f) {
    Pose p = facing_pose(model);
    p[digit_param(kMiddle, kSlotProximalFlexion)] = 0.5 * f;
    const DepthImage d = renderer.render(model.upsilon(p, beta), K);
    const std::string n = "big" + std::to_string(f);
    fs::create_directories(dir_ / n);
    write_depth_png_mm(path(n + "/depth.png"), d);
    write_mask_png(path(n + "/mask.png"), coverage_mask(d));
    frames.push_back({{"depth", n + "/depth.png"}, {"mask", n + "/mask.png"}});
  }
  std::ofstream(path("two.json")) << json{{"intrinsics", "cam.json"}, {"frames", frames}}.dump(2);
  const RunResult r = run("eval real --frames '" + path("two.json") +
                          "' --K 2 --tile 64 --max-iterations 2 --init-restarts 1 --holdout "
                          "--no-reinit --handedness-check 0 --out '" +
                          path("eval") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("held out"), std::string::npos) << r.out;
  const json m = json::parse(slurp(path("eval/metrics.json")));
  EXPECT_EQ(m.at("handedness_check"), json({{"ran", false}}));  // --handedness-check 0
  const json& h = m.at("holdout");
  ASSERT_EQ(h.at("frames").size(), 2u);
  double mean = 0;
  for (int f = 0; f < 2; ++f) {
    const json& hf = h.at("frames").at(f);
    EXPECT_GT(hf.at("iou").get<double>(), 0.7) << f;
    EXPECT_EQ(hf.at("beta").size(), 2u);
    EXPECT_EQ(hf.at("template_iou"), m.at("template").at("frames").at(f).at("iou"));
    mean += hf.at("iou").get<double>() / 2;
  }
  EXPECT_NEAR(h.at("total").at("iou").get<double>(), mean, 1e-12);
  // Each fold saw one frame only, and not the same one.
  EXPECT_NE(h.at("frames").at(0).at("beta"), h.at("frames").at(1).at("beta"));
  EXPECT_EQ(h.at("total").at("template_iou"), m.at("template").at("total").at("iou"));
}

TEST_F(CliEval, EvalRealHoldoutRefusesASingleFrame) {
  const RunResult r = run("eval real --frames '" + path("manifest.json") + "' --holdout --out '" +
                          path("eval") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("at least two frames"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(path("manifest.json")), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("eval")));
}

TEST_F(CliEval, EvalRealRefusesFramesWithoutMasks) {
  std::ofstream(path("manifest.json"))
      << json{{"intrinsics", "cam.json"}, {"frames", {{{"depth", "1/depth.png"}}}}}.dump(2);
  const RunResult r =
      run("eval real --frames '" + path("manifest.json") + "' --out '" + path("eval") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("has no mask"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("eval")));
}

// The same from a folder whose mask is named Mask.png: the warning says why there is none.
TEST_F(CliEval, EvalRealWarnsOfAMaskNamedInAnotherCase) {
  fs::copy_file(path("cam.json"), path("intrinsics.json"));
  fs::rename(path("1/mask.png"), path("1/Mask.png"));
  fs::remove(path("manifest.json"));
  const RunResult r =
      run("eval real --frames '" + dir_.string() + "' --out '" + path("eval") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("eval real: warning: " + path("1/Mask.png") + " is not read"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("has no mask"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("eval")));
}

}  // namespace
}  // namespace glove
