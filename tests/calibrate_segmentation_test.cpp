// Hand segmentation (calibrate/segmentation.h): a synthetic hand with a forearm and a far
// background, hands alone, the real hadjust frames against their masks, and the empty-frame
// error; the
// classification of frame pixels before tiling (calibrate/frame_preparation.h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "calibrate/frame_preparation.h"
#include "calibrate/segmentation.h"
#include "common/error.h"
#include "energy/pose_prior.h"
#include "io/depth_io.h"
#include "io/frame_manifest.h"
#include "model/hand_model.h"
#include "render/tile_renderer.h"
#include "tests/test_support.h"

namespace glove {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Depth of the ray through pixel (u, v) hitting the cylinder of radius r around the segment
// a-b (caps ignored), or infinity.
double ray_cylinder_depth(const Intrinsics& K, int u, int v, const Eigen::Vector3d& a,
                          const Eigen::Vector3d& b, double r) {
  const Eigen::Vector3d d = K.unproject(u, v, 1.0);  // z = 1 per unit of ray parameter
  const Eigen::Vector3d ax = (b - a).normalized();
  const double len = (b - a).norm();
  // |(s d - a) x ax| = r, projected perpendicular to the axis.
  const Eigen::Vector3d dp = d - d.dot(ax) * ax, ap = -a - (-a).dot(ax) * ax;
  const double A = dp.squaredNorm(), B = 2 * dp.dot(ap), C = ap.squaredNorm() - r * r;
  const double disc = B * B - 4 * A * C;
  if (disc < 0) return INFINITY;
  for (double s : {(-B - std::sqrt(disc)) / (2 * A), (-B + std::sqrt(disc)) / (2 * A)}) {
    if (s <= 0) continue;
    const double along = (s * d - a).dot(ax);
    if (along >= 0 && along <= len) return s;  // z of the point, since d.z() = 1
  }
  return INFINITY;
}

// The open hand at rest, wrist at `wrist` (camera frame): fingers up in the image and the palm
// to the camera, then turned about the hand's length axis by `turn` (180°: the back to the
// camera), tilted back about the camera's x axis by `tilt` and rotated in the image by `roll`.
Pose open_hand_pose(const HandModel& model, const Eigen::Vector3d& wrist, double turn_deg,
                    double tilt_deg, double roll_deg) {
  const HandTemplate& t = model.hand_template();
  const Eigen::Vector3d length = t.joints.col(digit_joint(kMiddle, 1)).normalized();
  Eigen::Vector3d volar = -t.dorsal.col(kWristJoint);
  volar = (volar - volar.dot(length) * length).normalized();
  Eigen::Matrix3d hand_axes, cam_axes;
  hand_axes << length, volar, length.cross(volar);
  cam_axes << Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(0, 0, -1),
      Eigen::Vector3d(0, -1, 0).cross(Eigen::Vector3d(0, 0, -1));
  const Eigen::Matrix3d R = Eigen::AngleAxisd(roll_deg * kDeg, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(tilt_deg * kDeg, Eigen::Vector3d::UnitX()) *
                            cam_axes * hand_axes.transpose() *
                            Eigen::AngleAxisd(turn_deg * kDeg, length);
  Pose theta = Pose::Zero();
  theta.head<3>() = wrist;
  const Eigen::Vector3d e = R.eulerAngles(2, 1, 0);
  theta.segment<3>(kRotX) = Eigen::Vector3d(e[2], e[1], e[0]);
  return theta;
}

TEST(Segmentation, SyntheticHandWithForearmAndBackground) {
  const HandModel model = HandModel::load_default(5);
  const Intrinsics K{320, 240, 287.26, 287.26, 159.0, 119.0, 0.001, Handedness::kRight};
  const TileRenderer renderer(model.triangles(), model.triangle_parts(), K.width, K.height);
  // Open hand, fingers up in the image, palm to the camera, 0.45 m away, tilted 15° back.
  const Pose theta = open_hand_pose(model, {0.0, -0.02, 0.45}, 0, 15, 0);
  const DepthImage hand = renderer.render(model.upsilon(theta, model.mean_shape()), K);

  // Forearm: a 3 cm radius cylinder from the wrist joint 0.3 m back along the hand axis (down
  // in the image and away from the camera); background wall at 1.5 m.
  const Eigen::Matrix3Xd J = model.posed_joints(theta, model.mean_shape());
  const Eigen::Vector3d wrist = J.col(kWristJoint);
  const Eigen::Vector3d down = (wrist - J.col(digit_joint(kMiddle, 1))).normalized();
  const Eigen::Vector3d elbow = wrist + 0.30 * down;
  DepthImage depth(K.width, K.height);
  LabelImage truth(K.width, K.height);
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const double zh = hand.at(u, v) < kBackgroundDepth ? hand.at(u, v) : INFINITY;
      const double za = ray_cylinder_depth(K, u, v, wrist + 0.01 * down, elbow, 0.028);
      double z = std::min({zh, za, 1.5});
      depth.at(u, v) = static_cast<float>(z);
      if (zh < za && zh < 1.5) truth.label[size_t(v) * K.width + u] = kMaskHand;
    }
  SegmentationReport rep;
  const LabelImage mask = segment_hand(depth, K, {}, &rep);
  const double iou = mask_iou(mask, truth);
  std::printf("synthetic: IoU %.3f, blob %d px, hand %d px, truth %ld px, cut %d at %.3f m\n", iou,
              rep.blob_pixels, rep.hand_pixels,
              (long)std::count(truth.label.begin(), truth.label.end(), kMaskHand), rep.wrist_cut,
              rep.cut_at_m);
  EXPECT_TRUE(rep.wrist_cut);
  EXPECT_GE(iou, 0.90);  // measured 0.927
  // The cut follows docs/segmentation.md's rule on the reported width profile: past the palm's
  // widest bin (within 15 cm of the tips), the far edge of the first bin no wider than 1.1x the
  // forearm's median width beyond 20 cm, plus 4.5 cm.
  const SegmentationOptions so;
  const std::vector<double>& w = rep.width_profile_m;
  std::vector<double> arm;
  for (size_t b = static_cast<size_t>(so.hand_length_m / so.bin_m); b < w.size(); ++b)
    if (w[b] > 0) arm.push_back(w[b]);
  ASSERT_GE(arm.size(), 3u);
  std::sort(arm.begin(), arm.end());
  const double forearm = arm[arm.size() / 2];
  size_t widest = 0;
  for (size_t b = 0; b < w.size() && b * so.bin_m < so.palm_zone_m; ++b)
    if (w[b] > w[widest]) widest = b;
  size_t narrow = widest;
  while (!(w[narrow] > 0 && w[narrow] <= so.narrow_ratio * forearm)) ++narrow;
  EXPECT_NEAR(rep.cut_at_m, (narrow + 1) * so.bin_m + so.wrist_offset_m, 1e-12)
      << "narrowed bin " << narrow << ", forearm " << forearm << " m";
  // The wall is never part of the hand.
  for (size_t i = 0; i < mask.label.size(); ++i)
    if (depth.depth[i] >= 1.4f) {
      ASSERT_EQ(mask.label[i], 0) << "background pixel " << i;
    }
}

// The blob is the nearest surface within depth_band_m behind the seed depth, even where that
// surface goes on smoothly (a table, a forearm pointing away): a ramp from 0.45 m to 1.2 m is
// cut at the band.
TEST(Segmentation, TheBlobEndsAtTheDepthBand) {
  const Intrinsics K{160, 120, 140.0, 140.0, 79.5, 59.5, 0.001, Handedness::kRight};
  DepthImage depth(K.width, K.height, 3.0f);  // a far wall
  for (int v = 10; v < 110; ++v)
    for (int u = 50; u < 110; ++u) depth.at(u, v) = 0.45f + 0.0075f * (v - 10);  // 7.5 mm a row
  SegmentationOptions o;
  o.cut_wrist = false;
  SegmentationReport rep;
  const LabelImage mask = segment_hand(depth, K, o, &rep);
  long in_band = 0, beyond = 0;
  for (size_t i = 0; i < mask.label.size(); ++i) {
    const float z = depth.depth[i];
    if (z > 2) continue;
    if (z <= rep.seed_depth_m + o.depth_band_m) {
      ++in_band;
      EXPECT_EQ(mask.label[i], kMaskHand) << "pixel " << i << " at " << z << " m";
    } else {
      ++beyond;
      EXPECT_EQ(mask.label[i], 0) << "pixel " << i << " at " << z << " m";
    }
  }
  EXPECT_GT(in_band, 1000);
  EXPECT_GT(beyond, 2000);  // the ramp goes on well past the band
}

// docs/segmentation.md, step 3: when both ends of the blob are alike in width and depth, the
// fingertips are the end that does not touch the image border (the arm comes in from outside).
TEST(Segmentation, TheEndAtTheImageBorderIsTheArm) {
  const Intrinsics K{320, 240, 287.26, 287.26, 159.0, 119.0, 0.001, Handedness::kRight};
  for (const bool from_top : {false, true}) {
    DepthImage depth(K.width, K.height, 3.0f);
    // A uniform strip 6 cm wide and 40 cm long at 0.6 m, cut by the bottom (or top) border.
    for (int v = 0; v < 190; ++v)
      for (int u = 146; u < 175; ++u) depth.at(u, from_top ? v : K.height - 1 - v) = 0.6f;
    SegmentationReport rep;
    const LabelImage mask = segment_hand(depth, K, {}, &rep);
    const char* which = from_top ? "arm from the top" : "arm from the bottom";
    ASSERT_TRUE(rep.wrist_cut) << which;
    // The axis runs from the fingertips to the arm: towards the border, down or up in the image.
    EXPECT_GT(from_top ? -rep.axis.y() : rep.axis.y(), 0.99) << which;
    const int tip_row = from_top ? 189 : K.height - 190, border_row = from_top ? 0 : K.height - 1;
    EXPECT_EQ(mask.label[size_t(tip_row) * K.width + 160], kMaskHand) << which;
    EXPECT_EQ(mask.label[size_t(border_row) * K.width + 160], 0) << which;
  }
}

const std::string& kHadjust = testing_support::kHadjustDir;

TEST(Segmentation, HadjustAgainstMasks) {
  if (const std::string why = testing_support::hadjust_absent(); !why.empty()) GTEST_SKIP() << why;
  const FrameSet set = load_frame_folder(kHadjust);
  ASSERT_EQ(set.frames.size(), 8u);
  double sum = 0;
  for (const LoadedFrame& f : set.frames) {
    ASSERT_TRUE(f.mask);
    SegmentationReport rep;
    const LabelImage mask = segment_hand(f.depth, f.camera, {}, &rep, f.name);
    const double iou = mask_iou(mask, *f.mask);
    sum += iou;
    std::printf(
        "%s: IoU %.3f  z0 %.3f m  blob %d px  hand %d px  mask %ld px  length %.3f m  "
        "cut %d at %.3f m\n",
        f.name.c_str(), iou, rep.seed_depth_m, rep.blob_pixels, rep.hand_pixels,
        (long)std::count(f.mask->label.begin(), f.mask->label.end(), kMaskHand), rep.blob_length_m,
        rep.wrist_cut, rep.cut_at_m);
    EXPECT_GE(iou, 0.90) << f.name;  // measured: 0.914 (frame 2) to 0.996
  }
  std::printf("mean IoU %.3f\n", sum / set.frames.size());
}

// docs/segmentation.md, step 3: a hand alone in view (no forearm: a render, or a hand the mask
// or the depth band has cut at the wrist) has ends alike in width and off the border; the
// fingertips are the end farther from the median of its surface along the axis. The nearer
// end, the rule before, was the wrist in 72 of 132 views of the template, and the cut at
// hand_length_m then took a fingertip sliver.
TEST(Segmentation, AHandAloneHasItsFingertipsAwayFromThePalm) {
  const HandModel model = HandModel::load_default(5);
  const Intrinsics K{320, 240, 287.26, 287.26, 159.0, 119.0, 0.001, Handedness::kRight};
  const TileRenderer renderer(model.triangles(), model.triangle_parts(), K.width, K.height);
  int views = 0;
  for (const double turn : {0.0, 180.0})  // palm, then back, to the camera
    for (const double tilt : {-30.0, 0.0, 30.0})
      for (const double roll : {0.0, 90.0, 180.0}) {
        Pose theta = open_hand_pose(model, {0, 0, 0.45}, turn, tilt, roll);
        // The middle knuckle at the image centre, so that no end touches the border.
        const Eigen::Vector3d c =
            model.posed_joints(theta, model.mean_shape()).col(digit_joint(kMiddle, 1));
        theta[kTransX] -= c.x();
        theta[kTransY] -= c.y();
        DepthImage depth = renderer.render(model.upsilon(theta, model.mean_shape()), K);
        for (float& z : depth.depth)
          if (z >= kBackgroundDepth) z = 1.5f;  // a far wall
        SegmentationReport rep;
        const LabelImage mask = segment_hand(depth, K, {}, &rep);
        const Eigen::Matrix3Xd J = model.posed_joints(theta, model.mean_shape());
        const Eigen::Vector3d tip = J.col(digit_joint(kMiddle, 4));
        const std::string view = "turn " + std::to_string(int(turn)) + "°, tilt " +
                                 std::to_string(int(tilt)) + "°, roll " +
                                 std::to_string(int(roll)) + "°";
        EXPECT_LT(rep.blob_length_m, SegmentationOptions{}.hand_length_m + 0.05) << view;
        EXPECT_GT(rep.axis.dot(J.col(kWristJoint) - tip), 0) << view;
        // The middle fingertip's pixel is kept.
        const Eigen::Vector2d px = K.project(tip);
        long kept = 0, near_tip = 0;
        for (int dv = -3; dv <= 3; ++dv)
          for (int du = -3; du <= 3; ++du) {
            const int u = int(std::lround(px.x())) + du, v = int(std::lround(px.y())) + dv;
            if (u < 0 || v < 0 || u >= K.width || v >= K.height || depth.at(u, v) > 1.4f) continue;
            ++near_tip;
            kept += mask.label[size_t(v) * K.width + u] == kMaskHand;
          }
        EXPECT_GT(near_tip, 0) << view;
        EXPECT_EQ(kept, near_tip) << view;
        ++views;
      }
  EXPECT_EQ(views, 18);
}

// The same on the real hands of hadjust-user1 alone (their masks applied to the depth, the rest
// a far wall): the fingertips, up in every frame, are found up; before, frames 5, 7 and 8 were
// read the wrong way round, and frames 5 and 8 lost their fingertips to the cut.
TEST(Segmentation, HadjustHandsAloneHaveTheirFingertipsUp) {
  if (const std::string why = testing_support::hadjust_absent(); !why.empty()) GTEST_SKIP() << why;
  const FrameSet set = load_frame_folder(kHadjust);
  ASSERT_EQ(set.frames.size(), 8u);
  for (const LoadedFrame& f : set.frames) {
    ASSERT_TRUE(f.mask);
    DepthImage depth = f.depth;
    for (size_t i = 0; i < depth.depth.size(); ++i)
      if (f.mask->label[i] != kMaskHand) depth.depth[i] = 1.5f;
    SegmentationReport rep;
    segment_hand(depth, f.camera, {}, &rep, f.name);
    EXPECT_GT(rep.axis.y(), 0.5) << f.name;  // y down in the image: fingertips → wrist is down
  }
}

TEST(Segmentation, EmptyFrameIsAnErrorNamingTheFrame) {
  const Intrinsics K{32, 24, 30, 30, 15.5, 11.5, 0.001, Handedness::kRight};
  const DepthImage empty(32, 24, 0.0f);
  try {
    segment_hand(empty, K, {}, nullptr, "frame 7");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 7"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no valid depth"), std::string::npos) << e.what();
  }
  // Depth only beyond the segmentation's band (which the loader accepts, up to 8 m): the message
  // gives the band.
  const DepthImage far(32, 24, 5.0f);
  testing_support::expect_error([&] { segment_hand(far, K, {}, nullptr, "frame 8"); }, "frame 8",
                                {"outside the segmentation's 0.1-4 m", "give a mask"});
}

