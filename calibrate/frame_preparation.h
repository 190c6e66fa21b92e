#pragma once
// From a real full-resolution depth frame (io/frame_manifest.h) to the W x W observed tile the
// lifted energy fits (calibrate/lifted_energy.h): a crop window around the hand, resampling, and
// the classification of every tile pixel as hand depth, unknown (0, ignored) or known free space
// (kBackgroundDepth). See docs/cli.md, "How frames are prepared".
#include <Eigen/Core>

#include "calibrate/lifted_energy.h"
#include "io/frame_manifest.h"

namespace glove {

struct FramePreparationOptions {
  // With a mask: the mask's bounding box grown by this fraction on every side.
  double mask_pad_fraction = 0.1;
  // With a mask: non-hand pixels farther than the farthest masked depth plus this are known
  // free space; nearer ones (wrist, forearm, objects in front) are unknown.
  double background_margin_m = 0.03;
};

// The frame as the calibration sees it. Needs frame.initial_pose (throws glove::Error naming the
// frame otherwise) and β with the model's K entries. Throws glove::Error if the tile has no hand
// pixel, or if the crop window reaches behind the camera.
CalibrationFrame prepare_calibration_frame(const LoadedFrame& frame, const HandModel& model,
                                           const Eigen::VectorXd& beta, int tile,
                                           const FramePreparationOptions& options = {});
// The same with the start pose given (frame.initial_pose is ignored), so a caller with a pose
// of its own (the tracker) need not copy the full-resolution frame to set it.
CalibrationFrame prepare_calibration_frame(const LoadedFrame& frame, const Pose& pose,
                                           const HandModel& model, const Eigen::VectorXd& beta,
                                           int tile, const FramePreparationOptions& options = {});

}  // namespace glove
