// Intrinsics and pose JSON, β lists, meshes, and the real hadjust frames.
#include <gtest/gtest.h>

#include <unistd.h>
#include "tests/test_support.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/handedness.h"
#include "common/limits.h"
#include "io/depth_io.h"
#include "io/file.h"
#include "io/intrinsics_io.h"
#include "io/json_util.h"
#include "io/mesh_io.h"
#include "io/pose_io.h"

namespace glove {
namespace {

namespace fs = std::filesystem;

class IoFormats : public testing_support::TempDirTest {
 protected:
  IoFormats() : TempDirTest("glove_io_formats_") {}
};

using testing_support::expect_error;

const std::string kGoodIntrinsics =
    R"({"width": 320, "height": 240, "fx": 287.26, "fy": 287.0, "cx": 159.0, "cy": 119.5,
        "depth_unit": 0.001, "handedness": "left"})";

// kGoodIntrinsics with `key` replaced by `value` (or removed if value is empty).
std::string intrinsics_with(const std::string& key, const std::string& value) {
  nlohmann::json j = nlohmann::json::parse(kGoodIntrinsics);
  if (value.empty()) {
    j.erase(key);
    return j.dump();
  }
  std::string text = j.dump();
  const std::string needle = "\"" + key + "\":";
  const size_t at = text.find(needle);
  if (at == std::string::npos) return text.substr(0, text.size() - 1) + "," + needle + value + "}";
  const size_t end = text.find_first_of(",}", at);
  return text.substr(0, at + needle.size()) + value + text.substr(end);
}

TEST_F(IoFormats, IntrinsicsRead) {
  const Intrinsics K = read_intrinsics_json(write_text("k.json", kGoodIntrinsics));
  EXPECT_EQ(K.width, 320);
  EXPECT_EQ(K.height, 240);
  EXPECT_DOUBLE_EQ(K.fx, 287.26);
  EXPECT_DOUBLE_EQ(K.fy, 287.0);
  EXPECT_DOUBLE_EQ(K.cx, 159.0);
  EXPECT_DOUBLE_EQ(K.cy, 119.5);
  EXPECT_DOUBLE_EQ(K.depth_unit, 0.001);
  EXPECT_EQ(K.handedness, Handedness::kLeft);
}

TEST_F(IoFormats, IntrinsicsDefaultsAndRoundTrip) {
  const Intrinsics K = read_intrinsics_json(
      write_text("k.json", R"({"width":64,"height":48,"fx":50,"fy":51,"cx":31.5,"cy":23.5})"));
  EXPECT_DOUBLE_EQ(K.depth_unit, 0.001);
  EXPECT_EQ(K.handedness, Handedness::kRight);
  Intrinsics L = K;
  L.depth_unit = 0.000125;
  L.handedness = Handedness::kLeft;
  write_intrinsics_json(path("out.json"), L);
  const Intrinsics B = read_intrinsics_json(path("out.json"));
  EXPECT_EQ(B.width, L.width);
  EXPECT_EQ(B.height, L.height);
  EXPECT_EQ(B.fx, L.fx);
  EXPECT_EQ(B.fy, L.fy);
  EXPECT_EQ(B.cx, L.cx);
  EXPECT_EQ(B.cy, L.cy);
  EXPECT_EQ(B.depth_unit, L.depth_unit);
  EXPECT_EQ(B.handedness, L.handedness);
  Intrinsics bad = L;
  bad.fx = -1;
  expect_error([&] { write_intrinsics_json(path("bad.json"), bad); }, path("bad.json"), {"fx"});
  EXPECT_FALSE(fs::exists(path("bad.json")));
}

// The one spelling of each hand: what is written reads back; nothing else reads.
static_assert(parse_handedness(handedness_name(Handedness::kRight)) == Handedness::kRight);
static_assert(parse_handedness(handedness_name(Handedness::kLeft)) == Handedness::kLeft);
static_assert(!parse_handedness("Right") && !parse_handedness("") && !parse_handedness("left "));
static_assert(other_hand(Handedness::kRight) == Handedness::kLeft &&
              other_hand(Handedness::kLeft) == Handedness::kRight);

TEST_F(IoFormats, IntrinsicsMissingFile) {
  expect_error([&] { read_intrinsics_json(path("nope.json")); }, path("nope.json"),
               {"cannot open"});
}

