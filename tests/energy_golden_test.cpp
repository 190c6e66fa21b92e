// The golden energy (paper eq. 4-5) and its residual images.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "common/error.h"
#include "energy/golden_energy.h"
#include "energy/residual_image.h"

namespace glove {
namespace {

constexpr float kT = 0.10f;  // √τ
const double kTau = double(kT) * double(kT);

DepthImage random_tile(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> z(0.3f, 0.7f);
  DepthImage d(w, h);
  for (float& v : d.depth) v = z(rng);
  return d;
}

TEST(GoldenEnergy, ZeroForIdenticalImages) {
  DepthImage a = random_tile(16, 8, 1);
  a.depth[3] = kBackgroundDepth;
  a.depth[4] = 0.0f;
  EXPECT_EQ(golden_energy(a, a), 0.0);
  std::vector<float> r;
  golden_residuals(a, a, {}, r);
  ASSERT_EQ(r.size(), a.depth.size());
  for (float v : r) EXPECT_EQ(v, 0.0f);
}

TEST(GoldenEnergy, DefaultTruncationIsTenCentimetres) {
  EXPECT_DOUBLE_EQ(GoldenEnergyOptions{}.truncation, 0.10);
  EXPECT_FLOAT_EQ(GoldenEnergy().truncation(), 0.10f);
}

TEST(GoldenEnergy, ResidualIsTruncatedAbsoluteDifference) {
  const float obs[] = {0.50f, 0.50f, 0.50f, 0.50f, 0.50f};
  const float ren[] = {0.52f, 0.47f, 0.60f, 0.90f, 1.50f};
  float r[5];
  golden_residuals(obs, ren, 5, kT, r);
  EXPECT_NEAR(r[0], 0.02f, 1e-6);
  EXPECT_NEAR(r[1], 0.03f, 1e-6);
  EXPECT_NEAR(r[2], 0.10f, 1e-6);  // exactly at the threshold
  EXPECT_EQ(r[3], kT);
  EXPECT_EQ(r[4], kT);  // a 1 m difference costs √τ
  for (float v : r) EXPECT_LE(v, kT);
}

TEST(GoldenEnergy, OneMetreDifferenceCostsTauOverN) {
  const int n = 100;
  std::vector<float> obs(n, 0.5f), ren(n, 0.5f);
  ren[17] = 1.5f;
  EXPECT_NEAR(golden_energy(obs.data(), ren.data(), n, {.truncation = kT}), kTau / n, 1e-15);
}

TEST(GoldenEnergy, NeverExceedsTruncation) {
  const DepthImage a = random_tile(32, 32, 2), b = random_tile(32, 32, 3);
  DepthImage c = b;
  for (size_t i = 0; i < c.depth.size(); i += 3) c.depth[i] = kBackgroundDepth;
  std::vector<float> r;
  golden_residuals(a, c, {.truncation = 0.05}, r);
  ASSERT_EQ(r.size(), a.depth.size());
  for (float v : r) {
    EXPECT_GE(v, 0.0f);
    EXPECT_LE(v, 0.05f);
  }
  EXPECT_LE(golden_energy(a, c, {.truncation = 0.05}), 0.05 * 0.05 + 1e-12);
}

TEST(GoldenEnergy, MissingObservedPixelsAreIgnored) {
  const float obs[] = {0.0f, 0.0f, 0.0f, -1.0f, std::numeric_limits<float>::quiet_NaN()};
  const float ren[] = {0.5f, kBackgroundDepth, 0.0f, 0.5f, 0.5f};
  float r[5];
  golden_residuals(obs, ren, 5, kT, r);
  for (float v : r) EXPECT_EQ(v, 0.0f);
  EXPECT_EQ(golden_energy(obs, ren, 5), 0.0);
}

TEST(GoldenEnergy, BackgroundConventions) {
  // obs: free space, free space, hand,  hand
  // ren: no hit,     surface,    no hit, surface 2 cm behind
  const float obs[] = {kBackgroundDepth, kBackgroundDepth, 0.5f, 0.5f};
  const float ren[] = {kBackgroundDepth, 0.45f, kBackgroundDepth, 0.52f};
  float r[4];
  golden_residuals(obs, ren, 4, kT, r);
  EXPECT_EQ(r[0], 0.0f);  // both free space
  EXPECT_EQ(r[1], kT);    // model protrudes into free space: full penalty
  EXPECT_EQ(r[2], kT);    // hand pixel the model misses: full penalty
  EXPECT_NEAR(r[3], 0.02f, 1e-6);
}

TEST(GoldenEnergy, ModelInFreeSpaceCostsTau) {
  const int w = 8, h = 8;
  DepthImage obs(w, h, kBackgroundDepth), ren(w, h, kBackgroundDepth);
  ren.at(2, 3) = 0.4f;
  ren.at(5, 5) = 0.6f;
  EXPECT_NEAR(golden_energy(obs, ren, {.truncation = kT}), 2 * kTau / (w * h), 1e-15);
}

TEST(GoldenEnergy, NaNRenderedCostsFullPenalty) {
  const float obs[] = {0.5f};
  const float ren[] = {std::numeric_limits<float>::quiet_NaN()};
  float r[1];
  golden_residuals(obs, ren, 1, kT, r);
  EXPECT_EQ(r[0], kT);
}

TEST(GoldenEnergy, IsMeanOfSquaredResiduals) {
  DepthImage a = random_tile(17, 13, 4), b = random_tile(17, 13, 5);
  for (size_t i = 0; i < a.depth.size(); i += 7) a.depth[i] = 0.0f;
  for (size_t i = 0; i < a.depth.size(); i += 5) a.depth[i] = kBackgroundDepth;
  for (size_t i = 0; i < b.depth.size(); i += 4) b.depth[i] = kBackgroundDepth;
  std::vector<float> r;
  golden_residuals(a, b, {}, r);
  double sum = 0;
  for (float v : r) sum += double(v) * v;
  const double n = double(a.depth.size());
  EXPECT_NEAR(golden_energy(a, b), sum / n, 1e-12);
  const GoldenEnergy E;
  EXPECT_EQ(E(a, b), golden_energy(a, b));
  std::vector<float> r2(r.size());
  E.residuals(a.depth.data(), b.depth.data(), int(r2.size()), r2.data());
  EXPECT_EQ(r2, r);
}

// golden_energy sums whole blocks of pixels at once and the rest one by one: every length, with
// the special values (NaN and negative observed, NaN and background rendered, over-truncation
// differences) anywhere in a block or in the rest, gives the mean of golden_residuals' squares.
TEST(GoldenEnergy, EveryLengthAndPositionFollowsTheConventions) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int n = 1; n <= 50; ++n) {
    DepthImage a = random_tile(n, 1, 10 + n), b = random_tile(n, 1, 100 + n);
    for (int i = 0; i < n; ++i) {
      switch ((i * 7 + n) % 9) {
        case 0:
          a.depth[i] = nan;
          break;
        case 1:
          a.depth[i] = -0.5f;
          break;
        case 2:
          b.depth[i] = nan;
          break;
        case 3:
          b.depth[i] = kBackgroundDepth;
          break;
        case 4:
          a.depth[i] = 0.0f;
          break;
        case 5:
          b.depth[i] = a.depth[i] + 0.3f;
          break;  // beyond √τ
        default:
          break;
      }
    }
    std::vector<float> r(n);
    golden_residuals(a.depth.data(), b.depth.data(), n, kT, r.data());
    double sum = 0;
    for (float v : r) sum += double(v) * v;
    const double e = golden_energy(a.depth.data(), b.depth.data(), n);
    ASSERT_TRUE(std::isfinite(e)) << n;
    EXPECT_NEAR(e, sum / n, 1e-15 * (sum / n) + 1e-300) << n;
  }
}

