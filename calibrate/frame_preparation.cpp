#include "calibrate/frame_preparation.h"

#include <algorithm>
#include <limits>
#include <optional>

#include "calibrate/segmentation.h"
#include "common/error.h"

namespace glove {

CalibrationFrame prepare_calibration_frame(const LoadedFrame& frame, const HandModel& model,
                                           const Eigen::VectorXd& beta, int tile,
                                           const FramePreparationOptions& o) {
  if (!frame.initial_pose) throw Error(frame.depth_path, frame.name + " has no initial pose");
  return prepare_calibration_frame(frame, *frame.initial_pose, model, beta, tile, o);
}

CalibrationFrame prepare_calibration_frame(const LoadedFrame& frame, const Pose& theta,
                                           const HandModel& model, const Eigen::VectorXd& beta,
                                           int tile, const FramePreparationOptions& o) {
  if (tile < 1) throw Error(frame.name, "tile size must be positive");
  const Intrinsics& K = frame.camera;
  (void)model, (void)beta;  // the window and classes come from the (segmented) mask now

  // Without a mask: the segmentation's (nearest depth blob, forearm cut at the wrist), used
  // like a given mask, so a real forearm in view is unknown rather than hand.
  std::optional<LabelImage> segmented;
  if (!frame.mask) {
    try {
      segmented = segment_hand(frame.depth, K, {}, nullptr, frame.name);
    } catch (const Error& e) {
      throw Error(frame.depth_path, e.what());
    }
  }
  const LabelImage& hand_mask = frame.mask ? *frame.mask : *segmented;
  const CropWindow window = crop_window_from_mask_bbox(hand_mask, o.mask_pad_fraction);

  CalibrationFrame out;
  out.name = frame.name;
  out.camera = tile_intrinsics(K, window, tile, tile);
  out.initial_pose = theta;
  out.observed = resample_to_tile(frame.depth, K, window, tile, tile);
  // Tile pixels sampled outside the image are unknown, not free space.
  LabelImage inside_full(K.width, K.height);
  std::fill(inside_full.label.begin(), inside_full.label.end(), 1);
  const LabelImage inside = resample_to_tile(inside_full, K, window, tile, tile);
  std::vector<float>& d = out.observed.depth;

  float z_far = 0;  // farthest measured hand depth
  for (size_t i = 0; i < hand_mask.label.size(); ++i)
    if (hand_mask.label[i] && frame.depth.depth[i] > 0)
      z_far = std::max(z_far, frame.depth.depth[i]);
  const float free_beyond = z_far + static_cast<float>(o.background_margin_m);
  const LabelImage mask = resample_to_tile(hand_mask, K, window, tile, tile);
  for (size_t i = 0; i < d.size(); ++i) {
    if (!inside.label[i]) {
      d[i] = 0;
    } else if (mask.label[i]) {
      // Hand: keep the measurement; a hole stays 0 (missing).
    } else if (d[i] == 0 || d[i] > free_beyond) {
      // Behind the hand (or beyond the sensor's range): the model may not be there.
      d[i] = kBackgroundDepth;
    } else {
      // Outside the mask but not behind the hand: the wrist and forearm (not in the mask), or
      // something in front. Unknown, so it neither attracts nor repels the model.
      d[i] = 0;
    }
  }
  const long hand =
      std::count_if(d.begin(), d.end(), [](float z) { return z > 0 && z < kBackgroundDepth; });
  if (hand == 0)
    throw Error(frame.depth_path, frame.name + ": no hand pixels in the " + std::to_string(tile) +
                                      "x" + std::to_string(tile) + " tile" +
                                      (frame.mask ? " (no masked pixel with depth)"
                                                  : " (segmented, no pixel with depth)"));
  return out;
}

}  // namespace glove
