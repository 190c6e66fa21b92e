#pragma once
// The paper's tracking experiment (Sec. 8, Fig. 8 and 11) on synthetic subjects with ground truth
// (issue 5, §4; `glove eval tracking`). Per subject:
//   S3  template tracking with temporal coherence (first frame from the initializer);
//   S4  calibration (K = 5) on F evenly spaced frames of S3's track, then tracking again with the
//       personalized model;
//   S1  template, every frame on its own (the initializer seeds each frame), on every
//       `independent_stride`-th frame;
//   S2  as S4 but from S1's poses, tracked like S1;
//   and the part accuracy of models calibrated with K = 1..5 components (S4's procedure);
//   GT  tracking with the subject's true β (K = 5), the floor for S4.
// Markers are fitted per run on an equally spaced fraction of its frames (track/markers.h;
// TrackingExperimentOptions::marker_fraction, the paper's 5 % by default).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "energy/pose_prior.h"
#include "track/markers.h"
#include "track/part_classification.h"
#include "track/synthetic_sequence.h"
#include "track/tracker.h"

namespace glove {

struct TrackingExperimentOptions {
  int subjects = 5;
  int frames = 300;
  std::uint64_t seed = 1;
  int calibration_frames = 20;  // F, evenly spaced over the track that seeds the calibration
  int calibration_tile = 256;
  // S1/S2 seed every frame with the initializer (3-5 s per frame on two cores, docs/track.md), so
  // they run on every n-th frame; 0 skips them.
  int independent_stride = 30;
  std::vector<int> part_K = {1, 2, 3, 4, 5};  // K values of the part-accuracy curve
  double marker_fraction = 0.05;              // |H| / N of the marker fit (paper: 5 %)
  // Rounds of personalization: round 1 calibrates on S3's track; each further round tracks the
  // whole sequence with the last β and calibrates again on that track (the calibration's poses
  // then start from a tracker that already had the subject's shape). Applies to S4 and K1..K4.
  // 3 by default: on 2 subjects x 120 frames, one round gave S4/S3 = 0.68 with β far off
  // (β_3 = 2.0 for a true -0.84), two rounds 0.45; on 5 x 300, two rounds 0.69 and three 0.64
  // (docs/benchmarks.md).
  int calibration_rounds = 3;
  // Also track with the subject's true β ("GT"): the floor a perfect calibration would reach.
  bool oracle = true;
  TrackerOptions tracker;
  SyntheticSequenceOptions sequence;  // frames and seed are set per subject from the above
  std::function<void(const std::string&)> log;
};

// One tracking run of one subject.
struct TrackingRun {
  std::string setting;  // "S1" .. "S4", or "K3" for the part-accuracy runs
  int K = 5;
  Eigen::VectorXd beta;
  std::vector<int> frames;  // sequence indices tracked
  std::vector<Pose> poses;
  MarkerErrors markers;
  PartAccuracy parts;
  double seconds = 0;
  int reinitializations = 0;
  int refinements = 0;  // frames the tracker's refinement ran on (TrackerOptions::refine_every)
  double frames_per_second() const { return seconds > 0 ? frames.size() / seconds : 0; }
};

struct SubjectTracking {
  Eigen::VectorXd beta_gt;
  std::vector<TrackingRun> runs;
  const TrackingRun* run(const std::string& setting) const;
};

// One setting pooled over subjects.
struct PooledSetting {
  std::string setting;
  double marker_mean_mm = 0;           // over all (frame, marker) pairs of all subjects
  double marker_held_out_mean_mm = 0;  // the same without the frames the markers were fitted on
  std::vector<double> d_mm, fraction;  // Fig. 8 curve over all frames of all subjects
  double part_accuracy = 0;            // pixels pooled
  double frames_per_second = 0;        // frames / seconds over all subjects
  int reinitializations = 0;
  int refinements = 0;
};

struct TrackingExperimentResult {
  std::vector<std::string> marker_names;
  std::vector<SubjectTracking> subjects;
  std::vector<PooledSetting> pooled;  // S1..S4 (those run), GT, then K1..K4
  double marker_fraction = 0;         // the options' |H| / N the markers were fitted on
  double seconds = 0;
  const PooledSetting* setting(const std::string& name) const;
};

TrackingExperimentResult run_tracking_experiment(const PosePrior& prior,
                                                 const TrackingExperimentOptions& options);

}  // namespace glove