TEST(GoldenEnergy, Errors) {
  EXPECT_THROW(golden_energy(DepthImage(4, 4), DepthImage(4, 5)), Error);
  EXPECT_THROW(GoldenEnergy({.truncation = 0.0}), Error);
  EXPECT_THROW(GoldenEnergy({.truncation = std::nan("")}), Error);
  EXPECT_EQ(golden_energy(nullptr, nullptr, 0), 0.0);
}

// The signed residuals the solver's Jacobian differentiates, on fixed values: observed − rendered
// within ±√τ; +√τ where the model covers free space (or its depth is NaN); −√τ on an uncovered
// hand pixel; 0 where the observation is missing. Squared, they average to golden_energy.
TEST(GoldenEnergy, SignedResidualsOnFixedValues) {
  const float nan = std::nanf("");
  const float obs[] = {0.5f, kBackgroundDepth, 0.5f, 0.0f, 0.5f, 0.5f, 0.5f};
  const float ren[] = {0.47f, 0.45f, kBackgroundDepth, 0.45f, nan, 0.7f, 0.5f + kT};
  float r[7];
  golden_residuals_signed(obs, ren, 7, kT, r);
  EXPECT_FLOAT_EQ(r[0], 0.5f - 0.47f);
  EXPECT_EQ(r[1], kT);
  EXPECT_EQ(r[2], -kT);
  EXPECT_EQ(r[3], 0.0f);
  EXPECT_EQ(r[4], kT);
  EXPECT_EQ(r[5], -kT);
  EXPECT_FLOAT_EQ(r[6], 0.5f - (0.5f + kT));  // on the truncation: kept as it is
  double sum = 0;
  for (const float x : r) sum += double(x) * double(x);
  EXPECT_NEAR(golden_energy(obs, ren, 7), sum / 7, 1e-12);
}

