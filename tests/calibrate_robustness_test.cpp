// The robustness sweep (calibrate/robustness.h) at tiny settings, and its corruptions.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "calibrate/robustness.h"
#include "energy/pose_prior.h"
#include "model/hand_model.h"

namespace glove {
namespace {

TEST(Robustness, TinyLevelRunsAndIsWellFormed) {
  const HandModel model = HandModel::load_default(5);
  RobustnessOptions o;
  o.seeds = 1, o.frames = 2, o.tile = 64;
  o.calibration.solver.max_iterations = 5;
  RobustnessLevel level = default_robustness_levels().back();  // 3 background blobs
  ASSERT_EQ(level.family, "wrong mask");
  const RobustnessRow row = run_robustness_level(model, PosePrior::default_prior(), level, o);
  ASSERT_EQ(row.runs.size(), 1u);
  EXPECT_GT(row.runs[0].blob_pixels, 0);
  EXPECT_TRUE(std::isfinite(row.median_vertex_err_mm));
  EXPECT_GT(row.runs[0].template_vertex_err_mm, 0);
}

// Without a corruption the sweep's calibration recovers the subject: every seed ends far closer
// to it than the template it starts from, and the median seed within the success tolerance. Not
// every seed: at these tiny settings (4 frames of 96²) one may stop just outside it, and which one
// follows the rounding (seed 2 was inside on the AVX-512 machine of stops 1-31 and ended at
// 1.52 mm on an AVX2 one, against 1.5); docs/robustness.md measures the rate at F = 10, 128 px.
TEST(Robustness, CleanLevelRecoversTheSubject) {
  const HandModel model = HandModel::load_default(5);
  RobustnessOptions o;
  o.seeds = 3, o.frames = 4, o.tile = 96;
  const RobustnessLevel level = default_robustness_levels().front();
  ASSERT_EQ(level.family, "pose");
  ASSERT_EQ(level.pose_mm, 0);
  const RobustnessRow row = run_robustness_level(model, PosePrior::default_prior(), level, o);
  ASSERT_EQ(row.runs.size(), 3u);
  for (const RobustnessRun& run : row.runs) {
    SCOPED_TRACE(run.seed);
    std::printf("seed %llu: %.3f mm (template %.3f), |dbeta1| %.4f (template %.4f)\n",
                static_cast<unsigned long long>(run.seed), run.vertex_err_mean_mm,
                run.template_vertex_err_mm, run.beta1_abs_err, run.template_beta1_abs_err);
    EXPECT_LT(run.vertex_err_mean_mm, 0.3 * run.template_vertex_err_mm);
    EXPECT_LT(run.beta1_abs_err, 0.3 * run.template_beta1_abs_err);
  }
  EXPECT_LT(row.median_vertex_err_mm, o.vertex_tolerance_mm);
}

TEST(Robustness, LevelsCoverTheIssue) {
  const std::vector<RobustnessLevel> L = default_robustness_levels();
  double max_mm = 0, max_deg = 0;
  for (const RobustnessLevel& l : L)
    if (l.family == "pose")
      max_mm = std::max(max_mm, l.pose_mm), max_deg = std::max(max_deg, l.pose_deg);
  EXPECT_EQ(max_mm, 30);
  EXPECT_EQ(max_deg, 30);
  for (const char* f : {"noise", "silhouette dropout", "random dropout", "wrong mask"})
    EXPECT_TRUE(std::any_of(L.begin(), L.end(), [&](const auto& l) { return l.family == f; })) << f;
}

// A square "hand" at 0.5 m on free space.
DepthImage square_tile(int n) {
  DepthImage d(n, n, kBackgroundDepth);
  for (int v = n / 3; v < 2 * n / 3; ++v)
    for (int u = n / 3; u < 2 * n / 3; ++u) d.at(u, v) = 0.5f;
  return d;
}

TEST(Robustness, BackgroundBlobsAddHandDepthPixelsNextToTheHand) {
  const int n = 96;
  DepthImage d = square_tile(n);
  const Intrinsics K{n, n, 150, 150, 47.5, 47.5, 0.001, Handedness::kRight};
  std::mt19937_64 rng(3);
  const long long changed = add_background_blobs(d, K, 2, rng);
  EXPECT_GT(changed, 0);
  long long outside = 0;
  for (int v = 0; v < n; ++v)
    for (int u = 0; u < n; ++u) {
      const bool in_square = u >= n / 3 && u < 2 * n / 3 && v >= n / 3 && v < 2 * n / 3;
      const float z = d.at(u, v);
      if (in_square) {
        EXPECT_EQ(z, 0.5f);  // the hand is untouched
      } else if (z < kBackgroundDepth) {
        ++outside;
        EXPECT_NEAR(z, 0.5, 0.031);  // at the hand's depth
      }
    }
  EXPECT_EQ(outside, changed);
  // Every blob is centred next to the hand itself, not next to an earlier blob: no blob pixel
  // lies farther than 10 px plus the largest radius (3 cm at 0.5 m, 150 px/m: 9 px) from it.
  int farthest = 0;
  for (int seed = 1; seed <= 20; ++seed) {
    DepthImage d3 = square_tile(n);
    std::mt19937_64 rng3(seed);
    ASSERT_GT(add_background_blobs(d3, K, 3, rng3), 0);
    for (int v = 0; v < n; ++v)
      for (int u = 0; u < n; ++u) {
        const bool in_square = u >= n / 3 && u < 2 * n / 3 && v >= n / 3 && v < 2 * n / 3;
        if (in_square || d3.at(u, v) >= kBackgroundDepth) continue;
        const int du = std::max({n / 3 - u, u - (2 * n / 3 - 1), 0});
        const int dv = std::max({n / 3 - v, v - (2 * n / 3 - 1), 0});
        farthest = std::max(farthest, std::max(du, dv));
      }
  }
  EXPECT_LE(farthest, 10 + 9);
}

TEST(Robustness, RandomDropoutMissesAboutTheFraction) {
  DepthImage d = square_tile(90);
  std::mt19937_64 rng(5);
  const long long hand = 30 * 30;
  const long long n = apply_random_dropout(d, 0.3, rng);
  EXPECT_NEAR(double(n) / hand, 0.3, 0.05);
  EXPECT_EQ(std::count(d.depth.begin(), d.depth.end(), 0.0f), n);
}

}  // namespace
}  // namespace glove
