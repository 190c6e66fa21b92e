#pragma once
// Hand segmentation of a full-resolution depth frame without a mask (issue 4, §2; docs/
// segmentation.md): the nearest connected depth blob within a depth band, with the forearm cut
// at the wrist.
//   1. Seed depth z0: the `seed_fraction` quantile of the valid depths (not the single nearest
//      pixel, which is often a flying pixel).
//   2. Blob: 8-connected components of the valid pixels nearer than z0 + depth_band_m whose
//      neighbour depth steps are below step_m; the one holding most pixels nearer than z0 wins.
//   3. Wrist cut: the blob's 3D points and their principal axis; the fingertip end is the end
//      with the palm (clearly wider than a forearm, when one is in view), else the end away from
//      the image border, else the end farther from the median of the blob's surface along the
//      axis. Along the axis, past the palm's widest cross-section, the first one narrowed to the
//      forearm's width, plus wrist_offset_m, is the wrist (at most hand_length_m from the
//      fingertips); everything beyond it is cut. The region kept is the hand without the wrist,
//      as in the hadjust masks (IoU 0.91-1.00 against them).
// Measured figures and tuning: docs/segmentation.md.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "render/camera.h"
#include "render/depth_image.h"

namespace glove {

struct SegmentationOptions {
  double min_depth_m = 0.1;      // nearer depths are sensor artefacts
  double max_depth_m = 4.0;      // farther ones are background
  double seed_fraction = 0.005;  // z0 = this quantile of the valid depths, with at least
                                 // 10 valid pixels nearer than z0
  double depth_band_m = 0.20;    // the hand lies within this depth behind z0
  double step_m = 0.02;          // max depth step between 8-neighbours of one blob
  int min_blob_pixels = 30;      // fewer: not a hand
  // A blob covering less surface than this (a hand is ≈ 100-150 cm²) is not the hand but
  // something small in front of it: it is dropped and the seed taken again behind it.
  double min_blob_area_m2 = 0.003;
  // A "hand" covering more surface than this after the wrist cut is none: a wall, a table or a
  // body with no hand in front of it, or a hand merged with what it touches. Refused (a mask is
  // needed there) rather than fitted as a slab of wall.
  double max_hand_area_m2 = 0.06;
  double max_hand_width_m = 0.30;  // the same for its width across the axis (a spread hand: ~0.22)
  int max_attempts = 8;
  // Wrist cut (all distances along the principal axis, from the fingertip end).
  bool cut_wrist = true;
  double bin_m = 0.005;         // width-profile bin
  double palm_zone_m = 0.15;    // the palm's widest bin lies this near the fingertips
  double hand_length_m = 0.20;  // fingertips to wrist, at most (adult hands: 0.17-0.21 m)
  // A blob longer than hand_length_m + this has a forearm in view, and only then is the palm's
  // width what tells its ends apart (a hand alone is about as wide near either end).
  double min_forearm_m = 0.05;
  double narrow_ratio = 1.1;      // "narrowed to the forearm": width ≤ this × forearm width
  double wrist_offset_m = 0.045;  // the wrist lies this far beyond that narrowing
};

// Throws glove::Error naming `what` and the field unless every length is a finite positive
// number (bin_m at least 0.1 mm), seed_fraction lies in (0, 1), min_depth_m < max_depth_m, and
// the counts are at least 1. segment_hand calls it.
void check_options(const SegmentationOptions& o, const std::string& what);

struct SegmentationReport {
  double seed_depth_m = 0;                             // z0
  int blob_pixels = 0;                                 // before the wrist cut
  int hand_pixels = 0;                                 // in the returned mask
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // of the blob's points, camera frame
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();      // principal axis, fingertips → arm
  bool wrist_cut = false;                              // something was cut
  double blob_length_m = 0;                            // blob extent along the axis
  double cut_at_m = 0;                                 // the cut's distance from the fingertip end
  std::vector<double> width_profile_m;  // cross-section width per bin from the fingertips
};

// A hand mask (kMaskHand = hand, 0 = other) of depth's size. K gives the size and the
// unprojection. Throws glove::Error naming `frame_name` if the frame has no valid depth or no
// blob of min_blob_pixels.
LabelImage segment_hand(const DepthImage& depth, const Intrinsics& K,
                        const SegmentationOptions& options = {},
                        SegmentationReport* report = nullptr,
                        const std::string& frame_name = "depth frame");

// Intersection over union of the non-zero pixels of two same-size masks (1 when both are
// empty). Throws glove::Error on a size mismatch.
double mask_iou(const LabelImage& a, const LabelImage& b);

}  // namespace glove
