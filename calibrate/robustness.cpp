#include "calibrate/robustness.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "common/error.h"

namespace glove {
namespace {

bool is_hand(float z) { return z > 0 && z < kBackgroundDepth; }

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Whether some pixel of `hand` (width w, height h) lies within Chebyshev distance r of (u, v).
bool hand_within(const std::vector<char>& hand, int w, int h, int u, int v, int r) {
  for (int y = std::max(0, v - r); y <= std::min(h - 1, v + r); ++y)
    for (int x = std::max(0, u - r); x <= std::min(w - 1, u + r); ++x)
      if (hand[size_t(y) * w + x]) return true;
  return false;
}

}  // namespace

std::vector<RobustnessLevel> default_robustness_levels() {
  std::vector<RobustnessLevel> L;
  for (int e : {0, 10, 20, 30}) {
    RobustnessLevel l;
    l.family = "pose";
    l.label = std::to_string(e) + " mm / " + std::to_string(e) + " deg";
    l.value = e;
    l.unit = "initial error [mm and deg]";
    l.pose_mm = e, l.pose_deg = e;
    L.push_back(l);
  }
  for (double k : {1.0, 3.0}) {
    RobustnessLevel l;
    l.family = "noise";
    l.label = "sd x" + std::to_string(int(k)) + " (" + std::to_string(0.6 * k).substr(0, 3) +
              " mm at 0.5 m)";
    l.value = k;
    l.unit = "depth noise [x the sensor's SD]";
    l.sensor_noise = true, l.depth_sd_at_1m = 0.0025 * k, l.silhouette_dropout = 0;
    L.push_back(l);
  }
  for (double p : {0.5, 0.9}) {
    RobustnessLevel l;
    l.family = "silhouette dropout";
    l.label = "p = " + std::to_string(p).substr(0, 3);
    l.value = p;
    l.unit = "P(contour pixel missing)";
    l.sensor_noise = true, l.depth_sd_at_1m = 0, l.silhouette_dropout = p;
    L.push_back(l);
  }
  for (double p : {0.1, 0.3}) {
    RobustnessLevel l;
    l.family = "random dropout";
    l.label = std::to_string(int(100 * p)) + " %";
    l.value = p;
    l.unit = "fraction of hand pixels missing";
    l.random_dropout = p;
    L.push_back(l);
  }
  for (int b : {1, 3}) {
    RobustnessLevel l;
    l.family = "wrong mask";
    l.label = std::to_string(b) + (b == 1 ? " blob" : " blobs");
    l.value = b;
    l.unit = "background blobs by the hand";
    l.background_blobs = b;
    L.push_back(l);
  }
  return L;
}

long long apply_random_dropout(DepthImage& tile, double fraction, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u01(0, 1);
  long long n = 0;
  for (float& z : tile.depth)
    if (is_hand(z) && u01(rng) < fraction) z = 0, ++n;
  return n;
}

long long add_background_blobs(DepthImage& tile, const Intrinsics& camera, int blobs,
                               std::mt19937_64& rng) {
  std::vector<float> hand;
  for (float z : tile.depth)
    if (is_hand(z)) hand.push_back(z);
  if (hand.empty() || blobs <= 0) return 0;
  std::nth_element(hand.begin(), hand.begin() + hand.size() / 2, hand.end());
  const double z_hand = hand[hand.size() / 2];
  // The hand as it was before any blob: later blobs are placed next to it, not next to the
  // blobs painted before them.
  std::vector<char> hand_px(tile.depth.size());
  for (size_t i = 0; i < hand_px.size(); ++i) hand_px[i] = is_hand(tile.depth[i]);
  std::uniform_int_distribution<int> pu(0, tile.width - 1), pv(0, tile.height - 1);
  std::uniform_real_distribution<double> radius_m(0.015, 0.03), dz(-0.01, 0.03);
  long long changed = 0;
  for (int b = 0; b < blobs; ++b) {
    // A background pixel 3-10 px (Chebyshev) from the hand: next to it, as a segmentation
    // would leak.
    int cu = -1, cv = -1;
    for (int attempt = 0; attempt < 2000 && cu < 0; ++attempt) {
      const int u = pu(rng), v = pv(rng);
      if (tile.at(u, v) < kBackgroundDepth) continue;
      if (hand_within(hand_px, tile.width, tile.height, u, v, 10) &&
          !hand_within(hand_px, tile.width, tile.height, u, v, 2))
        cu = u, cv = v;
    }
    if (cu < 0) continue;
    const double r_px = radius_m(rng) * camera.fx / z_hand;
    const float z = static_cast<float>(z_hand + dz(rng));
    const int r = static_cast<int>(std::ceil(r_px));
    for (int v = std::max(0, cv - r); v <= std::min(tile.height - 1, cv + r); ++v)
      for (int u = std::max(0, cu - r); u <= std::min(tile.width - 1, cu + r); ++u)
        if ((u - cu) * (u - cu) + (v - cv) * (v - cv) <= r_px * r_px &&
            tile.at(u, v) >= kBackgroundDepth) {
          tile.at(u, v) = z;
          ++changed;
        }
  }
  return changed;
}

RobustnessRow run_robustness_level(const HandModel& model, const PosePrior& prior,
                                   const RobustnessLevel& level, const RobustnessOptions& o) {
  if (o.seeds < 1 || o.frames < 1 || o.tile < 8)
    throw Error("robustness sweep", "needs at least 1 seed, 1 frame and 8 px tiles");
  RobustnessRow row;
  row.level = level;
  std::vector<double> verr, db1, secs;
  int ok = 0;
  for (int i = 0; i < o.seeds; ++i) {
    SyntheticOptions so;
    so.frames = o.frames;
    so.shape_dims = o.K;
    so.seed = o.first_seed + i;
    so.tile_size = o.tile;
    so.perturbation.translation_m = 1e-3 * level.pose_mm / std::sqrt(3.0);  // per axis
    so.perturbation.global_rotation_deg = level.pose_deg;
    so.noise.enabled = level.sensor_noise;
    so.noise.depth_sd_at_1m = level.depth_sd_at_1m;
    so.noise.silhouette_dropout = level.silhouette_dropout;
    SyntheticSubject s = make_synthetic_subject(model, prior, so);
    // Corruptions of the observed tiles, from their own stream (the subject stays the same).
    std::mt19937_64 rng(so.seed * 7919 + 17);
    RobustnessRun run;
    run.seed = so.seed;
    for (CalibrationFrame& f : s.frames) {
      if (level.random_dropout > 0) apply_random_dropout(f.observed, level.random_dropout, rng);
      if (level.background_blobs > 0)
        run.blob_pixels += add_background_blobs(f.observed, f.camera, level.background_blobs, rng);
    }
    const auto start = std::chrono::steady_clock::now();
    const CalibrationResult r = calibrate(model, s.frames, prior, o.calibration);
    run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    run.vertex_err_mean_mm = 1e3 * rest_vertex_errors(model, r.beta, s.beta_gt).mean();
    run.beta1_abs_err = std::abs(r.beta[0] - s.beta_gt[0]);
    run.template_vertex_err_mm =
        1e3 * rest_vertex_errors(model, model.mean_shape(), s.beta_gt).mean();
    run.template_beta1_abs_err = std::abs(1.0 - s.beta_gt[0]);
    run.success =
        run.vertex_err_mean_mm < o.vertex_tolerance_mm && run.beta1_abs_err < o.beta1_tolerance;
    ok += run.success;
    verr.push_back(run.vertex_err_mean_mm);
    db1.push_back(run.beta1_abs_err);
    secs.push_back(run.seconds);
    row.runs.push_back(run);
  }
  row.success_rate = static_cast<double>(ok) / o.seeds;
  row.median_vertex_err_mm = median(verr);
  row.median_beta1_abs_err = median(db1);
  row.median_seconds = median(secs);
  return row;
}

}  // namespace glove