// depth_unit_m is read as depth_unit (the hadjust file spells it so); the largest image side is
// accepted and one pixel more is not.
TEST_F(IoFormats, IntrinsicsUnitSpellingAndLargestSide) {
  const Intrinsics K = read_intrinsics_json(
      write_text("m.json", R"({"width": 320, "height": 240, "fx": 287, "fy": 287, "cx": 159,
                               "cy": 119, "depth_unit_m": 0.0001})"));
  EXPECT_DOUBLE_EQ(K.depth_unit, 0.0001);
  const std::string side = std::to_string(kMaxImageSide);
  EXPECT_EQ(read_intrinsics_json(write_text("big.json", intrinsics_with("width", side))).width,
            kMaxImageSide);
  expect_error(
      [&] {
        read_intrinsics_json(write_text(
            "bigger.json", intrinsics_with("height", std::to_string(kMaxImageSide + 1))));
      },
      path("bigger.json"), {"larger than the " + side});
}

TEST_F(IoFormats, IntrinsicsBadFields) {
  struct Case {
    std::string key, value, expect;
  };
  const std::vector<Case> cases = {
      {"fx", "", "missing required field 'fx'"},
      {"width", "", "missing required field 'width'"},
      {"cy", "", "missing required field 'cy'"},
      {"fx", "\"287\"", "'fx' must be a number"},
      {"fx", "null", "'fx' must be a number, got null"},
      {"fy", "\"NaN\"", "'fy' must be a number"},
      {"fx", "0", "'fx' must be between 1 and 100000 pixels, got 0"},
      {"fy", "-287", "'fy' must be between 1 and 100000 pixels"},
      {"fx", "1e-300", "'fx' must be between 1 and 100000 pixels"},
      {"fy", "2e5", "'fy' must be between 1 and 100000 pixels"},
      {"cx", "1e300", "'cx' must be between -320 and 640 pixels"},
      {"cy", "-500", "'cy' must be between -240 and 480 pixels"},
      {"width", "40000", "'width' = 40000 pixels is larger than the 8192"},
      {"width", "2000000", "'width' = 2000000 pixels is larger than the 8192"},
      {"width", "-320", "'width' must be positive"},
      {"height", "0", "'height' must be positive"},
      {"width", "320.5", "'width' must be a whole number"},
      {"depth_unit", "0", "'depth_unit' must be between 1e-06 and 10 metres"},
      {"depth_unit", "1e-300", "'depth_unit' must be between 1e-06 and 10 metres"},
      {"depth_unit", "1e300", "'depth_unit' must be between 1e-06 and 10 metres"},
      {"handedness", "\"both\"", "'handedness'"},
      {"handedness", "\"Right\"", "'handedness' must be \"right\" or \"left\", got \"Right\""},
      {"handedness", "1", "'handedness' must be \"right\" or \"left\", got 1"},
      {"fxx", "1", "unknown field 'fxx'"},
      {"depth_unit_m", "0.001", "not both"},
      {"pixel_origin", "\"1-based\"", "pixel_origin"},
      {"pixel_origin", "\"1-based (not 0-based)\"", "must describe 0-based pixel centres"},
      {"cx", "1e400", "invalid JSON"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.key + " = " + c.value);
    const std::string p = write_text("k.json", intrinsics_with(c.key, c.value));
    expect_error([&] { read_intrinsics_json(p); }, p, {c.expect});
  }
  const std::string p = write_text("broken.json", R"({"width": 320, "height": )");
  expect_error([&] { read_intrinsics_json(p); }, p, {"invalid JSON"});
  const std::string q = write_text("array.json", "[1, 2]");
  expect_error([&] { read_intrinsics_json(q); }, q, {"must be a JSON object"});
  // A field given twice is ambiguous (nlohmann alone would keep the last).
  const std::string d = write_text(
      "dup.json", R"({"width":64,"height":48,"fx":50,"fy":51,"cx":31.5,"cy":23.5,"fx":60})");
  expect_error([&] { read_intrinsics_json(d); }, d, {"invalid JSON", "'fx' appears twice"});
}

TEST_F(IoFormats, PoseRoundTripNamedDegrees) {
  Pose theta = rest_pose(0.01, -0.02, 0.45);
  theta[kRotY] = 0.3;
  theta[digit_param(kIndex, kSlotProximalFlexion)] = 0.5;
  theta[digit_param(kThumb, kSlotAbduction)] = -0.2;
  write_pose_json(path("p.json"), theta);
  const Pose back = read_pose_json(path("p.json"));
  for (int i = 0; i < kPoseDims; ++i) EXPECT_NEAR(back[i], theta[i], 1e-12) << i;
  // Angles are degrees in the file, translations metres.
  const nlohmann::json j = nlohmann::json::parse(read_file(path("p.json")));
  EXPECT_NEAR(j["pose"]["index_mcp_flexion"].get<double>(), 0.5 * 180 / std::numbers::pi, 1e-9);
  EXPECT_DOUBLE_EQ(j["pose"]["global_tz"].get<double>(), 0.45);
  EXPECT_EQ(j["units"]["angle"], "deg");
}

