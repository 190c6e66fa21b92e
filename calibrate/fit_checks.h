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
  // A mask with fewer pixels with depth than this is named: at a few hundred pixels the
  // silhouette holds too little of the hand's contour to fit a shape (hadjust-user1's smallest
  // frame has 3203).
  int min_hand_pixels = 300;
  // A segmented region (a frame without a mask) more of whose outline than this fraction
  // continues into depth just beyond it (a neighbour outside within continuation_step of its
  // depth) is named: a hand's outline meets the background, and the forearm at the wrist cut
  // (hadjust-user1 without its masks: 5-9 %). A larger share is a piece cut out of a larger
  // surface: a hand touching something, or a depth_unit too large, whose depth steps break the
  // hand's surface into pieces (a 640 x 480 hand read 10 times too far: 21 %).
  double max_outline_continuing = 0.15;
  double continuation_step = 0.03;  // relative to the pixel's depth
  // A masked point cloud (its 2nd to 98th percentile along the camera's x, y and z) longer than
  // this, or shorter than the minimum, in metres, is named: an adult hand with a piece of the
  // wrist spans 0.1-0.3 m, so a span outside [0.05, 0.6] m is a wrong depth_unit or focal length
  // more likely than a hand.
  double min_hand_span_m = 0.05, max_hand_span_m = 0.6;
  // Points whose SD along their least principal axis is below this, in metres, are named: a
  // wall or a table. A hand has more relief even held flat (hadjust-user1: 5.4-20 mm; the
  // template's rest pose facing the camera: 8.6 mm); a plane has the sensor's noise (≈ 2 mm at
  // 1 m for a structured-light camera; a rendered plane 0.2 mm).
  double min_hand_relief_m = 0.0025;
  // A fit whose shape components all end within this many population SDs of where they
  // started (with at least one iteration) is named: it has in effect not moved (hadjust-user1's
  // fit moves β_2 by 1.14 SD; two frames of it at --tile 128 by 0.0004 SD at most).
  double min_shape_change_sd = 0.01;
  // A frame whose fitted model overlaps its hand pixels in the tile by less than this IoU
  // (unknown pixels left out of the union) is named: the fits of hadjust-user1's frames overlap
  // by 0.886-0.938, a hand fitted from the wrong side (its fingers where the wrist is) by 0.74.
  double min_silhouette_iou = 0.8;
  // Intrinsics with fx and fy this far apart (ratio), or a horizontal field of view outside
  // [min, max] degrees, are named: depth cameras have square pixels and fields of view of
  // 30-120°.
  double max_focal_ratio = 1.25;
  double min_field_of_view_deg = 10, max_field_of_view_deg = 150;
};

// One sentence per finding, empty when the fit looks plausible; a fit that ended on a linear
// solver failure is one, and so is one that left the shape where it began
// (min_shape_change_sd).
// `frame_names[f]` names frame f (the result's order); `frame_names` may be empty, then frames are
// numbered from 1.
std::vector<std::string> check_fit(const CalibrationResult& result,
                                   const std::vector<std::string>& frame_names,
                                   const FitCheckOptions& options = {});

// The silhouette overlap of each frame's fit, in the tile: |R ∩ H| / |R ∪ H| for the model's
// pixels R (result.poses[f], result.beta) and the hand pixels H of frames[f].observed, model
// pixels over unknown ones (0) left out. One render per frame.
std::vector<double> tile_silhouette_ious(const HandModel& model,
                                         std::span<const CalibrationFrame> frames,
                                         const CalibrationResult& result);
// One sentence per frame whose overlap is below min_silhouette_iou: a fit in a wrong basin ends
// "converged" with an energy no check above can call high on its own (one frame, or all alike).
std::vector<std::string> check_fit_silhouettes(const HandModel& model,
                                               std::span<const CalibrationFrame> frames,
                                               const CalibrationResult& result,
                                               const std::vector<std::string>& frame_names,
                                               const FitCheckOptions& options = {});

// The same for the inputs, before any fit: one sentence per frame whose mask is mostly pixels
// without depth (max_mask_without_depth), covers most of the image's border
// (max_mask_border_fraction), holds too few pixels with depth (min_hand_pixels), a point cloud
// no hand spans (min/max_hand_span_m) or one as flat as a wall (min_hand_relief_m); the last
// three are checked on the segmentation's region (segment_hand, default options) of a frame
// without a mask. And one per intrinsics (shared ones once) with non-square pixels or an
// implausible field of view.
std::vector<std::string> check_frames(std::span<const LoadedFrame> frames,
                                      const FitCheckOptions& options = {});

}  // namespace glove
