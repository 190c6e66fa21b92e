#pragma once
// Synthetic tracking sequences with ground truth (issue 5, §4): a subject with β drawn from the
// population model moves smoothly through poses drawn from the pose prior; full sensor frames are
// rendered with the sensor-noise model, with the ground-truth silhouette as mask, the
// ground-truth part labels and ground-truth markers (two semantic surface points per digit).
// Deterministic for a seed. See docs/track.md.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibrate/synthetic.h"
#include "io/frame_manifest.h"
#include "track/markers.h"

namespace glove {

struct SyntheticSequenceOptions {
  int frames = 300;
  std::uint64_t seed = 1;
  // A 320 x 240 depth camera like the one of hadjust-user1 (a sequence of 300 frames then holds
  // ~140 MB of depth, masks and labels).
  Intrinsics sensor{320, 240, 287.26, 287.26, 159.0, 119.0, 0.001, Handedness::kRight};
  SensorNoiseOptions noise{.enabled = true};
  double background_m = 1.0;  // depth of the wall behind the hand
  // A new articulation from the prior every key_frames frames, eased in between (at 30 fps a
  // new hand shape every second).
  int key_frames = 30;
  // Global motion: slow sinusoids with random phases, periods of 4-9 s at 30 fps.
  double rotation_amplitude_deg = 25;     // about the view axis; 0.6 × this out of plane
  double translation_amplitude_m = 0.04;  // in x and y; depth 0.45-0.6 m
};

struct SyntheticSequence {
  Eigen::VectorXd beta_gt;  // K = the model's
  std::vector<Pose> poses_gt;
  std::vector<LoadedFrame> frames;    // full sensor frames, mask = true silhouette, no poses
  std::vector<LabelImage> labels_gt;  // HandPart per pixel, full sensor size
  MarkerFrames markers_gt;            // per frame 3 x T
  std::vector<std::string> marker_names;
};

// The markers: for each digit its tip and a point on the back of its middle joint (PIP; IP for
// the thumb), as vertex indices of the coarse template mesh.
struct MarkerDefinition {
  std::vector<std::string> names;
  std::vector<int> vertices;
};
MarkerDefinition default_marker_definition(const HandModel& model);

SyntheticSequence make_synthetic_sequence(const HandModel& model, const PosePrior& prior,
                                          const SyntheticSequenceOptions& options);

}  // namespace glove
