// Bad inputs to `glove render` and `glove prior fit`: a non-zero exit and a message naming the
// file or option, never a crash or a silent default.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include "tests/cli_run.h"
#include "tests/test_support.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "io/depth_io.h"
#include "io/hand_glb.h"
#include "io/intrinsics_io.h"
#include "io/model_file.h"
#include "io/pose_io.h"
#include "model/hand_model.h"
#include "model/pose.h"
#include "render/tile_renderer.h"

namespace glove {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using testing_cli::RunResult;
using testing_cli::slurp;

class CliCommands : public testing_support::TempDirTest {
 protected:
  CliCommands() : TempDirTest("glove_cli_commands_") {}
  void SetUp() override {
    TempDirTest::SetUp();
    Intrinsics K;
    K.width = 64;
    K.height = 48;
    K.fx = K.fy = 60;
    K.cx = 31.5;
    K.cy = 23.5;
    write_intrinsics_json(path("cam.json"), K);
    write_pose_json(path("pose.json"), rest_pose(0, 0, 0.5));
  }
  void write_text(const std::string& name, const std::string& text) const {
    std::ofstream(path(name), std::ios::binary) << text;
  }
  RunResult run(const std::string& args) const {
    return testing_cli::run_glove(args, path("stdout"), path("stderr"));
  }
  std::string render_args(const std::string& pose, const std::string& intrinsics,
                          const std::string& extra = "") const {
    return "render --pose '" + pose + "' --intrinsics '" + intrinsics + "' --out '" + path("out") +
           "' " + extra;
  }
  void expect_failure(const RunResult& r, const std::string& names, int exit_code = 2) const {
    EXPECT_EQ(r.exit_code, exit_code) << r.err;
    EXPECT_NE(r.err.find(names), std::string::npos) << "stderr: " << r.err;
  }
};

// What render writes is the model at that pose and shape: depth.png read back with the same
// intrinsics equals the library's render of Υ(θ, β) to the millimetre rounding, and mesh.ply has
// its vertices.
TEST_F(CliCommands, RenderWritesTheShapedHand) {
  const HandModel model = HandModel::load_default(2);
  Intrinsics K = read_intrinsics_json(path("cam.json"));
  const TileRenderer renderer(model.triangles(), {}, K.width, K.height);
  auto hand_pixels = [](const DepthImage& d) {
    return std::count_if(d.depth.begin(), d.depth.end(), [](float z) { return z > 0; });
  };
  long area[2];
  for (int i = 0; i < 2; ++i) {
    const double b1 = i == 0 ? 1.1 : 0.9;
    fs::remove_all(path("out"));
    const RunResult r =
        run(render_args(path("pose.json"), path("cam.json"), "--K 2 --beta " + std::to_string(b1)));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const DepthImage got = read_depth_png(path("out/depth.png"), K);
    const DepthImage want =
        renderer.render(model.upsilon(rest_pose(0, 0, 0.5), Eigen::Vector2d(b1, 0)), K);
    ASSERT_EQ(got.depth.size(), want.depth.size());
    for (size_t p = 0; p < got.depth.size(); ++p) {
      const bool hit = want.depth[p] < kBackgroundDepth;
      ASSERT_EQ(got.depth[p] > 0, hit) << p;
      if (hit) {
        ASSERT_NEAR(got.depth[p], want.depth[p], 0.0005 + 1e-6) << p;
      }
    }
    area[i] = hand_pixels(got);
    EXPECT_NE(slurp(path("out/mesh.ply"))
                  .find("element vertex " + std::to_string(model.num_vertices()) + "\n"),
              std::string::npos);
  }
  EXPECT_GT(area[0], area[1] * 1.2);  // β_1 = 1.1 against 0.9: (1.1 / 0.9)² ≈ 1.49 the area
  // In the camera's depth unit: 0.1 mm counts are read back by the same intrinsics.
  K.depth_unit = 0.0001;
  write_intrinsics_json(path("cam01.json"), K);
  fs::remove_all(path("out"));
  const RunResult r = run(render_args(path("pose.json"), path("cam01.json"), "--K 2"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const DepthImage got = read_depth_png(path("out/depth.png"), K);
  const DepthImage want =
      renderer.render(model.upsilon(rest_pose(0, 0, 0.5), model.mean_shape()), K);
  for (size_t p = 0; p < got.depth.size(); ++p)
    if (want.depth[p] < kBackgroundDepth) {
      ASSERT_NEAR(got.depth[p], want.depth[p], 0.00005 + 1e-6);
    }
}

// Output problems that would only show at the first write are found before any work: a name
// longer than the file system allows, and an output that is one of the inputs.
// glove export: a model file's β as the rigged hand, for its own hand or the other one, and the
// template; bad input names the file and writes nothing.
TEST_F(CliCommands, ExportWritesTheRiggedHandOfAModelForEitherHand) {
  PersonalizedModel m;
  m.K = 3;
  m.beta = Eigen::Vector3d(1.03, -0.7, 1.4);
  write_personalized_model(path("model.json"), m);
  const auto glb_joints = [&](const std::string& file) { return load_hand_glb(path(file)).joints; };
  RunResult r =
      run("export --model '" + path("model.json") + "' --out '" + path("right.glb") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("the right hand of"), std::string::npos) << r.out;
  EXPECT_TRUE(slurp(path("right.glb")) ==
              hand_glb(HandModel::load_default(3, Handedness::kRight), m.beta));
  // The left hand: the mirror image of the same shape (the loader reads any glb as a right hand,
  // so its joints come back mirrored).
  r = run("export --model '" + path("model.json") + "' --hand left --out '" + path("left.glb") +
          "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(slurp(path("left.glb")) ==
              hand_glb(HandModel::load_default(3, Handedness::kLeft), m.beta));
  Eigen::Matrix3Xd mirrored = glb_joints("right.glb");
  mirrored.row(0) *= -1;
  EXPECT_LT((glb_joints("left.glb") - mirrored).cwiseAbs().maxCoeff(), 1e-9);
  // The template, at K = 7: β_mean, whose joints are the template's.
  r = run("export --model template --K 7 --out '" + path("template.glb") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const HandModel t = HandModel::load_default(7);
  EXPECT_LT((glb_joints("template.glb") - t.hand_template().joints).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_FALSE(glb_joints("template.glb").isApprox(glb_joints("right.glb")));

  // Refused, naming what is wrong, with nothing written.
  write_text("bad.json", R"({"K": 2, "beta": [1.0, NaN], "handedness": "right"})");
  expect_failure(run("export --model '" + path("bad.json") + "' --out '" + path("x.glb") + "'"),
                 path("bad.json"));
  expect_failure(
      run("export --model '" + path("model.json") + "' --K 4 --out '" + path("x.glb") + "'"),
      "--K: the model file");
  expect_failure(
      run("export --model '" + path("model.json") + "' --out '" + path("no/x.glb") + "'"),
      path("no"));
  expect_failure(run("export --hand both --out '" + path("x.glb") + "'"), "--hand",
                 testing_cli::kExitOptionValue);
  EXPECT_FALSE(fs::exists(path("x.glb")));
  EXPECT_FALSE(fs::exists(path("no")));
}

TEST_F(CliCommands, RenderRefusesAnUnwritableOrOverwritingOutput) {
  RunResult r = run("render --pose '" + path("pose.json") + "' --intrinsics '" + path("cam.json") +
                    "' --out '" + path(std::string(300, 'o')) + "'");
  expect_failure(r, "longer than 255 bytes");
  fs::create_directories(path("frames"));
  fs::copy_file(path("pose.json"), path("frames/depth.png"));  // an input named like an output
  r = run("render --pose '" + path("frames/depth.png") + "' --intrinsics '" + path("cam.json") +
          "' --out '" + path("frames") + "'");
  expect_failure(r, "would overwrite it with depth.png");
  EXPECT_EQ(slurp(path("frames/depth.png")), slurp(path("pose.json")));
}

TEST_F(CliCommands, RenderRefusesMissingIntrinsics) {
  const RunResult r = run(render_args(path("pose.json"), path("nocam.json")));
  expect_failure(r, path("nocam.json") + ": cannot open for reading");
  EXPECT_FALSE(fs::exists(path("out/depth.png")));
}

TEST_F(CliCommands, RenderRefusesANaNPose) {
  json pose = json::parse(pose_to_json(rest_pose(0, 0, 0.5)));
  pose["pose"]["global_tz"] = "NaN";
  write_text("nan.json", pose.dump());
  const RunResult r = run(render_args(path("nan.json"), path("cam.json")));
  expect_failure(r, path("nan.json"));
  EXPECT_NE(r.err.find("global_tz"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out/depth.png")));
}

TEST_F(CliCommands, RenderRefusesABetaLongerThanK) {
  const RunResult r = run(render_args(path("pose.json"), path("cam.json"), "--K 2 --beta 1,0,0"));
  expect_failure(r, "--beta");
  EXPECT_NE(r.err.find("K = 2"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out/depth.png")));
}

// A finite but impossible shape (an overflowing scale) is refused before anything is written.
TEST_F(CliCommands, RenderRefusesANonsenseBeta) {
  const RunResult r = run(render_args(path("pose.json"), path("cam.json"), "--beta=1e300"));
  expect_failure(r, "--beta");
  EXPECT_NE(r.err.find("beta_1"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out")));
  // Just past a bound, the value is printed as given, not rounded onto the bound.
  const RunResult near = run(render_args(path("pose.json"), path("cam.json"), "--beta=5.0000001"));
  expect_failure(near, "beta_1 (the scale) = 5.0000001 is not in [0.2, 5]");
}

// A --beta that is no list of numbers is an option value error (CLI11's 105), as a bad
// --step-scales is; what depends on --K (the count, each beta_k's range) exits 2 above.
TEST_F(CliCommands, RenderRefusesABetaThatIsNoList) {
  for (const char* beta : {"1,,2", "nan", "1,x"}) {
    SCOPED_TRACE(beta);
    const RunResult r =
        run(render_args(path("pose.json"), path("cam.json"), std::string("--beta=") + beta));
    EXPECT_EQ(r.exit_code, 105) << r.err;
    EXPECT_NE(r.err.find("--beta"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(path("out")));
  }
}

// A hand behind the camera renders nothing: an all-background depth.png would be a file every
// other command refuses as an empty frame, so none is written.
TEST_F(CliCommands, RenderRefusesAHandOutOfView) {
  write_pose_json(path("behind.json"), rest_pose(0, 0, -1));
  const RunResult r = run(render_args(path("behind.json"), path("cam.json")));
  expect_failure(r, path("behind.json"));
  EXPECT_NE(r.err.find("not in view"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out")));
  // Nearer than the renderer's near plane: culled, and said so.
  write_pose_json(path("touching.json"), rest_pose(0, 0, 0.005));
  const RunResult t = run(render_args(path("touching.json"), path("cam.json")));
  expect_failure(t, path("touching.json"));
  EXPECT_NE(t.err.find("nearer than 1 cm"), std::string::npos) << t.err;
  // In view, but where no depth camera sees a hand (9.5 m; 4 cm): a frame the loaders refuse.
  Intrinsics tele;  // a long lens, so that the hand at 9.5 m still covers pixels
  tele.width = 64, tele.height = 48, tele.fx = tele.fy = 3000, tele.cx = 31.5, tele.cy = 23.5;
  write_intrinsics_json(path("tele.json"), tele);
  for (const auto& [z, cam] : {std::pair{9.5, "tele.json"}, std::pair{0.04, "cam.json"}}) {
    write_pose_json(path("far.json"), rest_pose(0, 0, z));
    const RunResult f = run(render_args(path("far.json"), path(cam)));
    expect_failure(f, path("far.json"));
    EXPECT_NE(f.err.find("where no depth camera sees a hand (0.05 to 8 m)"), std::string::npos)
        << f.err;
    EXPECT_FALSE(fs::exists(path("out")));
  }
}

// A depth unit in which the hand's depths (about 0.5 m here) round to 0 or pass 65535 counts would
// write a depth.png that reads back empty or clamped: refused, naming the intrinsics.
TEST_F(CliCommands, RenderRefusesADepthUnitThatCannotHoldTheHand) {
  Intrinsics K = read_intrinsics_json(path("cam.json"));
  for (const double unit : {10.0, 1e-6}) {
    K.depth_unit = unit;
    write_intrinsics_json(path("unit.json"), K);
    const RunResult r = run(render_args(path("pose.json"), path("unit.json")));
    expect_failure(r, path("unit.json") + ": depth_unit");
    EXPECT_NE(r.err.find("cannot hold the hand's depths"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(path("out"))) << unit;
  }
  // Half a metre per unit holds the hand in one value: its shape is gone, so refused too; a
  // centimetre is the coarsest unit taken.
  K.depth_unit = 0.5;
  write_intrinsics_json(path("unit.json"), K);
  RunResult r = run(render_args(path("pose.json"), path("unit.json")));
  expect_failure(r, path("unit.json") + ": depth_unit 0.5 m would store the hand's depths");
  EXPECT_NE(r.err.find("as 1 value:"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out")));
  for (const double unit : {0.01, 1e-4}) {  // 1e-4: a tenth of a millimetre holds up to 6.5 m
    K.depth_unit = unit;
    write_intrinsics_json(path("unit.json"), K);
    r = run(render_args(path("pose.json"), path("unit.json")));
    EXPECT_EQ(r.exit_code, 0) << unit << ": " << r.err;
    fs::remove_all(path("out"));
  }
}

// A depth unit that holds the nearest of the hand's depths but not the farthest would clamp the
// far side of the hand: refused too (the bound is the far depth's, not the near one's).
TEST_F(CliCommands, RenderRefusesADepthUnitThatClampsTheFarSide) {
  Intrinsics K = read_intrinsics_json(path("cam.json"));
  const HandModel model = HandModel::load_default(5);
  const TileRenderer renderer(model.triangles(), {}, K.width, K.height);
  const DepthImage d = renderer.render(model.upsilon(rest_pose(0, 0, 0.5), model.mean_shape()), K);
  float z_near = kBackgroundDepth, z_far = 0;
  for (const float z : d.depth)
    if (z < kBackgroundDepth) z_near = std::min(z_near, z), z_far = std::max(z_far, z);
  ASSERT_LT(z_near, z_far * 0.999f);
  K.depth_unit = 0.5 * (z_near + z_far) / 65535;  // z_near fits in 16 bits, z_far does not
  write_intrinsics_json(path("unit.json"), K);
  const RunResult r = run(render_args(path("pose.json"), path("unit.json")));
  expect_failure(r, path("unit.json") + ": depth_unit");
  EXPECT_NE(r.err.find("cannot hold the hand's depths"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out")));
}

// Intrinsics of a left-hand camera render the left hand (the mirrored template), as every
// other command reading them fits it.
TEST_F(CliCommands, RenderDrawsTheHandTheIntrinsicsName) {
  Intrinsics K = read_intrinsics_json(path("cam.json"));
  K.handedness = Handedness::kLeft;
  write_intrinsics_json(path("left.json"), K);
  Pose p = rest_pose(0, 0, 0.5);
  p[kRotY] = 0.6;  // turned, so that the mirror image differs from the hand
  write_pose_json(path("turned.json"), p);
  const RunResult r = run(render_args(path("turned.json"), path("left.json"), "--K 2"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const HandModel left = HandModel::load_default(2, Handedness::kLeft);
  const HandModel right = HandModel::load_default(2, Handedness::kRight);
  const DepthImage got = read_depth_png(path("out/depth.png"), K);
  const TileRenderer lr(left.triangles(), {}, K.width, K.height);
  const TileRenderer rr(right.triangles(), {}, K.width, K.height);
  const DepthImage want = lr.render(left.upsilon(p, left.mean_shape()), K);
  const DepthImage other = rr.render(right.upsilon(p, right.mean_shape()), K);
  ASSERT_EQ(got.depth.size(), want.depth.size());
  int differ_from_right = 0;
  for (size_t i = 0; i < got.depth.size(); ++i) {
    ASSERT_EQ(got.depth[i] > 0, want.depth[i] < kBackgroundDepth) << i;
    differ_from_right += (got.depth[i] > 0) != (other.depth[i] < kBackgroundDepth);
  }
  EXPECT_GT(differ_from_right, 0) << "the test's pose does not tell the hands apart";
}

// One pose has no spread to fit; a header naming fewer than 28 columns is no header of a pose.
TEST_F(CliCommands, PriorFitRefusesOnePoseAndAShortHeader) {
  std::string line = "0";
  for (int i = 1; i < 28; ++i) line.append(",0");
  write_text("one.csv", line + "\n");
  RunResult r = run("prior fit --poses '" + path("one.csv") + "' --out '" + path("p.json") + "'");
  expect_failure(r, path("one.csv") + ": need at least two poses, found 1");
  EXPECT_FALSE(fs::exists(path("p.json")));
  std::string header = "global_tx";
  for (int i = 1; i < 27; ++i) header.append(",").append(pose_params()[i].name);
  write_text("short_header.csv", header + "\n" + line + "\n" + line + "\n");
  r = run("prior fit --poses '" + path("short_header.csv") + "' --out '" + path("p.json") + "'");
  expect_failure(r, path("short_header.csv") + ": line 1: the header names 27 columns");
  EXPECT_FALSE(fs::exists(path("p.json")));
}

// The seed ranges of bench calibration and eval robustness are checked before any run, as bench
// speed's are.
TEST_F(CliCommands, SeedRangesThatWrapAreRefusedFirst) {
  RunResult r =
      run("bench calibration --seeds 2 --first-seed 18446744073709551615 --frames 1 "
          "--K 1 --tile 16 --max-iterations 0");
  expect_failure(r, "--first-seed: 2 seeds from 18446744073709551615 would pass");
  EXPECT_EQ(r.out.find("median"), std::string::npos) << r.out;
  r =
      run("eval robustness --seeds 2 --first-seed 18446744073709551615 --frames 1 --tile 16 "
          "--out '" +
          path("rob") + "'");
  expect_failure(r, "--first-seed: 2 seeds from 18446744073709551615 would pass");
  EXPECT_FALSE(fs::exists(path("rob")));
}

// CRLF line ends and blank lines are read; an angle outside the joint's limits is refused, as a
// pose file's would be.
TEST_F(CliCommands, PriorFitReadsCrlfAndRefusesImpossibleAngles) {
  std::string line = "0";
  for (int i = 1; i < 28; ++i) line.append(i == 14 ? ",20" : ",0");
  write_text("crlf.csv", line + "\r\n\r\n" + line + "\r\n" + line + "\r\n");
  RunResult r = run("prior fit --poses '" + path("crlf.csv") + "' --out '" + path("p.json") + "'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(path("p.json")));
  std::string bad = "0";
  for (int i = 1; i < 28; ++i) bad.append(i == 14 ? ",500" : ",0");
  write_text("bad.csv", line + "\n" + bad + "\n");
  r = run("prior fit --poses '" + path("bad.csv") + "' --out '" + path("q.json") + "'");
  expect_failure(r, path("bad.csv"));
  EXPECT_NE(r.err.find("line 2: index_pip_flexion = 500 deg is outside its limits"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(path("q.json")));
}

// A binary file given by mistake is said to be one: its first cell's bytes, a NUL among them,
// would cut the printed message short.
TEST_F(CliCommands, PriorFitRefusesABinaryFile) {
  write_text("sheet.xlsx", std::string("PK\x03\x04\x14\x00\x06\x00rest\n", 13));
  RunResult r =
      run("prior fit --poses '" + path("sheet.xlsx") + "' --out '" + path("p.json") + "'");
  expect_failure(r, path("sheet.xlsx") + ": is not a pose CSV (it holds binary data, not text)");
  write_text("img.png", "\x89PNG\r\n\x1a\nrest");
  r = run("prior fit --poses '" + path("img.png") + "' --out '" + path("p.json") + "'");
  expect_failure(r, path("img.png") + ": is a PNG image, not a pose CSV");
  // A control byte in a cell is quoted as \xNN.
  write_text("tab.csv", "0\x01,0\n");
  r = run("prior fit --poses '" + path("tab.csv") + "' --out '" + path("p.json") + "'");
  expect_failure(r, "entry 1 \"0\\x01\" is not a number");
  EXPECT_FALSE(fs::exists(path("p.json")));
}

// A header names the columns; columns are read in θ order, so a header in another order is
// refused, as is a regularization that makes a prior `calibrate --prior` would refuse.
TEST_F(CliCommands, PriorFitChecksTheHeaderAndWhatItWrites) {
  std::string header = "global_tx", swapped = "global_tx";
  for (int i = 1; i < 28; ++i) {
    // Appended piecewise: GCC 12 at -O3 -march=x86-64-v3 warns (-Wrestrict, a false positive)
    // about "," + name.
    header.append(",").append(pose_params()[i].name);
    const int j = i == 10 ? 11 : i == 11 ? 10 : i;  // two articulation columns swapped
    swapped.append(",").append(pose_params()[j].name);
  }
  std::string a = "0", b = "0";
  for (int i = 1; i < 28; ++i) a.append(i < 3 ? ",0" : ",10"), b.append(i < 3 ? ",0" : ",12");
  write_text("ok.csv", "# comment\n" + header + "\n" + a + "\n" + b + "\n");
  RunResult r = run("prior fit --poses '" + path("ok.csv") + "' --out '" + path("p.json") + "'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  write_text("swapped.csv", swapped + "\n" + a + "\n" + b + "\n");
  r = run("prior fit --poses '" + path("swapped.csv") + "' --out '" + path("q.json") + "'");
  expect_failure(r, path("swapped.csv"));
  EXPECT_NE(r.err.find("header column 11 is '" + std::string(pose_params()[11].name) +
                       "', expected '" + std::string(pose_params()[10].name) + "'"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(path("q.json")));
  r = run("prior fit --poses '" + path("ok.csv") + "' --regularization 200 --out '" +
          path("q.json") + "'");
  expect_failure(r, path("ok.csv"));
  EXPECT_NE(r.err.find("would be refused"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("lower --regularization"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("q.json")));
  // Within the bound it writes the fit: each variance is the sample variance plus the
  // regularization (angles of 10° and 12°: (2°)² / 2 in rad²). A header after a byte-order mark
  // (a spreadsheet's "CSV UTF-8") is read like any other.
  write_text("bom.csv", "\xEF\xBB\xBF" + header + "\n" + a + "\n" + b + "\n");
  r = run("prior fit --poses '" + path("bom.csv") + "' --regularization 100 --out '" +
          path("q.json") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json q = nlohmann::json::parse(slurp(path("q.json")));
  const double rad = 3.14159265358979323846 / 180;
  EXPECT_NEAR(q["covariance"][5][5].get<double>(), 100 + 2 * rad * 2 * rad / 2, 1e-9);
  EXPECT_NEAR(q["mean"][5].get<double>(), 11 * rad, 1e-12);
}

TEST_F(CliCommands, PriorFitRefusesAMalformedCsv) {
  std::string good_line = "0";
  for (int i = 1; i < 28; ++i) good_line.append(",0");
  write_text("poses.csv", good_line + "\n" + good_line + "\n0,1,two\n");
  RunResult r = run("prior fit --poses '" + path("poses.csv") + "' --out '" + path("p.json") + "'");
  expect_failure(r, path("poses.csv"));
  EXPECT_NE(r.err.find("line 3: entry 3 \"two\" is not a number"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("p.json")));
  // Hexadecimal and a number below double's range are not silently read as numbers.
  for (const char* cell : {"0x1", "1e-400"}) {
    write_text("odd.csv", good_line + "\n" + std::string(cell) + good_line.substr(1) + "\n");
    r = run("prior fit --poses '" + path("odd.csv") + "' --out '" + path("p.json") + "'");
    expect_failure(r, path("odd.csv") + ": line 2: entry 1 \"" + cell + "\" is");
    EXPECT_FALSE(fs::exists(path("p.json")));
  }
  write_text("short.csv", good_line + "\n0,0,0\n");
  r = run("prior fit --poses '" + path("short.csv") + "' --out '" + path("p.json") + "'");
  expect_failure(r, path("short.csv"));
  EXPECT_NE(r.err.find("3 values"), std::string::npos) << r.err;
  r = run("prior fit --poses '" + path("absent.csv") + "' --out '" + path("p.json") + "'");
  expect_failure(r, path("absent.csv"));
  // A trailing comma is an empty 29th value; an indented '#' line is a comment; a folder or a
  // FIFO is no CSV (a FIFO would block the read).
  write_text("trail.csv", good_line + ",\n" + good_line + "\n");
  r = run("prior fit --poses '" + path("trail.csv") + "' --out '" + path("p.json") + "'");
  expect_failure(r, path("trail.csv"));
  EXPECT_NE(r.err.find("line 1 ends with a comma"), std::string::npos) << r.err;
  write_text("indent.csv", "  # two rest poses\n" + good_line + "\n" + good_line + "\n");
  r = run("prior fit --poses '" + path("indent.csv") + "' --out '" + path("p.json") + "'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  fs::create_directories(path("csvdir"));
  r = run("prior fit --poses '" + path("csvdir") + "' --out '" + path("q.json") + "'");
  expect_failure(r, path("csvdir"));
  EXPECT_NE(r.err.find("is a directory"), std::string::npos) << r.err;
  ASSERT_EQ(::mkfifo(path("fifo.csv").c_str(), 0600), 0);
  r = run("prior fit --poses '" + path("fifo.csv") + "' --out '" + path("q.json") + "'");
  expect_failure(r, path("fifo.csv"));
  EXPECT_NE(r.err.find("not a regular file"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("q.json")));
}

// Every frame is held at full resolution until the work, so a frame set larger than memory
// fails while it is read: on the frame that crosses the limit, named, with what was held
// before it (it was a nameless std::bad_alloc). 8 frames of 4096² under a 450 MB address
// space; the sanitizers reserve far more address space than that, so not under them.
TEST_F(CliCommands, AFrameSetLargerThanMemoryNamesTheFrame) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "ulimit -v and a sanitizer's shadow memory do not mix";
#else
  Intrinsics K;
  K.width = K.height = 4096;
  K.fx = K.fy = 3000;
  K.cx = K.cy = 2047.5;
  write_intrinsics_json(path("big.json"), K);
  DepthImage d(K.width, K.height);
  std::fill(d.depth.begin(), d.depth.end(), 0.5f);
  write_depth_png_mm(path("d0.png"), d);
  nlohmann::json m = {{"intrinsics", "big.json"}, {"frames", nlohmann::json::array()}};
  for (int i = 0; i < 8; ++i) {
    const std::string name = "d" + std::to_string(i) + ".png";
    if (i > 0) fs::copy_file(path("d0.png"), path(name));
    m["frames"].push_back({{"depth", name}});
  }
  std::ofstream(path("many.json")) << m.dump();
  const RunResult r = testing_cli::run_glove(
      "calibrate --frames '" + path("many.json") + "' --out '" + path("o") + "'", path("stdout"),
      path("stderr"), dir_.string(), "ulimit -v 450000 && ");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("out of memory reading it, with "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(" (frames["), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("of " + path("many.json") + ")"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("o")));
#endif
}

// Every command's help shows each flag as it is typed and each default as a value: CLI11's
// negated-flag form ("!--no-x") printed "--no-oracle{false}".
TEST_F(CliCommands, HelpOfEveryCommandIsPlain) {
  for (const char* cmd :
       {"demo", "synth", "render", "calibrate", "init", "track", "prior fit", "prior default",
        "bench calibration", "bench speed", "bench init", "eval real", "eval robustness",
        "eval tracking", "eval markers", "export"}) {
    SCOPED_TRACE(cmd);
    const RunResult r = run(std::string(cmd) + " --help");
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("--help"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("{false}"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("{true}"), std::string::npos) << r.out;
  }
  const RunResult r =
      run("eval tracking --frames 4 --calibration-frames 5 --out '" + path("trk") + "'");
  expect_failure(r, "--calibration-frames");
  EXPECT_FALSE(fs::exists(path("trk"))) << "refused only after the experiment";
}

// bench init runs the initializer as glove calibrate does (three restarts) on a synthetic frame
// and finds that frame's hand: its joints within 25 mm of the truth (12 mm at these coarse 32²
// tiles; the template's shape against the subject's is part of it).
TEST_F(CliCommands, BenchInitFindsTheSyntheticHand) {
  const RunResult r =
      run("bench init --frames 1 --tile 32 --K 1 --json '" + path("init.json") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("median joint error"), std::string::npos) << r.out;
  std::ifstream in(path("init.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("restarts").get<int>(), 3);
  ASSERT_EQ(j.at("frames").size(), 1u);
  const nlohmann::json& f = j.at("frames")[0];
  EXPECT_GT(f.at("tiles").get<int>(), 1000);
  EXPECT_GT(f.at("seconds").get<double>(), 0.0);
  EXPECT_LT(f.at("joint_error_mm").get<double>(), 25.0);
  EXPECT_DOUBLE_EQ(j.at("median_joint_error_mm").get<double>(),
                   f.at("joint_error_mm").get<double>());
}

// `glove --version` names the version CMake's project() sets and the template's package.
TEST_F(CliCommands, VersionNamesTheReleaseAndTheTemplate) {
  const RunResult r = run("--version");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.rfind(std::string("glove ") + GLOVE_TEST_VERSION, 0), 0u) << r.out;
  EXPECT_NE(r.out.find(GLOVE_TEST_TEMPLATE), std::string::npos) << r.out;
}

// Outputs that would fail only at the first write, after the work, are refused before it.
TEST_F(CliCommands, OutputsThatWouldFailLaterAreRefusedFirst) {
  const std::string render =
      "render --pose '" + path("pose.json") + "' --intrinsics '" + path("cam.json") + "' ";
  expect_failure(run(render + "--out ''"), "--out: is empty");
  fs::create_symlink(path("nowhere"), path("dangling"));
  expect_failure(run(render + "--out '" + path("dangling") + "'"), "symbolic link to nothing");
  // printf: /bin/sh has no $'...' quoting.
  expect_failure(run(render + "--out \"$(printf '" + path("bad") + "\\377')\""),
                 "is not valid UTF-8");
  // A file name that fits NAME_MAX but not with the ".tmp" of the atomic write.
  expect_failure(run("prior default --out '" + path(std::string(253, 'q')) + "'"),
                 "written through <name>.tmp");
  RunResult r = run("bench speed --frames 1 --repeats 1 --tile 16 --K 1 --json '" +
                    path("absent/x.json") + "'");
  expect_failure(r, "not an existing folder");
  EXPECT_EQ(r.out.find("median"), std::string::npos) << "refused only after the runs: " << r.out;
  // /proc takes no new file, though its permission bits let root write (the check tries a file).
  r = run("bench speed --frames 1 --repeats 1 --tile 16 --K 1 --json /proc/glove-bench.json");
  expect_failure(r, "cannot write --json: /proc is not writable");
  EXPECT_EQ(r.out.find("median"), std::string::npos) << "refused only after the runs: " << r.out;
  expect_failure(run(render + "--out /proc/glove-render"),
                 "cannot create --out: /proc is not writable");
  expect_failure(run("prior default --out /proc/glove-prior.json"), "/proc is not writable");
  expect_failure(run("synth --seed -1 --out '" + path("s") + "'"), "a seed is a whole number",
                 testing_cli::kExitOptionValue);
  EXPECT_FALSE(fs::exists(path("s")));
  // Messages name the option given, and seeds do not wrap around 2^64.
  fs::create_directories(path("adir"));
  r = run("bench speed --frames 1 --repeats 1 --tile 16 --K 1 --json '" + path("adir") + "'");
  expect_failure(r, "--json is a directory");
  r = run("bench speed --frames 1 --repeats 2 --tile 16 --K 1 --first-seed 18446744073709551615");
  expect_failure(r, "--first-seed: 2 seeds from 18446744073709551615 would pass");
  EXPECT_EQ(r.out.find("median"), std::string::npos) << r.out;
  expect_failure(run("synth --seed 18446744073709551616 --out '" + path("s") + "'"),
                 "a seed is at most", testing_cli::kExitOptionValue);
  // An empty path names its option, not a nameless file.
  expect_failure(run("render --pose '' --intrinsics '" + path("cam.json") + "'"),
                 "--pose: a path, not \"\"", testing_cli::kExitOptionValue);
  // A binary file given as JSON is said to be one; no raw byte reaches the terminal.
  {
    std::ofstream png(path("img.png"), std::ios::binary);
    png << "\x89PNG\r\n\x1a\n\xff\xfe";
  }
  r = run("render --pose '" + path("img.png") + "' --intrinsics '" + path("cam.json") + "'");
  expect_failure(r, path("img.png") + ": is a PNG image, not a JSON file");
  EXPECT_EQ(r.err.find('\xff'), std::string::npos) << r.err;
}

// Results printed to a full disk are not lost silently: exit 3 and a message, while the files,
// complete by then, are in place.
TEST_F(CliCommands, AFullStandardOutputIsAnError) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full on this system";
  // Not through run_glove, which reads the stdout file back (/dev/full reads as endless zeros).
  const int status = std::system(("'" + std::string(GLOVE_CLI) + "' prior default --out '" +
                                  path("p.json") + "' >/dev/full 2>'" + path("stderr") + "'")
                                     .c_str());
  const std::string err = slurp(path("stderr"));
  ASSERT_TRUE(WIFEXITED(status)) << status;
  EXPECT_EQ(WEXITSTATUS(status), 3) << err;
  EXPECT_NE(err.find("standard output: cannot write the results"), std::string::npos) << err;
  EXPECT_TRUE(fs::exists(path("p.json")));
}

// A misspelt command is named with the commands there (CLI11 alone says "A subcommand is
// required"); an empty --beta or --json is refused rather than read as "not given".
TEST_F(CliCommands, AMisspeltCommandOrAnEmptyValueIsNamed) {
  // An option where a command is due is named too; the level's own options still work.
  RunResult r = run("--bogus");
  EXPECT_EQ(r.exit_code, testing_cli::kExitExtras) << r.err;
  EXPECT_NE(r.err.find("'--bogus' is not an option of glove; give a command first (demo, "),
            std::string::npos)
      << r.err;
  r = run("prior --bogus=1 fit");
  EXPECT_EQ(r.exit_code, testing_cli::kExitExtras) << r.err;
  EXPECT_NE(r.err.find("'--bogus' is not an option of glove prior; give a command first (fit, "
                       "default)"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(run("--version").exit_code, 0);
  EXPECT_EQ(run("prior -h").exit_code, 0);
  r = run("calibrat --frames x");
  EXPECT_EQ(r.exit_code, testing_cli::kExitExtras);
  EXPECT_NE(r.err.find("'calibrat' is not a command of glove (demo, render, synth, synth-sequence, "
                       "calibrate,"),
            std::string::npos)
      << r.err;
  r = run("prior bogus");
  EXPECT_EQ(r.exit_code, testing_cli::kExitExtras);
  EXPECT_NE(r.err.find("'bogus' is not a command of glove prior (fit, default)"), std::string::npos)
      << r.err;
  EXPECT_EQ(run("prior default --out '" + path("p.json") + "'").exit_code, 0);
  // An unknown option of a command with required ones: CLI11 alone says "--pose is required".
  r = run("render --bogus --intrinsics x.json");
  EXPECT_EQ(r.exit_code, testing_cli::kExitExtras) << r.err;
  EXPECT_NE(r.err.find("'--bogus' is not an option of glove render (see glove render --help)"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find("required"), std::string::npos) << r.err;
  // Without an unknown option the missing one is named; a negative value is not an option.
  r = run("render --beta -0.5 --intrinsics x.json");
  EXPECT_NE(r.err.find("--pose is required"), std::string::npos) << r.err;
  r = run(render_args(path("pose.json"), path("cam.json"), "--beta ''"));
  expect_failure(r, "--beta", testing_cli::kExitOptionValue);
  EXPECT_NE(r.err.find("not \"\""), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("out")));
  r = run("bench speed --frames 1 --repeats 1 --tile 16 --K 1 --json ''");
  expect_failure(r, "--json", testing_cli::kExitOptionValue);
  EXPECT_EQ(r.out.find("median"), std::string::npos) << r.out;
  // A path whose value was left out takes the next option for it: `--out --noise` wrote into a
  // folder "--noise" and ran without noise.
  r = testing_cli::run_glove("synth --frames 1 --K 1 --tile 16 --out --noise", path("stdout"),
                             path("stderr"), dir_.string());
  expect_failure(r, "--out: a path, not the option \"--noise\"", testing_cli::kExitOptionValue);
  EXPECT_FALSE(fs::exists(dir_ / "--noise"));
  EXPECT_NE(r.err.find("./--noise"), std::string::npos) << r.err;
}

// bench speed --json holds the figures its table prints, per frame count.
TEST_F(CliCommands, BenchSpeedJsonHoldsTheTable) {
  const RunResult r =
      run("bench speed --frames 1 2 --repeats 2 --tile 16 --K 1 --first-seed 7 "
          "--json '" +
          path("speed.json") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(slurp(path("speed.json")));
  EXPECT_EQ(j.at("first_seed"), 7);
  EXPECT_EQ(j.at("repeats"), 2);
  EXPECT_GE(j.at("threads").get<int>(), 1);
  ASSERT_EQ(j.at("rows").size(), 2u);
  for (int i = 0; i < 2; ++i) {
    const json& row = j.at("rows").at(i);
    EXPECT_EQ(row.at("frames"), i + 1);
    EXPECT_GT(row.at("min_seconds").get<double>(), 0);
    EXPECT_LE(row.at("min_seconds").get<double>(), row.at("median_seconds").get<double>());
    EXPECT_LE(row.at("median_seconds").get<double>(), row.at("max_seconds").get<double>());
  }
}

// A FIFO (or a device: as root a rename would replace /dev/null itself) where an output file
// goes is refused before the work and left as it is, by the commands writing one file and those
// writing a folder; so are a link to nothing and a loop of links above --out.
TEST_F(CliCommands, NoOutputReplacesAFifoOrFollowsABrokenLink) {
  ASSERT_EQ(::mkfifo(path("fifo.json").c_str(), 0600), 0);
  RunResult r = run("prior default --out '" + path("fifo.json") + "'");
  expect_failure(r, path("fifo.json") + ": is in the way of an output file (not a regular file)");
  r = run("bench speed --frames 1 --repeats 1 --tile 16 --K 1 --json '" + path("fifo.json") + "'");
  expect_failure(r, "is in the way of an output file");
  EXPECT_EQ(r.out.find("median"), std::string::npos) << "refused only after the runs: " << r.out;
  EXPECT_TRUE(fs::is_fifo(path("fifo.json")));
  fs::create_directories(path("s"));
  ASSERT_EQ(::mkfifo(path("s/metrics.json").c_str(), 0600), 0);
  r = run("synth --frames 1 --K 1 --tile 16 --out '" + path("s") + "'");
  expect_failure(r, path("s/metrics.json") + ": is in the way of an output file");
  EXPECT_TRUE(r.out.empty()) << "refused only after the work: " << r.out;
  EXPECT_TRUE(fs::is_fifo(path("s/metrics.json")));
  fs::create_directories(path("q"));
  ASSERT_EQ(::mkfifo(path("q/intrinsics.json").c_str(), 0600), 0);
  expect_failure(run("synth-sequence --frames 1 --out '" + path("q") + "'"),
                 path("q/intrinsics.json") + ": is in the way of an output file");
  EXPECT_FALSE(fs::exists(path("q/1")));
  // A folder where a report's overlay goes, a file where a sequence's folder goes, a folder where
  // a frame's depth goes: each said before the work, not after it.
  fs::create_directories(path("o/overlay_0.png"));
  r = run("synth --frames 1 --K 1 --tile 16 --out '" + path("o") + "'");
  expect_failure(r, path("o/overlay_0.png") + ": is in the way of an output file");
  EXPECT_TRUE(r.out.empty()) << "refused only after the work: " << r.out;
  fs::create_directories(path("t"));
  write_text("t/truth", "a file");
  expect_failure(run("synth-sequence --frames 1 --out '" + path("t") + "'"),
                 path("t/truth") + ": is in the way of an output folder");
  fs::create_directories(path("u/2/depth.png"));
  expect_failure(run("synth-sequence --frames 2 --out '" + path("u") + "'"),
                 path("u/2/depth.png") + ": is in the way of an output file");
  EXPECT_FALSE(fs::exists(path("u/1")));
  // An output file named as a link: the rename would replace the link (as root, --out
  // /dev/stdout replaced that system link), so it is refused, and link and target stay.
  write_text("target.json", "keep");
  fs::create_symlink(path("target.json"), path("link.json"));
  for (const std::string& args :
       {"prior default --out '" + path("link.json") + "'",
        "bench speed --frames 1 --repeats 1 --tile 16 --K 1 --json '" + path("link.json") + "'"}) {
    r = run(args);
    expect_failure(r, path("link.json") + ": --");
    EXPECT_NE(r.err.find("is a symbolic link (to " + path("target.json") + ")"), std::string::npos)
        << r.err;
    EXPECT_EQ(r.out.find("median"), std::string::npos) << "refused only after the runs: " << r.out;
    EXPECT_TRUE(fs::is_symlink(path("link.json")));
    EXPECT_EQ(slurp(path("target.json")), "keep");
  }
  // Above --out: a link to nothing, a loop.
  fs::create_symlink(path("nowhere/deeper"), path("dangling"));
  fs::create_symlink(path("loop"), path("loop"));
  for (const std::string& out : {path("dangling/sub"), path("loop/sub/x")}) {
    r = run("synth --frames 1 --K 1 --tile 16 --out '" + out + "'");
    expect_failure(r, out + ": cannot create --out");
    EXPECT_TRUE(r.out.empty()) << "refused only after the work: " << r.out;
  }
}

}  // namespace
}  // namespace glove