// A frame of a flat wall and nothing in front of it: the nearest blob is the wall, which no
// wrist cut makes a hand (what it keeps is the wall's 0.8 m across). Refused, not segmented.
TEST(Segmentation, AWallIsNoHand) {
  const Intrinsics K{320, 240, 287.26, 287.26, 159, 119, 0.001, Handedness::kRight};
  const DepthImage wall(320, 240, 1.0f);
  testing_support::expect_error(
      [&] { segment_hand(wall, K, {}, nullptr, "frame 3"); }, "frame 3",
      {"covers", "cm² after the wrist cut, more than any hand", "give the frame a mask"});
}

// A mask that bleeds onto the background by one pixel must not turn the background behind the
// hand into unknown: the farthest hand depth ignores mask depths beyond a 3 cm gap.
TEST(FramePreparation, AMaskPixelOnTheBackgroundKeepsItFree) {
  const int W = 24, H = 16;
  DepthImage depth(W, H, 1.0f);  // a wall at 1 m
  LabelImage mask(W, H);
  for (int v = 4; v < 12; ++v)
    for (int u = 6; u < 16; ++u) {
      mask.label[size_t(v) * W + u] = 255;
      depth.depth[size_t(v) * W + u] = 0.45f + 0.002f * u;  // a tilted palm, 0.462-0.48 m
    }
  EXPECT_FLOAT_EQ(farthest_hand_depth(depth, mask), 0.48f);
  mask.label[size_t(4) * W + 16] = 255;  // one mask pixel on the wall
  EXPECT_FLOAT_EQ(farthest_hand_depth(depth, mask), 0.48f);
  // And one on something in front of the hand: the walk starts at the median, not the nearest.
  mask.label[size_t(5) * W + 5] = 255;
  depth.depth[size_t(5) * W + 5] = 0.30f;
  EXPECT_FLOAT_EQ(farthest_hand_depth(depth, mask), 0.48f);
  const DepthImage c = classify_observation(depth, mask);
  EXPECT_EQ(c.depth[0], kBackgroundDepth);
  EXPECT_EQ(c.depth[size_t(8) * W + 20], kBackgroundDepth);
  // A hand whose depth really extends that far has no gap: it all counts.
  for (int u = 16; u < 24; ++u) {
    mask.label[size_t(6) * W + u] = 255;
    depth.depth[size_t(6) * W + u] = 0.48f + 0.02f * (u - 15);  // 2 cm steps up to 0.66 m
  }
  EXPECT_FLOAT_EQ(farthest_hand_depth(depth, mask), 0.64f);
  EXPECT_EQ(farthest_hand_depth(DepthImage(W, H, 0.0f), mask), 0.0f);
  EXPECT_THROW(farthest_hand_depth(DepthImage(2, 2, 0.5f), mask), Error);
  // Mixed-depth pixels between the hand's edge and the wall bridge every 3 cm gap: the walk
  // still stops 20 cm behind the median, and the wall stays free space.
  for (int u = 0; u < W; ++u) {
    const size_t i = size_t(13) * W + u;
    mask.label[i] = 255;
    depth.depth[i] = 0.48f + 0.52f * u / (W - 1);  // 0.48 .. 1.0 m in 2.3 cm steps
  }
  const float far = farthest_hand_depth(depth, mask);
  EXPECT_LT(far, 0.5f + kHandDepthExtentM);
  EXPECT_GT(far, 0.6f);
  EXPECT_EQ(classify_observation(depth, mask).depth[0], kBackgroundDepth);
}

