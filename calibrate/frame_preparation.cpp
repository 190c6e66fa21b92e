#include "calibrate/frame_preparation.h"

#include <algorithm>
#include <limits>

#include "common/error.h"

namespace glove {

CalibrationFrame prepare_calibration_frame(const LoadedFrame& frame, const HandModel& model,
                                           const Eigen::VectorXd& beta, int tile,
                                           const FramePreparationOptions& o) {
  if (!frame.initial_pose) throw Error(frame.depth_path, frame.name + " has no initial pose");
  if (tile < 1) throw Error(frame.name, "tile size must be positive");
  const Intrinsics& K = frame.camera;
  const Pose& theta = *frame.initial_pose;

  CropWindow window;
  if (frame.mask) {
    window = crop_window_from_mask_bbox(*frame.mask, o.mask_pad_fraction);
  } else {
    const Eigen::Vector3d centre = model.posed_joints(theta, beta).rowwise().mean();
    try {
      window = crop_window_around(K, centre, o.window_radius_m);
    } catch (const Error& e) {
      throw Error(frame.depth_path, frame.name +
                                        ": the initial pose puts the hand where no crop "
                                        "window fits (" +
                                        e.problem() + ")");
    }
  }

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

  if (frame.mask) {
    float z_far = 0;  // farthest measured hand depth
    for (size_t i = 0; i < frame.mask->label.size(); ++i)
      if (frame.mask->label[i] && frame.depth.depth[i] > 0)
        z_far = std::max(z_far, frame.depth.depth[i]);
    const float free_beyond = z_far + static_cast<float>(o.background_margin_m);
    const LabelImage mask = resample_to_tile(*frame.mask, K, window, tile, tile);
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
  } else {
    const Eigen::Matrix3Xd V = model.posed_coarse(theta, beta);
    const double z_min = V.row(2).minCoeff() - o.depth_band_m;
    const double z_max = V.row(2).maxCoeff() + o.depth_band_m;
    for (size_t i = 0; i < d.size(); ++i) {
      if (!inside.label[i] || d[i] == 0 || d[i] < z_min) {
        d[i] = 0;  // missing, or an occluder in front of the hand: unknown
      } else if (d[i] > z_max) {
        d[i] = kBackgroundDepth;
      }
    }
  }

  const long hand =
      std::count_if(d.begin(), d.end(), [](float z) { return z > 0 && z < kBackgroundDepth; });
  if (hand == 0)
    throw Error(frame.depth_path,
                frame.name + ": no hand pixels in the " + std::to_string(tile) + "x" +
                    std::to_string(tile) + " tile" +
                    (frame.mask ? " (no masked pixel with depth)"
                                : " (no depth within the initial pose's depth band; is the "
                                  "initial pose near the hand?)"));
  return out;
}

}  // namespace glove
