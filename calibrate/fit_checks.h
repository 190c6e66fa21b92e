#pragma once
// Plausibility checks of a finished calibration. The LM ends "converged" at whatever minimum it
// reached, and a wrong initial pose or a mask of another frame gives one too: a shape no hand
// has, or one frame the shape does not explain. These checks turn such fits into warnings a user
// sees (stderr, metrics.json) instead of a silent exit 0.
#include <span>
#include <string>
#include <vector>

#include "calibrate/calibrator.h"
#include "io/frame_manifest.h"

namespace glove {

struct FitCheckOptions {
  // A shape component this many population SDs from its mean (shape_components()) is rare
  // enough to name: 3 SD is one hand in 370 per component.
  double max_shape_sd = 3.0;
  // A frame whose final golden energy exceeds this multiple of the frames' median is named (with
  // three frames or more): its pose is likely wrong or its mask off.
  double max_frame_energy_ratio = 4.0;
  // A mask with more than this fraction of its pixels without depth is named: a sensor leaves
  // few hand pixels unmeasured (none in hadjust-user1's masks), a mask of another frame or one
  // registered to another camera leaves many.
  double max_mask_without_depth = 0.10;
  // A mask over more than this fraction of the image's border pixels is named: a hand (its
  // forearm) leaves the image on one side at most, an inverted mask or a depth image saved as
  // the mask covers nearly all of the border.
  double max_mask_border_fraction = 0.75;
};

// One sentence per finding, empty when the fit looks plausible; a fit that ended on a linear
// solver failure is one, and so is one that accepted no step and left the shape where it began.
// `frame_names[f]` names frame f (the result's order); `frame_names` may be empty, then frames are
// numbered from 1.
std::vector<std::string> check_fit(const CalibrationResult& result,
                                   const std::vector<std::string>& frame_names,
                                   const FitCheckOptions& options = {});

// The same for the inputs, before any fit: one sentence per frame whose mask is mostly pixels
// without depth (max_mask_without_depth), or covers most of the image's border
// (max_mask_border_fraction).
std::vector<std::string> check_frames(std::span<const LoadedFrame> frames,
                                      const FitCheckOptions& options = {});

}  // namespace glove