TEST(ResidualImage, Colours) {
  const float obs[] = {0.0f, 0.5f, kBackgroundDepth, 0.5f};
  const float ren[] = {0.5f, 0.5f, 0.45f, kBackgroundDepth};
  std::uint8_t rgb[12];
  residual_rgb(obs, ren, 4, kT, ResidualView::kSigned, rgb);
  EXPECT_EQ(rgb[0], kIgnoredGrey);  // missing observation: grey
  EXPECT_EQ(rgb[1], kIgnoredGrey);
  EXPECT_EQ(rgb[3], rgb[4]);  // agreement: neutral
  EXPECT_EQ(rgb[4], rgb[5]);
  EXPECT_GT(rgb[6], 2 * rgb[8]);   // protrusion into free space: red
  EXPECT_GT(rgb[11], 2 * rgb[9]);  // uncovered hand pixel: blue
  residual_rgb(obs, ren, 4, kT, ResidualView::kMagnitude, rgb);
  EXPECT_GT(rgb[6], 2 * rgb[8]);  // both full residuals are red in the magnitude view
  EXPECT_GT(rgb[9], 2 * rgb[11]);
  float s[4];
  signed_residuals(obs, ren, 4, kT, s);
  EXPECT_TRUE(std::isnan(s[0]));
  EXPECT_EQ(s[1], 0.0f);
  EXPECT_EQ(s[2], kT);
  EXPECT_EQ(s[3], -kT);
  const DepthImage a(2, 2, 0.5f);
  EXPECT_EQ(residual_rgb(a, a).size(), 12u);
  EXPECT_THROW(residual_rgb(a, DepthImage(2, 3, 0.5f)), Error);
  // A NaN ratio is drawn as agreement, not read out of the map; a nonsense truncation is refused.
  std::uint8_t c[3];
  diverging_colour(std::nanf(""), kT, c);
  EXPECT_EQ(c[0], rgb[3]);
  diverging_colour(0.0f, 0.0f, c);
  EXPECT_EQ(c[1], rgb[4]);
  EXPECT_THROW(residual_rgb(obs, ren, 4, 0.0f, ResidualView::kSigned, rgb), Error);
  EXPECT_THROW(residual_rgb(obs, ren, 4, std::nanf(""), ResidualView::kSigned, rgb), Error);
}

}  // namespace
}  // namespace glove