TEST_F(IoFormats, PoseLimitsRoundTrip) {
  // Values exactly at the limits survive rad -> deg -> rad.
  write_pose_json(path("lo.json"), pose_lower_bounds());
  write_pose_json(path("hi.json"), pose_upper_bounds());
  EXPECT_TRUE(pose_within_limits(read_pose_json(path("lo.json"))));
  EXPECT_TRUE(pose_within_limits(read_pose_json(path("hi.json"))));
}

std::string theta_json(const std::vector<std::string>& values) {
  std::string s = R"({"theta": [)";
  for (size_t i = 0; i < values.size(); ++i) s += (i ? ", " : "") + values[i];
  return s + "]}";
}

TEST_F(IoFormats, PoseThetaArray) {
  std::vector<std::string> v(kPoseDims, "0");
  v[kTransZ] = "0.5";
  v[digit_param(kMiddle, kSlotMiddleFlexion)] = "90";
  const Pose theta = read_pose_json(write_text("t.json", theta_json(v)));
  EXPECT_DOUBLE_EQ(theta[kTransZ], 0.5);
  EXPECT_NEAR(theta[digit_param(kMiddle, kSlotMiddleFlexion)], std::numbers::pi / 2, 1e-12);
}

// A repeat is a key twice in one object: the same key in an object nested in it, or in sibling
// objects of an array, is not.
TEST(IoJson, KeysRepeatOnlyWithinOneObject) {
  const nlohmann::json j =
      json_util::parse(R"({"a": {"a": 1}, "b": [{"c": 1}, {"c": 2}], "c": 3})", "ok.json");
  EXPECT_EQ(j["b"][1]["c"], 2);
  expect_error([] { json_util::parse(R"({"a": [{"c": 1, "d": {}, "c": 2}]})", "nest.json"); },
               "nest.json", {"'c' appears twice"});
  expect_error([] { json_util::parse(R"({"": 1, "": 2})", "empty.json"); }, "empty.json",
               {"'' appears twice"});
}

// The limits of common/limits.h: nesting (arrays and objects alike) and the number of values,
// both found before a DOM is built; and a syntax error is reported before a repeated key.
TEST(IoJson, StructureLimits) {
  auto nested = [](int depth) {
    std::string open, close;
    for (int i = 0; i < depth; ++i) {
      open += i % 2 ? "[" : R"({"k":)";
      close = (i % 2 ? "]" : "}") + close;
    }
    return open + "1" + close;
  };
  EXPECT_NO_THROW(json_util::parse(nested(kMaxJsonDepth), "deep.json"));
  expect_error([&] { json_util::parse(nested(kMaxJsonDepth + 1), "deeper.json"); }, "deeper.json",
               {"nested more than 64 levels deep"});
  // One value more than the limit is refused by the first pass, which builds nothing.
  std::string many = "[0";
  many.reserve(2 * kMaxJsonValues + 2);
  for (long long i = 1; i < kMaxJsonValues; ++i) many += ",0";
  expect_error([&] { json_util::parse(many + "]", "many.json"); }, "many.json",
               {"holds more than 16777216 JSON values"});
  expect_error([] { json_util::parse(R"({"a": 1, "a": 2, ])", "both.json"); }, "both.json",
               {"invalid JSON", "syntax error"});
  // An array of many small objects, which nlohmann's callback parser took quadratic time over,
  // is parsed whole.
  std::string objects = R"({"frames": [)";
  for (int i = 0; i < 100000; ++i) {
    if (i > 0) objects += ',';
    objects += R"({"depth": "d"})";
  }
  EXPECT_EQ(json_util::parse(objects + "]}", "objects.json")["frames"].size(), 100000u);
}

