// End-to-end calibration on small synthetic problems, and the finite-difference machinery.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "calibrate/calibrator.h"
#include "calibrate/fit_checks.h"
#include "calibrate/frame_preparation.h"
#include "calibrate/pose_init.h"
#include "calibrate/segmentation.h"
#include "calibrate/synthetic.h"
#include "common/error.h"
#include "io/depth_io.h"
#include "tests/test_support.h"

namespace glove {
namespace {

// A rare shape and a frame the shape does not explain are named; a plausible fit gives nothing.
TEST(FitChecks, NameARareShapeAndAnUnexplainedFrame) {
  CalibrationResult r;
  r.beta = Eigen::VectorXd::Zero(5);
  r.beta << 1.05, 0.4, -2.9, 1.2, -0.3;  // β_1 0.6 SD, the rest within 3 SD
  r.energies_final.assign(4, {2e-4, 1e-6});
  EXPECT_TRUE(check_fit(r, {"a", "b", "c", "d"}).empty());
  r.beta[3] = 3.49;                     // thickness 3.5 SD
  r.beta[0] = 1.0 - 3.2 * 0.087;        // size 3.2 SD small
  r.energies_final[2].golden = 9.7e-4;  // 4.85 x the median
  const std::vector<std::string> w = check_fit(r, {"a", "b", "c", "d"});
  ASSERT_EQ(w.size(), 3u);
  EXPECT_NE(w[0].find("beta_1 (size)"), std::string::npos) << w[0];
  EXPECT_NE(w[0].find("3.2 population SDs below its mean"), std::string::npos) << w[0];
  EXPECT_NE(w[1].find("3.5 population SDs above its mean"), std::string::npos) << w[1];
  EXPECT_NE(w[1].find("beta_4 (thickness) = 3.490"), std::string::npos) << w[1];
  EXPECT_NE(w[2].find("c ends with a golden energy of 0.00097, 4.8 times"), std::string::npos)
      << w[2];
  // With two frames there is no median to speak of; NaN is never plausible.
  r.energies_final.resize(2);
  r.beta << 1.0, std::nan(""), 0, 0, 0;
  const std::vector<std::string> w2 = check_fit(r, {});
  ASSERT_EQ(w2.size(), 1u);
  EXPECT_NE(w2[0].find("beta_2"), std::string::npos) << w2[0];
  // Iterations without one accepted step: the shape is where it began.
  r.beta[1] = 0;
  r.beta_initial = r.beta;
  r.summary.iterations = 6;
  r.summary.termination = TerminationReason::kTooManyRejections;
  const std::vector<std::string> w_stuck = check_fit(r, {});
  ASSERT_EQ(w_stuck.size(), 1u);
  EXPECT_NE(w_stuck[0].find("the solver accepted no step (no progress: too many rejected steps)"),
            std::string::npos)
      << w_stuck[0];
  // Steps accepted that move no component by a hundredth of an SD leave the same shape; one of
  // 0.02 SD is a move.
  r.summary.accepted_steps = 2;
  r.beta[2] += 0.004;
  const std::vector<std::string> w_crawl = check_fit(r, {});
  ASSERT_EQ(w_crawl.size(), 1u);
  EXPECT_NE(w_crawl[0].find("the shape moved by 0.004 population SDs at most (2 steps accepted"),
            std::string::npos)
      << w_crawl[0];
  r.beta[2] += 0.016;
  EXPECT_TRUE(check_fit(r, {}).empty());
  r.beta_initial = r.beta;
  r.summary.iterations = r.summary.accepted_steps = 0;
  // A solve that failed leaves the fit wherever it stood.
  r.summary.termination = TerminationReason::kLinearSolverFailure;
  r.summary.message = "damped system not positive definite";
  const std::vector<std::string> w3 = check_fit(r, {});
  ASSERT_EQ(w3.size(), 1u);
  EXPECT_NE(w3[0].find("linear solver failure (damped system not positive definite)"),
            std::string::npos)
      << w3[0];
}

// The two mask tests below use 10 x 10 images without a camera: only their own check is on.
FitCheckOptions mask_checks_only() {
  FitCheckOptions o;
  o.min_hand_pixels = 0;
  o.min_hand_span_m = 0;
  o.max_hand_span_m = std::numeric_limits<double>::infinity();
  o.min_hand_relief_m = 0;
  o.max_focal_ratio = std::numeric_limits<double>::infinity();
  o.min_field_of_view_deg = -1;
  o.max_field_of_view_deg = std::numeric_limits<double>::infinity();
  return o;
}

// A mask mostly over pixels without depth (another frame's mask) is named before the fit; one
// with a few such pixels, or no mask at all, is not.
TEST(FitChecks, NameAMaskOverPixelsWithoutDepth) {
  std::vector<LoadedFrame> frames(3);
  for (int f = 0; f < 3; ++f) {
    frames[f].name = "frame " + std::to_string(f + 1);
    frames[f].depth = DepthImage(10, 10);
    std::fill(frames[f].depth.depth.begin(), frames[f].depth.depth.end(), 0.5f);
    LabelImage mask(10, 10);
    for (int p = 0; p < 50; ++p) mask.label[p] = kMaskHand;  // the top half
    frames[f].mask = mask;
  }
  frames[0].mask_path = "1/mask.png";
  for (int p = 0; p < 30; ++p) frames[0].depth.depth[p] = 0;  // 30 of 50 without depth
  for (int p = 0; p < 4; ++p) frames[1].depth.depth[p] = 0;   // 4 of 50: a sensor's edge
  frames[2].mask.reset();
  const std::vector<std::string> w = check_frames(frames, mask_checks_only());
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("frame 1: 30 of its 50 mask pixels (60 %) have no depth"), std::string::npos)
      << w[0];
  EXPECT_NE(w[0].find("1/mask.png"), std::string::npos) << w[0];
}

// An inverted mask (or a depth image saved as the mask) covers the image's border, which a hand
// leaves on one side at most: named. The top half (half of the border) is not.
TEST(FitChecks, NameAMaskOverTheImagesBorder) {
  std::vector<LoadedFrame> frames(2);
  for (int f = 0; f < 2; ++f) {
    frames[f].name = "frame " + std::to_string(f + 1);
    frames[f].depth = DepthImage(10, 8, 0.5f);
    frames[f].mask = LabelImage(10, 8);
  }
  frames[1].mask_path = "2/mask.png";
  for (int p = 0; p < 40; ++p) frames[0].mask->label[p] = kMaskHand;  // the top half
  std::fill(frames[1].mask->label.begin(), frames[1].mask->label.end(), kMaskHand);
  frames[1].mask->label[3 * 10 + 4] = 0;  // the "hand", inverted, in the middle
  std::vector<std::string> w = check_frames(frames, mask_checks_only());
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("frame 2: the mask covers 100 % of the image's border"), std::string::npos)
      << w[0];
  EXPECT_NE(w[0].find("inverted"), std::string::npos) << w[0];
  EXPECT_NE(w[0].find("2/mask.png"), std::string::npos) << w[0];
  // All but the bottom row: 22 of the 32 border pixels (69 %), not named; with three pixels of
  // the bottom row, 25 of 32 (78 %), named.
  std::fill(frames[1].mask->label.begin(), frames[1].mask->label.end(), 0);
  for (int p = 0; p < 70; ++p) frames[1].mask->label[p] = kMaskHand;
  EXPECT_TRUE(check_frames(frames, mask_checks_only()).empty());
  for (int x = 0; x < 3; ++x) frames[1].mask->label[70 + x] = kMaskHand;
  w = check_frames(frames, mask_checks_only());
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("frame 2: the mask covers 78 % of the image's border"), std::string::npos)
      << w[0];
}

