#pragma once
// Marker localization (paper Sec. 8): marker t is a combination w_t (Σ w_t = 1; Glove also
// requires w_t >= 0, a convex combination, where the paper's weights are affine) of four
// vertices Y_t of the posed model P(θ_f; V(β), L(β)), with w_t fitted by least squares to the
// ground-truth positions G_ft over an equally spaced 5 % sample H of the frames:
//   w_t = argmin_{w >= 0, 1ᵀw = 1} Σ_{f∈H} ‖P(θ_f; V(β), L(β)) Y_tᵀ w − G_ft‖².
// Metrics: the mean marker error and, for D = 0..80 mm, the fraction of frames whose worst
// marker error is below D (the curves of the paper's Fig. 8 and 9). See docs/track.md.
#include <array>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/hand_model.h"

namespace glove {

// Ground truth or predicted marker positions: per frame 3 x T, metres, camera coordinates.
// A NaN column marks a marker that is not available in that frame.
using MarkerFrames = std::vector<Eigen::Matrix3Xd>;

// `count` frame indices equally spaced over n frames: max(1, round(fraction · n)) of them.
std::vector<int> equally_spaced_subset(int n, double fraction);

struct MarkerModel {
  std::vector<std::array<int, 4>> vertices;  // Y_t: four vertex indices per marker
  std::vector<Eigen::Vector4d> weights;      // w_t: barycentric, >= 0 and summing to 1
  int num_markers() const { return static_cast<int>(vertices.size()); }
};

// Picks, for each marker, the four vertices nearest to it on average over the frames in H, and
// fits their barycentric weights (w >= 0, Σw = 1, least squares over H): the marker stays
// inside its vertices' hull, so a fit on few frames cannot extrapolate (affine weights fitted
// on one frame reach |w| >> 1 where the four are nearly coplanar, and amplify every later
// vertex motion). posed[f]: the model's (coarse) posed vertices in frame f, 3 x M;
// truth[f]: 3 x T. Throws glove::Error on size mismatches, an empty H or a marker never seen in
// H. A tiny pull towards equal weights (1e-9 relative) keeps a degenerate fit unique.
MarkerModel fit_marker_model(std::span<const Eigen::Matrix3Xd> posed, const MarkerFrames& truth,
                             std::span<const int> H);

// The markers of one frame: column t = posed · Y_tᵀ w_t.
Eigen::Matrix3Xd predict_markers(const MarkerModel& m, const Eigen::Matrix3Xd& posed);

struct MarkerErrors {
  Eigen::MatrixXd error_m;      // frames x T distances, metres (NaN where no ground truth)
  double mean_m = 0;            // over all available (frame, marker) pairs
  std::vector<double> worst_m;  // per frame, the largest marker error (NaN: none available)
  // Frames the marker model was fitted on (H), and the mean over the other frames' pairs only:
  // the paper scores all frames, H included, where the fit is best (NaN when no pair is held out).
  std::vector<bool> fitted;
  double held_out_mean_m = 0;
  std::vector<double> d_mm;      // thresholds D, 0..max_mm
  std::vector<double> fraction;  // fraction of frames with worst error below D
};

// Errors of predicted against true markers, and the Fig. 8 curve for D = 0, step, ..., max_mm.
// `fitted`: the frames in H, left out of held_out_mean_m (throws on an index out of range).
MarkerErrors marker_errors(const MarkerFrames& predicted, const MarkerFrames& truth,
                           double max_mm = 80, double step_mm = 1,
                           std::span<const int> fitted = {});

// The whole evaluation for one tracked sequence: the model posed per frame (coarse mesh), the
// marker model fitted on an equally spaced `fraction` of the frames, errors over all frames
// (and over the frames outside H).
struct MarkerEvaluation {
  MarkerModel model;
  std::vector<int> fitted_frames;  // H
  MarkerFrames predicted;
  MarkerErrors errors;
};
MarkerEvaluation evaluate_markers(const HandModel& model, const Eigen::VectorXd& beta,
                                  std::span<const Pose> poses, const MarkerFrames& truth,
                                  double fraction = 0.05);
// The same for the frames a tracker returned (TrackingResult::frames, track/tracker.h): their
// poses, without copying them out first.
struct TrackedFrame;
MarkerEvaluation evaluate_markers(const HandModel& model, const Eigen::VectorXd& beta,
                                  std::span<const TrackedFrame> frames, const MarkerFrames& truth,
                                  double fraction = 0.05);

}  // namespace glove
