#pragma once
// The robustness sweep of issue 4, §5 (docs/robustness.md): the synthetic experiment
// (calibrate/synthetic.h) under growing initial-pose errors, depth noise, missing pixels and a
// wrong mask (background blobs next to the hand, paper Fig. 12), with a success rate per level.
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "calibrate/synthetic.h"

namespace glove {

// One level of one perturbation family; fields not set keep the synthetic defaults.
struct RobustnessLevel {
  std::string family;  // "pose", "noise", "silhouette dropout", "random dropout", "wrong mask"
  std::string label;   // e.g. "20 mm / 20°"
  double value = 0;    // the level's size in the family's unit (for plots)
  std::string unit;    // that unit, as a plot's axis label
  double pose_mm = 10, pose_deg = 5;  // initial global error: RMS translation, rotation SD
  bool sensor_noise = false;
  double depth_sd_at_1m = 0;      // with sensor_noise (synthetic default 0.0025)
  double silhouette_dropout = 0;  // with sensor_noise
  double random_dropout = 0;      // fraction of hand pixels set missing, uniformly
  int background_blobs = 0;       // blobs at hand depth added next to the hand per frame
};

struct RobustnessOptions {
  int seeds = 2;
  std::uint64_t first_seed = 1;
  int frames = 10;
  int tile = 128;
  int K = 5;
  // Success: mean rest-pose vertex error below this, and |β1 − β1_gt| below beta1_tolerance.
  double vertex_tolerance_mm = 1.5;
  double beta1_tolerance = 0.01;
  CalibrationOptions calibration;
};

struct RobustnessRun {
  std::uint64_t seed = 0;
  double vertex_err_mean_mm = 0, beta1_abs_err = 0, seconds = 0;
  // The same errors of the template (β_mean) against the subject: what the fit starts from.
  double template_vertex_err_mm = 0, template_beta1_abs_err = 0;
  long long blob_pixels = 0;  // background-blob pixels injected, all frames
  bool success = false;
};

struct RobustnessRow {
  RobustnessLevel level;
  std::vector<RobustnessRun> runs;
  double success_rate = 0;
  double median_vertex_err_mm = 0, median_beta1_abs_err = 0, median_seconds = 0;
};

// The default sweep: pose 0/10/20/30 mm and degrees; sensor noise ×1, ×3; silhouette dropout
// 0.5, 0.9; random dropout 10 %, 30 %; 1 and 3 background blobs.
std::vector<RobustnessLevel> default_robustness_levels();

// Runs options.seeds synthetic calibrations at one level.
RobustnessRow run_robustness_level(const HandModel& model, const PosePrior& prior,
                                   const RobustnessLevel& level, const RobustnessOptions& options);

// Sets a `fraction` of the tile's hand pixels (0 < depth < kBackgroundDepth) to 0 (missing).
// Returns how many.
long long apply_random_dropout(DepthImage& tile, double fraction, std::mt19937_64& rng);

// A wrong mask: `blobs` discs (radius 1.5-3 cm at the hand's depth) of depth within
// [-1, +3] cm of the hand's median depth, centred on background pixels 3-10 px (Chebyshev) from the
// hand, painted over background pixels only (free space becomes "hand"). `camera`: the tile's
// intrinsics. Returns the pixels changed.
long long add_background_blobs(DepthImage& tile, const Intrinsics& camera, int blobs,
                               std::mt19937_64& rng);

}  // namespace glove