// A 320 x 240 frame at hadjust-user1's camera with depth_at(x, y) metres where that is > 0 (and
// nothing elsewhere), masked there when `masked`.
const Intrinsics kHadjustCamera{320, 240, 287.26, 287.26, 159.0, 119.0, 0.001, Handedness::kRight};
template <class DepthAt>
LoadedFrame camera_frame(const std::string& name, bool masked, DepthAt depth_at) {
  LoadedFrame f;
  f.name = name;
  f.camera = kHadjustCamera;
  f.intrinsics_path = "intrinsics.json";
  f.depth = DepthImage(320, 240);
  if (masked) f.mask = LabelImage(320, 240);
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x)
      if (const double z = depth_at(x, y); z > 0) {
        f.depth.depth[y * 320 + x] = static_cast<float>(z);
        if (masked) f.mask->label[y * 320 + x] = kMaskHand;
      }
  return f;
}

// A camera whose pixels are not square or whose field of view no depth camera has is named once
// for the frames that share it; a mask of a few pixels, and a point cloud too long or too short
// for a hand (a depth_unit off by 8), are named per frame. A plausible frame is not.
TEST(FitChecks, NameImplausibleIntrinsicsAndHandSizes) {
  const Intrinsics& K = kHadjustCamera;
  // A dome 15 cm across at 0.5 m: 43 px in radius, 5800 pixels, its middle 2 cm nearer than its
  // rim (a relief of 5.8 mm SD, as a hand held flat has).
  const auto frame = [&](const std::string& name, double depth_m, double radius_px) {
    return camera_frame(name, true, [&](int x, int y) {
      const double r = std::hypot(x - 160.0, y - 120.0) / radius_px;
      return r <= 1 ? depth_m * (1 - 0.04 * (1 - r * r)) : 0.0;
    });
  };
  std::vector<LoadedFrame> frames = {frame("frame 1", 0.5, 43)};
  EXPECT_TRUE(check_frames(frames).empty());
  frames.push_back(frame("frame 2", 4.0, 43));   // depth_unit 8 mm read as 1 mm: 1.2 m across, 1.06
                                                 // m between its 2nd and 98th percentiles
  frames.push_back(frame("frame 3", 0.5, 2.8));  // 21 pixels
  std::vector<std::string> w = check_frames(frames);
  ASSERT_EQ(w.size(), 3u) << testing::PrintToString(w);
  EXPECT_NE(w[0].find("frame 2: the masked points span 1.06 m"), std::string::npos)
      << testing::PrintToString(w);
  EXPECT_NE(w[0].find("check depth_unit (0.001 m per unit)"), std::string::npos) << w[0];
  EXPECT_NE(w[1].find("frame 3: only 21 mask pixels have depth"), std::string::npos) << w[1];
  EXPECT_NE(w[2].find("frame 3: the masked points span 0.0"), std::string::npos) << w[2];
  // fx = 1: a 179° view, and fy 287 times fx; said once for the two frames that share them.
  frames = {frame("frame 1", 0.5, 43), frame("frame 2", 0.5, 43)};
  for (LoadedFrame& f : frames) f.camera.fx = 1;
  w = check_frames(frames);
  ASSERT_GE(w.size(), 2u) << testing::PrintToString(w);
  EXPECT_NE(w[0].find("fx = 1 and fy = 287.26 differ by a factor of 287.26"), std::string::npos)
      << w[0];
  EXPECT_NE(w[0].find("(intrinsics.json)"), std::string::npos) << w[0];
  EXPECT_NE(w[1].find("field of view of 179°"), std::string::npos) << w[1];
  EXPECT_EQ(std::count(w.begin(), w.end(), w[0]), 1);
  EXPECT_EQ(std::count(w.begin(), w.end(), w[1]), 1);
  // Within the ranges: fy 10 % off fx, a 60° view.
  for (LoadedFrame& f : frames) f.camera.fx = 1.1 * K.fy;
  EXPECT_TRUE(check_frames(frames).empty()) << testing::PrintToString(check_frames(frames));
}

// F frames of a K = 2 subject in 64² tiles, seed 4: small enough for a unit test.
SyntheticOptions small_subject_options(int frames) {
  SyntheticOptions so;
  so.frames = frames;
  so.shape_dims = 2;
  so.tile_size = 64;
  so.seed = 4;
  return so;
}

// What calibrate() is given by a program, not a loader, is checked before the fit: a NaN or
// infinite start (a NaN mesh draws nothing, so that frame had silently dropped out of the fit),
// a NaN β, an observed buffer shorter than its tile, a frame of the other hand.
TEST(Calibration, RefusesInputsThatWouldFitSilentlyWrong) {
  const HandModel model = HandModel::load_default(2);
  const PosePrior& prior = PosePrior::default_prior();
  const SyntheticSubject s = make_synthetic_subject(model, prior, small_subject_options(2));
  const std::string frame = s.frames[0].name;
  const auto refused = [&](std::vector<CalibrationFrame> frames, const Eigen::VectorXd& beta,
                           const std::string& subject, const std::vector<std::string>& parts) {
    testing_support::expect_error([&] { calibrate(model, frames, prior, {}, beta); }, subject,
                                  parts);
  };
  std::vector<CalibrationFrame> f = s.frames;
  f[0].initial_pose[kRotX] = std::numeric_limits<double>::quiet_NaN();
  refused(f, {}, frame + " (initial pose)", {"global_rx is NaN"});
  f = s.frames;
  f[1].initial_pose[kTransZ] = -std::numeric_limits<double>::infinity();
  refused(f, {}, s.frames[1].name + " (initial pose)", {"global_tz is infinite"});
  Eigen::VectorXd beta = model.mean_shape();
  beta[1] = std::numeric_limits<double>::quiet_NaN();
  refused(s.frames, beta, "calibration", {"initial beta", "NaN or infinite"});
  f = s.frames;
  f[0].observed.depth.resize(10);
  refused(f, {}, frame + " (observed tile)", {"holds 10 values, not the 4096 of 64x64"});
  f = s.frames;
  f[0].observed.depth[100] = -0.5f;
  refused(f, {}, frame + " (observed tile)", {"is -0.5", "finite and >= 0"});
  f = s.frames;
  f[1].camera.handedness = Handedness::kLeft;
  refused(f, {}, s.frames[1].name, {"shows the left hand", "the model is the right hand's"});
  EXPECT_NO_THROW(check_model_hand(model, Handedness::kRight, "a right hand"));
}

