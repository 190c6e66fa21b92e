#pragma once
// A model-based hand tracker (issue 5, §1): per frame a pose-only projected Levenberg-Marquardt
// on the golden energy with the pose prior (the lifted energy with F = 1 and β held fixed),
// started from the previous frame's pose (temporal coherence, the paper's S3/S4), or from the
// initializer on every frame (S1/S2). When the fit says the track is lost, the initializer
// re-seeds the frame and the better of the two fits is kept. See docs/track.md.
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibrate/frame_preparation.h"
#include "calibrate/lifted_energy.h"
#include "calibrate/pose_init.h"
#include "energy/pose_prior.h"
#include "io/frame_manifest.h"
#include "model/hand_model.h"
#include "render/tile_renderer.h"

namespace glove {

// PoseInitOptions for the tracker's refinement (TrackerOptions::refinement).
PoseInitOptions default_refinement_options();
// PoseInitOptions for the tracker's initializer: the defaults with two restarts. A track that
// starts in a wrong basin stays there (its own energy is its reference), so the first frame
// gets the more reliable search.
PoseInitOptions default_tracker_init_options();

struct TrackerOptions {
  int tile = 128;  // W = H of each frame's tile; the hand spans ~100-150 px at 640 x 480
  // Start each frame from the previous frame's pose (S3/S4). false: every frame on its own,
  // seeded by the initializer (S1/S2).
  bool temporal_coherence = true;
  int max_iterations = 15;           // LM iterations per frame
  double function_tolerance = 1e-3;  // per-frame LM stop on relative decrease
  double prior_weight = 1e-7;        // λ_prior, as in calibration
  // Lost track: the fitted frame's golden energy (per-pixel mean of squared metres) above
  // lost_factor × the median of the last `lost_window` kept frames, and above lost_floor.
  // Then the initializer re-seeds the frame. lost_factor <= 0 turns re-initialization off.
  double lost_factor = 4.0;
  // E_gold is a mean over the tile's pixels and a wrong silhouette pixel costs τ = 0.01 m²:
  // 2e-5 is 0.2 % of the tile's pixels wrong, about 1 % of the hand's where it covers a quarter
  // of the tile (the synthetic sequences' frames sit at 4-7e-5 with the true shape: noise).
  double lost_floor = 2e-5;
  int lost_window = 15;
  // Suspect track, checked before the lost test: E_gold above refine_factor × the median of the
  // last `lost_window` kept frames and above lost_floor. Then refine_pose (calibrate/pose_init.h,
  // with `refinement` below) runs from the fitted pose and its result is kept when it lowers
  // E_gold + λ·prior. It pulls back a finger that slid into a neighbouring basin, which a
  // frame-to-frame LM cannot. <= 0: off.
  double refine_factor = 1.5;
  // Also refine every n-th tracked frame whatever its energy (0: never): a track that started
  // wrong, or drifted slowly, raises its own reference and is not suspect by the test above.
  int refine_every = 10;
  // The refinement's searches and LM (calibrate/pose_init.h). Default: one digit-search pass
  // (~500 tiles), no global search, 5 LM iterations; about 0.15 s at tile 128 on two cores
  // (5 x 300 frames: 25 -> 17 frames/s with ~37 refinements per 300).
  PoseInitOptions refinement = default_refinement_options();
  // The initializer (first frame, re-initialization, S1/S2); default_tracker_init_options().
  PoseInitOptions init = default_tracker_init_options();
  FramePreparationOptions preparation;
  // track_sequence: keep every frame's tile in its TrackedFrame. false drops each after the
  // progress callback has seen it (a 2000-frame track at 1024² tiles would hold 8 GiB of them;
  // glove track copies the few it draws in the callback).
  bool keep_tiles = true;
};

// Throws glove::Error naming `what` and the field for options the tracker cannot run as
// documented: a tile outside 8..kMaxImageSide, max_iterations below 1, a NaN or negative
// tolerance, λ or lost_floor, a NaN lost_factor or refine_factor (≤ 0 turns either off),
// lost_window below 1, refine_every below 0, and what check_options refuses of `refinement`,
// `init` and the preparation's segmentation. The constructor calls it.
void check_options(const TrackerOptions& o, const std::string& what = "tracker");

struct TrackedFrame {
  std::string name;
  Pose pose = Pose::Zero();
  double golden = 0, prior = 0;  // energy parts of the kept fit (prior already × λ)
  // What the suspect and lost tests compare the fit's E_gold with: the median of the last
  // lost_window kept frames' E_gold (the upper one of an even count); each test's threshold is
  // max(lost_floor, its factor × this). Reported also when both tests are off. 0 when there was
  // none: the first frame, and a frame the initializer seeded before the tests (without temporal
  // coherence or a manifest pose). A lost frame that the initializer re-seeded keeps the
  // reference it failed.
  double reference_golden = 0;
  int iterations = 0;
  bool initialized = false;  // seeded by the initializer (first frame, S1/S2 or re-init)
  bool refined = false;      // the suspect-track refinement ran on this frame
  bool lost = false;         // the track-lost test fired on this frame
  double seconds = 0;
  CalibrationFrame tile;  // the observed tile and its camera, for overlays and metrics
};

struct TrackingResult {
  std::vector<TrackedFrame> frames;
  int reinitializations = 0;
  int refinements = 0;
  double seconds = 0;  // the whole sequence, the first frame's initializer (5-10 s) included
  // Over `seconds`: on a short sequence the first frame's initialization dominates; each
  // TrackedFrame's own `seconds` gives the per-frame rate.
  double frames_per_second() const { return seconds > 0 ? frames.size() / seconds : 0; }
};

class Tracker {
 public:
  // model and prior must outlive the tracker; β has the model's K entries.
  Tracker(const HandModel& model, const Eigen::VectorXd& beta, const PosePrior& prior,
          const TrackerOptions& options = {});

