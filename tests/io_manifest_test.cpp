// Frame manifests and frame folders (io/frame_manifest.h): loading and every refusal.
#include <gtest/gtest.h>

#include <unistd.h>
#include "tests/test_support.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "io/depth_io.h"
#include "io/frame_manifest.h"
#include "io/intrinsics_io.h"
#include "io/pose_io.h"
#include "model/hand_model.h"
#include "render/tile_renderer.h"

namespace glove {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

Intrinsics small_camera() {
  Intrinsics K;
  K.width = 160;
  K.height = 120;
  K.fx = K.fy = 150.0;
  K.cx = 79.5;
  K.cy = 59.5;
  return K;
}

Pose pose_a() { return rest_pose(0.0, 0.0, 0.45); }
Pose pose_b() {
  Pose p = rest_pose(0.01, -0.01, 0.5);
  p[digit_param(kIndex, kSlotProximalFlexion)] = 0.5;
  return p;
}

// Rendered once for all tests: the model takes a moment to load.
struct Rendered {
  DepthImage a, b;
  LabelImage mask_a;
};
const Rendered& rendered() {
  static const Rendered r = [] {
    const HandModel model = HandModel::load_default(2);
    const Intrinsics K = small_camera();
    const TileRenderer renderer(model.triangles(), {}, K.width, K.height);
    Rendered out;
    out.a = renderer.render(model.upsilon(pose_a(), model.mean_shape()), K);
    out.b = renderer.render(model.upsilon(pose_b(), model.mean_shape()), K);
    out.mask_a = coverage_mask(out.a);
    return out;
  }();
  return r;
}

class IoManifest : public testing_support::TempDirTest {
 protected:
  IoManifest() : TempDirTest("glove_io_manifest_") {}
  void SetUp() override {
    TempDirTest::SetUp();
    fs::create_directories(dir_ / "1");
    fs::create_directories(dir_ / "2");
    const Rendered& r = rendered();
    write_intrinsics_json(path("cam.json"), small_camera());
    write_depth_png_mm(path("1/depth.png"), r.a);
    write_mask_png(path("1/mask.png"), r.mask_a);
    write_pose_json(path("1/pose.json"), pose_a());
    write_depth_png_mm(path("2/depth.png"), r.b);
  }
  // Frame 1: files; frame 2: an inline pose and inline per-frame intrinsics.
  json good_manifest() const {
    return {{"intrinsics", "cam.json"},
            {"frames",
             {{{"depth", "1/depth.png"}, {"mask", "1/mask.png"}, {"pose", "1/pose.json"}},
              {{"depth", "2/depth.png"},
               {"name", "index bent"},
               {"intrinsics", json::parse(intrinsics_to_json(small_camera()))},
               {"pose", json::parse(pose_to_json(pose_b()))}}}}};
  }
  std::string write_manifest(const json& j) const { return write_text("manifest.json", j.dump(2)); }
};

using testing_support::expect_error;

TEST_F(IoManifest, RenderedFramesShowTheHand) {
  int a = 0, b = 0;
  for (float z : rendered().a.depth) a += z < kBackgroundDepth;
  for (float z : rendered().b.depth) b += z < kBackgroundDepth;
  EXPECT_GT(a, 200);
  EXPECT_GT(b, 200);
}

TEST_F(IoManifest, LoadsAGoodManifest) {
  const FrameSet set = load_frame_manifest(write_manifest(good_manifest()));
  EXPECT_EQ(set.source, path("manifest.json"));
  ASSERT_EQ(set.frames.size(), 2u);
  const LoadedFrame& f1 = set.frames[0];
  const LoadedFrame& f2 = set.frames[1];
  EXPECT_EQ(f1.name, "frame 1");
  EXPECT_EQ(f2.name, "index bent");
  EXPECT_EQ(f1.depth_path, path("1/depth.png"));
  EXPECT_EQ(f1.camera.width, 160);
  EXPECT_EQ(f2.camera.height, 120);
  EXPECT_EQ(f1.depth.width, 160);
  EXPECT_EQ(f1.depth.height, 120);
  ASSERT_TRUE(f1.mask);
  EXPECT_FALSE(f2.mask);
  ASSERT_TRUE(f1.initial_pose);
  ASSERT_TRUE(f2.initial_pose);
  EXPECT_LT((*f1.initial_pose - pose_a()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((*f2.initial_pose - pose_b()).cwiseAbs().maxCoeff(), 1e-9);
  // Depth in metres, 1 mm quantization; background (not written) reads as missing.
  const DepthImage& truth = rendered().a;
  for (size_t i = 0; i < truth.depth.size(); ++i) {
    if (truth.depth[i] < kBackgroundDepth) {
      EXPECT_NEAR(f1.depth.depth[i], truth.depth[i], 0.0006);
      EXPECT_EQ(f1.mask->label[i], kMaskHand);
    } else {
      EXPECT_EQ(f1.depth.depth[i], 0.0f);
      EXPECT_EQ(f1.mask->label[i], 0);
    }
  }
  // load_frames dispatches on the kind of path.
  EXPECT_EQ(load_frames(path("manifest.json")).frames.size(), 2u);
}

TEST_F(IoManifest, InlineIntrinsicsAndAbsolutePaths) {
  json j = good_manifest();
  j["intrinsics"] = json::parse(intrinsics_to_json(small_camera()));
  j["frames"][0]["depth"] = path("1/depth.png");
  const FrameSet set = load_frame_manifest(write_manifest(j));
  EXPECT_EQ(set.frames[0].depth_path, path("1/depth.png"));
  EXPECT_DOUBLE_EQ(set.frames[0].camera.fx, 150.0);
}

TEST_F(IoManifest, FramesWithoutPosesLoad) {
  json j = good_manifest();
  j["frames"][0].erase("pose");
  j["frames"][1].erase("pose");
  const FrameSet set = load_frame_manifest(write_manifest(j));
  EXPECT_FALSE(set.frames[0].initial_pose);
  EXPECT_FALSE(set.frames[1].initial_pose);
}

TEST_F(IoManifest, RefusesBadManifests) {
  const std::string m = path("manifest.json");
  expect_error([&] { load_frame_manifest(path("absent.json")); }, path("absent.json"),
               {"cannot open"});
  write_text("manifest.json", "{\"frames\": [");
  expect_error([&] { load_frame_manifest(m); }, m, {"invalid JSON"});
  write_text("manifest.json", "[1, 2]");  // e.g. the poses.json `glove track` writes
  expect_error([&] { load_frame_manifest(m); }, m, {"is a JSON list, not a frame manifest"});
  // The two files likeliest to be given in a manifest's place: a depth image and the camera file.
  write_text("manifest.json", std::string("\x89PNG\r\n\x1a\n", 8) + "rest of an image");
  expect_error([&] { load_frames(m); }, m, {"is a PNG image, not a frame manifest"});
  write_text("manifest.json",
             R"({"width": 320, "height": 240, "fx": 287, "fy": 287, "cx": 159, "cy": 119})");
  expect_error([&] { load_frames(m); }, m, {"is an intrinsics file, not a frame manifest"});
  write_text("manifest.json", "\"frames\"");
  expect_error([&] { load_frame_manifest(m); }, m, {"must be a JSON object"});
  expect_error(
      [&] {
        load_frame_manifest(write_manifest({{"intrinsics", "cam.json"}}));
      },
      m, {"missing field 'frames'"});
  expect_error(
      [&] {
        load_frame_manifest(
            write_manifest({{"intrinsics", "cam.json"}, {"frames", json::array()}}));
      },
      m, {"no frames"});
  json j = good_manifest();
  j["frame"] = j["frames"];
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, m, {"unknown field 'frame'"});
  j = good_manifest();
  j["depth_format"] = "exr";
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, m, {"depth_format", "\"exr\""});
  j = good_manifest();
  j["frames"][1].erase("depth");
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, m,
               {"frames[1]", "missing field 'depth'"});
  j = good_manifest();
  j["frames"][0]["dept"] = "1/depth.png";
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, m,
               {"frames[0]", "unknown field 'dept'"});
  j = good_manifest();
  j["frames"][0]["depth"] = 7;
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, m, {"frames[0]", "'depth'"});
}