// What an options fuzz of the API found (stop 27): short buffers read past their end, and
// nonsense options returned NaN or fitted nothing without a word. Each is now a glove::Error
// that names the option or the image.
TEST(InputChecks, NonsenseOptionsAndShortBuffersAreErrors) {
  const HandModel model = HandModel::load_default(2);
  const PosePrior& prior = PosePrior::default_prior();
  const SyntheticSubject s = make_synthetic_subject(model, prior, small_subject_options(2));
  const Intrinsics K{320, 240, 287.26, 287.26, 159.0, 119.0, 0.001, Handedness::kRight};
  const auto has = [](auto&& f, const std::string& words) {
    SCOPED_TRACE(words);
    try {
      f();
      ADD_FAILURE() << "no glove::Error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  // Buffers shorter than their size.
  DepthImage short_depth(320, 240, 0.5f);
  short_depth.depth.resize(100);
  LabelImage short_mask(100, 100);
  short_mask.label.resize(3);
  const LabelImage mask(100, 100);
  has([&] { resample_to_tile(short_depth, K, {0, 0, 320, 240}, 64, 64); }, "holds 100 values");
  has([&] { enclosed_by_mask(short_mask); }, "holds 3 values, not the 10000");
  has([&] { mask_iou(mask, short_mask); }, "the second mask: holds 3 values");
  has([&] { segment_hand(short_depth, K); }, "holds 100 values");
  // Sizes beyond any image.
  has(
      [&] {
        resample_to_tile(DepthImage(320, 240), K, {0, 0, 320, 240}, 100000, 100000);
      },
      "is not 1..8192 pixels a side");
  // The problem's parameter vector and poses.
  const TileRenderer r(model.triangles(), {}, 64, 64);
  LiftedEnergy energy(model, r, s.frames, prior);
  has([&] { energy.evaluate(Eigen::VectorXd::Zero(5)); }, "has 5 entries, the problem 58");
  const std::vector<Pose> one_pose = {s.frames[0].initial_pose};
  has([&] { energy.pack(one_pose, model.mean_shape()); }, "1 poses for 2");
  // Options that fitted nothing or gave NaN.
  const auto lifted = [&](const LiftedEnergyOptions& eo) {
    LiftedEnergy(model, r, s.frames, prior, eo);
  };
  LiftedEnergyOptions eo;
  eo.golden.truncation = std::numeric_limits<double>::quiet_NaN();
  has([&] { lifted(eo); }, "truncation");
  eo = {};
  eo.step_scale = 0;
  has([&] { lifted(eo); }, "step_scale must be a positive number");
  eo = {};
  eo.shape_steps[0] = -1;
  has([&] { lifted(eo); }, "shape_steps[0] must be a positive number");
  has([&] { golden_energy(s.frames[0].observed, s.frames[0].observed, {-1.0}); }, "truncation");
  std::vector<CalibrationFrame> empty = s.frames;
  std::fill(empty[1].observed.depth.begin(), empty[1].observed.depth.end(), 0.0f);
  has([&] { calibrate(model, empty, prior); }, "has no hand pixel");
  // The solver settings the calibration uses pass the solver's own check.
  EXPECT_NO_THROW(check_options(CalibrationOptions::default_solver_options()));
  PoseInitOptions po;
  po.depth_offset_m = std::numeric_limits<double>::quiet_NaN();
  has([&] { check_options(po, "f"); }, "PoseInitOptions::depth_offset_m is nan");
  po = {};
  po.tile = 100000;
  has([&] { check_options(po, "f"); }, "PoseInitOptions::tile is 100000, not in 8..8192");
  po = {};
  po.preparation.segmentation.bin_m = 0;
  has([&] { check_options(po, "f"); }, "SegmentationOptions::bin_m is 0");
  SegmentationOptions so;
  so.hand_length_m = -1;
  has([&] { segment_hand(DepthImage(320, 240, 0.5f), K, so); }, "hand_length_m is -1");
  so = {};
  so.min_blob_area_m2 = std::numeric_limits<double>::infinity();  // would refuse every blob
  has([&] { check_options(so, "f"); }, "min_blob_area_m2 is inf: a finite number of at least 0");
  Eigen::VectorXd nan_beta = model.mean_shape();
  nan_beta[0] = std::numeric_limits<double>::quiet_NaN();
  has([&] { search_digits(s.frames[0], model, nan_beta, s.frames[0].initial_pose, {}); },
      "beta has a NaN or infinite entry");
  Pose nan_pose = s.frames[0].initial_pose;
  nan_pose[4] = std::numeric_limits<double>::quiet_NaN();
  has([&] { refine_pose(s.frames[0], model, model.mean_shape(), nan_pose, {}); },
      "global_ry is NaN");
  has([&] { crop_window_from_mask_bbox(mask, std::numeric_limits<double>::quiet_NaN()); },
      "padding fraction");
  SyntheticOptions noisy = small_subject_options(2);
  noisy.noise.enabled = true;
  noisy.noise.depth_sd_at_1m = std::numeric_limits<double>::quiet_NaN();
  has([&] { make_synthetic_subject(model, prior, noisy); }, "depth_sd_at_1m");
}

// A fit whose model misses much of its frame's hand (a pose in a wrong basin) is named by its
// silhouette overlap in the tile; the true poses are not.
TEST(FitChecks, NameAFrameTheModelOverlapsLittle) {
  const HandModel model = HandModel::load_default(2);
  const SyntheticOptions so = small_subject_options(2);
  const SyntheticSubject s = make_synthetic_subject(model, PosePrior::default_prior(), so);
  CalibrationResult r;
  r.beta = s.beta_gt;
  r.poses = s.poses_gt;
  std::vector<double> ious = tile_silhouette_ious(model, s.frames, r);
  ASSERT_EQ(ious.size(), 2u);
  EXPECT_GT(ious[0], 0.97);
  EXPECT_GT(ious[1], 0.97);
  EXPECT_TRUE(check_fit_silhouettes(model, s.frames, r, {"a", "b"}).empty());
  r.poses[1][kTransX] += 0.03;  // 3 cm across: about half the hand's breadth
  ious = tile_silhouette_ious(model, s.frames, r);
  EXPECT_LT(ious[1], 0.8);
  const std::vector<std::string> w = check_fit_silhouettes(model, s.frames, r, {"a", "b"});
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("b: the fitted model overlaps the hand's pixels by an IoU of only 0."),
            std::string::npos)
      << w[0];
  EXPECT_NE(w[0].find("give it an initial pose"), std::string::npos) << w[0];
}

// A region as flat as a wall is no hand: named for a mask, and, without a mask, for what the
// segmentation would fit (a tilted plane 100 x 100 px, 17 cm across at 0.5 m, which it takes
// for a hand). A dome (the relief of a hand held flat) is named flat in neither case.
TEST(FitChecks, NameAFlatRegionMaskedOrSegmented) {
  const Intrinsics& K = kHadjustCamera;
  const auto frame = [&](const std::string& name, bool dome, bool masked) {
    return camera_frame(name, masked, [&](int x, int y) {
      if (x < 110 || x >= 210 || y < 70 || y >= 170) return 0.0;
      const double u = (x - 160.0) / 50, v = (y - 120.0) / 50;
      // The plane z = 0.5 + 0.5 X (a 27° tilt), or a dome 2 cm high over the same square.
      const double X = (x - K.cx) / K.fx;
      return dome ? 0.5 - 0.02 * std::max(0.0, 1 - u * u - v * v) : 0.5 / (1 - 0.5 * X);
    });
  };
  std::vector<LoadedFrame> frames = {frame("frame 1", false, true), frame("frame 2", false, false),
                                     frame("frame 3", true, true), frame("frame 4", true, false)};
  const std::vector<std::string> w = check_frames(frames);
  const auto said = [&](const std::string& text) {
    return std::any_of(w.begin(), w.end(),
                       [&](const std::string& s) { return s.find(text) != std::string::npos; });
  };
  EXPECT_TRUE(said("frame 1: the masked points lie within 0.")) << testing::PrintToString(w);
  EXPECT_TRUE(
      said("mm (SD) of a plane, where a hand's surface, even held flat, has 5 mm of "
           "relief or more: is it a wall or a table"))
      << testing::PrintToString(w);
  EXPECT_TRUE(said("frame 2: the points of the segmented hand (no mask given) lie within 0."))
      << testing::PrintToString(w);
  EXPECT_TRUE(said("no mask: give one")) << testing::PrintToString(w);
  // The domes have relief (the segmentation cuts frame 4's square at a "wrist", which another
  // check names).
  EXPECT_FALSE(said("frame 3")) << testing::PrintToString(w);
  EXPECT_FALSE(said("frame 4: the points of the segmented hand (no mask given) lie within"))
      << testing::PrintToString(w);
}

// A hand read with a depth_unit ten times too large lies ten times as far, with depth steps ten
// times as deep: the segmentation breaks it apart and keeps a piece, whose outline continues
// into the rest. Named for a frame without a mask; the hand read right is not.
TEST(FitChecks, NameASegmentedPieceOfALargerSurface) {
  const HandModel model = HandModel::load_default(2);
  const Intrinsics K{640, 480, 575.0, 575.0, 319.5, 239.5, 0.001, Handedness::kRight};
  const TileRenderer renderer(model.triangles(), {}, K.width, K.height);
  DepthImage d = renderer.render(model.upsilon(rest_pose(0, 0, 0.3), model.mean_shape()), K);
  for (float& z : d.depth)
    if (z >= kBackgroundDepth) z = 0;
  LoadedFrame f;
  f.name = "hand";
  f.camera = K;
  f.depth = d;
  std::vector<LoadedFrame> frames = {f};
  EXPECT_TRUE(check_frames(frames).empty()) << testing::PrintToString(check_frames(frames));
  for (float& z : frames[0].depth.depth) z *= 10;
  const std::vector<std::string> w = check_frames(frames);
  ASSERT_FALSE(w.empty());
  EXPECT_NE(w[0].find("hand: "), std::string::npos) << w[0];
  EXPECT_NE(w[0].find("of the segmented hand's outline (no mask given) continues into the depth "
                      "around it"),
            std::string::npos)
      << testing::PrintToString(w);
  EXPECT_NE(w[0].find("a depth_unit too large (0.001 m per unit)"), std::string::npos) << w[0];
}

TEST(Calibration, SmallSyntheticSubjectRecoversShape) {
  const HandModel model = HandModel::load_default(2);
  SyntheticOptions so = small_subject_options(3);
  const PosePrior& prior = PosePrior::default_prior();
  SyntheticSubject s = make_synthetic_subject(model, prior, so);
  s.beta_gt << 1.08, 0.8;  // a clearly non-template subject
  // Re-render with the chosen ground truth.
  so.seed = 4;
  const TileRenderer r(model.triangles(), {}, 64, 64);
  for (int f = 0; f < so.frames; ++f)
    s.frames[f].observed = r.render(model.upsilon(s.poses_gt[f], s.beta_gt), s.frames[f].camera);
  const CalibrationResult res = calibrate(model, s.frames, prior);
  std::printf("%s\nbeta_est %f %f  gt %f %f\n", res.summary.brief_report().c_str(), res.beta[0],
              res.beta[1], s.beta_gt[0], s.beta_gt[1]);
  EXPECT_LT(res.summary.final_energy, res.summary.initial_energy);
  EXPECT_NEAR(res.beta[0], s.beta_gt[0], 0.02);
  const Eigen::VectorXd err = rest_vertex_errors(model, res.beta, s.beta_gt);
  const Eigen::VectorXd err0 = rest_vertex_errors(model, model.mean_shape(), s.beta_gt);
  // At 64 x 64 (≈4 mm pixels) and three frames the scale is found well, the 2.3 %-per-SD
  // elongation only roughly: the stated tolerance is half the template's error.
  EXPECT_LT(err.mean(), 0.5 * err0.mean());
}

}  // namespace
}  // namespace glove