// A sensor's shadow beside a finger bent over the palm: a hole without depth that the mask
// surrounds. It is unknown (the palm lies behind it); a gap open to the border stays free.
TEST(FramePreparation, HolesTheMaskEnclosesAreUnknown) {
  const int W = 20, H = 16;
  DepthImage depth(W, H, 0.0f);
  LabelImage mask(W, H);
  for (int v = 3; v < 12; ++v)
    for (int u = 4; u < 15; ++u) mask.label[size_t(v) * W + u] = 255, depth.depth[v * W + u] = 0.5f;
  auto set = [&](int u, int v, std::uint8_t m) {
    mask.label[size_t(v) * W + u] = m;
    depth.depth[size_t(v) * W + u] = 0.0f;
  };
  set(8, 6, 0), set(9, 6, 0), set(8, 7, 0);   // enclosed hole, 3 pixels
  for (int v = 3; v < 8; ++v) set(12, v, 0);  // a slit from the top edge of the mask: open
  set(9, 9, 255);                             // a mask pixel without depth
  // An enclosed pixel with a far depth: the wall seen through a ring of fingers.
  mask.label[size_t(9) * W + 6] = 0, depth.depth[size_t(9) * W + 6] = 1.5f;
  const std::vector<char> enclosed = enclosed_by_mask(mask);
  EXPECT_EQ(std::count(enclosed.begin(), enclosed.end(), 1), 4);
  EXPECT_TRUE(enclosed[9 * W + 6]);
  EXPECT_TRUE(enclosed[6 * W + 8] && enclosed[6 * W + 9] && enclosed[7 * W + 8]);
  auto at = [&](const DepthImage& d, int u, int v) { return d.depth[size_t(v) * W + u]; };
  const DepthImage on = classify_observation(depth, mask);
  EXPECT_EQ(at(on, 8, 6), 0.0f);               // shadow: unknown
  EXPECT_EQ(at(on, 6, 9), kBackgroundDepth);   // measured free space, enclosed or not
  EXPECT_EQ(at(on, 12, 5), kBackgroundDepth);  // open slit: free
  EXPECT_EQ(at(on, 9, 9), 0.0f);               // a mask hole stays missing
  EXPECT_EQ(at(on, 0, 0), kBackgroundDepth);
  FramePreparationOptions off;
  off.enclosed_holes_unknown = false;
  const DepthImage classic = classify_observation(depth, mask, off);
  EXPECT_EQ(at(classic, 8, 6), kBackgroundDepth);
  EXPECT_EQ(at(classic, 12, 5), kBackgroundDepth);
  // A mask that touches the border everywhere leaves nothing enclosed there.
  LabelImage full(W, H);
  std::fill(full.label.begin(), full.label.end(), 255);
  full.label[0] = 0;
  const std::vector<char> none = enclosed_by_mask(full);
  EXPECT_EQ(std::count(none.begin(), none.end(), 1), 0);
}