TEST_F(IoManifest, RefusesMissingFiles) {
  json j = good_manifest();
  j["frames"][1]["depth"] = "2/nothere.png";
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("2/nothere.png"),
               {"cannot open", "frames[1]", "manifest.json"});
  j = good_manifest();
  j["frames"][0]["mask"] = "1/nomask.png";
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("1/nomask.png"),
               {"cannot open", "frames[0]"});
  j = good_manifest();
  j["frames"][0]["pose"] = "1/nopose.json";
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("1/nopose.json"),
               {"cannot open", "frames[0]"});
  j = good_manifest();
  j["intrinsics"] = "nocam.json";
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("nocam.json"),
               {"cannot open", "field 'intrinsics' of", "manifest.json"});
  // A NUL inside a path (legal in JSON) must not cut it short to another file.
  j = good_manifest();
  j["frames"][0]["depth"] = std::string("1/depth.png\0junk", 16);
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("manifest.json"),
               {"frames[0]", "NUL"});
}

TEST_F(IoManifest, RefusesMissingIntrinsics) {
  json j = good_manifest();
  j.erase("intrinsics");
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("manifest.json"),
               {"frames[0]", "no intrinsics"});
  j["frames"][0]["intrinsics"] = {{"width", 160}, {"height", 120}, {"fx", 150}};
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("manifest.json"),
               {"frames[0]", "missing required field 'fy'"});
}

