// Automatic pose initialization (calibrate/pose_init.h) on a rendered frame with a known pose,
// and on a real hadjust frame when ../shared has it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numbers>

#include <Eigen/Geometry>

#include "calibrate/frame_preparation.h"
#include "calibrate/handedness_check.h"
#include "calibrate/pose_init.h"
#include "calibrate/real_eval.h"
#include "common/error.h"
#include "energy/golden_energy.h"
#include "io/depth_io.h"
#include "render/tile_renderer.h"
#include "tests/test_support.h"

namespace glove {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Eigen::Matrix3d rotation(const Pose& p) {
  return (Eigen::AngleAxisd(p[kRotZ], Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(p[kRotY], Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(p[kRotX], Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d volar_axis(const HandModel& model) {
  const HandTemplate& t = model.hand_template();
  const Eigen::Vector3d length = t.joints.col(digit_joint(kMiddle, 1)).normalized();
  Eigen::Vector3d volar = -t.dorsal.col(kWristJoint);
  return (volar - volar.dot(length) * length).normalized();
}

// The hand facing the camera with fingers up (as calibrate/synthetic.cpp places it), turned by
// `roll_deg` about the view axis, 45 cm away, the prior's mean articulation.
Pose facing_pose(const HandModel& model, double roll_deg) {
  const HandTemplate& t = model.hand_template();
  const Eigen::Vector3d length = t.joints.col(digit_joint(kMiddle, 1)).normalized();
  const Eigen::Vector3d volar = volar_axis(model);
  Eigen::Matrix3d hand_axes, cam_axes;
  hand_axes << length, volar, length.cross(volar);
  const Eigen::Vector3d up(0, -1, 0), towards(0, 0, -1);
  cam_axes << up, towards, up.cross(towards);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(roll_deg * kDeg, Eigen::Vector3d::UnitZ()) *
                            cam_axes * hand_axes.transpose();
  Pose p = PosePrior::default_prior().mean_pose(Pose::Zero());
  p.head<3>() = Eigen::Vector3d(0.01, 0.06, 0.45);
  const Eigen::Vector3d cba = R.eulerAngles(2, 1, 0);
  p.segment<3>(kRotX) = Eigen::Vector3d(cba[2], cba[1], cba[0]);
  return p;
}

// A 320 x 240 frame (the hadjust camera) rendering the model at `gt`, mask from coverage.
LoadedFrame rendered_frame(const HandModel& model, const Pose& gt) {
  const Intrinsics K{320, 240, 287.26, 287.26, 159.0, 119.0, 0.001, Handedness::kRight};
  const TileRenderer r(model.triangles(), {}, K.width, K.height);
  LoadedFrame f;
  f.name = "rendered";
  f.camera = K;
  f.depth = r.render(model.upsilon(gt, model.mean_shape()), K);
  LabelImage mask(K.width, K.height);
  for (size_t i = 0; i < f.depth.depth.size(); ++i) {
    if (f.depth.depth[i] < kBackgroundDepth) {
      mask.label[i] = kMaskHand;
    } else {
      f.depth.depth[i] = 0;
    }
  }
  f.mask = mask;
  return f;
}

// The forearm cue takes a mask cut across depth that goes on for the wrist. A sliver of depth
// cut off the fingertips (what a segmentation that mistook the ends leaves) has the votes but no
// forearm's surface beyond it: both length directions are searched. A band of the fingers' length
// beyond the cut is read as a forearm.
TEST(PoseInit, ForearmCueNeedsAForearmBeyondTheCut) {
  const HandModel model = HandModel::load_default(5);
  const LoadedFrame full = rendered_frame(model, facing_pose(model, 0));  // fingers up
  const int W = full.camera.width;
  int top = full.camera.height;
  for (size_t i = 0; i < full.mask->label.size(); ++i)
    if (full.mask->label[i]) top = std::min(top, static_cast<int>(i) / W);
  const auto cut_top = [&](int rows) {
    LoadedFrame f = full;
    for (int i = 0; i < (top + rows) * W; ++i) f.mask->label[i] = 0;  // depth stays
    return f;
  };
  PoseInitOptions o;  // the cue is decided before the search: search as little as possible
  o.tile = 64;
  o.rounds = 0;
  o.digit_rounds = 0;
  o.global_rounds = 0;
  o.refine = 1;
  o.lm_iterations = 1;
  const auto cue = [&](const LoadedFrame& f, const PoseInitOptions& opts) {
    PoseInitReport rep;
    initialize_pose(f, model, model.mean_shape(), opts, &rep);
    return rep.length_from_forearm;
  };
  EXPECT_FALSE(cue(full, o));
  const LoadedFrame sliver = cut_top(8);
  EXPECT_FALSE(cue(sliver, o));
  PoseInitOptions any_area = o;
  any_area.min_forearm_area_m2 = 0;
  EXPECT_TRUE(cue(sliver, any_area)) << "the sliver has the votes of a cut";
  EXPECT_TRUE(cue(cut_top(45), o));
}

TEST(PoseInit, RecoversGlobalPoseOfRenderedHand) {
  const HandModel model = HandModel::load_default(5);
  // A lighter global search than the default (one branch, four rounds) keeps this test at a few
  // seconds (the sanitizer build runs it too); GlobalSearchRecoversATiltedPalm tests the search.
  PoseInitOptions o;
  o.global_branches = 1;
  o.global_rounds = 4;
  for (double roll : {0.0, 35.0}) {
    const Pose gt = facing_pose(model, roll);
    const LoadedFrame f = rendered_frame(model, gt);
    PoseInitReport rep;
    const Pose p = initialize_pose(f, model, model.mean_shape(), o, &rep);
    const double dt = (p.head<3>() - gt.head<3>()).norm();
    const Eigen::Vector3d v = volar_axis(model);
    const double palm_deg =
        std::acos(std::clamp((rotation(p) * v).dot(rotation(gt) * v), -1.0, 1.0)) / kDeg;
    // The energy floor: the true pose scored in the same tile (nearest-neighbour resampling of
    // the 320 x 240 frame moves silhouette pixels, each costing the full truncated residual).
    LoadedFrame g = f;
    g.initial_pose = gt;
    const CalibrationFrame tile = prepare_calibration_frame(g, 128);
    const TileRenderer tr(model.triangles(), {}, 128, 128);
    const double floor =
        golden_energy(tile.observed, tr.render(model.upsilon(gt, model.mean_shape()), tile.camera));
    std::printf(
        "roll %.0f: wrist error %.1f mm, palm direction error %.1f deg, golden %.3g "
        "(true pose %.3g, search %.3g), %.2f s\n",
        roll, 1000 * dt, palm_deg, rep.golden, floor, rep.search_energy, rep.seconds);
    EXPECT_LT(dt, 0.02);
    EXPECT_LT(palm_deg, 30.0);
    // Measured: 2.8x (roll 0) and 1.7x (roll 35) the floor with the digit search (3.8x and 1.7x
    // without); the finger articulation is where the initializer is still short (docs/init.md).
    EXPECT_LT(rep.golden, 5 * floor);
  }
}

// The facing hand with the index finger's MCP, PIP and DIP flexed by the given degrees.
Pose index_flexed(const HandModel& model, double mcp_deg, double pip_deg, double dip_deg) {
  Pose p = facing_pose(model, 0.0);
  p[digit_param(kIndex, kSlotProximalFlexion)] = mcp_deg * kDeg;
  p[digit_param(kIndex, kSlotMiddleFlexion)] = pip_deg * kDeg;
  p[digit_param(kIndex, kSlotDistalFlexion)] = dip_deg * kDeg;
  return p;
}

// rendered_frame at `gt`, prepared into a 128 x 128 tile around that pose.
CalibrationFrame rendered_tile(const HandModel& model, const Pose& gt) {
  LoadedFrame f = rendered_frame(model, gt);
  f.initial_pose = gt;
  return prepare_calibration_frame(f, 128);
}

// A frame rendered with the index finger flexed, searched from the same pose with the index
// straight: the digit search must find the flexion (the LM alone cannot: the straight finger
// overlaps no finger pixels of the data).
TEST(PoseInit, DigitSearchRecoversAFlexedFinger) {
  const HandModel model = HandModel::load_default(5);
  const Pose gt = index_flexed(model, 60, 70, 40);
  const CalibrationFrame tile = rendered_tile(model, gt);
  Pose start = gt;
  for (int slot : {kSlotProximalFlexion, kSlotMiddleFlexion, kSlotDistalFlexion})
    start[digit_param(kIndex, slot)] = 0;
  PoseInitOptions o;
  o.digit_rounds = 1;
  double score = 0;
  int rendered = 0;
  const Pose p = search_digits(tile, model, model.mean_shape(), start, o, &score, &rendered);
  double worst = 0;
  for (int slot : {kSlotProximalFlexion, kSlotMiddleFlexion, kSlotDistalFlexion})
    worst = std::max(worst, std::abs(p[digit_param(kIndex, slot)] - gt[digit_param(kIndex, slot)]));
  // Global part untouched; other digits may move only where the data does not pin them.
  EXPECT_EQ(p.head<kGlobalPoseDims>(), start.head<kGlobalPoseDims>());
  const TileRenderer tr(model.triangles(), {}, 128, 128);
  const double e_start = golden_energy(
      tile.observed, tr.render(model.upsilon(start, model.mean_shape()), tile.camera));
  const double e_gt =
      golden_energy(tile.observed, tr.render(model.upsilon(gt, model.mean_shape()), tile.camera));
  std::printf(
      "index flexion error %.1f deg (worst joint), score %.3g (start %.3g, truth %.3g), "
      "%d tiles\n",
      worst / kDeg, score, e_start, e_gt, rendered);
  // The grid steps are ~18-30 deg wide (the LM after the search closes the rest).
  EXPECT_LT(worst, 20 * kDeg);
  EXPECT_LT(score, 0.5 * e_start);
  // Deterministic.
  EXPECT_EQ(p, search_digits(tile, model, model.mean_shape(), start, o));
}

// The search's finest step is 12 degrees: a finger that far off is put back to within the LM's
// reach (the start's flexion is off by exactly one step, so only the step itself recovers it).
TEST(PoseInit, DigitSearchTakesItsTwelveDegreeStep) {
  const HandModel model = HandModel::load_default(5);
  const Pose gt = index_flexed(model, 47, 33, 21);
  const CalibrationFrame tile = rendered_tile(model, gt);
  Pose start = gt;
  start[digit_param(kIndex, kSlotProximalFlexion)] -= 12 * kDeg;
  PoseInitOptions o;
  o.digit_rounds = 1;
  o.digit_prior_samples = 0;
  const Pose p = search_digits(tile, model, model.mean_shape(), start, o);
  for (int slot : {kSlotProximalFlexion, kSlotMiddleFlexion, kSlotDistalFlexion})
    EXPECT_NEAR(p[digit_param(kIndex, slot)], gt[digit_param(kIndex, slot)], 1 * kDeg) << slot;
}

// The derivative-free polish from a pose a few millimetres and degrees off the truth.
TEST(PoseInit, PolishImprovesAPerturbedPose) {
  const HandModel model = HandModel::load_default(5);
  const Pose gt = facing_pose(model, 20.0);
  const CalibrationFrame tile = rendered_tile(model, gt);
  Pose start = gt;
  start[kTransX] += 0.004;
  start[kRotZ] += 4 * kDeg;
  start[digit_param(kMiddle, kSlotAbduction)] += 8 * kDeg;
  PoseInitOptions o;
  double e_start = 0, e_end = 0;
  polish_pose(tile, model, model.mean_shape(), start, 0, o, &e_start);
  const Pose p = polish_pose(tile, model, model.mean_shape(), start, 10, o, &e_end);
  std::printf("polish: score %.3g -> %.3g\n", e_start, e_end);
  EXPECT_LT(e_end, 0.5 * e_start);
  EXPECT_EQ(p, polish_pose(tile, model, model.mean_shape(), start, 10, o));
}

// The global search from a pose whose palm is tilted 12 deg about the camera's x axis, 6 mm
// off across and 10 mm in depth, the wrist flexed 10 deg: it must bring the palm back (the
// fingers are right, so the LM's silhouette steps are all that is wrong).
TEST(PoseInit, GlobalSearchRecoversATiltedPalm) {
  const HandModel model = HandModel::load_default(5);
  const Pose gt = facing_pose(model, 20.0);
  const CalibrationFrame tile = rendered_tile(model, gt);
  Pose start = gt;
  start.segment<3>(kRotX) = global_rotation_angles(
      Eigen::AngleAxisd(12 * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix() * rotation(gt));
  start[kTransX] += 0.006;
  start[kTransZ] += 0.010;
  start[kWristFlexion] += 10 * kDeg;
  PoseInitOptions o;
  o.digit_rounds = 0;  // fingers are right; keeps the test fast
  o.global_branches = 1;
  double e_start = 0, e_end = 0;
  int rendered = 0;
  polish_pose(tile, model, model.mean_shape(), start, 0, o, &e_start);
  const Pose p = search_global(tile, model, model.mean_shape(), start, o, &e_end, &rendered);
  const Eigen::Vector3d v = volar_axis(model);
  const double palm_deg =
      std::acos(std::clamp((rotation(p) * v).dot(rotation(gt) * v), -1.0, 1.0)) / kDeg;
  const double start_deg =
      std::acos(std::clamp((rotation(start) * v).dot(rotation(gt) * v), -1.0, 1.0)) / kDeg;
  // Mean coarse-vertex distance to the truth (global rotation and wrist flexion trade off).
  auto vertex_error = [&](const Pose& q) {
    return (model.posed_coarse(q, model.mean_shape()) - model.posed_coarse(gt, model.mean_shape()))
        .colwise()
        .norm()
        .mean();
  };
  double e_gt = 0;
  polish_pose(tile, model, model.mean_shape(), gt, 0, o, &e_gt);
  std::printf(
      "global search: score %.3g -> %.3g (truth %.3g), palm %.1f -> %.1f deg, vertex error "
      "%.1f -> %.1f mm, %d tiles\n",
      e_start, e_end, e_gt, start_deg, palm_deg, 1000 * vertex_error(start), 1000 * vertex_error(p),
      rendered);
  EXPECT_LT(e_end, 0.3 * e_start);
  EXPECT_LT(vertex_error(p), 0.4 * vertex_error(start));  // measured 27.1 -> 7.9 mm
  // The fingers were not touched (digit search off).
  EXPECT_EQ(p.tail<kPoseDims - 8>(), start.tail<kPoseDims - 8>());
  EXPECT_EQ(p, search_global(tile, model, model.mean_shape(), start, o));
}

// A short search (seconds, not minutes) for the tests of the initializer's bookkeeping.
PoseInitOptions light_init_options() {
  PoseInitOptions o;
  o.rounds = 2;
  o.refine = 1;
  o.lm_iterations = 3;
  return o;
}

// A right hand whose intrinsics say "left" (or leave out the default "right" for a left hand):
// the other hand's model fits it better, and the check says so and what to set; read as the
// right hand it is, no warning.
TEST(HandednessCheck, NamesTheHandThatFitsBetter) {
  const HandModel right = HandModel::load_default(5);
  const HandModel left = HandModel::load_default(5, Handedness::kLeft);
  const LoadedFrame as_right = rendered_frame(right, facing_pose(right, 10.0));
  LoadedFrame as_left = as_right;
  as_left.camera.handedness = Handedness::kLeft;
  // RecoversGlobalPoseOfRenderedHand's options: the right hand's fit is near its floor.
  PoseInitOptions o;
  o.global_branches = 1;
  o.global_rounds = 4;
  PoseInitReport given;
  initialize_pose(as_left, left, left.mean_shape(), o, &given);
  const HandednessCheck c = check_handedness({&as_left, 1}, {&given.energy, 1}, 5, o);
  ASSERT_TRUE(c.ran);
  EXPECT_EQ(c.given, Handedness::kLeft);
  EXPECT_EQ(c.other, Handedness::kRight);
  EXPECT_EQ(c.frames, std::vector<std::string>{"rendered"});
  EXPECT_EQ(c.given_total, given.energy);
  EXPECT_LT(c.other_total, 0.8 * c.given_total);  // measured: 0.64 of it
  EXPECT_TRUE(c.other_fits_better);
  const std::string w = handedness_warning(c);
  for (const char* part : {"the right hand's model fits rendered better than the left hand's",
                           "set \"handedness\": \"right\""})
    EXPECT_NE(w.find(part), std::string::npos) << w;

  // Read as the right hand it is: the right hand's energy is the check's above.
  const HandednessCheck d = check_handedness({&as_right, 1}, {&c.other_total, 1}, 5, o);
  ASSERT_TRUE(d.ran);
  EXPECT_EQ(d.other, Handedness::kLeft);
  EXPECT_EQ(d.other_total, c.given_total);  // the left hand's search, as deterministic
  EXPECT_FALSE(d.other_fits_better);
  EXPECT_EQ(handedness_warning(d), "");
}

// Which frames the check runs on, its ratio, and what it refuses; energies are given, so a huge
// given energy makes any other fit "better" and a tiny one none.
TEST(HandednessCheck, ChecksEvenlySpacedFramesAgainstTheRatio) {
  const HandModel model = HandModel::load_default(2);
  std::vector<LoadedFrame> frames;
  for (int i = 0; i < 5; ++i) {
    frames.push_back(rendered_frame(model, facing_pose(model, 10.0 * i)));
    frames.back().name = "f" + std::to_string(i + 1);
  }
  PoseInitOptions o = light_init_options();
  o.rounds = 0;
  o.refine = 1;
  o.lm_iterations = 1;
  o.digit_rounds = 0;
  o.global_rounds = 0;
  HandednessCheckOptions ho;
  // Energies far above any fit's, each frame its own: the checked frames' are the ones summed.
  const std::vector<double> huge = {1, 2, 3, 4, 5}, tiny(5, 1e-12);
  const HandednessCheck c = check_handedness(frames, huge, 2, o, ho);
  EXPECT_EQ(c.frames, (std::vector<std::string>{"f1", "f3", "f5"}));
  EXPECT_EQ(c.given_energy, (std::vector<double>{1, 3, 5}));
  EXPECT_EQ(c.given_total, 9.0);
  EXPECT_EQ(c.other_energy.size(), 3u);
  EXPECT_EQ(c.ratio, 0.9);
  EXPECT_TRUE(c.other_fits_better);
  EXPECT_FALSE(check_handedness(frames, tiny, 2, o, ho).other_fits_better);
  // The ratio is the margin: above other/given the other hand is reported, below it not.
  const double r = c.other_total / c.given_total;
  EXPECT_EQ(c.energy_ratio, r);
  // An exact fit with the hand named (energy 0) is never beaten.
  const HandednessCheck exact = check_handedness(frames, std::vector<double>(5, 0.0), 2, o, ho);
  EXPECT_EQ(exact.energy_ratio, std::numeric_limits<double>::infinity());
  EXPECT_FALSE(exact.other_fits_better);
  ho.ratio = r * 0.99;
  EXPECT_FALSE(check_handedness(frames, huge, 2, o, ho).other_fits_better);
  ho.ratio = r * 1.01;
  EXPECT_TRUE(check_handedness(frames, huge, 2, o, ho).other_fits_better);
  ho = {};
  ho.max_frames = 2;
  EXPECT_EQ(check_handedness(frames, huge, 2, o, ho).frames,
            (std::vector<std::string>{"f1", "f5"}));
  // Rounded to the nearest frame: 3 of 4 are f1, f3 (1.5 rounded up) and f4.
  ho.max_frames = 3;
  EXPECT_EQ(check_handedness({frames.data(), 4}, {huge.data(), 4}, 2, o, ho).frames,
            (std::vector<std::string>{"f1", "f3", "f4"}));
  ho.max_frames = 1;
  EXPECT_EQ(check_handedness(frames, huge, 2, o, ho).frames, std::vector<std::string>{"f1"});
  ho.max_frames = 9;
  EXPECT_EQ(check_handedness(frames, huge, 2, o, ho).frames.size(), 5u);
  ho.max_frames = 0;
  const HandednessCheck off = check_handedness(frames, huge, 2, o, ho);
  EXPECT_FALSE(off.ran);
  EXPECT_TRUE(off.frames.empty());
  EXPECT_EQ(handedness_warning(off), "");
  EXPECT_EQ(handedness_check_line(off), "");
  EXPECT_EQ(
      handedness_check_line(c).rfind("handedness check: the left hand's initializer energy is ", 0),
      0u)
      << handedness_check_line(c);
  EXPECT_NE(handedness_check_line(c).find(" of the right's on 3 frame(s)"), std::string::npos);
  EXPECT_FALSE(check_handedness(std::span<const LoadedFrame>(), {}, 2, o).ran);

  testing_support::expect_error(
      [&] {
        check_handedness(frames, {huge.data(), 4}, 2, o);
      },
      "handedness check", {"one initializer energy per frame", "4", "5"});
  frames[3].camera.handedness = Handedness::kLeft;
  testing_support::expect_error([&] { check_handedness(frames, huge, 2, o); }, "f4",
                                {"left hand", "f1's the right"});
}

TEST(PoseInit, DeterministicForASeed) {
  const HandModel model = HandModel::load_default(5);
  const LoadedFrame f = rendered_frame(model, facing_pose(model, 10.0));
  PoseInitOptions o = light_init_options();
  o.digit_rounds = 1;
  o.digit_prior_samples = 2;
  o.global_rounds = 2;
  o.global_branches = 1;
  o.global_samples = 4;
  const Pose a = initialize_pose(f, model, model.mean_shape(), o);
  const Pose b = initialize_pose(f, model, model.mean_shape(), o);
  EXPECT_EQ(a, b);
  // And the seed is used: another one searches other hypotheses.
  o.seed += 1;
  EXPECT_NE(initialize_pose(f, model, model.mean_shape(), o), a);
}

// Restarts keep the best of independent searches: restart 0 is the single run itself, so the
// result is never worse than one run, and it is the better of the two seeds' runs.
TEST(PoseInit, RestartsKeepTheBestRun) {
  const HandModel model = HandModel::load_default(5);
  const LoadedFrame f = rendered_frame(model, facing_pose(model, 10.0));
  PoseInitOptions o = light_init_options();
  o.digit_rounds = 0;
  o.global_rounds = 0;
  // A seed whose second restart beats its first, so keeping restart 0 would fail here.
  o.seed = 3;
  PoseInitReport one, other, both;
  const Pose a = initialize_pose(f, model, model.mean_shape(), o, &one);
  PoseInitOptions o2 = o;
  o2.seed = o.seed + 1000003;
  const Pose b = initialize_pose(f, model, model.mean_shape(), o2, &other);
  ASSERT_LT(other.energy, one.energy);
  o.restarts = 2;
  const Pose c = initialize_pose(f, model, model.mean_shape(), o, &both);
  EXPECT_EQ(both.energy, std::min(one.energy, other.energy));
  EXPECT_EQ(c, one.energy <= other.energy ? a : b);
  EXPECT_EQ(both.hypotheses_rendered, one.hypotheses_rendered + other.hypotheses_rendered);
  o.restarts = 0;
  EXPECT_THROW(initialize_pose(f, model, model.mean_shape(), o), Error);
}

// Mask pixels without depth (a sensor that drops the silhouette's edge) are missing hand in the
// tile the initializer scores in, as in the calibration's tile: the energy the initializer
// reports is the calibration tile's energy of the pose it returns.
TEST(PoseInit, ScoresInTheTileCalibrationSees) {
  const HandModel model = HandModel::load_default(5);
  LoadedFrame f = rendered_frame(model, facing_pose(model, 0.0));
  const int W = f.camera.width, H = f.camera.height;
  const LabelImage& m = *f.mask;
  long dropped = 0;
  for (int v = 1; v + 1 < H; ++v)
    for (int u = 1; u + 1 < W; ++u) {
      const size_t i = size_t(v) * W + u;
      if (m.label[i] && (!m.label[i - 1] || !m.label[i + 1] || !m.label[i - W] || !m.label[i + W]))
        f.depth.depth[i] = 0, ++dropped;
    }
  ASSERT_GT(dropped, 200);
  PoseInitOptions o;
  o.rounds = 2;
  o.digit_rounds = 0;
  o.global_rounds = 0;
  o.lm_iterations = 5;
  PoseInitReport rep;
  const Pose p = initialize_pose(f, model, model.mean_shape(), o, &rep);
  LoadedFrame g = f;
  g.initial_pose = p;
  const CalibrationFrame tile = prepare_calibration_frame(g, o.tile);
  const TileRenderer tr(model.triangles(), {}, o.tile, o.tile);
  const double golden =
      golden_energy(tile.observed, tr.render(model.upsilon(p, model.mean_shape()), tile.camera));
  EXPECT_NEAR(rep.golden, golden, 1e-9 * golden);
  // Without the LM (refine = 0) the report's golden part is still the winner's, not 0.
  o.refine = 0;
  const Pose q = initialize_pose(f, model, model.mean_shape(), o, &rep);
  g.initial_pose = q;
  const CalibrationFrame tile_q = prepare_calibration_frame(g, o.tile);
  const double golden_q = golden_energy(
      tile_q.observed, tr.render(model.upsilon(q, model.mean_shape()), tile_q.camera));
  EXPECT_NEAR(rep.golden, golden_q, 1e-9 * golden_q);
  // With another truncation the initializer scores that energy (personalize() passes the
  // calibration's, so its steps compare one energy).
  o.golden.truncation = 0.02;
  const Pose t = initialize_pose(f, model, model.mean_shape(), o, &rep);
  g.initial_pose = t;
  const CalibrationFrame tile_t = prepare_calibration_frame(g, o.tile);
  const double golden_t = golden_energy(
      tile_t.observed, tr.render(model.upsilon(t, model.mean_shape()), tile_t.camera), o.golden);
  EXPECT_NEAR(rep.golden, golden_t, 1e-9 * golden_t);
  EXPECT_GT(std::abs(golden_t -
                     golden_energy(tile_t.observed,
                                   tr.render(model.upsilon(t, model.mean_shape()), tile_t.camera))),
            1e-3 * golden_t);
}

// A library caller's empty frame set is an error, not a crash on frames.front().
TEST(RealEval, EmptyFrameSetIsAClearError) {
  FrameSet empty;
  empty.source = "nothing.json";
  try {
    evaluate_real_frames(empty);
    FAIL() << "expected glove::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("nothing.json: no frames"), std::string::npos) << e.what();
  }
}

TEST(PoseInit, EmptyFrameIsAClearError) {
  const HandModel model = HandModel::load_default(5);
  LoadedFrame f = rendered_frame(model, facing_pose(model, 0.0));
  std::fill(f.mask->label.begin(), f.mask->label.end(), 0);
  f.mask_path = "empty-mask.png";
  try {
    initialize_pose(f, model, model.mean_shape());
    FAIL() << "expected glove::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("empty-mask.png"), std::string::npos) << e.what();
  }
}

// A mask of a few pixels: the mask, which says where the hand is, is named, not the depth.
TEST(PoseInit, ATinyMaskIsTheMasksFault) {
  const HandModel model = HandModel::load_default(5);
  LoadedFrame f = rendered_frame(model, facing_pose(model, 0.0));
  f.depth_path = "depth.png";
  f.mask_path = "tiny-mask.png";
  long kept = 0;
  for (size_t i = 0; i < f.mask->label.size(); ++i)
    if (f.mask->label[i] && kept++ >= 5) f.mask->label[i] = 0;
  testing_support::expect_error([&] { initialize_pose(f, model, model.mean_shape()); },
                                "tiny-mask.png", {"marks 5 hand pixels", "at least 20"});
}

TEST(PoseInit, HadjustFrameOneSilhouette) {
  const std::string& dir = testing_support::kHadjustDir;
  if (const std::string why = testing_support::hadjust_absent(); !why.empty()) GTEST_SKIP() << why;
  FrameSet set = load_frames(dir);
  const LoadedFrame& f = set.frames.front();
  const HandModel model = HandModel::load_default(5);
  PoseInitReport rep;
  PoseInitOptions o;  // a lighter global search, as in RecoversGlobalPoseOfRenderedHand
  o.global_branches = 1;
  o.global_rounds = 4;
  LoadedFrame posed = f;
  posed.initial_pose = initialize_pose(f, model, model.mean_shape(), o, &rep);
  // Measured at the frame's own resolution, against the mask as given.
  const PreparedImage im = prepare_image(posed, o.preparation);
  const TileRenderer r(model.triangles(), {}, im.camera.width, im.camera.height);
  const FitMetrics m =
      fit_metrics(f.name, im.observed, im.mask,
                  r.render(model.upsilon(*posed.initial_pose, model.mean_shape()), im.camera));
  std::printf("hadjust %s: IoU %.3f, depth MAE %.2f mm, energy %.3g, %.2f s\n", f.name.c_str(),
              m.iou, m.depth_mae_mm, rep.energy, rep.seconds);
  EXPECT_GE(m.iou, 0.80);
}

// A 12 x 8 frame drawn by hand: the model's palm covers free space, its index misses a mask pixel
// next to it, a mask pixel far from the model has no part, one model pixel is over unknown, and a
// thumb pixel lies over free space away from the mask's edge.
// Four pixels: one hit in the mask (2 mm deep), one mask pixel missed, the model over an unknown
// pixel and a free pixel nobody covers. The IoU counts the unknown pixel against the model,
// IoU* leaves it out, and the depth MAE is in millimetres.
// A LoadedFrame a program built by hand is checked before anything indexes it
// (check_loaded_frame): a camera of another size than the depth image, a short buffer, a NaN
// depth, a mask of another size, a NaN start pose, a NaN focal length. Each is a glove::Error
// naming the frame; the size mismatch had corrupted the heap in initialize_pose.
TEST(PoseInit, AHandBuiltFrameIsCheckedBeforeItIsRead) {
  const HandModel model = HandModel::load_default(5);
  const LoadedFrame good = rendered_frame(model, facing_pose(model, 0.0));
  const auto refused = [&](const LoadedFrame& f, const std::vector<std::string>& parts) {
    SCOPED_TRACE(parts.front());
    PoseInitOptions o;
    o.tile = 32;
    testing_support::expect_error([&] { initialize_pose(f, model, model.mean_shape(), o); },
                                  f.name + parts.front(), {parts.begin() + 1, parts.end()});
    testing_support::expect_error([&] { initialization_mask(f); }, f.name + parts.front(), {});
    testing_support::expect_error([&] { prepare_image(f); }, f.name + parts.front(), {});
  };
  LoadedFrame f = good;
  f.camera.width = 640, f.camera.height = 480;
  refused(f, {" (depth image, against its intrinsics)", "is 320x240, expected 640x480"});
  f = good;
  f.depth.depth.resize(100);
  refused(f, {" (depth image, against its intrinsics)", "holds 100 values, not the 76800"});
  f = good;
  f.depth.at(7, 5) = std::numeric_limits<float>::quiet_NaN();
  refused(f, {" (depth image, against its intrinsics)", "pixel (7, 5) is nan"});
  f = good;
  f.mask = LabelImage(160, 120);
  refused(f, {" (mask, against its intrinsics)", "is 160x120, expected 320x240"});
  f = good;
  f.initial_pose = facing_pose(model, 0.0);
  (*f.initial_pose)[kRotY] = std::numeric_limits<double>::infinity();
  refused(f, {" (initial pose)", "global_ry is infinite"});
  f = good;
  f.camera.fx = std::numeric_limits<double>::quiet_NaN();
  refused(f, {" (intrinsics)", "fx = nan", "finite and positive"});
  EXPECT_NO_THROW(check_loaded_frame(good));
}

TEST(RealEval, FitMetricsOfFourPixels) {
  DepthImage obs(4, 1), rendered(4, 1);
  LabelImage mask(4, 1);
  mask.label = {kMaskHand, kMaskHand, 0, 0};
  obs.depth = {0.500f, 0.500f, 0.0f, kBackgroundDepth};
  rendered.depth = {0.502f, kBackgroundDepth, 0.5f, kBackgroundDepth};
  const FitMetrics m = fit_metrics("four", obs, mask, rendered);
  EXPECT_NEAR(m.iou, 1.0 / 3, 1e-12);
  EXPECT_NEAR(m.iou_known, 1.0 / 2, 1e-12);
  EXPECT_EQ(m.depth_pixels, 1);
  EXPECT_NEAR(m.depth_mae_mm, 2.0, 1e-3);
}

// Frames of both hands cannot share one shape: refused before any work, naming the frame.
TEST(RealEval, FramesOfBothHandsAreRefused) {
  FrameSet set;
  set.source = "both.json";
  LoadedFrame a, b;
  a.name = "frame 1", b.name = "frame 2";
  b.camera.handedness = Handedness::kLeft;
  set.frames = {a, b};
  testing_support::expect_error([&] { evaluate_real_frames(set, {}); }, "both.json",
                                {"frame 2", "different hand"});
}

TEST(RealEval, SilhouetteErrorPartsNameTheParts) {
  const int W = 12, H = 8;
  DepthImage obs(W, H), rendered(W, H);
  LabelImage mask(W, H), labels(W, H);
  std::fill(obs.depth.begin(), obs.depth.end(), kBackgroundDepth);
  std::fill(rendered.depth.begin(), rendered.depth.end(), kBackgroundDepth);
  auto at = [&](int x, int y) { return y * W + x; };
  auto model = [&](int x, int y, HandPart p) {
    rendered.depth[at(x, y)] = 0.5f;
    labels.label[at(x, y)] = std::uint8_t(p);
  };
  auto hand = [&](int x, int y) { mask.label[at(x, y)] = 255, obs.depth[at(x, y)] = 0.5f; };
  // Agreement: a 2 x 2 palm block and an index pixel.
  for (int y = 2; y < 4; ++y)
    for (int x = 2; x < 4; ++x) hand(x, y), model(x, y, HandPart::kPalm);
  hand(5, 2), model(5, 2, HandPart::kIndex);
  model(1, 2, HandPart::kPalm), model(1, 3, HandPart::kPalm);  // palm over free space
  hand(6, 2);                                                  // missed, next to the index
  hand(11, 7);                                                 // missed, far from everything
  model(2, 4, HandPart::kForearm), obs.depth[at(2, 4)] = 0;    // over an unknown pixel
  model(9, 0, HandPart::kThumb);  // over free space, no mask pixel among its 8 neighbours
  const SilhouetteErrorParts e =
      silhouette_error_parts("hand-drawn", obs, mask, rendered, labels, 3);
  EXPECT_EQ(e.model_only[int(HandPart::kPalm)], 2);
  EXPECT_EQ(e.mask_only[int(HandPart::kIndex)], 1);
  EXPECT_EQ(e.mask_only[0], 1);
  EXPECT_EQ(e.model_only[int(HandPart::kThumb)], 1);
  EXPECT_EQ(e.model_over_unknown, 1);
  long total = 0;
  for (int k = 0; k < kNumHandParts; ++k) total += e.model_only[k] + e.mask_only[k];
  EXPECT_EQ(total, 5);
  // All but the thumb pixel touch the mask's edge; the lone mask pixel in the corner touches
  // its own edge (and the image's).
  EXPECT_EQ(e.at_mask_edge, 5);
  // The counts are exactly the pixels the IoU holds against the model.
  const FitMetrics m = fit_metrics("hand-drawn", obs, mask, rendered);
  EXPECT_NEAR(m.iou, 5.0 / (5 + 5 + 1), 1e-12);
  // The largest patch of one kind: the two palm pixels over free space (the unknown pixel
  // diagonally below them is another kind); without them the union loses two.
  EXPECT_EQ(e.largest_patch.pixels, 2);
  EXPECT_EQ(e.largest_patch.kind, SilhouetteErrorParts::Kind::kModelOverFree);
  EXPECT_EQ(e.largest_patch.x0, 1);
  EXPECT_EQ(e.largest_patch.x1, 1);
  EXPECT_EQ(e.largest_patch.y0, 2);
  EXPECT_EQ(e.largest_patch.y1, 3);
  EXPECT_NEAR(e.iou_without_largest_patch, 5.0 / 9, 1e-12);
  labels.width = 5;
  EXPECT_THROW(silhouette_error_parts("hand-drawn", obs, mask, rendered, labels), Error);
}

// A crack of missing depth across the mask (an occlusion edge's dropout, open to the outside) is
// one patch however thin; a block the model misses is another kind, and would join the
// intersection.
TEST(RealEval, TheLargestErrorPatchIsFoundWhateverItsShape) {
  const int W = 20, H = 12;
  DepthImage obs(W, H), rendered(W, H);
  LabelImage mask(W, H), labels(W, H);
  std::fill(obs.depth.begin(), obs.depth.end(), kBackgroundDepth);
  std::fill(rendered.depth.begin(), rendered.depth.end(), kBackgroundDepth);
  auto at = [&](int x, int y) { return y * W + x; };
  for (int y = 1; y < 11; ++y)
    for (int x = 1; x < 19; ++x) {
      mask.label[at(x, y)] = 255, obs.depth[at(x, y)] = 0.5f;
      rendered.depth[at(x, y)] = 0.5f, labels.label[at(x, y)] = std::uint8_t(HandPart::kPalm);
    }
  // The crack: a diagonal line of 9 pixels from the mask's top edge, 8-connected only.
  for (int k = 0; k < 9; ++k)
    mask.label[at(4 + k, 1 + k)] = 0, obs.depth[at(4 + k, 1 + k)] = kBackgroundDepth;
  // A 2 x 3 block the model misses, smaller than the crack.
  for (int y = 2; y < 4; ++y)
    for (int x = 15; x < 18; ++x) rendered.depth[at(x, y)] = kBackgroundDepth;
  SilhouetteErrorParts e = silhouette_error_parts("crack", obs, mask, rendered, labels);
  const long inter = 18 * 10 - 9 - 6, uni = 18 * 10;
  EXPECT_NEAR(fit_metrics("crack", obs, mask, rendered).iou, double(inter) / uni, 1e-12);
  EXPECT_EQ(e.largest_patch.pixels, 9);
  EXPECT_EQ(e.largest_patch.kind, SilhouetteErrorParts::Kind::kModelOverFree);
  EXPECT_EQ(e.largest_patch.x0, 4);
  EXPECT_EQ(e.largest_patch.x1, 12);
  EXPECT_EQ(e.largest_patch.y0, 1);
  EXPECT_EQ(e.largest_patch.y1, 9);
  EXPECT_NEAR(e.iou_without_largest_patch, double(inter) / (uni - 9), 1e-12);
  EXPECT_STREQ(patch_kind_name(e.largest_patch.kind), "model over free space");
  // A larger missed block (4 x 3) wins, and would count as covered.
  for (int y = 6; y < 10; ++y)
    for (int x = 14; x < 17; ++x) rendered.depth[at(x, y)] = kBackgroundDepth;
  e = silhouette_error_parts("crack", obs, mask, rendered, labels);
  EXPECT_EQ(e.largest_patch.pixels, 12);
  EXPECT_EQ(e.largest_patch.kind, SilhouetteErrorParts::Kind::kMaskMissed);
  EXPECT_NEAR(e.iou_without_largest_patch, double(inter - 12 + 12) / uni, 1e-12);
  EXPECT_STREQ(patch_kind_name(e.largest_patch.kind), "mask missed");
  // No error at all: no patch.
  const SilhouetteErrorParts none = silhouette_error_parts(
      "same", obs, mask,
      [&] {
        DepthImage same = rendered;
        for (int i = 0; i < W * H; ++i) same.depth[i] = mask.label[i] ? 0.5f : kBackgroundDepth;
        return same;
      }(),
      labels);
  EXPECT_EQ(none.largest_patch.pixels, 0);
  EXPECT_STREQ(patch_kind_name(none.largest_patch.kind), "none");
  EXPECT_NEAR(none.iou_without_largest_patch, 1.0, 1e-12);
}

}  // namespace
}  // namespace glove