TEST_F(IoFormats, PoseBadFiles) {
  std::vector<std::string> v(kPoseDims, "0");
  auto with = [&](int i, const std::string& x) {
    auto w = v;
    w[i] = x;
    return theta_json(w);
  };
  struct Case {
    std::string text;
    std::vector<std::string> expect;
  };
  const int pip = digit_param(kIndex, kSlotMiddleFlexion);
  std::vector<std::string> short_v(27, "0"), long_v(29, "0");
  const std::vector<Case> cases = {
      {theta_json(short_v), {"27 entries", "expected 28"}},
      {theta_json(long_v), {"29 entries", "expected 28"}},
      {with(3, "\"NaN\""), {"theta[3]", "global_rx", "must be a number"}},
      {with(5, "null"), {"theta[5]", "got null"}},
      {with(7, "1e400"), {"invalid JSON"}},
      {with(pip, "120"), {"index_pip_flexion", "120", "deg", "outside its limits", "[-5", "110]"}},
      {with(kTransX, "11"), {"global_tx", "11 m", "[-10, 10] m"}},
      {R"({"theta": 3})", {"'theta' must be an array"}},
      {R"({"pose": {"global_tx": 0}})", {"missing pose parameters", "global_ty", "pinky_dip"}},
      {R"({"pose": {"index_mcp_flex": 0}})", {"unknown pose parameter 'index_mcp_flex'"}},
      {R"({"angles": []})", {"unknown field 'angles'"}},
      {R"({})", {"missing field"}},
      {R"({"pose": {}, "theta": []})", {"not both"}},
      {R"({"units": {"translation": "m", "angle": "rad"}, "theta": []})", {"'units'", "degrees"}},
      {R"({"pose": {"global_tx": 0, "global_tx": 1}})", {"'global_tx' appears twice"}},
      {R"({"theta": [], "units": {}, "theta": []})", {"'theta' appears twice"}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    const std::string p = write_text("p.json", c.text);
    expect_error([&] { read_pose_json(p); }, p, c.expect);
  }
  Pose nan_pose = rest_pose();
  nan_pose[kRotZ] = std::nan("");
  expect_error([&] { write_pose_json(path("nan.json"), nan_pose); }, path("nan.json"),
               {"global_rz"});
  EXPECT_FALSE(fs::exists(path("nan.json")));
}

TEST(IoBeta, ParseAndPad) {
  Eigen::VectorXd b = parse_beta("1.1, -0.5 ,0.25", 5, "--beta");
  ASSERT_EQ(b.size(), 5);
  EXPECT_DOUBLE_EQ(b[0], 1.1);
  EXPECT_DOUBLE_EQ(b[1], -0.5);
  EXPECT_DOUBLE_EQ(b[2], 0.25);
  EXPECT_EQ(b[3], 0.0);
  EXPECT_EQ(b[4], 0.0);
  EXPECT_DOUBLE_EQ(parse_beta("+2", 1, "x")[0], 2.0);
  EXPECT_EQ(format_beta(b), "1.1,-0.5,0.25,0,0");
  EXPECT_EQ(parse_beta(format_beta(b), 5, "x"), b);
}

TEST(IoBeta, Errors) {
  expect_error([] { parse_beta("", 5, "--beta"); }, "--beta", {"empty"});
  expect_error([] { parse_beta("  ", 5, "--beta"); }, "--beta", {"empty"});
  expect_error([] { parse_beta("1,,0", 5, "--beta"); }, "--beta", {"entry 2 is empty"});
  expect_error([] { parse_beta("1,abc", 5, "--beta"); }, "--beta", {"entry 2", "not a number"});
  expect_error([] { parse_beta("1,0.5x", 5, "--beta"); }, "--beta", {"not a number"});
  expect_error([] { parse_beta("nan", 5, "--beta"); }, "--beta", {"not finite"});
  expect_error([] { parse_beta("1,inf", 5, "--beta"); }, "--beta", {"not finite"});
  expect_error([] { parse_beta("1e400", 5, "--beta"); }, "--beta", {"out of range"});
  expect_error([] { parse_beta("1,0,0,0,0,0", 5, "--beta"); }, "--beta", {"6 entries", "K = 5"});
  // Finite but no hand: an overflowing or mirrored scale, a component far outside the population.
  expect_error([] { parse_beta("1e300", 5, "--beta"); }, "--beta", {"beta_1", "not in [0.2, 5]"});
  expect_error([] { parse_beta("-1", 5, "--beta"); }, "--beta", {"beta_1", "not in [0.2, 5]"});
  expect_error([] { parse_beta("0", 5, "--beta"); }, "--beta", {"beta_1"});
  expect_error([] { parse_beta("1,0,11", 5, "--beta"); }, "--beta", {"beta_3 = 11", "10"});
}

// read_ply refuses what write_ply cannot have made, with the file named and no huge allocation
// for a count the file cannot hold (inputs found by fuzzing).
TEST_F(IoFormats, ReadPlyRefusesWhatWritePlyCannotMake) {
  const std::string header3 =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const std::string vertices3 = "0 0 0\n1 0 0\n0 1 0\n";
  auto refused = [&](const std::string& text, const std::vector<std::string>& parts) {
    SCOPED_TRACE(text.substr(0, 200));
    {
      std::ofstream f(path("x.ply"), std::ios::binary);
      f << text;
    }
    expect_error([&] { read_ply(path("x.ply")); }, path("x.ply"), parts);
  };
  {
    std::ofstream f(path("x.ply"), std::ios::binary);
    f << header3 << vertices3 << "3 0 1 2\n";
  }
  EXPECT_EQ(read_ply(path("x.ply")).triangles.col(0), Eigen::Vector3i(0, 1, 2));
  refused(header3 + vertices3 + "3 0 1 -5\n", {"face 0 refers to vertex -5 of 3"});
  refused(header3 + vertices3 + "3 0 1 3\n", {"face 0 refers to vertex 3 of 3"});
  refused(header3 + vertices3 + "4 0 1 2 0\n", {"face 0 is not a triangle"});
  // (A stream reads neither "nan" nor "inf" as a number.)
  refused(header3 + "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", {"truncated or malformed"});
  refused(header3 + vertices3, {"truncated or malformed"});
  refused(header3 + "0 0 0\n1 0 0\n", {"more than the 12 bytes after it can hold"});
  std::string many = header3;
  many.replace(many.find("vertex 3"), 8, "vertex 1000");
  refused(many + vertices3 + "3 0 1 2\n", {"declares 1000 vertices and 1 faces", "26 bytes"});
  std::string faces = header3;  // 26 bytes after it hold 3 faces of 8 bytes, not 4
  faces.replace(faces.find("face 1"), 6, "face 4");
  refused(faces + vertices3 + "3 0 1 2\n", {"declares 3 vertices and 4 faces", "26 bytes"});
  refused(
      "ply\nformat ascii 1.0\nelement vertex 99999999999999\nproperty float x\n"
      "property float y\nproperty float z\nelement face 0\nend_header\n",
      {"declares 99999999999999 vertices"});
  refused(
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
      "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
      "element face 0\nend_header\n0 0 0 -1 256 7\n",
      {"vertex 0 has colour -1, outside 0..255"});
  refused(
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
      "property float z\nelement edge 0\nend_header\n0 0 0\n",
      {"element 'edge' is not one write_ply makes"});
  refused("ply\nformat binary_little_endian 1.0\nend_header\n", {"only ASCII PLY"});
  refused("PLY\n", {"not a PLY file"});
  refused(
      "ply\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 9999999999999999999\nend_header\n",
      {"no 'format ascii 1.0' line"});
  refused(
      "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
      "property float z\nelement face 9999999999999999999\nend_header\n",
      {"declares 0 vertices and"});
}

TEST_F(IoFormats, PlyAndObj) {
  Eigen::Matrix3Xf V(3, 4);
  V << 0, 1, 0, 0.1f, 0, 0, 1, 0.2f, 0, 0, 0, 1.0f / 3;
  Eigen::Matrix3Xi F(3, 2);
  F << 0, 0, 1, 1, 2, 3;
  const std::vector<std::uint8_t> rgb = {255, 0, 0, 0, 255, 0, 0, 0, 255, 9, 8, 7};
  write_ply(path("m.ply"), V, F, rgb);
  const PlyMesh m = read_ply(path("m.ply"));
  EXPECT_TRUE(m.vertices.isApprox(V.cast<double>(), 1e-7));
  EXPECT_EQ(m.triangles, F);
  EXPECT_EQ(m.rgb, rgb);
  write_ply(path("plain.ply"), Eigen::Matrix3Xd(V.cast<double>()), F);
  EXPECT_TRUE(read_ply(path("plain.ply")).rgb.empty());
  write_obj(path("m.obj"), V, F);
  const std::string obj = read_file(path("m.obj"));
  EXPECT_NE(obj.find("\nf 1 2 3\n"), std::string::npos) << obj;  // 1-based indices
  EXPECT_NE(obj.find("\nv 1 0 0\n"), std::string::npos) << obj;
  // Texture coordinates per corner: one vt per distinct UV, v turned up, faces v/vt.
  Eigen::Matrix2Xd uv(2, 6);
  uv << 0, 1, 0, 1, 0.25, 0.5,  //
      0, 0, 1, 0, 0.75, 1;
  write_obj(path("uv.obj"), V, F, uv);
  const std::string with_uv = read_file(path("uv.obj"));
  EXPECT_NE(with_uv.find("\nvt 0 1\nvt 1 1\nvt 0 0\nvt 0.25 0.25\nvt 0.5 0\n"), std::string::npos)
      << with_uv;
  EXPECT_NE(with_uv.find("\nf 1/1 2/2 3/3\nf 1/2 2/4 4/5\n"), std::string::npos) << with_uv;
  expect_error([&] { write_obj(path("uv_bad.obj"), V, F, uv.leftCols(5)); }, path("uv_bad.obj"),
               {"5 corners for 2 triangles"});
  uv(1, 2) = std::nan("");
  expect_error([&] { write_obj(path("uv_bad.obj"), V, F, uv); }, path("uv_bad.obj"),
               {"not finite"});
  EXPECT_FALSE(fs::exists(path("uv_bad.obj")));
  // PLY keeps the vertices and gives each face its corners' UVs (MeshLab's `texcoord`, v up).
  uv(1, 2) = 1;
  write_ply(path("uv.ply"), V, F, rgb, uv);
  const std::string ply_uv = read_file(path("uv.ply"));
  EXPECT_NE(ply_uv.find("property list uchar int vertex_indices\nproperty list uchar float "
                        "texcoord\nend_header\n"),
            std::string::npos)
      << ply_uv;
  EXPECT_NE(ply_uv.find("\n3 0 1 2 6 0 1 1 1 0 0\n3 0 1 3 6 1 1 0.25 0.25 0.5 0\n"),
            std::string::npos)
      << ply_uv;
  const PlyMesh back = read_ply(path("uv.ply"));
  EXPECT_EQ(back.triangles, F);
  EXPECT_EQ(back.rgb, rgb);
  EXPECT_EQ(back.corner_uv, uv);  // these UVs are exact in float and in 1 - v
  EXPECT_EQ(m.corner_uv.cols(), 0);
  expect_error([&] { write_ply(path("uv_bad.ply"), V, F, {}, uv.leftCols(5)); }, path("uv_bad.ply"),
               {"5 corners for 2 triangles"});
  uv(0, 4) = std::numeric_limits<double>::infinity();
  expect_error([&] { write_ply(path("uv_bad.ply"), V, F, {}, uv); }, path("uv_bad.ply"),
               {"not finite"});
  EXPECT_FALSE(fs::exists(path("uv_bad.ply")));
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\n";
  const std::string verts = "0 0 0\n1 0 0\n0 1 0\n";
  write_text("uv4.ply", header + "property list uchar float texcoord\nend_header\n" + verts +
                            "3 0 1 2 4 0 0 1 0\n");
  expect_error([&] { read_ply(path("uv4.ply")); }, path("uv4.ply"),
               {"face 0 has 4 texture coordinates, expected 6"});
  write_text("uvnan.ply", header + "property list uchar float texcoord\nend_header\n" + verts +
                              "3 0 1 2 6 0 0 1 0 nan 1\n");
  expect_error([&] { read_ply(path("uvnan.ply")); }, path("uvnan.ply"), {"truncated or malformed"});
  write_text("normals.ply",
             header + "property list uchar float normal\nend_header\n" + verts + "3 0 1 2 1 0\n");
  expect_error([&] { read_ply(path("normals.ply")); }, path("normals.ply"),
               {"face properties are not those write_ply makes"});
  Eigen::Matrix3Xi bad = F;
  bad(2, 1) = 4;
  expect_error([&] { write_ply(path("bad.ply"), V, bad); }, path("bad.ply"),
               {"triangle 1", "vertex 4", "4 vertices"});
  expect_error([&] { write_ply(path("bad.ply"), V, F, std::span(rgb).first(5)); }, path("bad.ply"),
               {"5 bytes"});
  EXPECT_FALSE(fs::exists(path("bad.ply")));
}

// The real frames of ../shared/data/hadjust-user1 (third-party data, not in the repository).
TEST(IoHadjust, ReadsFrameOne) {
  const std::string& dir = testing_support::kHadjustDir;
  if (const std::string why = testing_support::hadjust_absent(); !why.empty()) GTEST_SKIP() << why;
  const Intrinsics K = read_intrinsics_json(dir + "/intrinsics.json");
  EXPECT_EQ(K.width, 320);
  EXPECT_EQ(K.height, 240);
  EXPECT_DOUBLE_EQ(K.fx, 287.26);
  EXPECT_DOUBLE_EQ(K.cx, 159.0);
  EXPECT_DOUBLE_EQ(K.depth_unit, 0.001);
  EXPECT_EQ(K.handedness, Handedness::kRight);
  const DepthImage d = read_depth_png(dir + "/1/depth.png", K);
  const LabelImage m = read_mask_png(dir + "/1/mask.png", K.width, K.height);
  EXPECT_EQ(d.width, 320);
  EXPECT_EQ(d.height, 240);
  int hand = 0, hand_valid = 0;
  for (size_t i = 0; i < d.depth.size(); ++i) {
    if (!m.label[i]) continue;
    ++hand;
    if (d.depth[i] == 0) continue;  // missing measurement
    ++hand_valid;
    EXPECT_GE(d.depth[i], 0.3f) << i;
    EXPECT_LE(d.depth[i], 0.7f) << i;
  }
  EXPECT_GT(hand, 1000);
  EXPECT_GT(hand_valid, hand * 9 / 10);
}

// Global rotations are angles too: degrees in pose files, both ways.
TEST_F(IoFormats, PoseGlobalRotationsAreDegrees) {
  std::vector<std::string> v(kPoseDims, "0");
  v[kTransZ] = "0.5";
  v[kRotX] = "90";
  v[kRotZ] = "-45";
  const Pose theta = read_pose_json(write_text("t.json", theta_json(v)));
  EXPECT_NEAR(theta[kRotX], std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(theta[kRotZ], -std::numbers::pi / 4, 1e-12);
  Pose p = rest_pose(0, 0, 0.5);
  p[kRotY] = std::numbers::pi / 6;
  write_pose_json(path("p.json"), p);
  const nlohmann::json j = nlohmann::json::parse(read_file(path("p.json")));
  EXPECT_NEAR(j["pose"]["global_ry"].get<double>(), 30.0, 1e-9);
}

// A value a rounding past a limit (within the reader's slack) is stored at the limit, so the
// pose read is within limits.
TEST_F(IoFormats, PoseJustPastALimitIsClampedToIt) {
  std::vector<std::string> v(kPoseDims, "0");
  v[kTransZ] = "0.5";
  const int pip = digit_param(kIndex, kSlotMiddleFlexion);
  v[pip] = "110.00000001";
  const Pose theta = read_pose_json(write_text("t.json", theta_json(v)));
  EXPECT_TRUE(pose_within_limits(theta));
  EXPECT_EQ(theta[pip], pose_upper_bounds()[pip]);
}

// A pose sequence with no frames is refused, in both of its forms.
TEST_F(IoFormats, PoseSequenceWithoutFramesIsRefused) {
  for (const char* text : {"[]", R"({"frames": []})"}) {
    SCOPED_TRACE(text);
    const std::string p = write_text("seq.json", text);
    expect_error([&] { read_pose_sequence_json(p); }, p, {"no frames"});
  }
}

// What glove track writes: the poses with the shape they were fitted with. A manifest's pose
// files are read relative to it; a bad model or pose file is named.
TEST_F(IoFormats, PoseSequenceKeepsItsModelAndReadsPoseFiles) {
  Pose theta = Pose::Zero();
  theta[2] = 0.5;
  const std::string pose = pose_to_json(theta);
  const std::string p =
      write_text("track.json", R"({"model": {"K": 2, "beta": [0.9, 0.5], "handedness": "left"},
                        "model_file": "m.json", "frames": [{"name": "frame 1", "pose": )" +
                                   pose + "}]}");
  const PoseSequence s = read_pose_sequence(p);
  ASSERT_EQ(s.poses.size(), 1u);
  EXPECT_EQ(s.poses[0], theta);
  ASSERT_TRUE(s.model.has_value());
  EXPECT_EQ(s.model->K, 2);
  EXPECT_EQ(s.model->beta, Eigen::Vector2d(0.9, 0.5));
  EXPECT_EQ(s.model->handedness, Handedness::kLeft);
  // A bare array, and a manifest with a pose file beside it: no model.
  write_text("p1.json", pose);
  const std::string m =
      write_text("manifest.json", R"({"frames": [{"depth": "d.png", "pose": "p1.json"}]})");
  const PoseSequence fromfile = read_pose_sequence(m);
  EXPECT_FALSE(fromfile.model.has_value());
  ASSERT_EQ(fromfile.poses.size(), 1u);
  EXPECT_EQ(fromfile.poses[0], theta);
  EXPECT_FALSE(read_pose_sequence(write_text("a.json", "[{\"pose\": " + pose + "}]")).model);
  const std::string absent =
      write_text("absent.json", R"({"frames": [{"pose": "p1.json"}, {"pose": "nowhere.json"}]})");
  expect_error([&] { read_pose_sequence(absent); }, (dir_ / "nowhere.json").string(),
               {"frame 2 of " + absent});
  const std::string bad = write_text(
      "bad.json", R"({"model": {"K": 2, "beta": [0.9]}, "frames": [{"pose": "p1.json"}]})");
  expect_error([&] { read_pose_sequence(bad); }, bad + ", \"model\"", {"\"beta\" has 1 entries"});
  const std::string none = write_text("none.json", R"({"frames": [{"name": "frame 1"}]})");
  expect_error([&] { read_pose_sequence(none); }, none + ", frame 1", {"has no \"pose\""});
  // The names, for the caller to check against its frames; "" where a frame has none.
  EXPECT_EQ(s.names, std::vector<std::string>{"frame 1"});
  EXPECT_EQ(fromfile.names, std::vector<std::string>{""});
  // A misspelt "model" would score the poses with the template's joints; an unknown field in a
  // frame is refused too; a NUL in a pose path would read the path before it.
  const std::string typo = write_text(
      "typo.json", R"({"modle": {"K": 2, "beta": [0.9, 0.5]}, "frames": [{"pose": "p1.json"}]})");
  expect_error([&] { read_pose_sequence(typo); }, typo, {"unknown field 'modle'", "model"});
  const std::string extra =
      write_text("extra.json", R"({"frames": [{"pose": "p1.json", "poze": "p1.json"}]})");
  expect_error([&] { read_pose_sequence(extra); }, extra + ", frame 1", {"unknown field 'poze'"});
  const std::string nul = write_text("nul.json", R"({"frames": [{"pose": "p1.json\u0000junk"}]})");
  expect_error([&] { read_pose_sequence(nul); }, nul + ", frame 1", {"'pose' contains a NUL"});
  const std::string unnamed =
      write_text("unnamed.json", R"({"frames": [{"name": 3, "pose": "p1.json"}]})");
  expect_error([&] { read_pose_sequence(unnamed); }, unnamed + ", frame 1",
               {"'name' must be a string"});
  // glove track's per-frame figures are read as it writes them, or refused.
  const std::string tracked =
      write_text("tracked.json", R"({"frames": [{"pose": "p1.json", "golden": 1.5e-4, "prior": 0, )"
                                 R"("iterations": 7, "reference_golden": 1.2e-4, "seconds": 0.02, )"
                                 R"("from_manifest_pose": false, )"
                                 R"("initialized": true, "refined": false, "lost": false}]})");
  EXPECT_EQ(read_pose_sequence(tracked).poses.size(), 1u);
  for (const auto& [field, message] : std::vector<std::pair<std::string, std::string>>{
           {R"("golden": "low")", "'golden' must be a number, got the string \"low\""},
           {R"("seconds": -1)", "'seconds' must be a non-negative number, not -1"},
           {R"("reference_golden": -1e-5)",
            "'reference_golden' must be a non-negative number, not -1e-05"},
           {R"("iterations": 2.5)", "'iterations' must be a non-negative whole number, not 2.5"},
           {R"("lost": "no")", "'lost' must be true or false, not \"no\""},
           {R"("refined": 1)", "'refined' must be true or false, not 1"}}) {
    const std::string f =
        write_text("field.json", R"({"frames": [{"pose": "p1.json", )" + field + "}]}");
    expect_error([&] { read_pose_sequence(f); }, f + ", frame 1", {message});
  }
}

// A negative vertex index is out of range as much as one past the end.
TEST_F(IoFormats, MeshWithANegativeIndexIsRefused) {
  Eigen::Matrix3Xf V = Eigen::Matrix3Xf::Zero(3, 3);
  V(0, 1) = 1, V(1, 2) = 1;
  Eigen::Matrix3Xi F(3, 1);
  F << 0, -1, 2;
  expect_error([&] { write_ply(path("neg.ply"), V, F); }, path("neg.ply"),
               {"triangle 0", "vertex -1"});
  expect_error([&] { write_obj(path("neg.obj"), V, F); }, path("neg.obj"), {"vertex -1"});
  EXPECT_FALSE(fs::exists(path("neg.ply")));
  EXPECT_FALSE(fs::exists(path("neg.obj")));
}

// A NaN vertex would write "nan", which no viewer reads: refused, nothing written.
TEST_F(IoFormats, MeshWithANonFiniteVertexIsRefused) {
  Eigen::Matrix3Xd V = Eigen::Matrix3Xd::Zero(3, 3);
  V(0, 1) = 1, V(1, 2) = std::nan("");
  Eigen::Matrix3Xi F(3, 1);
  F << 0, 1, 2;
  expect_error([&] { write_ply(path("nan.ply"), V, F); }, path("nan.ply"), {"non-finite"});
  EXPECT_FALSE(fs::exists(path("nan.ply")));
}

}  // namespace
}  // namespace glove