TEST_F(IoManifest, RefusesBadPoses) {
  const std::string m = path("manifest.json");
  // Pose files.
  json theta = json::array();
  for (int i = 0; i < kPoseDims - 1; ++i) theta.push_back(0.0);
  write_text("1/pose.json", json{{"theta", theta}}.dump());
  expect_error([&] { load_frame_manifest(write_manifest(good_manifest())); }, path("1/pose.json"),
               {"27 entries", "expected 28", "frames[0]"});
  json named = json::parse(pose_to_json(pose_a()));
  named["pose"]["index_pip_flexion"] = "NaN";
  write_text("1/pose.json", named.dump());
  expect_error([&] { load_frame_manifest(write_manifest(good_manifest())); }, path("1/pose.json"),
               {"index_pip_flexion", "must be a number"});
  named = json::parse(pose_to_json(pose_a()));
  named["pose"]["index_pip_flexion"] = 170.0;
  write_text("1/pose.json", named.dump());
  expect_error([&] { load_frame_manifest(write_manifest(good_manifest())); }, path("1/pose.json"),
               {"index_pip_flexion", "outside its limits"});
  write_pose_json(path("1/pose.json"), pose_a());
  // Inline poses: the manifest is the subject, the entry is named.
  json j = good_manifest();
  j["frames"][1]["pose"] = {{"theta", theta}};
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, m,
               {"frames[1]", "'pose'", "27 entries"});
  j["frames"][1]["pose"] = named;
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, m,
               {"frames[1]", "outside its limits"});
  j["frames"][1]["pose"] = 3;
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, m, {"frames[1]", "'pose'"});
}

