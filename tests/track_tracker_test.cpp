// The tracker on a short synthetic sequence, the sequence generator itself, and the model file.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "io/model_file.h"
#include "tests/test_support.h"
#include "track/synthetic_sequence.h"
#include "track/tracker.h"
#include "track/tracking_experiment.h"

namespace glove {
namespace {

SyntheticSequence short_sequence(const HandModel& model, int frames, std::uint64_t seed) {
  SyntheticSequenceOptions o;
  o.frames = frames;
  o.seed = seed;
  return make_synthetic_sequence(model, PosePrior::default_prior(), o);
}

double mean_joint_error(const HandModel& m, const Pose& a, const Pose& b,
                        const Eigen::VectorXd& beta) {
  return (m.posed_joints(a, beta) - m.posed_joints(b, beta)).colwise().norm().mean();
}

TEST(SyntheticSequence, DeterministicWithMarkersOnTheSurfaceAndAWall) {
  const HandModel model = HandModel::load_default(5);
  const SyntheticSequence a = short_sequence(model, 3, 4), b = short_sequence(model, 3, 4);
  ASSERT_EQ(a.frames.size(), 3u);
  EXPECT_EQ(a.frames[2].depth.depth, b.frames[2].depth.depth);
  EXPECT_EQ(a.beta_gt, b.beta_gt);
  ASSERT_EQ(a.marker_names.size(), 10u);
  const MarkerDefinition def = default_marker_definition(model);
  const Eigen::Matrix3Xd posed = model.posed_coarse(a.poses_gt[1], a.beta_gt);
  for (int t = 0; t < 10; ++t)
    EXPECT_LT((a.markers_gt[1].col(t) - posed.col(def.vertices[t])).norm(), 1e-12);
  // Mask = labelled pixels; off the hand the wall's depth, on it the hand's.
  long hand = 0;
  for (size_t p = 0; p < a.labels_gt[0].label.size(); ++p) {
    const bool in = a.labels_gt[0].label[p] != 0;
    EXPECT_EQ(a.frames[0].mask->label[p] != 0, in);
    const float z = a.frames[0].depth.depth[p];
    if (!in) {
      EXPECT_FLOAT_EQ(z, 1.0f);
    } else {
      EXPECT_TRUE(z == 0 || (z > 0.3f && z < 0.8f));
    }
    hand += in;
  }
  EXPECT_GT(hand, 1500);  // ~100 px tall hand at 320 x 240
  // Consecutive frames move a little, not a lot (smooth motion).
  EXPECT_LT(mean_joint_error(model, a.poses_gt[0], a.poses_gt[1], a.beta_gt), 0.01);
}

// Started at the first frame's true pose, the tracker with the true shape follows the sequence.
TEST(Tracker, FollowsASmoothSequenceWithTheTrueShape) {
  const HandModel model = HandModel::load_default(5);
  SyntheticSequence seq = short_sequence(model, 6, 7);
  seq.frames[0].initial_pose = seq.poses_gt[0];
  TrackerOptions o;
  o.tile = 64;
  o.max_iterations = 10;
  const auto t0 = std::chrono::steady_clock::now();
  const TrackingResult r =
      track_sequence(model, seq.beta_gt, seq.frames, PosePrior::default_prior(), o);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.frames.size(), 6u);
  for (size_t f = 0; f < 6; ++f) {
    EXPECT_FALSE(r.frames[f].initialized) << f;
    const double err = mean_joint_error(model, r.frames[f].pose, seq.poses_gt[f], seq.beta_gt);
    EXPECT_LT(err, 0.006) << "frame " << f;
    // Against a tracker that never moves: holding frame 0's pose is 6.5-10 mm off by frames
    // 3-5 (the tracker at this 64 px tile: 3.3-4.4 mm).
    if (f >= 3) {
      const double frozen = mean_joint_error(model, seq.poses_gt[0], seq.poses_gt[f], seq.beta_gt);
      EXPECT_LT(err, 0.6 * frozen) << "frame " << f;
    }
    EXPECT_GT(r.frames[f].iterations, 0);
  }
  // The time is the tracking's own: positive, within the call's wall time, and the rate is
  // frames over it (not, say, over the iterations).
  EXPECT_GT(r.seconds, 0);
  EXPECT_LE(r.seconds, wall);
  EXPECT_DOUBLE_EQ(r.frames_per_second(), 6 / r.seconds);
  // The marker evaluation takes the tracked frames as they are: the same as from their poses.
  std::vector<Pose> poses;
  for (const TrackedFrame& f : r.frames) poses.push_back(f.pose);
  const MarkerEvaluation from_frames =
      evaluate_markers(model, seq.beta_gt, r.frames, seq.markers_gt, 0.5);
  const MarkerEvaluation from_poses =
      evaluate_markers(model, seq.beta_gt, poses, seq.markers_gt, 0.5);
  EXPECT_EQ(from_frames.fitted_frames, from_poses.fitted_frames);
  EXPECT_EQ(from_frames.errors.mean_m, from_poses.errors.mean_m);
  EXPECT_GT(from_frames.errors.mean_m, 0.0);
  // Without the tiles kept: the same track, the tiles seen by the callback and dropped after.
  o.keep_tiles = false;
  int seen = 0;
  const TrackingResult lean = track_sequence(
      model, seq.beta_gt, seq.frames, PosePrior::default_prior(), o,
      [&](int, const TrackedFrame& f) { seen += f.tile.observed.depth.empty() ? 0 : 1; });
  EXPECT_EQ(seen, 6);
  for (size_t f = 0; f < 6; ++f) {
    EXPECT_EQ(lean.frames[f].pose, r.frames[f].pose) << f;
    EXPECT_TRUE(lean.frames[f].tile.observed.depth.empty()) << f;
    EXPECT_EQ(r.frames[f].tile.observed.depth.size(), 64u * 64u) << f;
  }
}

// Options the tracker cannot run as documented are refused by name when it is made: a NaN
// factor would have turned its lost and suspect tests off without a word.
TEST(Tracker, RefusesOptionsItCannotRunAsDocumented) {
  const HandModel model = HandModel::load_default(5);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto refused = [&](auto set, std::vector<std::string> words,
                           const std::string& subject = "tracker") {
    TrackerOptions o;
    set(o);
    testing_support::expect_error(
        [&] { Tracker(model, model.mean_shape(), PosePrior::default_prior(), o); }, subject, words);
  };
  refused([&](auto& o) { o.lost_factor = nan; }, {"TrackerOptions::lost_factor is nan"});
  refused([&](auto& o) { o.refine_factor = nan; }, {"TrackerOptions::refine_factor is nan"});
  refused([](auto& o) { o.lost_window = 0; }, {"TrackerOptions::lost_window is 0, not in 1.."});
  refused([](auto& o) { o.tile = 4; }, {"TrackerOptions::tile is 4, not in 8..8192"});
  refused([](auto& o) { o.max_iterations = 0; }, {"TrackerOptions::max_iterations is 0"});
  refused([](auto& o) { o.lost_floor = -1; }, {"TrackerOptions::lost_floor is -1"});
  refused([](auto& o) { o.refinement.restarts = 0; }, {"PoseInitOptions::restarts is 0"},
          "tracker (TrackerOptions::refinement)");
  refused([](auto& o) { o.init.tile = 1; }, {"PoseInitOptions::tile is 1"},
          "tracker (TrackerOptions::init)");
  refused([](auto& o) { o.init.golden.truncation = 0.05; },
          {"TrackerOptions::init.golden.truncation is 0.05: not refinement.golden.truncation"});
  // One truncation for all three (the fit takes the refinement's): fine.
  TrackerOptions tau;
  tau.init.golden.truncation = tau.refinement.golden.truncation = 0.05;
  EXPECT_NO_THROW(check_options(tau));
  // Off is a factor <= 0, not a NaN: these are fine.
  TrackerOptions off;
  off.lost_factor = 0;
  off.refine_factor = -1;
  EXPECT_NO_THROW(check_options(off));
}

// The tracker refuses a frame of the other hand (the mirror image would track it plausibly and
// wrongly) and a frame check_loaded_frame refuses, naming the frame; track_sequence refuses no
// frames.
TEST(Tracker, RefusesAFrameOfTheOtherHandOrABrokenFrame) {
  const HandModel left = HandModel::load_default(5, Handedness::kLeft);
  const HandModel right = HandModel::load_default(5);
  const SyntheticSequence seq = short_sequence(right, 1, 5);
  Tracker t(left, left.mean_shape(), PosePrior::default_prior());
  const std::string name = seq.frames[0].name;
  testing_support::expect_error([&] { t.step(seq.frames[0]); }, name,
                                {"shows the right hand", "Handedness::kRight"});
  Tracker r(right, right.mean_shape(), PosePrior::default_prior());
  LoadedFrame broken = seq.frames[0];
  broken.camera.width = 640;
  testing_support::expect_error([&] { r.step(broken); },
                                name + " (depth image, against its intrinsics)",
                                {"is 320x240, expected 640x240"});
  testing_support::expect_error(
      [&] { track_sequence(right, right.mean_shape(), {}, PosePrior::default_prior()); },
      "tracking", {"no frames to track"});
  Eigen::VectorXd nan_beta = right.mean_shape();
  nan_beta[0] = std::numeric_limits<double>::quiet_NaN();
  testing_support::expect_error([&] { Tracker(right, nan_beta, PosePrior::default_prior()); },
                                "tracker", {"beta has a NaN or infinite entry"});
}

TEST(Tracker, ReinitializesWhenTheTrackIsLost) {
  const HandModel model = HandModel::load_default(5);
  SyntheticSequence seq = short_sequence(model, 2, 8);
  TrackerOptions o;
  o.tile = 64;
  o.max_iterations = 8;
  o.init.rounds = 4;
  o.init.refine = 1;
  o.init.lm_iterations = 10;
  o.init.global_rounds = 2;
  o.init.global_branches = 1;
  Tracker tracker(model, seq.beta_gt, PosePrior::default_prior(), o);
  LoadedFrame first = seq.frames[0];
  first.initial_pose = seq.poses_gt[0];
  const TrackedFrame a = tracker.step(first);
  EXPECT_FALSE(a.lost);
  // The same frame shifted 12 cm sideways in the image: far outside the last pose's reach.
  LoadedFrame moved = seq.frames[0];
  testing_support::shift_frame_right(moved, 70, 1.0f);
  const TrackedFrame b = tracker.step(moved);
  EXPECT_TRUE(b.lost);
  EXPECT_EQ(b.reference_golden, a.golden);  // the window holds one frame; kept after the re-init
  // Against the same two frames tracked without the re-initialization (lost_factor 0): the
  // frame-to-frame fit from the last pose stays lost, the re-initialized one finds the hand.
  TrackerOptions never = o;
  never.lost_factor = 0;
  Tracker stays(model, seq.beta_gt, PosePrior::default_prior(), never);
  stays.step(first);
  const TrackedFrame lost = stays.step(moved);
  EXPECT_FALSE(lost.lost);
  EXPECT_LT(b.golden, 0.25 * lost.golden) << "lost: " << lost.golden << ", first: " << a.golden;
  EXPECT_LT(b.golden, 4 * a.golden + 2e-5);
  EXPECT_THROW(Tracker(model, Eigen::VectorXd::Ones(3), PosePrior::default_prior(), o), Error);
}

// Seven frames whose hand depth carries noise of 0-12 mm in no order, so that their energies are
// not in order either; the first frame starts from its true pose.
SyntheticSequence noisy_sequence(const HandModel& model) {
  SyntheticSequence seq = short_sequence(model, 7, 11);
  const double noise_mm[] = {0, 12, 9, 1, 2, 3, 6};
  std::mt19937_64 rng(5);
  for (size_t f = 0; f < seq.frames.size(); ++f) {
    std::normal_distribution<float> n(0.f, float(noise_mm[f] * 1e-3));
    LoadedFrame& fr = seq.frames[f];
    for (size_t p = 0; p < fr.depth.depth.size(); ++p)
      if (fr.mask->label[p] && fr.depth.depth[p] > 0) fr.depth.depth[p] += n(rng);  // not the wall
  }
  seq.frames[0].initial_pose = seq.poses_gt[0];
  return seq;
}

// The suspect and lost tests compare each frame with the median E_gold of the last lost_window
// frames: every frame's reference is that median (the upper one of an even count) of the frames
// before it, the window trimmed to its length. The frames' depth carries noise of changing
// amplitude so that the energies are not in order: the median differs somewhere from the
// window's first, from the median of the untrimmed history and from that of a window one frame
// longer (checked, so the test cannot pass vacuously).
TEST(Tracker, JudgesEachFrameAgainstTheMedianOfItsWindow) {
  const HandModel model = HandModel::load_default(5);
  const SyntheticSequence seq = noisy_sequence(model);
  TrackerOptions o;
  o.tile = 64;
  o.max_iterations = 3;
  o.refine_factor = 0;  // neither test acts: the track and its energies stay the plain fit's
  o.lost_factor = 0;
  o.refine_every = 0;
  o.lost_window = 3;
  const TrackingResult r =
      track_sequence(model, seq.beta_gt, seq.frames, PosePrior::default_prior(), o);
  ASSERT_EQ(r.frames.size(), 7u);
  EXPECT_EQ(r.frames[0].reference_golden, 0);
  auto upper_median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  bool median_not_first = false, trimmed_differs = false, longer_differs = false;
  for (size_t f = 1; f < r.frames.size(); ++f) {
    ASSERT_FALSE(r.frames[f].initialized) << f;
    std::vector<double> before;
    for (size_t g = 0; g < f; ++g) before.push_back(r.frames[g].golden);
    auto last = [&](size_t n) {
      return std::vector<double>(before.end() - std::min(n, before.size()), before.end());
    };
    const double m = upper_median(last(3));
    EXPECT_EQ(r.frames[f].reference_golden, m) << "frame " << f;
    median_not_first |= m != last(3).front();
    trimmed_differs |= m != upper_median(before);
    longer_differs |= m != upper_median(last(4));
  }
  EXPECT_TRUE(median_not_first && trimmed_differs && longer_differs)
      << "the energies do not tell the window's median from its first, from the untrimmed "
         "median or from a longer window's";
}

// Before tracking, check_tracking_inputs reports how much of the hand consecutive frames share:
// most of it along a sequence, all of it for a repeated frame, none for a frame moved past the
// hand's width, and NaN for frames of another size.
TEST(Tracker, InputCheckReportsHowMuchOfTheHandConsecutiveFramesShare) {
  const HandModel model = HandModel::load_default(5);
  const SyntheticSequence seq = short_sequence(model, 2, 12);
  LoadedFrame moved = seq.frames[1];
  const auto [first, last] = testing_support::mask_columns(*moved.mask);
  const int shift = last - first + 5;
  ASSERT_LT(last + shift, moved.depth.width - 5) << "the moved hand must stay in the image";
  testing_support::shift_frame_right(moved, shift, 1.0f);
  SyntheticSequenceOptions small_o;
  small_o.frames = 1;
  small_o.seed = 12;
  small_o.sensor = {160, 120, 143.63, 143.63, 79.5, 59.5, 0.001, Handedness::kRight};
  const LoadedFrame small =
      make_synthetic_sequence(model, PosePrior::default_prior(), small_o).frames[0];
  const std::vector<LoadedFrame> frames = {seq.frames[0], seq.frames[1], seq.frames[1], moved,
                                           small};
  TrackerOptions o;
  o.tile = 32;
  const TrackingInputReport r =
      check_tracking_inputs(model, seq.beta_gt, frames, o, "a test's frames");
  ASSERT_EQ(r.consecutive_mask_iou.size(), 4u);
  EXPECT_GT(r.consecutive_mask_iou[0], 0.5);
  EXPECT_LT(r.consecutive_mask_iou[0], 1.0);
  EXPECT_EQ(r.consecutive_mask_iou[1], 1.0);
  EXPECT_EQ(r.consecutive_mask_iou[2], 0.0);
  EXPECT_TRUE(std::isnan(r.consecutive_mask_iou[3]));
  EXPECT_TRUE(check_tracking_inputs(model, seq.beta_gt, std::span(frames.data(), 1), o, "one")
                  .consecutive_mask_iou.empty());
}

// The not-a-sequence rule on made-up overlaps: it counts the pairs tracked frame to frame (not
// into a frame with a manifest pose, not of two sizes, not without temporal coherence), warns
// when more than half of them are below kSequenceMaskIou, and names the lowest.
TEST(Tracker, NotASequenceWarningCountsThePairsTrackedFrameToFrame) {
  std::vector<LoadedFrame> frames(5);
  for (size_t i = 0; i < frames.size(); ++i) frames[i].name = std::string(1, char('a' + i));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto warning = [&](std::vector<double> iou, bool temporal = true) {
    TrackingInputReport r;
    r.consecutive_mask_iou = std::move(iou);
    return not_a_sequence_warning(frames, r, temporal);
  };
  EXPECT_EQ(warning({0.9, 0.3, 0.2, 0.8}), "");  // 2 of 4: half is not most
  const std::string w = warning({0.9, 0.3, 0.1, 0.2});
  EXPECT_EQ(w.rfind("3 of the 4 frames tracked from the previous frame's pose share less than "
                    "half of their hand pixels with it (mask IoU; lowest 0.10, c to d)",
                    0),
            0u)
      << w;
  EXPECT_NE(w.find("--independent"), std::string::npos);
  EXPECT_EQ(warning({0.9, 0.3, 0.1, 0.2}, false), "");  // --independent: nothing follows
  EXPECT_EQ(warning({0.9, 0.5, 0.5, 0.1}), "");         // 0.5 is not below
  // A pair of two sizes is not compared: 2 of 3, the lowest after it.
  EXPECT_EQ(warning({0.3, nan, 0.05, 0.7}).rfind("2 of the 3 frames", 0), 0u);
  EXPECT_NE(warning({0.3, nan, 0.05, 0.7}).find("lowest 0.05, c to d"), std::string::npos);
  // Frames c and d start from their manifest poses: the pairs into them do not count.
  frames[2].initial_pose = frames[3].initial_pose = rest_pose();
  EXPECT_EQ(warning({0.1, 0.2, 0.3, 0.9}), "");  // 1 of 2
  frames[2].initial_pose.reset();
  EXPECT_NE(warning({0.1, 0.2, 0.3, 0.9}).find("2 of the 3 frames"), std::string::npos);
  // Two frames: one pair, said in the singular.
  const std::vector<LoadedFrame> two(frames.begin(), frames.begin() + 2);
  TrackingInputReport one;
  one.consecutive_mask_iou = {0.2};
  EXPECT_EQ(not_a_sequence_warning(two, one, true)
                .rfind("1 of the 1 frame tracked from the previous frame's pose shares less than "
                       "half of its hand pixels",
                       0),
            0u);
  EXPECT_THROW(not_a_sequence_warning(frames, one, true), Error);  // 1 pair for 5 frames
  // The summary's figures: over the compared pairs, the upper median of an even count.
  TrackingInputReport r;
  r.consecutive_mask_iou = {0.9, 0.3, nan, 0.2, 0.8};
  EXPECT_EQ(r.min_iou(), 0.2);
  EXPECT_EQ(r.median_iou(), 0.8);
  r.consecutive_mask_iou = {nan};
  EXPECT_TRUE(std::isnan(r.min_iou()) && std::isnan(r.median_iou()));
}

// The suspect test's decision uses the reported median, not the last frame's energy: with a
// refinement that cannot move the pose (no digit search, no LM), a frame is refined exactly when
// its E_gold exceeds refine_factor × reference_golden, on the same noisy frames as above.
TEST(Tracker, TheSuspectTestComparesWithTheReportedMedian) {
  const HandModel model = HandModel::load_default(5);
  const SyntheticSequence seq = noisy_sequence(model);
  TrackerOptions o;
  o.tile = 64;
  o.max_iterations = 3;
  o.lost_factor = 0;
  o.refine_every = 0;
  o.lost_window = 3;
  o.lost_floor = 0;
  o.refine_factor = 1.0;  // refined when worse than the window's median
  o.refinement.digit_rounds = 0;
  o.refinement.lm_iterations = 0;
  const TrackingResult r =
      track_sequence(model, seq.beta_gt, seq.frames, PosePrior::default_prior(), o);
  bool median_differs_from_last = false, some_refined = false, some_not = false;
  for (size_t f = 1; f < r.frames.size(); ++f) {
    const TrackedFrame& t = r.frames[f];
    ASSERT_GT(t.reference_golden, 0) << f;
    EXPECT_EQ(t.refined, t.golden > t.reference_golden) << "frame " << f;
    median_differs_from_last |=
        (t.golden > t.reference_golden) != (t.golden > r.frames[f - 1].golden);
    (t.refined ? some_refined : some_not) = true;
  }
  EXPECT_TRUE(median_differs_from_last && some_refined && some_not)
      << "the energies do not tell the median from the last frame's";
}

// A cheap initializer for the tests below (one restart, few rounds, no global search).
PoseInitOptions cheap_init() {
  PoseInitOptions o;
  o.tile = 64;
  o.rounds = 1;
  o.refine = 1;
  o.lm_iterations = 5;
  o.digit_rounds = 0;
  o.global_rounds = 0;
  o.global_branches = 0;
  return o;
}

// Without temporal coherence (S1/S2) every frame is seeded by the initializer, not by the last
// pose, and an initialized frame is never judged against the frames before: not suspect, not
// lost, even with the two tests set to fire at any energy.
TEST(Tracker, WithoutTemporalCoherenceEveryFrameIsInitializedAndNeverFlagged) {
  const HandModel model = HandModel::load_default(5);
  const SyntheticSequence seq = short_sequence(model, 3, 9);
  TrackerOptions o;
  o.tile = 64;
  o.max_iterations = 4;
  o.temporal_coherence = false;
  o.init = cheap_init();
  o.refine_factor = 1e-9;
  o.lost_factor = 1e-9;
  o.lost_floor = 0;
  o.refine_every = 0;
  const TrackingResult r =
      track_sequence(model, seq.beta_gt, seq.frames, PosePrior::default_prior(), o);
  ASSERT_EQ(r.frames.size(), 3u);
  for (size_t f = 0; f < 3; ++f) {
    EXPECT_TRUE(r.frames[f].initialized) << f;
    EXPECT_FALSE(r.frames[f].refined) << f;
    EXPECT_FALSE(r.frames[f].lost) << f;
  }
}

// With both tests firing on every frame after the first, the refinement's and the
// re-initialization's results replace the frame-to-frame fit only when they lower its energy:
// no frame ends higher than the same frame tracked with both tests off (same start, same fit).
TEST(Tracker, ARefinementOrReinitializationIsKeptOnlyWhenItLowersTheEnergy) {
  const HandModel model = HandModel::load_default(5);
  SyntheticSequence seq = short_sequence(model, 3, 10);
  seq.frames[0].initial_pose = seq.poses_gt[0];
  TrackerOptions plain;
  plain.tile = 64;
  plain.max_iterations = 4;
  plain.init = cheap_init();
  plain.refine_factor = 0;
  plain.lost_factor = 0;
  plain.refine_every = 0;
  TrackerOptions eager = plain;
  eager.refine_factor = 1e-9;
  eager.lost_factor = 1e-9;
  eager.lost_floor = 0;
  const PosePrior& prior = PosePrior::default_prior();
  Tracker a(model, seq.beta_gt, prior, plain), b(model, seq.beta_gt, prior, eager);
  EXPECT_EQ(a.step(seq.frames[0]).golden, b.step(seq.frames[0]).golden);
  // Frame 1 starts from the same pose in both: frame 0's fit.
  const TrackedFrame fa = a.step(seq.frames[1]), fb = b.step(seq.frames[1]);
  EXPECT_FALSE(fa.refined || fa.lost);
  EXPECT_TRUE(fb.refined && fb.lost);
  EXPECT_LE(fb.golden + fb.prior, fa.golden + fa.prior);
}

// A track that starts with a finger bent the wrong way: the frame-to-frame LM has no gradient
// to unbend it (no overlap), the periodic refinement's digit search does.
TEST(Tracker, RefinementPullsBackAWronglyBentFinger) {
  const HandModel model = HandModel::load_default(5);
  const SyntheticSequence seq = short_sequence(model, 1, 9);
  const Pose& gt = seq.poses_gt[0];
  Pose start = gt;
  for (int slot : {kSlotProximalFlexion, kSlotMiddleFlexion, kSlotDistalFlexion})
    start[digit_param(kIndex, slot)] = gt[digit_param(kIndex, slot)] > 0.8 ? 0.0 : 1.4;
  start = project_pose(start);
  LoadedFrame first = seq.frames[0];
  first.initial_pose = start;
  auto index_error = [&](const Pose& p) {
    const Eigen::Matrix3Xd a = model.posed_joints(p, seq.beta_gt),
                           b = model.posed_joints(gt, seq.beta_gt);
    double worst = 0;
    for (int j = 0; j < a.cols(); ++j) worst = std::max(worst, (a.col(j) - b.col(j)).norm());
    return worst;
  };
  TrackerOptions o;
  o.tile = 128;
  o.refine_every = 0;
  o.refine_factor = 0;
  const TrackedFrame plain = Tracker(model, seq.beta_gt, PosePrior::default_prior(), o).step(first);
  o.refine_every = 1;
  const TrackedFrame refined =
      Tracker(model, seq.beta_gt, PosePrior::default_prior(), o).step(first);
  EXPECT_FALSE(plain.refined);
  EXPECT_TRUE(refined.refined);
  std::printf("worst joint error: LM only %.1f mm, with refinement %.1f mm (start %.1f mm)\n",
              1000 * index_error(plain.pose), 1000 * index_error(refined.pose),
              1000 * index_error(start));
  EXPECT_GT(index_error(plain.pose), 0.02);
  EXPECT_LT(index_error(refined.pose), 0.5 * index_error(plain.pose));
  EXPECT_LT(refined.golden + refined.prior, plain.golden + plain.prior);
  // Not periodic: the suspect test fires on a frame far worse than the one before.
  o.refine_every = 0;
  o.refine_factor = 1.5;
  Tracker tracker(model, seq.beta_gt, PosePrior::default_prior(), o);
  LoadedFrame good = seq.frames[0];
  good.initial_pose = gt;
  EXPECT_FALSE(tracker.step(good).refined);
  const TrackedFrame suspect = tracker.step(first);
  EXPECT_TRUE(suspect.refined);
  EXPECT_LT(index_error(suspect.pose), 0.5 * index_error(plain.pose));
}

// Options the experiment cannot run are refused before any subject is made, naming the field.
TEST(TrackingExperiment, RefusesOptionsItCannotRun) {
  const PosePrior& prior = PosePrior::default_prior();
  auto refused = [&](auto edit, const std::string& what) {
    SCOPED_TRACE(what);
    TrackingExperimentOptions o;
    edit(o);
    testing_support::expect_error([&] { run_tracking_experiment(prior, o); }, "tracking experiment",
                                  {what});
  };
  refused([](auto& o) { o.subjects = 0; }, "at least one subject");
  refused([](auto& o) { o.frames = 1; }, "at least two frames");
  refused([](auto& o) { o.calibration_frames = 0; }, "need calibration frames");
  refused([](auto& o) { o.calibration_rounds = 0; }, "calibration_rounds must be at least 1");
  refused([](auto& o) { o.calibration_tile = 0; }, "calibration_tile must be positive");
  refused([](auto& o) { o.part_K = {2, 6}; }, "part_K values must be in 1..5");
  refused([](auto& o) { o.part_K = {0}; }, "part_K values must be in 1..5");
  refused([](auto& o) { o.part_K = {3, 5, 3}; }, "part_K holds 3 twice");
}

// The experiment end to end on a tiny problem: every setting runs on every frame, the oracle
// tracks with the true β, the personalized runs carry their K, and it is deterministic.
TEST(TrackingExperiment, RunsEverySettingDeterministically) {
  TrackingExperimentOptions o;
  o.subjects = 1;
  o.frames = 4;
  o.calibration_frames = 2;
  o.sequence.sensor = {160, 120, 143.63, 143.63, 79.0, 59.0, 0.001, Handedness::kRight};
  o.calibration_tile = 64;
  o.calibration_rounds = 2;
  o.independent_stride = 0;
  o.part_K = {2, 5};
  o.tracker.tile = 64;
  o.tracker.max_iterations = 4;
  o.tracker.lost_factor = 0;  // no re-initialization
  // A light initializer for the first frame of each track (the default one takes seconds).
  o.tracker.init.tile = 64;
  o.tracker.init.rounds = 2;
  o.tracker.init.refine = 1;
  o.tracker.init.digit_rounds = 0;
  o.tracker.init.global_rounds = 0;
  o.tracker.init.lm_iterations = 5;
  const TrackingExperimentResult a = run_tracking_experiment(PosePrior::default_prior(), o);
  ASSERT_EQ(a.subjects.size(), 1u);
  const SubjectTracking& st = a.subjects[0];
  for (const char* name : {"S3", "S4", "GT", "K2"}) {
    SCOPED_TRACE(name);
    const TrackingRun* r = st.run(name);
    ASSERT_NE(r, nullptr);
    EXPECT_EQ(r->frames.size(), 4u);
    EXPECT_EQ(r->poses.size(), 4u);
    EXPECT_TRUE(std::isfinite(r->markers.mean_m));
    // 4 frames, markers fitted on one: three held out, pooled over the one subject.
    EXPECT_EQ(std::count(r->markers.fitted.begin(), r->markers.fitted.end(), true), 1);
    EXPECT_TRUE(std::isfinite(r->markers.held_out_mean_m));
    EXPECT_GT(r->parts.accuracy(), 0.3);
    ASSERT_NE(a.setting(name), nullptr);
    EXPECT_DOUBLE_EQ(a.setting(name)->marker_held_out_mean_mm, 1000 * r->markers.held_out_mean_m);
  }
  EXPECT_EQ(st.run("K2")->beta.size(), 2);
  EXPECT_EQ(st.run("S4")->beta.size(), 5);
  EXPECT_EQ(st.run("GT")->beta, st.beta_gt);
  EXPECT_EQ(st.run("S3")->beta, HandModel::load_default(5).mean_shape());
  EXPECT_EQ(st.run("S1"), nullptr);
  EXPECT_EQ(a.marker_fraction, o.marker_fraction);
  const TrackingExperimentResult b = run_tracking_experiment(PosePrior::default_prior(), o);
  // Every run of the rerun equals the first: shape, poses, markers, part accuracy.
  for (const TrackingRun& run : st.runs) {
    SCOPED_TRACE(run.setting);
    const TrackingRun* again = b.subjects[0].run(run.setting);
    ASSERT_NE(again, nullptr);
    EXPECT_EQ(again->beta, run.beta);
    ASSERT_EQ(again->poses.size(), run.poses.size());
    for (size_t f = 0; f < run.poses.size(); ++f) EXPECT_EQ(again->poses[f], run.poses[f]) << f;
    EXPECT_EQ(again->markers.mean_m, run.markers.mean_m);
    EXPECT_EQ(again->parts.accuracy(), run.parts.accuracy());
    EXPECT_EQ(b.setting(run.setting)->marker_mean_mm, a.setting(run.setting)->marker_mean_mm);
  }
}

TEST(ModelFile, ParsesWhatCalibrateWritesAndRefusesBadFiles) {
  const PersonalizedModel m = parse_personalized_model(
      R"({"K": 2, "beta": [0.95, -0.5], "handedness": "left", "poses": []})", "p.json");
  EXPECT_EQ(m.K, 2);
  EXPECT_DOUBLE_EQ(m.beta[1], -0.5);
  EXPECT_EQ(m.handedness, Handedness::kLeft);
  // Each bad file with the words its message must hold (the file's name is the subject).
  const std::vector<std::pair<const char*, const char*>> bad = {
      {"not json", "JSON"},
      {"[1]", "expected a JSON object"},
      {R"({"beta": [1]})", "\"K\" (the number of shape parameters) is missing"},
      {R"({"K": 26, "beta": [1]})", "\"K\" is 26, not in 1..25"},
      {R"({"K": 0, "beta": []})", "\"K\" is 0, not in 1..25"},
      {R"({"K": 2, "beta": [1]})", "\"beta\" has 1 entries, K = 2"},
      {R"({"K": 1, "beta": ["x"]})", "\"beta\"[0] is not a finite number"},
      {R"({"K": 1, "beta": [-1]})", "\"beta\"[0] (the scale) must be positive"},
      {R"({"K": 1, "beta": [1], "handedness": 3})", "\"handedness\" must be"},
      {R"({"K": 1, "beta": [1], "handedness": "Left"})", "\"handedness\" must be"},
      {R"({"K": 4294967298, "beta": [1, 0]})", "\"K\" is 4294967298"},
      {R"({"K": 2, "beta": [1e300, 0.1]})", "\"beta\": "},
      {R"({"K": 2, "beta": [1, 50]})", "\"beta\": "},
      {R"({"K": 1, "beta": [1], "handednes": "left"})", "unknown field \"handednes\""}};
  for (const auto& [text, words] : bad) {
    SCOPED_TRACE(text);
    // A named copy: lambdas may capture structured bindings only from C++20 on (clang 14: no).
    const char* file_text = text;
    testing_support::expect_error([&] { parse_personalized_model(file_text, "bad.json"); },
                                  "bad.json", {words});
  }
  // K = 25 is the largest the model has: accepted.
  std::string k25 = R"({"K": 25, "beta": [1)";
  for (int k = 1; k < 25; ++k) k25 += ", 0";
  EXPECT_EQ(parse_personalized_model(k25 + "]}", "k25.json").K, 25);
  testing_support::expect_error([] { read_personalized_model("/nonexistent/personalized.json"); },
                                "/nonexistent/personalized.json", {"cannot open"});
}

class ModelFileWrite : public testing_support::TempDirTest {
 protected:
  ModelFileWrite() : TempDirTest("glove_model_file_") {}
};

// A program saves a model with io's writer and reads it back; what the reader would refuse is
// not written (and leaves no file).
TEST_F(ModelFileWrite, WritesWhatItReadsAndNothingItWouldRefuse) {
  PersonalizedModel m;
  m.K = 3;
  m.beta = Eigen::Vector3d(0.97, 1.25, -0.125);
  m.handedness = Handedness::kLeft;
  write_personalized_model(path("p.json"), m);
  const PersonalizedModel back = read_personalized_model(path("p.json"));
  EXPECT_EQ(back.K, 3);
  EXPECT_EQ(back.beta, m.beta);  // exactly: nlohmann writes doubles round-trip
  EXPECT_EQ(back.handedness, Handedness::kLeft);
  const auto refused = [&](const PersonalizedModel& bad, const std::string& words) {
    SCOPED_TRACE(words);
    testing_support::expect_error([&] { write_personalized_model(path("bad.json"), bad); },
                                  path("bad.json"), {words});
    EXPECT_FALSE(std::filesystem::exists(path("bad.json")));
  };
  PersonalizedModel bad = m;
  bad.K = 5;
  refused(bad, "K = 5 but 3 beta entries");
  bad = m;
  bad.beta[2] = std::numeric_limits<double>::quiet_NaN();
  refused(bad, "NaN or infinite");
  bad = m;
  bad.beta[1] = 50;  // 50 SD: no hand
  refused(bad, "\"beta\": ");
  bad = m;
  bad.beta[0] = -1;
  refused(bad, "(the scale) must be positive");
}

}  // namespace
}  // namespace glove
