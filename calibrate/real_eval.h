#pragma once
// Evaluation on real depth frames with masks (issue 4, §4; `glove eval real`): initialize every
// frame's pose automatically, then fit (i) the template, β = β_mean with the poses optimized
// alone, and (ii) the personalized model, a full calibration of β and the poses. Both are
// measured on what a real frame offers without ground truth: silhouette overlap with the mask
// and the depth residual on mask pixels. See docs/init.md.
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibrate/calibrator.h"
#include "calibrate/frame_preparation.h"
#include "calibrate/handedness_check.h"
#include "calibrate/personalize.h"
#include "calibrate/pose_init.h"
#include "io/frame_manifest.h"
#include "model/hand_template.h"

namespace glove {

struct RealEvalOptions {
  int K = 5;
  // The hand spans ~130 px at 320 x 240, yet 256 fits better than 128 (IoU 0.876 vs 0.862 on
  // hadjust-user1, docs/init.md): finer silhouette steps for the finite differences.
  int tile = 256;
  // Three initializer restarts per frame (PoseInitOptions::restarts): on hadjust-user1 the
  // personalized IoU 0.907 -> 0.911 (min 0.863 -> 0.884), MAE 6.07 -> 5.88 mm, the init 3x
  // longer (docs/init.md). The search is stochastic; frame 4's best basin is found by one seed
  // in three. The initializer scores in tiles of the same size as the fit (`glove eval real
  // --tile` sets both): the figures in docs/init.md are measured so.
  PoseInitOptions init = [] {
    PoseInitOptions o;
    o.restarts = 3;
    o.tile = 256;
    return o;
  }();
  // Both fits run personalize() (calibrate/personalize.h) with these settings, the template's
  // with β held at β_mean: the coarse-to-fine LM, the re-search of every pose with the fit's β
  // and a second LM (kept when lower), the pose polish. So both get the same searches. Its
  // `search` is replaced by `init`: one set of search settings and one seed for the whole run.
  PersonalizationOptions fit;
  // Leave one out (`glove eval real --holdout`): for every frame, β calibrated on the other
  // frames (one calibrate() from the initializer's poses with `fit.calibration`), then that
  // frame's pose alone fitted with it by the template fit's steps (pose-only LM, re-search,
  // polish). The template fit (β_mean) sees no frame's shape either, so the two compare how well
  // each shape explains a frame it was not fitted to. Needs two frames or more.
  bool holdout = false;
  // After the initialization: the initializer again with the other hand's model on a few frames
  // (calibrate/handedness_check.h), so that a left hand read as the default right one is said.
  HandednessCheckOptions handedness_check;
  // Called with a line of progress ("init frame 3: ...", "template: ...").
  std::function<void(const std::string&)> log;
};

// Fit measures of one model on one frame, at the frame's own resolution (the model rendered
// with the frame's camera, against the mask as given), except iou_tile.
struct FitMetrics {
  double iou = 0;  // |rendered silhouette ∩ mask| / |rendered ∪ mask|
  // The same in the fitting tile, against the mask resampled to it (nearest neighbour): the
  // upsampled mask is a staircase of 2-pixel steps there.
  double iou_tile = 0;
  // The same with model pixels over unknown pixels outside the mask (the wrist and forearm
  // the mask leaves out, where the golden energy is blind too) left out of the union.
  double iou_known = 0;
  double depth_mae_mm =
      0;  // mean |observed − rendered| over mask pixels with depth hit by the model
  long depth_pixels = 0;         // pixels behind depth_mae_mm
  double golden = 0, prior = 0;  // energy parts (prior already × λ)
  double energy() const { return golden + prior; }
};

// Where a fit's silhouette errors lie on the hand: the pixels the IoU counts against the model,
// split by the model part (HandPart, indexed by its value) that causes them. model_only: pixels
// where the model covers known free space, by the part drawn there. mask_only: mask pixels the
// model misses, by the part of the nearest model pixel within `radius` pixels (index 0: none
// that near). Model pixels over unknown pixels (the wrist and forearm outside the mask) are
// counted apart in model_over_unknown. at_mask_edge counts the error pixels of all three kinds
// that touch the mask's edge: a pixel across it (in the mask for a pixel outside, outside it for
// a mask pixel) among their 8 neighbours. It tells a contour off by one pixel from a part that is
// misplaced or missing.
struct SilhouetteErrorParts {
  std::array<long, kNumHandParts> model_only{};
  std::array<long, kNumHandParts> mask_only{};
  long model_over_unknown = 0;
  long at_mask_edge = 0;
  // The largest 8-connected patch of error pixels of one kind: a part out of place, or a flaw of
  // the mask that no hand outline follows (a crack of missing depth along an occlusion edge, a
  // straight cut). Box in pixels, inclusive; empty (pixels 0) when the fit has no error.
  enum class Kind : std::uint8_t { kNone, kModelOverFree, kMaskMissed, kModelOverUnknown };
  struct Patch {
    long pixels = 0;
    Kind kind = Kind::kNone;
    int x0 = 0, y0 = 0, x1 = -1, y1 = -1;
  };
  Patch largest_patch;
  // The frame's IoU were that patch's pixels not errors: what one flaw costs the per-frame IoU.
  double iou_without_largest_patch = 0;
};
// "model over free space", "mask missed", "model over unknown" or "none".
const char* patch_kind_name(SilhouetteErrorParts::Kind kind);
// `labels` is the model's part render of `rendered` (TileRenderer::render_labels); `observed`
// classified as for fit_metrics. Throws glove::Error naming `name` if the sizes differ.
SilhouetteErrorParts silhouette_error_parts(const std::string& name, const DepthImage& observed,
                                            const LabelImage& mask, const DepthImage& rendered,
                                            const LabelImage& labels, int radius = 8);

struct ModelEval {
  std::vector<FitMetrics> frames;
  std::vector<SilhouetteErrorParts> error_parts;  // per frame, at the frame's own resolution
  std::vector<DepthImage> image_renders;          // the fits rendered at the frames' own resolution
  CalibrationResult result;
  double seconds = 0;
  // Totals: IoU mean and minimum over frames, depth MAE pooled over all pixels, energy summed.
  double iou_mean = 0, iou_min = 0, depth_mae_mm = 0, energy = 0;
  double iou_known_mean = 0, iou_tile_mean = 0;
};

// RealEvalOptions::holdout's result: per frame, the shape calibrated on the other frames and the
// metrics of the frame's own pose fit with it, at the frame's resolution (iou_tile included).
struct HoldoutEval {
  std::vector<Eigen::VectorXd> betas;
  std::vector<Pose> poses;
  std::vector<FitMetrics> frames;
  double iou_mean = 0, iou_min = 0, depth_mae_mm = 0;  // depth MAE pooled over the frames
  double seconds = 0;
};

struct RealEvalResult {
  std::string source;
  std::vector<std::string> names;
  std::vector<CalibrationFrame> frames;  // tiles, initial poses from the initializer
  std::vector<LabelImage> tile_masks;    // the masks resampled to the tiles
  std::vector<PreparedImage> images;     // the frames at their own resolution, classified
  std::vector<PoseInitReport> init;
  double init_seconds = 0;  // the handedness check's time apart (handedness.seconds)
  HandednessCheck handedness;
  ModelEval template_fit, personalized;
  // What personalize() reports of each fit's re-initialization (PersonalizationOptions::reinit).
  // template_fit.seconds and personalized.seconds include it.
  PersonalizationResult template_steps, personalized_steps;
  bool holdout_run = false;
  HoldoutEval holdout;
};

// The metrics of `rendered` against `observed` (classified as by classify_observation: hand
// depth, 0 unknown, kBackgroundDepth free) and `mask`, all of one size. iou_tile is left 0.
// Throws glove::Error naming `name` if the sizes differ.
FitMetrics fit_metrics(const std::string& name, const DepthImage& observed, const LabelImage& mask,
                       const DepthImage& rendered);

// Runs the evaluation. Throws glove::Error for unusable frames, and for a leave-one-out
// evaluation of fewer than two.
RealEvalResult evaluate_real_frames(const FrameSet& set, const RealEvalOptions& options = {});

}  // namespace glove
