#pragma once
// From a real full-resolution depth frame (io/frame_manifest.h) to the W x W observed tile the
// lifted energy fits (calibrate/lifted_energy.h): a crop window around the hand, resampling, and
// the classification of every tile pixel as hand depth, unknown (0, ignored) or known free space
// (kBackgroundDepth). See docs/cli.md, "How frames are prepared".
#include <vector>

#include <Eigen/Core>

#include "calibrate/lifted_energy.h"
#include "calibrate/segmentation.h"
#include "io/frame_manifest.h"

namespace glove {

struct FramePreparationOptions {
  // With a mask: the mask's bounding box grown by this fraction on every side.
  double mask_pad_fraction = 0.1;
  // With a mask: non-hand pixels farther than the farthest masked depth (farthest_hand_depth)
  // plus this are known free space; nearer ones (wrist, forearm, objects in front) are unknown.
  double background_margin_m = 0.03;
  // With a mask: pixels without depth that the mask encloses (no 4-connected path of non-mask
  // pixels to the image border), such as the sensor's shadow beside a finger bent in front of
  // the palm, are unknown rather than free space: the palm lies behind them.
  bool enclosed_holes_unknown = true;
  // Without a mask: how the hand is segmented (calibrate/segmentation.h). The initializer reads
  // the same field (PoseInitOptions::preparation), so both see one mask.
  SegmentationOptions segmentation;
};

// The frame as the calibration sees it: a tile x tile crop of the mask's bounding box (so it
// depends on no pose or shape), with frame.initial_pose as its start pose. Throws glove::Error
// naming the frame if it has no initial pose or the tile has no hand pixel.
CalibrationFrame prepare_calibration_frame(const LoadedFrame& frame, int tile,
                                           const FramePreparationOptions& options = {});
// Until stop 28 the crop took the model and β, which it no longer reads.
[[deprecated(
    "model and beta are not read: call prepare_calibration_frame(frame, tile, "
    "options)")]] CalibrationFrame
prepare_calibration_frame(const LoadedFrame& frame, const HandModel& model,
                          const Eigen::VectorXd& beta, int tile,
                          const FramePreparationOptions& options = {});
// The frame at its own resolution, classified like the tiles: `observed` holds hand depth
// (mask pixels; 0 where the sensor has none), 0 for unknown (outside the mask but not behind
// the hand: wrist, forearm, objects in front) and kBackgroundDepth for known free space.
struct PreparedImage {
  Intrinsics camera;  // the frame's own
  LabelImage mask;    // the given mask, or the segmentation's (calibrate/segmentation.h)
  DepthImage observed;
  CropWindow window;  // the mask's bounding box, padded: what the tiles show
};
// Throws glove::Error naming the frame (and its mask or depth file) if the mask is empty or of
// another size than the depth, or if it has no mask and segmentation finds no hand.
PreparedImage prepare_image(const LoadedFrame& frame, const FramePreparationOptions& options = {});
// Per pixel: 1 where the pixel is outside the mask and the mask encloses it (no 4-connected path
// of non-mask pixels to the image border), else 0.
std::vector<char> enclosed_by_mask(const LabelImage& mask);
// The widest gap between consecutive sorted depths of one hand surface (the depth of a hand's
// pixels is continuous well below this at any sensor resolution Glove accepts), and the farthest
// a hand pixel lies behind the median hand depth (a hand is about 0.19 m long; the mask leaves
// the forearm out).
inline constexpr float kHandDepthGapM = 0.03f;
inline constexpr float kHandDepthExtentM = 0.2f;
// The farthest depth of the mask's pixels with depth that is reached from their median without
// a gap wider than kHandDepthGapM and at most kHandDepthExtentM beyond it: the farthest hand
// depth, robust to mask pixels that bleed onto the background. 0 when no mask pixel has depth.
// Throws glove::Error if the sizes differ.
float farthest_hand_depth(const DepthImage& depth, const LabelImage& hand_mask);
// The per-pixel classification of PreparedImage::observed. Throws if the sizes differ.
DepthImage classify_observation(const DepthImage& depth, const LabelImage& hand_mask,
                                const FramePreparationOptions& options = {});

// The same with the start pose given (frame.initial_pose is ignored), so a caller with a pose
// of its own (the tracker) need not copy the full-resolution frame to set it.
CalibrationFrame prepare_calibration_frame(const LoadedFrame& frame, const Pose& pose, int tile,
                                           const FramePreparationOptions& options = {});
[[deprecated(
    "model and beta are not read: call prepare_calibration_frame(frame, pose, tile, "
    "options)")]] CalibrationFrame
prepare_calibration_frame(const LoadedFrame& frame, const Pose& pose, const HandModel& model,
                          const Eigen::VectorXd& beta, int tile,
                          const FramePreparationOptions& options = {});
// Throws glove::Error naming where `pose` came from (frame.pose_path, else `source`, the
// manifest that holds it inline) when the model at `pose` covers none of `tile`'s hand pixels:
// a pose behind the camera, of another frame or in another camera's coordinates converges to a
// fit of nothing at all (the whole silhouette missed costs the same for every shape), so a given
// start pose must touch the hand. A pose a few centimetres off still does. One render.
void check_pose_sees_hand(const LoadedFrame& frame, const CalibrationFrame& tile,
                          const HandModel& model, const Eigen::VectorXd& beta, const Pose& pose,
                          const std::string& source);
// The tile of an already prepared image (so its mask and classification are computed once).
CalibrationFrame prepare_calibration_frame(const LoadedFrame& frame, const PreparedImage& image,
                                           const Pose& pose, int tile);

}  // namespace glove