  // Tracks one frame. The start pose is, in this order: frame.initial_pose when given, the
  // previous frame's pose (temporal coherence), or the initializer's. Throws glove::Error
  // naming the frame when it has no hand pixels, fails check_loaded_frame, or shows the other
  // hand than the model's (check_model_hand).
  TrackedFrame step(const LoadedFrame& frame);
  // Forgets the previous frame (the next step starts afresh).
  void reset();

  const Eigen::VectorXd& beta() const { return beta_; }
  const TrackerOptions& options() const { return options_; }

 private:
  // Pose-only LM from `start` on the frame; fills pose, energies, iterations, tile.
  TrackedFrame fit(const LoadedFrame& frame, const Pose& start) const;

  const HandModel& model_;
  Eigen::VectorXd beta_;
  const PosePrior& prior_;
  TrackerOptions options_;
  TileRenderer renderer_;
  std::optional<Pose> previous_;
  long frames_since_refine_ = 0;       // tracked frames since the last refinement
  std::vector<double> recent_golden_;  // golden energy of the last kept frames
};

// What track_sequence would fail on minutes in, found before the first frame: prepares every
// frame as the tracker does (mask or segmentation, crop; throws glove::Error naming the frame
// without a usable hand) and checks that every given pose sees its frame's hand
// (check_pose_sees_hand; `source` names the manifest of inline poses). Returns what it saw that
// is not an error.
struct TrackingInputReport {
  // Entry i: the IoU of the hand masks (given or segmented) of frames i and i + 1, NaN where the
  // two differ in size. Frame-to-frame tracking assumes the hand moved little: a sequence at a
  // sensor's rate shares most of its hand pixels from one frame to the next (`glove
  // synth-sequence`: 0.86-0.98), unrelated frames do not (hadjust-user1's eight calibration
  // poses: 0.27-0.67). docs/track.md, "Frames that are not a sequence".
  std::vector<double> consecutive_mask_iou;
  // Over the pairs compared (the finite entries): the lowest IoU and the median (the upper one
  // of an even count); NaN when no pair was compared (one frame, or every pair of two sizes).
  double min_iou() const;
  double median_iou() const;
};
// Below this IoU of two consecutive frames' hand masks the hand moved more than a frame-to-frame
// fit follows (docs/track.md, "Frames that are not a sequence").
inline constexpr double kSequenceMaskIou = 0.5;
// The warning that the frames do not look like a sequence, or "" when they do. It counts the
// pairs (i, i + 1) whose frame i + 1 starts from frame i's fit: temporal coherence on, no manifest
// pose on frame i + 1, both frames of one size. It warns when more than half of them overlap less
// than kSequenceMaskIou, and names the lowest pair. input comes from check_tracking_inputs on
// the same frames.
std::string not_a_sequence_warning(std::span<const LoadedFrame> frames,
                                   const TrackingInputReport& input, bool temporal_coherence);
TrackingInputReport check_tracking_inputs(const HandModel& model, const Eigen::VectorXd& beta,
                                          std::span<const LoadedFrame> frames,
                                          const TrackerOptions& options, const std::string& source);

// Tracks a sequence with one Tracker. progress (optional) is called after every frame, with its
// tile whatever options.keep_tiles says. Throws glove::Error for no frames, and as
// Tracker::step does.
TrackingResult track_sequence(const HandModel& model, const Eigen::VectorXd& beta,
                              std::span<const LoadedFrame> frames, const PosePrior& prior,
                              const TrackerOptions& options = {},
                              const std::function<void(int, const TrackedFrame&)>& progress = {});

}  // namespace glove