namespace glove {
namespace {

// Two frames of a synthetic subject, 64 x 64 and K = 2 unless given (the small problem of the
// tests below).
SyntheticSubject two_frame_subject(const HandModel& model, const PosePrior& prior, int seed,
                                   int tile = 64, int K = 2) {
  SyntheticOptions so;
  so.frames = 2;
  so.shape_dims = K;
  so.tile_size = tile;
  so.seed = seed;
  return make_synthetic_subject(model, prior, so);
}

// Coarse-to-fine finite differences (CalibrationOptions::step_scales): the later runs start where
// the first stopped, so the energy can only go down; the summary adds up and the history goes on.
TEST(Calibration, FinerStepScalesContinueFromTheCoarseFit) {
  const HandModel model = HandModel::load_default(2);
  const PosePrior& prior = PosePrior::default_prior();
  const SyntheticSubject s = two_frame_subject(model, prior, 5);
  CalibrationOptions one;
  one.solver.max_iterations = 8;
  const CalibrationResult a = calibrate(model, s.frames, prior, one);
  CalibrationOptions three = one;
  three.step_scales = {1.0, 0.5, 0.25};
  std::vector<int> seen;  // the callback's iteration numbers: one count across the runs
  three.solver.callback = [&](const IterationRecord& r) {
    seen.push_back(r.iteration);
    return true;
  };
  const CalibrationResult b = calibrate(model, s.frames, prior, three);
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.front(), 0);
  for (size_t i = 1; i < seen.size(); ++i) EXPECT_EQ(seen[i], seen[i - 1] + 1);
  EXPECT_EQ(seen.back(), b.summary.iterations);
  std::printf("single scale: %s\nthree scales: %s\n", a.summary.brief_report().c_str(),
              b.summary.brief_report().c_str());
  EXPECT_EQ(b.summary.initial_energy, a.summary.initial_energy);
  EXPECT_LE(b.summary.final_energy, a.summary.final_energy);
  EXPECT_GT(b.summary.iterations, a.summary.iterations);
  EXPECT_EQ(b.summary.accepted_steps + b.summary.rejected_steps, b.summary.iterations);
  for (size_t i = 1; i < b.summary.history.size(); ++i) {
    EXPECT_EQ(b.summary.history[i].iteration, b.summary.history[i - 1].iteration + 1);
    EXPECT_GE(b.summary.history[i].seconds, b.summary.history[i - 1].seconds);
  }
  EXPECT_EQ(b.summary.history.back().energy, b.summary.final_energy);
  EXPECT_GT(b.tiles_rendered, a.tiles_rendered);