TEST_F(IoManifest, RefusesSizeMismatchesAndEmptyFrames) {
  json j = good_manifest();
  // Depth not the intrinsics' size.
  write_depth_png_mm(path("2/depth.png"), DepthImage(80, 60, 0.5f));
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("2/depth.png"),
               {"80x60", "160x120", "frames[1]"});
  // Only the height differs (as only the width may): refused all the same.
  write_depth_png_mm(path("2/depth.png"), DepthImage(160, 121, 0.5f));
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("2/depth.png"),
               {"160x121", "160x120"});
  write_depth_png_mm(path("2/depth.png"), rendered().b);
  // Mask not the depth's size.
  write_mask_png(path("1/mask.png"), LabelImage(80, 60));
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("1/mask.png"),
               {"80x60", "160x120"});
  // Mask without hand pixels.
  write_mask_png(path("1/mask.png"), LabelImage(160, 120));
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("1/mask.png"),
               {"empty mask", "frames[0]"});
  // A mask only over pixels without depth: nothing of the hand was measured.
  {
    LabelImage off(160, 120);
    for (size_t i = 0; i < off.label.size(); ++i)
      off.label[i] = rendered().a.depth[i] >= kBackgroundDepth ? kMaskHand : 0;
    write_mask_png(path("1/mask.png"), off);
    DepthImage holes = rendered().a;
    for (float& z : holes.depth) z = z >= kBackgroundDepth ? 0.0f : z;
    write_depth_png_mm(path("1/depth.png"), holes);
    expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("1/mask.png"),
                 {"hand pixels has a depth measurement", "frames[0]"});
    write_depth_png_mm(path("1/depth.png"), rendered().a);
  }
  write_mask_png(path("1/mask.png"), rendered().mask_a);
  // Without a mask the hand is the nearest percent of the depths, not their median: a frame
  // mostly of a far wall (9 m, beyond any hand) with the hand in front of it loads.
  {
    json no_mask = j;
    no_mask["frames"][0].erase("mask");
    DepthImage wall = rendered().a;
    for (float& z : wall.depth) z = z >= kBackgroundDepth ? 9.0f : z;
    write_depth_png_mm(path("1/depth.png"), wall);
    EXPECT_NO_THROW(load_frame_manifest(write_manifest(no_mask)));
    write_depth_png_mm(path("1/depth.png"), rendered().a);
  }
  // Depth all zero.
  write_depth_png_mm(path("2/depth.png"), DepthImage(160, 120, 0.0f));
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("2/depth.png"),
               {"empty frame", "frames[1]"});
  // Millimetre depth read with depth_unit 1 (metres): the hand 500 m away, and with 1e-5 5 mm
  // away. Refused naming the unit, not later as "no hand pixels".
  write_depth_png_mm(path("2/depth.png"), rendered().b);
  for (const double unit : {1.0, 1e-5}) {
    Intrinsics wrong = small_camera();
    wrong.depth_unit = unit;
    write_intrinsics_json(path("cam.json"), wrong);
    expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("1/depth.png"),
                 {"check depth_unit", "with 0.001, millimetres, the hand would lie at",
                  "median of the mask's depths", "frames[0]"});
  }
  // A hand 12 m away in millimetres: the advice names the unit that would put it in range and
  // says that the depths may not be a hand's; millimetres read as decimetres: millimetres.
  {
    write_intrinsics_json(path("cam.json"), small_camera());
    DepthImage far = rendered().a;
    for (float& z : far.depth) z = z > 0 && z < kBackgroundDepth ? 12.0f : z;
    write_depth_png_mm(path("1/depth.png"), far);
    expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("1/depth.png"),
                 {"the hand would lie 12 m", "with 0.0001, 0.1 mm, the hand would lie at 1.2 m",
                  "if it is right, these depths or this mask are not a hand's"});
    write_depth_png_mm(path("1/depth.png"), rendered().a);
    Intrinsics cm = small_camera();
    cm.depth_unit = 0.1;  // the hand at 50 m
    write_intrinsics_json(path("cam.json"), cm);
    expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("1/depth.png"),
                 {"with 0.001, millimetres, the hand would lie at"});
  }
  write_intrinsics_json(path("cam.json"), small_camera());
  EXPECT_NO_THROW(load_frame_manifest(write_manifest(j)));
  // Corrupt PNG bytes.
  write_text("2/depth.png", "\x89PNG\r\n\x1a\nnot really a png");
  expect_error([&] { load_frame_manifest(write_manifest(j)); }, path("2/depth.png"),
               {"corrupt PNG", "frames[1]"});
}

