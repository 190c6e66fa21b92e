#pragma once
// Automatic pose initialization from one depth frame (issue 4, §3): the paper took initial poses
// from a hand tracker; Glove finds them from the frame alone.
//   1. The hand's point cloud (mask pixels with depth; without a mask segment_hand's), its
//      centroid and principal axes: longest ≈ hand length, smallest ≈ palm normal.
//   2. A multi-hypothesis search in the spirit of PSO: each round renders all hypotheses (global
//      rotations around the PCA frame with both signs of both axes, × finger configurations from
//      the key poses and the prior mean) in ONE tiled render call, scores them by the golden
//      energy + λ·prior, keeps the best and perturbs them with shrinking spread.
//   3. A per-digit search (search_digits): each digit's four parameters in turn, the rest of the
//      pose fixed, over key-pose values, a flexion grid and prior samples, all rendered in one
//      call; a finger bent the wrong way has no overlap and so no LM gradient.
//   4. A pose-only Levenberg-Marquardt (LiftedEnergy, F = 1, shape fixed) with the pose prior
//      from the few best hypotheses; the lowest final energy wins.
//   5. A global search (search_global) around the winner: rotation, wrist and translation
//      candidates in one render call a round, with the digit search, then the LM again.
// Deterministic for a seed. See docs/init.md.
#include <cstdint>

#include <Eigen/Core>

#include "calibrate/frame_preparation.h"
#include "calibrate/segmentation.h"
#include "energy/golden_energy.h"
#include "energy/pose_prior.h"
#include "io/frame_manifest.h"
#include "model/hand_model.h"