  // A callback that stops the first run stops them all.
  CalibrationOptions abort = three;
  abort.solver.callback = [](const IterationRecord& r) { return r.iteration < 2; };
  const CalibrationResult c = calibrate(model, s.frames, prior, abort);
  EXPECT_EQ(c.summary.termination, TerminationReason::kUserAbort);
  EXPECT_EQ(c.summary.iterations, 2);
  // Step scales must be positive, and there must be one.
  CalibrationOptions bad = one;
  bad.step_scales = {};
  EXPECT_THROW(calibrate(model, s.frames, prior, bad), Error);
  bad.step_scales = {1.0, 0.0};
  EXPECT_THROW(calibrate(model, s.frames, prior, bad), Error);
  // A time budget the first run spends stops them too: a later run gets what is left, never a fresh
  // one. Once the budget is spent inside the first run's last iteration, it ends on its
  // iteration limit, and the finer runs must not start. 3 s is many linearizations of this
  // problem even under the sanitizers on a loaded machine (last, since it may skip).
  CalibrationOptions budget = three;
  budget.solver.max_iterations = 1;
  budget.solver.time_budget_seconds = 3.0;
  budget.solver.callback = [](const IterationRecord& r) {
    if (r.iteration == 1) std::this_thread::sleep_for(std::chrono::milliseconds(3100));
    return true;
  };
  const CalibrationResult d = calibrate(model, s.frames, prior, budget);
  if (d.summary.iterations == 0) GTEST_SKIP() << "the first linearization took the 3 s budget";
  EXPECT_EQ(d.summary.termination, TerminationReason::kMaxIterations);
  EXPECT_EQ(d.summary.iterations, 1);
  EXPECT_GE(d.summary.seconds_total, 3.0);
}

TEST(CentralDifference, PointsStayInsideTheBoxKeepingTheirWidth) {
  auto [a, c] = central_difference_points(0.5, 0.2, 0.0, 1.0);
  EXPECT_DOUBLE_EQ(a, 0.4);
  EXPECT_DOUBLE_EQ(c, 0.6);
  std::tie(a, c) = central_difference_points(0.95, 0.2, 0.0, 1.0);  // slides down
  EXPECT_DOUBLE_EQ(c, 1.0);
  EXPECT_DOUBLE_EQ(a, 0.8);
  std::tie(a, c) = central_difference_points(0.0, 0.2, 0.0, 1.0);  // at the lower limit
  EXPECT_DOUBLE_EQ(a, 0.0);
  EXPECT_DOUBLE_EQ(c, 0.2);
  std::tie(a, c) = central_difference_points(0.05, 0.2, 0.0, 0.1);  // box narrower than step
  EXPECT_DOUBLE_EQ(a, 0.0);
  EXPECT_DOUBLE_EQ(c, 0.1);
  // Every Table 1 stencil around every limit of θ stays inside.
  for (const auto& p : pose_params())
    for (double v : {p.min, p.max, 0.5 * (p.min + p.max)}) {
      std::tie(a, c) = central_difference_points(v, p.fd_step, p.min, p.max);
      EXPECT_GE(a, p.min) << p.name;
      EXPECT_LE(c, p.max) << p.name;
      EXPECT_NEAR(c - a, std::min(p.fd_step, p.max - p.min), 1e-12) << p.name;
    }
}

// With rotation_increments the rotation columns are turns about the hand's own axes: each column
// equals the central difference of turns R · Rot(e_k, ±ε/2) rendered in full, and a step composes
// R · exp([ω]×); the other parameters add as before.
TEST(LiftedEnergy, RotationIncrementsAreTurnsAboutTheHandsAxes) {
  const HandModel model = HandModel::load_default(2);
  const PosePrior& prior = PosePrior::default_prior();
  const SyntheticSubject s = two_frame_subject(model, prior, 9);
  const TileRenderer r(model.triangles(), {}, 64, 64);
  LiftedEnergyOptions opt;
  opt.prior_weight = 0;
  opt.rotation_increments = true;
  std::vector<CalibrationFrame> one(s.frames.begin(), s.frames.begin() + 1);
  LiftedEnergy energy(model, r, one, prior, opt);
  const Eigen::VectorXd b = model.mean_shape();
  const Eigen::VectorXd x = energy.pack(std::vector<Pose>{one[0].initial_pose}, b);
  BlockArrowNormalEquations neq(energy.layout());
  const double e_lin = energy.linearize(x, neq);
  EXPECT_NEAR(e_lin, energy.evaluate(x), 1e-12 * e_lin);
  // Column kRotY's Jᵀr against the brute-force one of full renders of the two turns.
  const Pose th = energy.pose(x, 0);
  const int P = 64 * 64;
  const float trunc = static_cast<float>(opt.golden.truncation);
  auto residuals = [&](const Pose& t) {
    const DepthImage d = r.render(model.upsilon(t, b), one[0].camera);
    std::vector<float> res(P);
    golden_residuals_signed(one[0].observed.depth.data(), d.depth.data(), P, trunc, res.data());
    return res;
  };
  const double eps = pose_params()[kRotY].fd_step;
  Pose lo = th, hi = th;
  const Eigen::Matrix3d R = global_rotation(th);
  lo.segment<3>(kRotX) =
      global_rotation_angles(R * Eigen::AngleAxisd(-eps / 2, Eigen::Vector3d::UnitY()));
  hi.segment<3>(kRotX) =
      global_rotation_angles(R * Eigen::AngleAxisd(eps / 2, Eigen::Vector3d::UnitY()));
  const std::vector<float> r0 = residuals(th), ra = residuals(lo), rc = residuals(hi);
  double g = 0;
  for (int p = 0; p < P; ++p)
    g += double(r0[p] / std::sqrt(float(P))) *
         double((rc[p] - ra[p]) / std::sqrt(float(P)) / float(eps));
  ASSERT_NE(g, 0.0);
  EXPECT_NEAR(neq.dense_rhs()[kRotY], g, 1e-4 * std::abs(g));
  // A step: the rotation part composes as a turn about the hand's axes, the rest adds.
  Eigen::VectorXd step = Eigen::VectorXd::Zero(x.size());
  step[kTransX] = 0.003;
  step.segment<3>(kRotX) = Eigen::Vector3d(0.02, -0.05, 0.01);
  const Eigen::VectorXd y = energy.retract(x, step);
  EXPECT_DOUBLE_EQ(y[kTransX], x[kTransX] + 0.003);
  const Eigen::Matrix3d want =
      R * Eigen::AngleAxisd(step.segment<3>(kRotX).norm(), step.segment<3>(kRotX).normalized());
  EXPECT_LT((global_rotation(energy.pose(y, 0)) - want).norm(), 1e-12);
  // Near the old angles, not on the other triple or a 2π shift (the angles move more than the
  // 0.055 rad turn near ry = ±90°).
  EXPECT_LT((y.segment<3>(kRotX) - x.segment<3>(kRotX)).norm(), 0.5);
  // Without the option a step simply adds.
  LiftedEnergy euler(model, r, one, prior, LiftedEnergyOptions{});
  EXPECT_EQ(euler.retract(x, step), x + step);
}

TEST(LiftedEnergy, LinearizeAgreesWithEvaluateAndSeesTheShape) {
  const HandModel model = HandModel::load_default(2);
  const PosePrior& prior = PosePrior::default_prior();
  const SyntheticSubject s = two_frame_subject(model, prior, 9);
  const TileRenderer r(model.triangles(), {}, 64, 64);
  LiftedEnergy energy(model, r, s.frames, prior);
  std::vector<Pose> init;
  for (const auto& f : s.frames) init.push_back(f.initial_pose);
  Eigen::VectorXd b = model.mean_shape();
  b[0] = 1.1;  // a larger hand than the data
  const Eigen::VectorXd x = energy.pack(init, b);
  BlockArrowNormalEquations neq(energy.layout());
  const double e_lin = energy.linearize(x, neq);
  const double e_eval = energy.evaluate(x);
  EXPECT_NEAR(e_lin, e_eval, 1e-12 * e_eval);  // the same residuals, summed in another order
  // Shrinking must lower the energy: the gradient Jᵀr on β_1 points that way (E'/2 gradient is
  // Jᵀr, and the step is x − δ).
  EXPECT_GT(neq.g_shape()[0], 0.0);
  EXPECT_EQ(energy.num_parameters(), 2 * kPoseDims + 2);
  // Every bound of x is respected by the box the solver sees.
  const Eigen::VectorXd lo = energy.lower_bounds(), hi = energy.upper_bounds();
  EXPECT_TRUE((x.array() >= lo.array()).all() && (x.array() <= hi.array()).all());
}

// A prior weight that linearize() and evaluate() would treat apart (linearize leaves λ <= 0 out,
// evaluate adds it; NaN rejects every step) is refused when the problem is made.
TEST(LiftedEnergy, RefusesAPriorWeightThatIsNoWeight) {
  const HandModel model = HandModel::load_default(2);
  const PosePrior& prior = PosePrior::default_prior();
  const SyntheticSubject s = two_frame_subject(model, prior, 9);
  const TileRenderer r(model.triangles(), {}, 64, 64);
  for (const double lambda : {-1e-7, std::nan(""), std::numeric_limits<double>::infinity()}) {
    LiftedEnergyOptions o;
    o.prior_weight = lambda;
    testing_support::expect_error([&] { LiftedEnergy(model, r, s.frames, prior, o); },
                                  "calibration", {"prior weight lambda must be a finite number"});
  }
  LiftedEnergyOptions zero;
  zero.prior_weight = 0;
  EXPECT_NO_THROW(LiftedEnergy(model, r, s.frames, prior, zero));
}

// The solver takes E(x0) from linearize() and compares it with evaluate()'s: they must agree at
// a tile whose 1/√(WH) is not exact in float (96 x 96) as well, and with an observed pixel
// beyond the background's depth far from the hand (charged τ by both, not skipped by one).
TEST(LiftedEnergy, LinearizeAgreesWithEvaluateAtAnyTileSize) {
  const HandModel model = HandModel::load_default(2);
  const PosePrior& prior = PosePrior::default_prior();
  SyntheticSubject s = two_frame_subject(model, prior, 9, 96);
  const TileRenderer r(model.triangles(), {}, 96, 96);
  std::vector<Pose> init;
  for (const auto& f : s.frames) init.push_back(f.initial_pose);
  Eigen::VectorXd b = model.mean_shape();
  b[0] = 1.06;
  for (const bool far_pixel : {false, true}) {
    if (far_pixel) {
      ASSERT_EQ(s.frames[0].observed.at(0, 0), kBackgroundDepth);  // a corner the hand is not in
      s.frames[0].observed.at(0, 0) = 150.0f;
    }
    LiftedEnergy energy(model, r, s.frames, prior);
    const Eigen::VectorXd x = energy.pack(init, b);
    BlockArrowNormalEquations neq(energy.layout());
    const double e_lin = energy.linearize(x, neq);
    const double e_eval = energy.evaluate(x);
    ASSERT_GT(e_eval, 0.0);
    EXPECT_NEAR(e_lin, e_eval, 1e-12 * e_eval) << (far_pixel ? "with" : "without") << " it";
  }
}

// β_1 pinned (beta1_min = beta1_max, a known hand size): its column is zero, not NaN, so the
// normal equations stay finite and the calibration still fits the poses and the other β.
TEST(LiftedEnergy, APinnedScaleHasAZeroColumn) {
  const HandModel model = HandModel::load_default(2);
  const PosePrior& prior = PosePrior::default_prior();
  const SyntheticSubject s = two_frame_subject(model, prior, 9);
  const TileRenderer r(model.triangles(), {}, 64, 64);
  LiftedEnergyOptions eo;
  eo.beta1_min = eo.beta1_max = 1.0;
  LiftedEnergy energy(model, r, s.frames, prior, eo);
  std::vector<Pose> init;
  for (const auto& f : s.frames) init.push_back(f.initial_pose);
  const Eigen::VectorXd x = energy.pack(init, model.mean_shape());
  BlockArrowNormalEquations neq(energy.layout());
  energy.linearize(x, neq);
  EXPECT_TRUE(neq.C().allFinite());
  EXPECT_TRUE(neq.g_shape().allFinite());
  EXPECT_EQ(neq.g_shape()[0], 0.0);
  EXPECT_EQ(neq.C()(0, 0), 0.0);
  for (int f = 0; f < 2; ++f) {
    EXPECT_TRUE(neq.A(f).allFinite()) << f;
    EXPECT_TRUE(neq.B(f).allFinite()) << f;
  }
  CalibrationOptions co;
  co.energy = eo;
  const CalibrationResult res = calibrate(model, s.frames, prior, co);
  EXPECT_GT(res.summary.accepted_steps, 0);
  EXPECT_LT(res.summary.final_energy, res.summary.initial_energy);
  EXPECT_EQ(res.beta[0], 1.0);
}

// A start outside the box is projected before the solve; the initial figures the result reports
// are of that projected start, so they add up to the summary's initial energy.
TEST(Calibration, InitialFiguresAreOfTheProjectedStart) {
  const HandModel model = HandModel::load_default(2);
  const PosePrior& prior = PosePrior::default_prior();
  const SyntheticSubject s = two_frame_subject(model, prior, 9);
  Eigen::VectorXd b0 = model.mean_shape();
  b0[1] = 6.0;  // beyond the ±4 SD box
  CalibrationOptions co;
  co.solver.max_iterations = 2;
  const CalibrationResult res = calibrate(model, s.frames, prior, co, b0);
  EXPECT_EQ(res.beta_initial[1], 4.0);
  double e0 = 0;
  for (const auto& e : res.energies_initial) e0 += e.golden + e.prior;
  EXPECT_NEAR(e0, res.summary.initial_energy, 1e-12 * e0);
}

// The box the solver sees for β: β_1 within [0.5, 1.5], β_2..β_5 within ±4 SD, the local
// thickness components (K > 5) within ±2 SD.
TEST(LiftedEnergy, LocalShapeComponentsHaveTheNarrowerBox) {
  const HandModel model = HandModel::load_default(7);
  SyntheticOptions so;
  so.frames = 1;
  so.shape_dims = 7;
  so.tile_size = 32;
  const SyntheticSubject s = make_synthetic_subject(model, PosePrior::default_prior(), so);
  const TileRenderer r(model.triangles(), {}, 32, 32);
  LiftedEnergy energy(model, r, s.frames, PosePrior::default_prior());
  const Eigen::VectorXd lo = energy.lower_bounds(), hi = energy.upper_bounds();
  ASSERT_EQ(lo.size(), kPoseDims + 7);
  EXPECT_EQ(lo[kPoseDims], 0.5);
  EXPECT_EQ(hi[kPoseDims], 1.5);
  for (int k = 1; k < 7; ++k) {
    const double limit = k < kGlobalShapeDims ? 4.0 : 2.0;
    EXPECT_EQ(lo[kPoseDims + k], -limit) << k;
    EXPECT_EQ(hi[kPoseDims + k], limit) << k;
  }
}

// The normal equations linearize() accumulates (digit columns drawn as the moving triangles over
// the rest, a fused residual pass, only informative pixels) equal those of the plain definition:
// every stencil mesh rendered whole, eq. (12) per pixel, JᵀJ and Jᵀr summed in double.
// Parameter: β_1's box narrower than its finite-difference step (0.02 against 0.04), so its
// stencil is the whole box and the column divides by the box's width, not the step's.
class BruteForceTest : public ::testing::TestWithParam<bool> {};

TEST_P(BruteForceTest, NormalEquationsMatchBruteForceCentralDifferences) {
  const HandModel model = HandModel::load_default(3);
  const PosePrior& prior = PosePrior::default_prior();
  const SyntheticSubject s = two_frame_subject(model, prior, 21, 96, 3);
  const TileRenderer r(model.triangles(), {}, 96, 96);
  LiftedEnergyOptions opt;
  opt.prior_weight = 0;  // the image part alone
  if (GetParam()) opt.beta1_min = 0.96, opt.beta1_max = 0.98;
  LiftedEnergy energy(model, r, s.frames, prior, opt);
  std::vector<Pose> init;
  for (const auto& f : s.frames) init.push_back(f.initial_pose);
  Eigen::VectorXd b = model.mean_shape();
  b[0] = 0.97, b[1] = 0.5, b[2] = -0.3;
  const Eigen::VectorXd x = energy.pack(init, b);
  BlockArrowNormalEquations neq(energy.layout());
  energy.linearize(x, neq);
  const Eigen::VectorXd lo = energy.lower_bounds(), hi = energy.upper_bounds();
  const int K = 3, cols = kPoseDims + K, P = 96 * 96;
  const float trunc = static_cast<float>(opt.golden.truncation);
  const double scale = 1.0 / std::sqrt(double(P));
  for (int f = 0; f < 2; ++f) {
    const float* obs = s.frames[f].observed.depth.data();
    auto residuals = [&](const Pose& th, const Eigen::VectorXd& be) {
      const DepthImage d = r.render(model.upsilon(th, be), s.frames[f].camera);
      std::vector<float> res(P);
      golden_residuals_signed(obs, d.depth.data(), P, trunc, res.data());
      return res;
    };
    const Pose th = energy.pose(x, f);
    const std::vector<float> r0 = residuals(th, b);
    Eigen::MatrixXd J(P, cols);
    for (int k = 0; k < cols; ++k) {
      const int i = k < kPoseDims ? f * kPoseDims + k : 2 * kPoseDims + (k - kPoseDims);
      const double v = k < kPoseDims ? th[k] : b[k - kPoseDims];
      const double step = k < kPoseDims ? pose_params()[k].fd_step : opt.shape_steps[k - kPoseDims];
      const auto [a, c] = central_difference_points(v, step, lo[i], hi[i]);
      Pose tha = th, thc = th;
      Eigen::VectorXd ba = b, bc = b;
      if (k < kPoseDims)
        tha[k] = a, thc[k] = c;
      else
        ba[k - kPoseDims] = a, bc[k - kPoseDims] = c;
      const std::vector<float> ra = residuals(tha, ba), rc = residuals(thc, bc);
      const float sk = float(scale) / float(c - a);
      for (int p = 0; p < P; ++p) J(p, k) = (rc[p] - ra[p]) * sk;
    }
    Eigen::VectorXd rv(P);
    for (int p = 0; p < P; ++p) rv[p] = r0[p] * float(scale);
    const Eigen::MatrixXd JtJ = J.transpose() * J;
    const Eigen::VectorXd Jtr = J.transpose() * rv;
    ASSERT_GT(JtJ.norm(), 0);
    const double tol = 1e-5 * JtJ.norm();
    EXPECT_LT((neq.A(f) - JtJ.topLeftCorner(kPoseDims, kPoseDims)).norm(), tol) << "frame " << f;
    EXPECT_LT((neq.B(f) - JtJ.topRightCorner(kPoseDims, K)).norm(), tol) << "frame " << f;
    EXPECT_LT((neq.frame_C(f) - JtJ.bottomRightCorner(K, K)).norm(), tol) << "frame " << f;
    EXPECT_LT((neq.g(f) - Jtr.head(kPoseDims)).norm(), 1e-5 * Jtr.norm()) << "frame " << f;
    EXPECT_LT((neq.frame_g_shape(f) - Jtr.tail(K)).norm(), 1e-5 * Jtr.norm()) << "frame " << f;
    EXPECT_NEAR(neq.frame_energy(f), rv.squaredNorm(), 1e-5 * rv.squaredNorm());
    // Column by column too: a digit's column is small beside the global ones, and pixels it
    // loses (a box too small for where its two ends differ) would hide in the norms above.
    for (int k = 0; k < kPoseDims; ++k)
      EXPECT_NEAR(neq.A(f)(k, k), JtJ(k, k), 1e-5 * JtJ(k, k) + 1e-12 * JtJ.norm())
          << "frame " << f << ", column " << k;
  }
  if (GetParam()) {
    EXPECT_NEAR(hi[2 * kPoseDims] - lo[2 * kPoseDims], 0.02, 1e-12);
  }
}
INSTANTIATE_TEST_SUITE_P(LiftedEnergy, BruteForceTest, ::testing::Bool());

// The pose prior's rows (eq. 9, with the Jacobian Lᵀ where Σ⁻¹ = L Lᵀ): between linearize() with
// λ > 0 and with λ = 0 at the same x, A_f differs by exactly λΣ⁻¹ on the articulation block, g_f
// by λΣ⁻¹(θ_a − μ), and nothing else moves. Σ⁻¹ is taken from the covariance itself, so a
// Jacobian of L instead of Lᵀ (eq. 9's typo) or rows on the wrong columns fails here.
TEST(LiftedEnergy, ThePosePriorAddsExactlyItsGaussNewtonBlocks) {
  const HandModel model = HandModel::load_default(2);
  const PosePrior& prior = PosePrior::default_prior();
  const SyntheticSubject s = two_frame_subject(model, prior, 13);
  const TileRenderer r(model.triangles(), {}, 64, 64);
  constexpr double kLambda = 1e-3;
  std::vector<Pose> init;
  for (const auto& f : s.frames) init.push_back(f.initial_pose);
  const ArticulationMatrix info = prior.covariance().inverse();
  std::vector<BlockArrowNormalEquations> neq;  // [0]: λ = 0, [1]: λ = kLambda
  std::vector<double> energies;
  std::vector<Pose> theta;  // the poses linearized at, as the energy unpacks them
  for (const double lambda : {0.0, kLambda}) {
    LiftedEnergyOptions opt;
    opt.prior_weight = lambda;
    LiftedEnergy energy(model, r, s.frames, prior, opt);
    const Eigen::VectorXd x = energy.pack(init, model.mean_shape());
    neq.emplace_back(energy.layout());
    energies.push_back(energy.linearize(x, neq.back()));
    theta = {energy.pose(x, 0), energy.pose(x, 1)};
  }
  double prior_energy = 0;
  for (int f = 0; f < 2; ++f) {
    const ArticulationVector d = theta[f].tail<kArticulationDims>() - prior.mean();
    Eigen::MatrixXd dA = Eigen::MatrixXd::Zero(kPoseDims, kPoseDims);
    dA.bottomRightCorner<kArticulationDims, kArticulationDims>() = kLambda * info;
    Eigen::VectorXd dg = Eigen::VectorXd::Zero(kPoseDims);
    dg.tail<kArticulationDims>() = kLambda * info * d;
    const double scale = kLambda * info.norm();
    EXPECT_LT((neq[1].A(f) - neq[0].A(f) - dA).norm(), 1e-9 * scale) << "frame " << f;
    EXPECT_LT((neq[1].g(f) - neq[0].g(f) - dg).norm(), 1e-9 * dg.norm()) << "frame " << f;
    EXPECT_EQ(neq[1].B(f), neq[0].B(f)) << "frame " << f;
    EXPECT_EQ(neq[1].frame_C(f), neq[0].frame_C(f)) << "frame " << f;
    EXPECT_EQ(neq[1].frame_g_shape(f), neq[0].frame_g_shape(f)) << "frame " << f;
    prior_energy += kLambda * d.dot(info * d);
  }
  ASSERT_GT(prior_energy, 0);
  EXPECT_NEAR(energies[1] - energies[0], prior_energy, 1e-9 * prior_energy);
}

// The sensor model of the synthetic experiments: on a flat patch at 0.5 m inside a 0.8 m one
// (background beyond), interior pixels get Gaussian noise of SD depth_sd_at_1m · z², only pixels
// beside background go missing (at the dropout rate), and background and 0 pixels stay as
// they are. The same generator state gives the same image.
TEST(SensorNoise, DepthSquaredNoiseAndDropoutOnlyAtTheSilhouette) {
  const int W = 200, H = 200;
  DepthImage clean(W, H);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const bool hand = u >= 20 && u < 180 && v >= 20 && v < 180;
      clean.at(u, v) = hand ? 0.5f : kBackgroundDepth;
    }
  clean.at(100, 100) = 0;  // a pixel already missing
  SensorNoiseOptions o;
  o.enabled = true;
  DepthImage a = clean, b = clean;
  std::mt19937_64 rng_a(11), rng_b(11);
  apply_sensor_noise(a, o, rng_a);
  apply_sensor_noise(b, o, rng_b);
  EXPECT_EQ(a.depth, b.depth);
  double sum = 0, sum2 = 0;
  long interior = 0, edge = 0, dropped = 0;
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const float z0 = clean.at(u, v), z = a.at(u, v);
      if (z0 >= kBackgroundDepth || z0 == 0) {
        EXPECT_EQ(z, z0) << u << "," << v;
        continue;
      }
      const bool on_edge = u == 20 || u == 179 || v == 20 || v == 179;
      if (on_edge) {
        ++edge;
        dropped += z == 0;
        continue;
      }
      ASSERT_NE(z, 0.0f) << "an interior pixel went missing at " << u << "," << v;
      const double e = z - z0;
      sum += e, sum2 += e * e, ++interior;
    }
  const double sd_want = o.depth_sd_at_1m * 0.25;  // 0.625 mm at 0.5 m
  const double mean = sum / interior, sd = std::sqrt(sum2 / interior - mean * mean);
  EXPECT_NEAR(sd, sd_want, 0.03 * sd_want);  // 25 000 samples: the SD's SE is about 0.5 %
  EXPECT_LT(std::abs(mean), 0.05 * sd_want);
  EXPECT_NEAR(double(dropped) / edge, o.silhouette_dropout, 0.06);  // 636 edge pixels
}

}  // namespace
}  // namespace glove