// The one measure of the hand's distance that the loaders and `glove render` share.
TEST(HandDistance, MedianUnderTheMaskElseTheNearestPercent) {
  DepthImage d(100, 10, 0.0f);  // 1000 pixels, all "no measurement"
  EXPECT_FALSE(hand_distance_m(d));
  for (size_t i = 0; i < d.depth.size(); ++i) d.depth[i] = 1.0f + 0.001f * float(i);  // 1..1.999 m
  d.depth[0] = 0.0f;                                              // not measured: skipped
  for (size_t i = 1; i <= 5; ++i) d.depth[i] = kBackgroundDepth;  // a render's background
  // 994 measured depths from 1.006 m; the nearest percent is the 10th of them (index 9).
  EXPECT_NEAR(*hand_distance_m(d), 1.015, 1e-6);
  LabelImage mask(100, 10);
  for (size_t i = 500; i < 600; ++i) mask.label[i] = 1;  // 1.5..1.599 m
  EXPECT_NEAR(*hand_distance_m(d, &mask), 1.55, 1e-6);
  std::fill(mask.label.begin(), mask.label.end(), 0);
  for (size_t i = 0; i <= 5; ++i) mask.label[i] = 1;  // only unmeasured pixels under the mask
  EXPECT_FALSE(hand_distance_m(d, &mask));
}

TEST_F(IoManifest, LoadsAFolderInNumericOrder) {
  fs::create_directories(dir_ / "10");
  write_depth_png_mm(path("10/depth.png"), rendered().b);
  write_pose_json(path("10/pose.json"), pose_b());
  fs::copy_file(path("cam.json"), path("intrinsics.json"));
  fs::create_directories(dir_ / "notes");  // not a frame
  const FrameSet set = load_frames(dir_.string());
  ASSERT_EQ(set.frames.size(), 3u);
  EXPECT_EQ(set.frames[0].name, "frame 1");
  EXPECT_EQ(set.frames[1].name, "frame 2");
  EXPECT_EQ(set.frames[2].name, "frame 10");
  EXPECT_TRUE(set.frames[0].mask);
  EXPECT_FALSE(set.frames[1].mask);
  EXPECT_TRUE(set.frames[0].initial_pose);
  EXPECT_FALSE(set.frames[1].initial_pose);
  EXPECT_TRUE(set.frames[2].initial_pose);
  // Folders 3 to 9 are not there: read as numbered, and said. Frame 10 is frame 2's depth again
  // (another file, so no duplicate path): said too, since it would count twice.
  ASSERT_EQ(set.notices.size(), 2u);
  EXPECT_EQ(set.notices[0], "frame folders 3-9 are missing from " + dir_.string() +
                                " (3 frames read, numbered 1 to 10)");
  EXPECT_EQ(set.notices[1],
            "frame 10's depth image is frame 2's, pixel for pixel: a copied frame? It counts "
            "twice in a fit");
  fs::remove_all(dir_ / "10");
  EXPECT_TRUE(load_frames(dir_.string()).notices.empty());
  fs::rename(dir_ / "1", dir_ / "3");  // 2, 3: the first frame folder is not 1
  EXPECT_EQ(load_frames(dir_.string()).notices,
            std::vector<std::string>{"frame folder 1 is missing from " + dir_.string() +
                                     " (2 frames read, numbered 2 to 3)"});
}

// On a case-sensitive file system "Mask.png" is not "mask.png": what looks right to the user is
// said (an optional file) or named in the error (a required one).
TEST_F(IoManifest, NamesFilesThatDifferOnlyInCase) {
  fs::copy_file(path("cam.json"), path("Intrinsics.json"));
  expect_error([&] { load_frame_folder(dir_.string()); }, path("intrinsics.json"),
               {"missing", "there is Intrinsics.json", "case-sensitive"});
  fs::rename(path("Intrinsics.json"), path("intrinsics.json"));
  fs::rename(path("1/mask.png"), path("1/Mask.png"));
  fs::rename(path("1/pose.json"), path("1/pose.JSON"));
  const FrameSet set = load_frame_folder(dir_.string());
  EXPECT_FALSE(set.frames[0].mask);
  EXPECT_FALSE(set.frames[0].initial_pose);
  ASSERT_EQ(set.notices.size(), 2u);
  EXPECT_EQ(set.notices[0], path("1/Mask.png") +
                                " is not read (file names are case-sensitive: mask.png); the "
                                "hand is segmented from the depth instead");
  EXPECT_NE(set.notices[1].find(path("1/pose.JSON") + " is not read"), std::string::npos);
  EXPECT_NE(set.notices[1].find("initializer"), std::string::npos);
  fs::rename(path("2/depth.png"), path("2/DEPTH.PNG"));
  expect_error([&] { load_frame_folder(dir_.string()); }, path("2/depth.png"),
               {"missing", "there is DEPTH.PNG"});
}

