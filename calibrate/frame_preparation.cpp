#include "calibrate/frame_preparation.h"

#include <algorithm>
#include <cstdio>
#include <string>

#include "calibrate/segmentation.h"
#include "common/error.h"
#include "render/tile_renderer.h"

namespace glove {

CalibrationFrame prepare_calibration_frame(const LoadedFrame& frame, int tile,
                                           const FramePreparationOptions& o) {
  if (!frame.initial_pose) throw Error(frame.depth_path, frame.name + " has no initial pose");
  return prepare_calibration_frame(frame, *frame.initial_pose, tile, o);
}

CalibrationFrame prepare_calibration_frame(const LoadedFrame& frame, const HandModel&,
                                           const Eigen::VectorXd&, int tile,
                                           const FramePreparationOptions& o) {
  return prepare_calibration_frame(frame, tile, o);
}

std::vector<char> enclosed_by_mask(const LabelImage& mask) {
  check_image_buffer(mask, "enclosed_by_mask: the mask");
  const int W = mask.width, H = mask.height;
  // Flood the non-mask pixels from the border; what the flood does not reach is enclosed.
  std::vector<char> reached(mask.label.size(), 0);
  std::vector<int> stack;
  auto visit = [&](int i) {
    if (!mask.label[i] && !reached[i]) reached[i] = 1, stack.push_back(i);
  };
  for (int x = 0; x < W; ++x) visit(x), visit((H - 1) * W + x);
  for (int y = 0; y < H; ++y) visit(y * W), visit(y * W + W - 1);
  while (!stack.empty()) {
    const int i = stack.back(), x = i % W, y = i / W;
    stack.pop_back();
    if (x > 0) visit(i - 1);
    if (x + 1 < W) visit(i + 1);
    if (y > 0) visit(i - W);
    if (y + 1 < H) visit(i + W);
  }
  std::vector<char> enclosed(mask.label.size());
  for (size_t i = 0; i < enclosed.size(); ++i) enclosed[i] = !mask.label[i] && !reached[i];
  return enclosed;
}

float farthest_hand_depth(const DepthImage& depth, const LabelImage& hand_mask) {
  check_image_buffer(depth, "farthest_hand_depth: the depth image");
  check_image_buffer(hand_mask, "farthest_hand_depth: the mask");
  if (depth.width != hand_mask.width || depth.height != hand_mask.height ||
      depth.depth.size() != hand_mask.label.size())
    throw Error("farthest_hand_depth",
                "the mask is " + std::to_string(hand_mask.width) + "x" +
                    std::to_string(hand_mask.height) + " but the depth image is " +
                    std::to_string(depth.width) + "x" + std::to_string(depth.height));
  std::vector<float> z;
  for (size_t i = 0; i < hand_mask.label.size(); ++i)
    if (hand_mask.label[i] && depth.depth[i] > 0) z.push_back(depth.depth[i]);
  if (z.empty()) return 0;
  std::sort(z.begin(), z.end());
  // A hand's surface is sampled densely in depth, so its sorted depths have no gap wider than
  // kHandDepthGapM; mask pixels beyond such a gap (the mask bleeding onto the background) would
  // otherwise turn the whole background into unknown. Mixed-depth pixels at a depth edge can
  // bridge the gap, so the walk also stops kHandDepthExtentM beyond the median.
  size_t k = (z.size() - 1) / 2;
  const float limit = z[k] + kHandDepthExtentM;
  while (k + 1 < z.size() && z[k + 1] - z[k] <= kHandDepthGapM && z[k + 1] <= limit) ++k;
  return z[k];
}

DepthImage classify_observation(const DepthImage& depth, const LabelImage& hand_mask,
                                const FramePreparationOptions& o) {
  check_image_buffer(depth, "classify_observation: the depth image");
  check_image_buffer(hand_mask, "classify_observation: the mask");
  if (depth.width != hand_mask.width || depth.height != hand_mask.height)
    throw Error("classify_observation",
                "the mask is " + std::to_string(hand_mask.width) + "x" +
                    std::to_string(hand_mask.height) + " but the depth image is " +
                    std::to_string(depth.width) + "x" + std::to_string(depth.height));
  const float z_far = farthest_hand_depth(depth, hand_mask);
  const float free_beyond = z_far + static_cast<float>(o.background_margin_m);
  DepthImage out = depth;
  std::vector<float>& d = out.depth;
  const std::vector<char> enclosed =
      o.enclosed_holes_unknown ? enclosed_by_mask(hand_mask) : std::vector<char>();
  for (size_t i = 0; i < d.size(); ++i) {
    if (hand_mask.label[i]) {
      // Hand: keep the measurement; a hole stays 0 (missing).
    } else if (d[i] == 0 && !enclosed.empty() && enclosed[i]) {
      // A hole the hand surrounds: a sensor shadow, not background. Unknown.
    } else if (d[i] == 0 || d[i] > free_beyond) {
      // Behind the hand (or beyond the sensor's range): the model may not be there.
      d[i] = kBackgroundDepth;
    } else {
      // Outside the mask but not behind the hand: the wrist and forearm (not in the mask), or
      // something in front. Unknown, so it neither attracts nor repels the model.
      d[i] = 0;
    }
  }
  return out;
}

PreparedImage prepare_image(const LoadedFrame& frame, const FramePreparationOptions& o) {
  check_loaded_frame(frame);
  PreparedImage out;
  out.camera = frame.camera;
  // Without a mask: the segmentation's (nearest depth blob, forearm cut at the wrist), used
  // like a given mask, so a real forearm in view is unknown rather than hand.
  if (frame.mask) {
    out.mask = *frame.mask;
  } else {
    try {
      out.mask = segment_hand(frame.depth, frame.camera, o.segmentation, nullptr, frame.name);
    } catch (const Error& e) {
      throw Error(frame.depth_path, e.what());
    }
  }
  try {
    out.observed = classify_observation(frame.depth, out.mask, o);
    out.window = crop_window_from_mask_bbox(out.mask, o.mask_pad_fraction);
  } catch (const Error& e) {
    throw Error(frame.mask_path.empty() ? frame.depth_path : frame.mask_path,
                frame.name + ": " + e.what());
  }
  return out;
}

CalibrationFrame prepare_calibration_frame(const LoadedFrame& frame, const Pose& theta, int tile,
                                           const FramePreparationOptions& o) {
  if (tile < 1) throw Error(frame.name, "tile size must be positive");
  return prepare_calibration_frame(frame, prepare_image(frame, o), theta, tile);
}

CalibrationFrame prepare_calibration_frame(const LoadedFrame& frame, const Pose& theta,
                                           const HandModel&, const Eigen::VectorXd&, int tile,
                                           const FramePreparationOptions& o) {
  return prepare_calibration_frame(frame, theta, tile, o);
}

void check_pose_sees_hand(const LoadedFrame& frame, const CalibrationFrame& tile,
                          const HandModel& model, const Eigen::VectorXd& beta, const Pose& pose,
                          const std::string& source) {
  const TileRenderer renderer(model.triangles(), {}, tile.camera.width, tile.camera.height);
  const DepthImage r = renderer.render(model.upsilon(pose, beta), tile.camera);
  const std::vector<float>& o = tile.observed.depth;
  long over_hand = 0, rendered = 0;
  for (size_t i = 0; i < o.size(); ++i) {
    if (r.depth[i] >= kBackgroundDepth) continue;
    ++rendered;
    over_hand += o[i] > 0 && o[i] < kBackgroundDepth;
  }
  if (over_hand > 0) return;
  char where[200];
  std::snprintf(where, sizeof where,
                "the model at this pose (wrist at %.3g, %.3g, %.3g m) covers none of the frame's "
                "hand pixels (%ld model pixels in its %dx%d tile)",
                pose[kTransX], pose[kTransY], pose[kTransZ], rendered, tile.camera.width,
                tile.camera.height);
  const bool inline_pose = frame.pose_path.empty();
  throw Error(inline_pose ? source : frame.pose_path,
              frame.name + (inline_pose ? "'s inline pose: " : ": ") + where +
                  ": a pose behind the camera, of another frame or in another camera's "
                  "coordinates?");
}

CalibrationFrame prepare_calibration_frame(const LoadedFrame& frame, const PreparedImage& image,
                                           const Pose& theta, int tile) {
  if (tile < 1) throw Error(frame.name, "tile size must be positive");
  check_pose_finite(theta, frame.name + " (start pose)");
  CalibrationFrame out;
  out.name = frame.name;
  out.camera = tile_intrinsics(image.camera, image.window, tile, tile);
  out.initial_pose = theta;
  // Nearest-neighbour sampling commutes with the per-pixel classification, and samples outside
  // the image come out 0: unknown, not free space.
  out.observed = resample_to_tile(image.observed, image.camera, image.window, tile, tile);
  const std::vector<float>& d = out.observed.depth;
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