// Frame preparation (calibrate/frame_preparation.h): the classes of a hand-made frame at its
// own resolution, and tiles that are those classes resampled.
TEST(FramePreparation, ClassifiesAtTheFramesResolutionAndTilesSampleIt) {
  LoadedFrame f;
  f.name = "frame 3";
  f.camera = {40, 30, 40, 40, 19.5, 14.5, 0.001, Handedness::kRight};
  f.depth = DepthImage(40, 30, 0.0f);
  LabelImage mask(40, 30);
  for (int v = 8; v < 20; ++v)
    for (int u = 10; u < 24; ++u) {
      mask.label[size_t(v) * 40 + u] = 255;
      f.depth.depth[size_t(v) * 40 + u] = (u == 12 && v == 9) ? 0.0f : 0.50f;  // one hole
    }
  for (int v = 20; v < 30; ++v)  // the forearm below, not in the mask, as near as the hand
    for (int u = 14; u < 20; ++u) f.depth.depth[size_t(v) * 40 + u] = 0.52f;
  f.depth.depth[2 * 40 + 2] = 1.9f;  // far background
  f.mask = mask;
  const PreparedImage im = prepare_image(f);
  auto at = [&](int u, int v) { return im.observed.depth[size_t(v) * 40 + u]; };
  EXPECT_EQ(at(15, 12), 0.50f);            // hand depth kept
  EXPECT_EQ(at(12, 9), 0.0f);              // a hole in the hand stays missing
  EXPECT_EQ(at(16, 25), 0.0f);             // forearm: unknown
  EXPECT_EQ(at(2, 2), kBackgroundDepth);   // behind the hand: free
  EXPECT_EQ(at(30, 5), kBackgroundDepth);  // no depth, outside the mask: free
  EXPECT_EQ(im.mask.label, mask.label);
  EXPECT_GT(im.window.w, 14.0);

  const CalibrationFrame tile = prepare_calibration_frame(f, im, rest_pose(), 32);
  const CalibrationFrame same = prepare_calibration_frame(f, rest_pose(), 32);
  EXPECT_EQ(same.observed.depth, tile.observed.depth);
  EXPECT_EQ(same.camera.fx, tile.camera.fx);
  // The overloads that took a model and β (deprecated: neither is read) still give this tile.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
  const HandModel model = HandModel::load_default(1);
  EXPECT_EQ(prepare_calibration_frame(f, rest_pose(), model, model.mean_shape(), 32).observed.depth,
            tile.observed.depth);
  LoadedFrame posed = f;
  posed.initial_pose = rest_pose();
  EXPECT_EQ(prepare_calibration_frame(posed, model, model.mean_shape(), 32).observed.depth,
            tile.observed.depth);
#pragma GCC diagnostic pop

  // Against resampling first and classifying the tile's pixels, with a mask that reaches the
  // image's left edge so the padded window samples outside the image (unknown there).
  LoadedFrame edge = f;
  for (int v = 8; v < 20; ++v)
    for (int u = 0; u < 10; ++u) {
      edge.mask->label[size_t(v) * 40 + u] = 255;
      edge.depth.depth[size_t(v) * 40 + u] = 0.51f;
    }
  const CalibrationFrame t2 = prepare_calibration_frame(edge, prepare_image(edge), rest_pose(), 32);
  const CropWindow win = crop_window_from_mask_bbox(*edge.mask, 0.1);
  ASSERT_LT(win.u0, 0.0);
  const DepthImage d = resample_to_tile(edge.depth, edge.camera, win, 32, 32);
  const LabelImage mk = resample_to_tile(*edge.mask, edge.camera, win, 32, 32);
  LabelImage ones(40, 30);
  std::fill(ones.label.begin(), ones.label.end(), 1);
  const LabelImage inside = resample_to_tile(ones, edge.camera, win, 32, 32);
  const float free_beyond = 0.51f + 0.03f;  // farthest masked depth + background_margin_m
  int outside = 0;
  for (size_t i = 0; i < d.depth.size(); ++i) {
    const float z = d.depth[i];
    const float want = !inside.label[i]              ? 0.0f
                       : mk.label[i]                 ? z
                       : (z == 0 || z > free_beyond) ? kBackgroundDepth
                                                     : 0.0f;
    outside += !inside.label[i];
    ASSERT_EQ(t2.observed.depth[i], want) << "tile pixel " << i;
  }
  EXPECT_GT(outside, 0);

  EXPECT_THROW(classify_observation(f.depth, LabelImage(20, 30)), Error);
  LoadedFrame empty = f;
  empty.mask = LabelImage(40, 30);  // nothing masked
  empty.mask_path = "seq/3/mask.png";
  try {
    prepare_image(empty);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("seq/3/mask.png"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("frame 3"), std::string::npos) << e.what();
  }
}

