// Ground-truth joint / marker files (io/joints_io.h): joints text and NYU uvd CSV, conversions
// and every refusal.
#include <gtest/gtest.h>

#include <unistd.h>
#include "tests/test_support.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "common/error.h"
#include "io/joints_io.h"

namespace glove {
namespace {

namespace fs = std::filesystem;

class IoJoints : public testing_support::TempDirTest {
 protected:
  IoJoints() : TempDirTest("glove_io_joints_") {}
};

using testing_support::expect_error;

// ---- joints text -------------------------------------------------------------------------------

TEST_F(IoJoints, TextRoundTripWithNames) {
  const std::string file = write_text("j.txt",
                                      "# two frames, millimetres\n"
                                      "thumb_tip index_tip\n"
                                      "10 -20 450  30.5 40 460\n"
                                      "\n"
                                      "# a comment between frames\n"
                                      "11,-21,451, 31.5,41,+461\n");
  const MarkerTrack m = load_joints_text(file);
  EXPECT_EQ(m.source, file);
  ASSERT_EQ(m.num_frames(), 2);
  ASSERT_EQ(m.num_markers(), 2);
  EXPECT_EQ(m.names, (std::vector<std::string>{"thumb_tip", "index_tip"}));
  EXPECT_EQ(m.lines, (std::vector<int>{3, 6}));
  EXPECT_EQ(m.labels, (std::vector<std::string>{"", ""}));
  EXPECT_DOUBLE_EQ(m.positions[0](0, 0), 0.010);
  EXPECT_DOUBLE_EQ(m.positions[0](1, 0), -0.020);
  EXPECT_DOUBLE_EQ(m.positions[0](2, 0), 0.450);
  EXPECT_DOUBLE_EQ(m.positions[0](0, 1), 0.0305);
  EXPECT_DOUBLE_EQ(m.positions[1](2, 1), 0.461);
  EXPECT_TRUE(m.visible(0, 0));
  EXPECT_TRUE(m.visible(1, 1));
}

TEST_F(IoJoints, TextColumnHeaderCrlfAndUnits) {
  const std::string text =
      "a_x,a_y,a_z,b.X,b.Y,b.Z\r\n"
      "0.1,0.2,0.3,0.4,0.5,0.6\r\n";
  JointsTextOptions opt;
  opt.unit = 1.0;
  opt.y_up = true;
  const MarkerTrack m = parse_joints_text(text, "mem", opt);
  EXPECT_EQ(m.names, (std::vector<std::string>{"a", "b"}));
  ASSERT_EQ(m.num_frames(), 1);
  EXPECT_DOUBLE_EQ(m.positions[0](0, 1), 0.4);
  EXPECT_DOUBLE_EQ(m.positions[0](1, 1), -0.5);  // y up in the file -> y down
  EXPECT_DOUBLE_EQ(m.positions[0](2, 1), 0.6);
  // A UTF-8 byte order mark (spreadsheet exports) is not part of the first entry.
  const MarkerTrack bom = parse_joints_text(
      "\xEF\xBB\xBF"
      "1,2,3\n",
      "mem");
  EXPECT_EQ(bom.names, (std::vector<std::string>{"joint_0"}));
  EXPECT_DOUBLE_EQ(bom.positions[0](0, 0), 0.001);
}

TEST_F(IoJoints, TextDefaultNamesSelectionAndSkippedColumns) {
  const std::string text =
      "depth_0001.png 1 2 300 4 5 600 7 8 900\n"
      "depth_0002.png 1 2 301 4 5 601 7 8 901\n";
  JointsTextOptions opt;
  opt.skip_columns = 1;
  opt.joints = {2, 0};
  const MarkerTrack m = parse_joints_text(text, "mem", opt);
  EXPECT_EQ(m.names, (std::vector<std::string>{"joint_2", "joint_0"}));
  EXPECT_EQ(m.labels, (std::vector<std::string>{"depth_0001.png", "depth_0002.png"}));
  ASSERT_EQ(m.num_frames(), 2);
  EXPECT_DOUBLE_EQ(m.positions[1](2, 0), 0.901);
  EXPECT_DOUBLE_EQ(m.positions[1](2, 1), 0.301);
}

TEST_F(IoJoints, TextNanAsInvisible) {
  const std::string text = "1 2 3 nan nan nan\n4 5 6 7 8 9\n";
  JointsTextOptions opt;
  opt.nan_is_invisible = true;
  const MarkerTrack m = parse_joints_text(text, "mem", opt);
  EXPECT_TRUE(m.visible(0, 0));
  EXPECT_FALSE(m.visible(0, 1));
  EXPECT_TRUE(m.positions[0].col(1).array().isNaN().all());
  EXPECT_TRUE(m.visible(1, 1));
  expect_error([&] { parse_joints_text("1 2 3 nan 5 6\n", "mem", opt); }, "mem",
               {"line 1 (frame 1)", "joint 1", "some but not all"});
  expect_error([&] { parse_joints_text(text, "mem"); }, "mem",
               {"line 1 (frame 1)", "joint 1", "NaN", "nan_is_invisible"});
}

TEST_F(IoJoints, TextErrors) {
  expect_error([&] { load_joints_text(path("absent.txt")); }, path("absent.txt"), {"cannot open"});
  const std::string empty = write_text("empty.txt", "");
  expect_error([&] { load_joints_text(empty); }, empty, {"no frames", "empty"});
  expect_error([&] { parse_joints_text("# only\n\n  # comments\n", "mem"); }, "mem", {"no frames"});
  expect_error([&] { parse_joints_text("a b\n", "mem"); }, "mem", {"header", "no frames"});

  const std::string bad_count = write_text("c.txt", "1 2 3 4 5 6\n1 2 3 4 5\n");
  expect_error([&] { load_joints_text(bad_count); }, bad_count,
               {"line 2 (frame 2)", "has 5 numbers", "not a multiple of 3", "has 6"});
  expect_error([&] { parse_joints_text("1 2 3 4\n", "mem"); }, "mem",
               {"line 1 (frame 1)", "4 numbers", "multiple of 3"});
  const std::string bad_t = write_text("t.txt", "# c\n1 2 3 4 5 6\n1 2 3\n");
  expect_error([&] { load_joints_text(bad_t); }, bad_t,
               {"line 3 (frame 2)", "3 numbers (1 joints)", "line 2", "(2 joints)", "same joints"});

  expect_error([&] { parse_joints_text("1 2 3\n1 2 x3\n", "mem"); }, "mem",
               {"line 2 (frame 2)", "entry 3 'x3'", "not a number"});
  expect_error([&] { parse_joints_text("1 2 3\n1 2 3.5mm\n", "mem"); }, "mem",
               {"'3.5mm'", "not a number"});
  expect_error([&] { parse_joints_text("1 2 3\n1 2 inf\n", "mem"); }, "mem",
               {"line 2 (frame 2)", "'inf'", "infinite"});
  expect_error([&] { parse_joints_text("1 -infinity 3\n", "mem"); }, "mem", {"infinite"});
  expect_error([&] { parse_joints_text("1 2 1e400\n", "mem"); }, "mem", {"out of double range"});
  // Finite but no hand's: 1e300 mm, and 10.001 m (the bound is 10 m; 9999 mm passes).
  expect_error([&] { parse_joints_text("1 2 3\n1 1e300 3\n", "mem"); }, "mem",
               {"line 2 (frame 2)", "joint 0 (joint_0)", "more than the 10 m", "wrong unit"});
  expect_error([&] { parse_joints_text("1 2 -10001\n", "mem"); }, "mem", {"10.001 m"});
  EXPECT_NO_THROW(parse_joints_text("1 -9999 9999\n", "mem"));
  // At or behind the camera (found by fuzzing): a flipped z axis or another frame. 1 mm passes.
  expect_error([&] { parse_joints_text("1 2 3\n10 20 -300\n", "mem"); }, "mem",
               {"line 2 (frame 2)", "joint 0 (joint_0) lies at z = -0.3 m",
                "not in front of the camera", "camera frame"});
  expect_error([&] { parse_joints_text("10 20 0\n", "mem"); }, "mem", {"z = 0 m"});
  expect_error([&] { parse_joints_text("10 20 0.999\n", "mem"); }, "mem", {"at least 0.001 m"});
  EXPECT_NO_THROW(parse_joints_text("10 20 1\n", "mem"));
  // A joint name twice would keep one of the two in metrics.json's per-marker errors.
  expect_error([&] { parse_joints_text("a a\n1 2 300 4 5 300\n", "mem"); }, "mem",
               {"line 1", "joints 0 and 1 both 'a'"});
  expect_error(
      [&] { parse_joints_text("a_x a_y a_z b_x b_y b_z a.x a.y a.z\n1 2 3 4 5 6 7 8 9\n", "mem"); },
      "mem", {"joints 0 and 2 both 'a'"});
  EXPECT_NO_THROW(parse_joints_text("a A\n1 2 300 4 5 300\n", "mem"));
  expect_error([&] { parse_joints_text("1,,2,3\n", "mem"); }, "mem", {"line 1", "empty entry"});
  expect_error([&] { parse_joints_text("1,2,3,\n", "mem"); }, "mem", {"line 1", "empty entry"});
  expect_error([&] { parse_joints_text(",1,2,3\n", "mem"); }, "mem", {"line 1", "empty entry"});

  expect_error([&] { parse_joints_text("a b c\n1 2 3 4 5 6\n", "mem"); }, "mem",
               {"line 1", "header has 3 names", "2 joints"});
  expect_error([&] { parse_joints_text("a b c d\n1 2 3 4 5 6\n", "mem"); }, "mem",
               {"line 1", "header has 4 names", "give 2 names or 6 column names"});
  // The first frame short of a joint that the header and the second frame have: it is named.
  expect_error(
      [&] { parse_joints_text("a b c\n1 2 3 4 5 6\n1 2 3 4 5 6 7 8 9\n", "mem"); }, "mem",
      {"line 2 (frame 1): has 6 numbers (2 joints) but the header (line 1) and frame 2 (line 3) "
       "have 3 joints"});
  expect_error([&] { parse_joints_text("a_x a_y b_z q_x q_y q_z\n1 2 3 4 5 6\n", "mem"); }, "mem",
               {"header columns 1-3", "<name>_x"});

  JointsTextOptions sel;
  sel.joints = {0, 2};
  expect_error([&] { parse_joints_text("1 2 3 4 5 6\n", "mem", sel); }, "mem",
               {"joint index 2", "out of range [0, 1]"});
  sel.joints = {1, 1};
  expect_error([&] { parse_joints_text("1 2 3 4 5 6\n", "mem", sel); }, "mem", {"twice"});
  JointsTextOptions unit;
  unit.unit = 0;
  expect_error([&] { parse_joints_text("1 2 3\n", "mem", unit); }, "mem", {"unit"});
  JointsTextOptions skip;
  skip.skip_columns = 1;
  expect_error([&] { parse_joints_text("f1\n", "mem", skip); }, "mem",
               {"line 1", "skipped", "numbers must follow"});
}

// ---- NYU uvd CSV -------------------------------------------------------------------------------

// One frame: joint t at u = 300 + t, v = 200 + t, d = 700 + t (mm), joint `zero_d` with d = 0.
std::string nyu_row(int zero_d = -1, double first_d = 700) {
  std::string s;
  for (int t = 0; t < kNyuJointCount; ++t) {
    const double d = t == zero_d ? 0.0 : (t == 0 ? first_d : 700.0 + t);
    char buf[64];
    std::snprintf(buf, sizeof buf, "%s%d,%d,%.6f", t ? "," : "", 300 + t, 200 + t, d);
    s += buf;
  }
  return s + "\n";
}

TEST(IoNyu, NamesSubsetAndIntrinsics) {
  ASSERT_EQ(nyu_joint_names().size(), 36u);
  EXPECT_EQ(nyu_joint_names()[0], "F1_KNU3_A");
  EXPECT_EQ(nyu_joint_names()[24], "TH_KNU3_A");
  EXPECT_EQ(nyu_joint_names()[35], "PALM_6");
  const std::vector<int> j14 = nyu_eval_joints_14();
  EXPECT_EQ(j14, (std::vector<int>{0, 3, 6, 9, 12, 15, 18, 21, 24, 25, 27, 30, 31, 32}));
  const Intrinsics K = nyu_kinect_intrinsics();
  EXPECT_EQ(K.width, 640);
  EXPECT_EQ(K.height, 480);
  EXPECT_DOUBLE_EQ(K.fx, 588.036865);
  EXPECT_DOUBLE_EQ(K.fy, 587.075073);
  EXPECT_DOUBLE_EQ(K.cx, 320.0);
  EXPECT_DOUBLE_EQ(K.cy, 240.0);
  EXPECT_DOUBLE_EQ(K.depth_unit, 0.001);
}

TEST_F(IoJoints, NyuUvdToXyz) {
  // Joint 0 at (u, v, d) = (400, 200, 800 mm), the rest anywhere.
  std::string row = "400,200,800";
  for (int t = 1; t < kNyuJointCount; ++t) row += ",320,240,700";
  const std::string file = write_text("nyu.csv", "# joint_uvd, kinect 1\n" + row + "\n");
  const MarkerTrack m = load_nyu_uvd_csv(file, nyu_kinect_intrinsics());
  ASSERT_EQ(m.num_frames(), 1);
  ASSERT_EQ(m.num_markers(), 36);
  EXPECT_EQ(m.names[0], "F1_KNU3_A");
  EXPECT_EQ(m.lines, (std::vector<int>{2}));
  // By hand: x = (400 - 320) / 588.036865 * 0.8 = 0.108836710 m,
  //          y = (200 - 240) / 587.075073 * 0.8 = -0.054507507 m (down positive), z = 0.8 m.
  EXPECT_NEAR(m.positions[0](0, 0), 0.108836710, 1e-8);
  EXPECT_NEAR(m.positions[0](1, 0), -0.054507507, 1e-8);
  EXPECT_DOUBLE_EQ(m.positions[0](2, 0), 0.8);
  // NYU's convert_uvd_to_xyz (mm, y up): x = (u/640 - 0.5) d 1.08836710,
  // y = (0.5 - v/480) d 0.817612648; Glove is the same in metres with y negated.
  const double x_nyu = (400.0 / 640 - 0.5) * 800 * 1.08836710;
  const double y_nyu = (0.5 - 200.0 / 480) * 800 * 0.817612648;
  // (NYU's two functions round the focal lengths differently: 4e-8 relative, nanometres here.)
  EXPECT_NEAR(m.positions[0](0, 0), x_nyu * 1e-3, 1e-8);
  EXPECT_NEAR(m.positions[0](1, 0), -y_nyu * 1e-3, 1e-8);
  // The principal point unprojects onto the optical axis.
  EXPECT_NEAR(m.positions[0](0, 1), 0.0, 1e-15);
  EXPECT_NEAR(m.positions[0](1, 1), 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(m.positions[0](2, 1), 0.7);
}

TEST_F(IoJoints, NyuSelectionHeaderSkipAndZeroDepth) {
  std::string header = "frame";
  for (int t = 0; t < kNyuJointCount; ++t) {
    header += ',';
    header += nyu_joint_names()[t];
    header += "_u,v,d";
  }
  std::string text = header;  // appended piecewise: GCC 12 -Wrestrict misfires on string +
  text += "\n1,";
  text += nyu_row();
  text += "2,";
  text += nyu_row(25);
  NyuUvdOptions opt;
  opt.joints = nyu_eval_joints_14();
  opt.skip_columns = 1;
  const Intrinsics K = nyu_kinect_intrinsics();
  const MarkerTrack m = parse_nyu_uvd_csv(text, "nyu.csv", K, opt);
  ASSERT_EQ(m.num_frames(), 2);
  ASSERT_EQ(m.num_markers(), 14);
  EXPECT_EQ(m.names[8], "TH_KNU3_A");
  EXPECT_EQ(m.names[9], "TH_KNU3_B");
  EXPECT_EQ(m.labels, (std::vector<std::string>{"1", "2"}));
  // Marker 1 is NYU joint 3: u = 303, v = 203, d = 703 mm.
  const Eigen::Vector3d expect = K.unproject(303, 203, 0.703);
  EXPECT_NEAR((m.positions[0].col(1) - expect).norm(), 0.0, 1e-15);
  // Frame 2: joint 25 (marker 9) has d = 0: not visible; the others are.
  EXPECT_TRUE(m.visible(0, 9));
  EXPECT_FALSE(m.visible(1, 9));
  EXPECT_TRUE(m.positions[1].col(9).array().isNaN().all());
  for (int k = 0; k < 14; ++k) EXPECT_EQ(m.visible(1, k), k != 9) << k;
}

// A camera per frame: each line is unprojected with its own frame's intrinsics, and a count
// that is not the lines' is refused, naming both.
TEST_F(IoJoints, NyuCameraPerFrame) {
  Intrinsics a = nyu_kinect_intrinsics(), b = a;
  b.fx = 2 * a.fx;
  b.cx = 300;
  const std::vector<Intrinsics> cameras = {a, b};
  const MarkerTrack m = parse_nyu_uvd_csv(nyu_row() + nyu_row(), "n.csv", cameras);
  ASSERT_EQ(m.num_frames(), 2);
  EXPECT_NEAR((m.positions[0].col(0) - a.unproject(300, 200, 0.7)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((m.positions[1].col(0) - b.unproject(300, 200, 0.7)).norm(), 0.0, 1e-15);
  EXPECT_GT((m.positions[0].col(0) - m.positions[1].col(0)).norm(), 1e-3);
  expect_error([&] { parse_nyu_uvd_csv(nyu_row(), "n.csv", cameras); }, "n.csv",
               {"1 frames of joints but 2 cameras"});
  expect_error([&] { parse_nyu_uvd_csv(nyu_row() + nyu_row() + nyu_row(), "n.csv", cameras); },
               "n.csv", {"3 frames of joints but 2 cameras"});
}

TEST_F(IoJoints, NyuErrors) {
  const Intrinsics K = nyu_kinect_intrinsics();
  expect_error([&] { load_nyu_uvd_csv(path("absent.csv"), K); }, path("absent.csv"),
               {"cannot open"});
  const std::string empty = write_text("empty.csv", "\n# nothing\n");
  expect_error([&] { load_nyu_uvd_csv(empty, K); }, empty, {"no frames"});
  const std::string short_row = write_text("short.csv", nyu_row() + "1,2,3\n");
  expect_error([&] { load_nyu_uvd_csv(short_row, K); }, short_row,
               {"line 2 (frame 2)", "has 3 numbers", "expected 108", "36 NYU joints"});
  expect_error([&] { parse_nyu_uvd_csv(nyu_row(-1, -5), "n.csv", K); }, "n.csv",
               {"line 1 (frame 1)", "joint 0 (F1_KNU3_A)", "negative depth", "-5"});
  std::string bad = nyu_row();
  bad.replace(bad.find("700"), 3, "7o0");
  expect_error([&] { parse_nyu_uvd_csv(nyu_row() + bad, "n.csv", K); }, "n.csv",
               {"line 2 (frame 2)", "entry 3 '7o0", "not a number"});
  expect_error([&] { parse_nyu_uvd_csv(nyu_row(-1, 1e9), "n.csv", K); }, "n.csv",
               {"line 1 (frame 1)", "joint 0 (F1_KNU3_A)", "more than the 10 m"});
  // Off the image by more than its size, or (almost) at the camera: found by fuzzing.
  auto with_u = [](const std::string& u) { return u + nyu_row().substr(3); };
  expect_error([&] { parse_nyu_uvd_csv(with_u("-1000000"), "n.csv", K); }, "n.csv",
               {"line 1 (frame 1)", "joint 0 (F1_KNU3_A)", "(u, v) = (-1000000, 200) px",
                "640 x 480 px off it"});
  expect_error([&] { parse_nyu_uvd_csv(with_u("1281"), "n.csv", K); }, "n.csv", {"px off it"});
  EXPECT_NO_THROW(parse_nyu_uvd_csv(with_u("-640"), "n.csv", K));
  EXPECT_NO_THROW(parse_nyu_uvd_csv(with_u("1280"), "n.csv", K));
  std::string v_off = nyu_row();
  v_off.replace(4, 3, "961");
  expect_error([&] { parse_nyu_uvd_csv(v_off, "n.csv", K); }, "n.csv", {"(300, 961) px"});
  v_off.replace(4, 3, "-481");
  expect_error([&] { parse_nyu_uvd_csv(v_off, "n.csv", K); }, "n.csv", {"(300, -481) px"});
  v_off.replace(4, 4, "-480");
  EXPECT_NO_THROW(parse_nyu_uvd_csv(v_off, "n.csv", K));
  expect_error([&] { parse_nyu_uvd_csv(nyu_row(-1, 0.5), "n.csv", K); }, "n.csv",
               {"joint 0 (F1_KNU3_A)", "not in front of the camera"});
  std::string inf = nyu_row();
  inf.replace(0, 3, "inf");
  expect_error([&] { parse_nyu_uvd_csv(inf, "n.csv", K); }, "n.csv", {"line 1", "infinite"});
  std::string nan = nyu_row();
  nan.replace(0, 3, "nan");
  expect_error([&] { parse_nyu_uvd_csv(nan, "n.csv", K); }, "n.csv",
               {"line 1 (frame 1)", "joint 0 (F1_KNU3_A)", "NaN"});
  NyuUvdOptions allow;
  allow.nan_is_invisible = true;
  expect_error([&] { parse_nyu_uvd_csv(nan, "n.csv", K, allow); }, "n.csv", {"some but not all"});
  std::string all_nan = nyu_row();
  all_nan.replace(0, all_nan.find(',', all_nan.find(',', all_nan.find(',') + 1) + 1),
                  "nan,nan,nan");
  const MarkerTrack m = parse_nyu_uvd_csv(all_nan, "n.csv", K, allow);
  EXPECT_FALSE(m.visible(0, 0));
  EXPECT_TRUE(m.visible(0, 1));

  NyuUvdOptions sel;
  sel.joints = {36};
  expect_error([&] { parse_nyu_uvd_csv(nyu_row(), "n.csv", K, sel); }, "n.csv",
               {"joint index 36", "[0, 35]"});
  Intrinsics bad_k = K;
  bad_k.fx = 0;
  expect_error([&] { parse_nyu_uvd_csv(nyu_row(), "n.csv", bad_k); }, "n.csv",
               {"invalid intrinsics", "fx = 0"});
}

// Header names go into metrics.json and the report, which hold UTF-8 only: a header that is not
// is refused when read, naming its line.
TEST_F(IoJoints, NonUtf8HeaderNameIsRefused) {
  expect_error([] { parse_joints_text("# c\nthumb idx\xff\n1 2 3 4 5 6\n", "mem"); }, "mem",
               {"line 2", "not valid UTF-8"});
}

// depth_unit scales d to metres: zero (every joint at the camera) is invalid intrinsics.
TEST(IoNyu, ZeroDepthUnitIsRefused) {
  Intrinsics K = nyu_kinect_intrinsics();
  K.depth_unit = 0;
  expect_error([&] { parse_nyu_uvd_csv(nyu_row(), "n.csv", K); }, "n.csv",
               {"invalid intrinsics", "depth_unit = 0"});
}

}  // namespace
}  // namespace glove