namespace glove {

// The initializer's own defaults. `glove init`, `glove calibrate` and `glove eval real` run it
// with RealEvalOptions{}.init (calibrate/real_eval.h): tile 256 and three restarts.
struct PoseInitOptions {
  int tile = 128;       // tile size of the scoring (≈ the hand's pixel size at 320 x 240)
  int hypotheses = 64;  // per round, rendered in one call
  int rounds = 20;      // rounds after the first
  int elites = 16;      // hypotheses kept between rounds (a quarter per sign combination)
  // Spread of the perturbations in round 1, halved every two rounds.
  double rotation_sd_deg = 12.0;
  double translation_sd_m = 0.01;
  double joint_sd_deg = 10.0;
  // The model's centroid is placed this far behind the cloud's (a camera sees the front surface).
  double depth_offset_m = 0.01;
  // Orient the length axis away from where the mask is cut but the depth continues (the
  // forearm); off, or without a clear cue, both directions are searched.
  bool use_forearm_cue = true;
  // A side's votes count only where the depth beyond the cut goes on over at least this much
  // surface (m², flood-filled from the voting pixels through non-mask depth in steps under 3 cm):
  // a forearm does (hadjust-user1: 45-82 cm² beyond its masks), a sliver the segmentation cut off
  // a fingertip does not (a 640 x 480 render: 0.35 cm², whose 65 pixels had turned the search
  // round, fingers to the wrist).
  double min_forearm_area_m2 = 5e-4;
  int refine = 4;  // best hypotheses refined by the LM (one per sign combination)
  // Per-digit search (search_digits) before each LM: passes over the five digits (0: off) and
  // prior samples per digit and pass.
  int digit_rounds = 2;
  int digit_prior_samples = 8;
  // Global pattern search (search_global) around the LM's winner and at the start of
  // refine_pose: rounds (0: off) and random candidates per round.
  int global_rounds = 8;
  int global_samples = 32;
  int global_branches = 3;  // best first-round candidates also searched with the fingers
  // Derivative-free polish (polish_pose) of the LM's winner, in rounds (0: off). Off by default
  // here: the calibration's LM tends to reject every step from a polished pose, so
  // personalize() (calibrate/personalize.h) polishes the fitted poses instead.
  int polish_iterations = 0;
  int lm_iterations = 40;      // per refinement
  double prior_weight = 1e-7;  // λ_prior, as in calibration
  // The golden energy scored (√τ = 10 cm), as in calibration: personalize() passes the
  // calibration's, so that every energy its steps compare is one energy.
  GoldenEnergyOptions golden;
  std::uint64_t seed = 1;
  // Independent runs of the whole search (seeds seed, seed + 1000003, ...), the lowest final
  // energy kept. The search is stochastic and one run in a few lands in a mirrored or
  // wrongly-bent basin; a second run rarely does the same.
  int restarts = 1;
  const PosePrior* prior = nullptr;  // nullptr: PosePrior::default_prior()
  // The scoring tile's preparation, and without a mask its segmentation: pass calibration the
  // same options so both fit one mask.
  FramePreparationOptions preparation;
};

// Throws glove::Error naming `what` and the field for options no search can run with: a tile
// outside 8..kMaxImageSide, counts below their least (hypotheses, elites, restarts,
// global_samples: 1; the others 0) or above 65536, spreads, offsets, λ or the truncation NaN or
// out of range, and what check_options refuses of preparation.segmentation. initialize_pose,
// initialization_mask and the searches below call it. They do not check the model's hand against
// the frame's: check_handedness runs the initializer with the other hand's model on purpose.
void check_options(const PoseInitOptions& o, const std::string& what);

struct PoseInitReport {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // of the hand cloud, camera coordinates
  Eigen::Vector3d length_axis = Eigen::Vector3d::Zero(), normal_axis = Eigen::Vector3d::Zero();
  int cloud_points = 0;
  bool length_from_forearm = false;  // the forearm cue decided the length direction
  double search_energy = 0;  // best score of the hypothesis search (step 4), before the digit
                             // search, the LM and the global search (golden + λ prior)
  double digit_energy = 0;   // the LM winner's score after its digit search
  double energy = 0;         // after the LM (golden + λ prior)
  double golden = 0;         // golden part of `energy`
  int hypotheses_rendered = 0;
  double seconds = 0;
};

// The hand mask initialize_pose uses: frame.mask if given, else segment_hand's;
// both reduced to the pixels with a depth.
// Throws glove::Error naming the frame if no pixel qualifies.
LabelImage initialization_mask(const LoadedFrame& frame, const PoseInitOptions& options = {});

// A pose for `frame` (β with the model's K entries, usually β_mean). frame.initial_pose is
// ignored. Throws glove::Error naming the frame when it has no usable hand pixels.
Pose initialize_pose(const LoadedFrame& frame, const HandModel& model, const Eigen::VectorXd& beta,
                     const PoseInitOptions& options = {}, PoseInitReport* report = nullptr);

// Coordinate search over the digits in `tile` (a prepared frame; its initial_pose is ignored):
// for each digit in turn, candidates for its four parameters (the current values, every key
// pose's, a grid of proximal flexion × curl × abduction, local ±12° steps, prior samples) with
// the rest of `pose` fixed, all rendered in one call and scored by golden + λ·prior; the best is
// kept. Since only that digit moves, the full-tile energy ranks candidates exactly as the
// energy of the pixels it changes would. o.digit_rounds passes; never raises the score.
// `score`/`rendered`: optional outputs (final score, tiles rendered).
Pose search_digits(const CalibrationFrame& tile, const HandModel& model,
                   const Eigen::VectorXd& beta, const Pose& pose, const PoseInitOptions& o = {},
                   double* score = nullptr, int* rendered = nullptr);

// Pattern search over the global pose and the wrist around `pose` in `tile`, the fingers fixed:
// turns about the camera axes through the model's coarse centroid, the wrist's two angles,
// shifts of the centroid, and o.global_samples random moves of all of them, 98 candidates in
// one render call a round, scored by golden + λ·prior; the best strict improvement is taken, a
// round without one halves the steps (twice at most); o.global_rounds rounds at most. For a palm
// tilted wrongly where the LM stops on silhouette steps. Never raises the score.
Pose search_global(const CalibrationFrame& tile, const HandModel& model,
                   const Eigen::VectorXd& beta, const Pose& pose, const PoseInitOptions& o = {},
                   double* score = nullptr, int* rendered = nullptr);

// Derivative-free polish of `pose` in `tile`: each round steps every parameter by ±{1, 3, 8}
// (mm for translations, degrees for angles) in one render call and takes the best single move,
// or all improving moves together when that is better; stops when nothing improves or after
// `rounds`. The LM stops where silhouette steps make its finite differences disagree with the
// energy; this does not. `score`: golden + λ·prior at the result. Never raises the score.
Pose polish_pose(const CalibrationFrame& tile, const HandModel& model, const Eigen::VectorXd& beta,
                 const Pose& pose, int rounds, const PoseInitOptions& o = {},
                 double* score = nullptr);

// The later steps of initialize_pose from a given pose, in `tile`: the global pattern search (when
// o.global_rounds > 0, the default), the digit search, the pose-only LM, and the polish (when
// o.polish_iterations > 0). For re-initializing with another β (personalize() uses the fitted
// one). Fills report's digit_energy, energy, golden, hypotheses_rendered and seconds.
Pose refine_pose(const CalibrationFrame& tile, const HandModel& model, const Eigen::VectorXd& beta,
                 const Pose& pose, const PoseInitOptions& o = {}, PoseInitReport* report = nullptr);

}  // namespace glove