namespace glove {
namespace {

// The synthetic experiment by the fitting pipeline (what `glove demo` runs): the same subject and
// start as the paper's single run, whose LM run at scale 1 is the pipeline's first, so it ends
// no higher; the posed-model errors are measured per frame against the truth.
TEST(SyntheticExperiment, ThePipelineEndsNoHigherThanOneLmRun) {
  const HandModel model = HandModel::load_default(2);
  const PosePrior& prior = PosePrior::default_prior();
  SyntheticOptions so;
  so.frames = 2;
  so.shape_dims = 2;
  so.tile_size = 64;
  so.seed = 5;
  CalibrationOptions single;
  single.solver.max_iterations = 15;
  PersonalizationOptions pipeline;
  pipeline.calibration.solver.max_iterations = 15;
  pipeline.calibration.step_scales = {1.0, 0.5};
  pipeline.polish_rounds = 2;
  pipeline.search.tile = 64;
  pipeline.search.global_rounds = 2;
  pipeline.search.digit_rounds = 1;
  pipeline.search.lm_iterations = 10;
  const SyntheticRun one = run_synthetic_experiment(model, prior, so, single);
  const SyntheticRun all = run_synthetic_experiment(model, prior, so, pipeline);
  EXPECT_FALSE(one.pipeline_run);
  ASSERT_TRUE(all.pipeline_run);
  EXPECT_TRUE(all.pipeline.reinit_run);
  EXPECT_EQ(all.subject.beta_gt, one.subject.beta_gt);
  EXPECT_LE(all.result.summary.final_energy, one.result.summary.final_energy);
  EXPECT_LT(all.result.summary.final_energy, all.result.summary.initial_energy);
  EXPECT_DOUBLE_EQ(all.result.summary.initial_energy, one.result.summary.initial_energy);
  for (const SyntheticRun* r : {&one, &all}) {
    ASSERT_EQ(r->posed_err_initial.size(), 2u);
    ASSERT_EQ(r->posed_err_final.size(), 2u);
    // The start is β_mean at poses perturbed by ~1 cm and 10° a joint: centimetres off; the fit
    // comes closer on both frames.
    for (size_t f = 0; f < 2; ++f) {
      EXPECT_GT(r->posed_err_initial[f], 0.004);
      EXPECT_LT(r->posed_err_final[f], r->posed_err_initial[f]);
    }
  }
  // One start for both: the initial errors are the same numbers.
  EXPECT_EQ(all.posed_err_initial, one.posed_err_initial);
}

}  // namespace
}  // namespace glove