// A given start pose must put the model over some of the frame's hand pixels: over free space
// or unknown pixels only it is refused, naming the pose file (or the manifest of an inline
// pose); a pose a few centimetres off the hand still touches it and passes.
TEST(PoseCheck, AStartPoseMustTouchTheHand) {
  const HandModel model = HandModel::load_default(1);
  const Eigen::VectorXd beta = model.mean_shape();
  CalibrationFrame tile;
  tile.camera = {64, 64, 60.0, 60.0, 31.5, 31.5, 0.001, Handedness::kRight};
  const Pose at = rest_pose(0.0, 0.0, 0.5);
  const TileRenderer renderer(model.triangles(), {}, 64, 64);
  const DepthImage rendered = renderer.render(model.upsilon(at, beta), tile.camera);
  // The hand where the model at `at` is, free space and unknown pixels around it.
  tile.observed = DepthImage(64, 64, kBackgroundDepth);
  long hand = 0;
  for (size_t i = 0; i < rendered.depth.size(); ++i)
    if (rendered.depth[i] < kBackgroundDepth) tile.observed.depth[i] = 0.5f, ++hand;
  ASSERT_GT(hand, 100);
  LoadedFrame f;
  f.name = "frame 3";
  f.pose_path = "3/pose.json";
  check_pose_sees_hand(f, tile, model, beta, at, "m.json");
  check_pose_sees_hand(f, tile, model, beta, rest_pose(0.03, -0.03, 0.52), "m.json");
  // Over unknown pixels only (the hand's pixels turned unknown): refused.
  CalibrationFrame unknown = tile;
  for (float& z : unknown.observed.depth)
    if (z < kBackgroundDepth) z = 0;
  testing_support::expect_error(
      [&] { check_pose_sees_hand(f, unknown, model, beta, at, "m.json"); }, "3/pose.json",
      {"frame 3: the model at this pose", "covers none"});
  // Over free space only (the hand in a corner the model does not reach): refused; an inline
  // pose is named by the manifest.
  CalibrationFrame corner = tile;
  std::fill(corner.observed.depth.begin(), corner.observed.depth.end(), kBackgroundDepth);
  for (int v = 0; v < 3; ++v)
    for (int u = 0; u < 3; ++u) {
      ASSERT_GE(rendered.at(u, v), kBackgroundDepth);
      corner.observed.at(u, v) = 0.5f;
    }
  f.pose_path.clear();
  testing_support::expect_error([&] { check_pose_sees_hand(f, corner, model, beta, at, "m.json"); },
                                "m.json", {"frame 3's inline pose", "covers none"});
}

}  // namespace
}  // namespace glove