TEST_F(IoManifest, RefusesBadFolders) {
  expect_error([&] { load_frame_folder(dir_.string()); }, path("intrinsics.json"), {"missing"});
  fs::copy_file(path("cam.json"), path("intrinsics.json"));
  fs::create_directories(dir_ / "3");
  expect_error([&] { load_frame_folder(dir_.string()); }, path("3/depth.png"), {"missing"});
  fs::remove_all(dir_ / "1");
  fs::remove_all(dir_ / "2");
  fs::remove_all(dir_ / "3");
  expect_error([&] { load_frame_folder(dir_.string()); }, dir_.string(), {"no frames"});
}

// Inputs that would be read "successfully" into something the user did not mean: a frame twice,
// two folders with one number, a link where an optional file should be, a 10-digit folder name,
// a JSON nested without end, a device instead of a file.
TEST_F(IoManifest, RefusesAmbiguousOrUnreadableInputs) {
  const std::string m = path("manifest.json");
  json twice = good_manifest();
  twice["frames"][1]["depth"] = "1/../1/depth.png";
  expect_error([&] { load_frame_manifest(write_manifest(twice)); }, m,
               {"frame 2", "is also frame 1's"});
  fs::copy_file(path("cam.json"), path("intrinsics.json"));
  fs::create_directories(dir_ / "01");
  write_depth_png_mm(path("01/depth.png"), rendered().b);
  expect_error([&] { load_frame_folder(dir_.string()); }, dir_.string(),
               {"01/ and 1/ have the same number"});
  fs::remove_all(dir_ / "01");
  fs::create_directory_symlink(dir_ / "absent", dir_ / "2" / "mask.png");
  expect_error([&] { load_frame_folder(dir_.string()); }, path("2/mask.png"),
               {"cannot be reached"});
  fs::remove(dir_ / "2" / "mask.png");
  // The same for the files a folder must have: a dangling link is not "missing".
  for (const char* f : {"2/depth.png", "intrinsics.json"}) {
    SCOPED_TRACE(f);
    fs::rename(path(f), path("moved"));
    fs::create_symlink(dir_ / "absent", path(f));
    expect_error([&] { load_frame_folder(dir_.string()); }, path(f), {"cannot be reached"});
    fs::remove(path(f));
    fs::rename(path("moved"), path(f));
  }
  fs::create_directories(dir_ / "1234567890");
  expect_error([&] { load_frame_folder(dir_.string()); }, path("1234567890"),
               {"more than 9 digits"});
  fs::remove_all(dir_ / "1234567890");
  // A numbered entry that is no folder would drop its frame silently: a file, a link to
  // nothing, a loop of links.
  write_text("7", "");
  expect_error([&] { load_frame_folder(dir_.string()); }, path("7"), {"is not a folder"});
  fs::remove(dir_ / "7");
  fs::create_directory_symlink(dir_ / "absent", dir_ / "8");
  expect_error([&] { load_frame_folder(dir_.string()); }, path("8"),
               {"cannot be followed", "No such file"});
  fs::remove(dir_ / "8");
  fs::create_directory_symlink(dir_ / "9", dir_ / "9");
  expect_error([&] { load_frame_folder(dir_.string()); }, path("9"), {"cannot be followed"});
  fs::remove(dir_ / "9");
  write_text("deep.json", "{\"frames\": " + std::string(5000, '[') + std::string(5000, ']') + "}");
  expect_error([&] { load_frame_manifest(path("deep.json")); }, path("deep.json"),
               {"nested more than 64 levels"});
  expect_error([] { load_frame_manifest("/dev/zero"); }, "/dev/zero", {"not a regular file"});
  // Two entries named alike: messages and metrics could not tell them apart.
  json named = good_manifest();
  named["frames"][0]["name"] = "index bent";
  expect_error([&] { load_frame_manifest(write_manifest(named)); }, m,
               {"frames[1]", "the name \"index bent\" is another frame's too"});
  // A name heads progress lines and the report's tables: empty, multi-line or with a NUL it
  // would garble them.
  for (const std::string& bad :
       {std::string(), std::string("two\nlines"), std::string("a\0b", 3), std::string(201, 'x'),
        std::string("next\xc2\x85line"), std::string("c1\xc2\x9f"),
        std::string("line\xe2\x80\xa8sep"), std::string("par\xe2\x80\xa9sep")}) {
    json odd = good_manifest();
    odd["frames"][0]["name"] = bad;
    expect_error([&] { load_frame_manifest(write_manifest(odd)); }, m,
                 {"frames[0]", "field 'name' must be 1 to 200 characters"});
  }
  // Other text outside ASCII is a name like any other (\xc2\xa0 a no-break space, \xe2\x80\xa6 …).
  for (const std::string& fine : {std::string("caf\xc3\xa9"),
                                  std::string("a\xc2\xa0"
                                              "b"),
                                  std::string("wait\xe2\x80\xa6")}) {
    json odd = good_manifest();
    odd["frames"][0]["name"] = fine;
    EXPECT_EQ(load_frame_manifest(write_manifest(odd)).frames[0].name, fine);
  }
  // A binary file where JSON is expected is named as such, not quoted byte by byte.
  expect_error([&] { load_frame_manifest(path("1/depth.png")); }, path("1/depth.png"),
               {"is a PNG image"});
  write_text("binary.json", std::string("{\"frames\": \xff\xfe\0\x01", 14));
  expect_error([&] { load_frame_manifest(path("binary.json")); }, path("binary.json"),
               {"binary data, not text"});
  // Text with a typed quote is text, not binary data: nlohmann's position is kept, and the
  // bytes it quotes are escaped.
  write_text("quoted.json",
             "{\"frames\": [{\"name\": \xe2\x80\x9c"
             "fist\xe2\x80\x9d}]}");
  expect_error([&] { load_frame_manifest(path("quoted.json")); }, path("quoted.json"),
               {"invalid JSON: parse error at line 1, column 22", "\\xE2"});
  // In a folder, a frame whose depth file is a link to another frame's.
  fs::remove_all(dir_ / "1234567890");
  fs::remove(dir_ / "2" / "depth.png");
  fs::create_symlink(dir_ / "1" / "depth.png", dir_ / "2" / "depth.png");
  expect_error([&] { load_frame_folder(dir_.string()); }, dir_.string(),
               {"frame 2", "is also frame 1's"});
}

// The real frames of ../shared/data/hadjust-user1 (third-party data, not in the repository).
TEST(IoManifestHadjust, LoadsTheFolder) {
  const std::string& dir = testing_support::kHadjustDir;
  if (const std::string why = testing_support::hadjust_absent(); !why.empty()) GTEST_SKIP() << why;
  const FrameSet set = load_frames(dir);
  ASSERT_EQ(set.frames.size(), 8u);
  for (size_t i = 0; i < set.frames.size(); ++i) {
    const LoadedFrame& f = set.frames[i];
    EXPECT_EQ(f.name, "frame " + std::to_string(i + 1));
    EXPECT_EQ(f.depth.width, 320);
    EXPECT_EQ(f.depth.height, 240);
    ASSERT_TRUE(f.mask);
    EXPECT_EQ(f.mask->width, 320);
    EXPECT_FALSE(f.initial_pose);
  }
}

}  // namespace
}  // namespace glove
