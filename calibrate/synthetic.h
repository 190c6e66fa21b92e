#pragma once
// The synthetic ground-truth experiment of paper Sec. 8 (Fig. 6, 7): a subject with known β and
// poses, rendered depth frames, and a calibration from β_mean and perturbed poses.
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "calibrate/calibrator.h"
#include "calibrate/personalize.h"

namespace glove {

// An optional sensor-noise model (docs/calibrate.md): Gaussian depth noise growing with depth
// squared (structured-light sensors), and missing pixels along silhouettes.
struct SensorNoiseOptions {
  bool enabled = false;
  double depth_sd_at_1m = 0.0025;   // m; σ(z) = depth_sd_at_1m · z², ≈0.6 mm at 0.5 m
  double silhouette_dropout = 0.5;  // probability that a hand pixel next to background is missing
};

// Applies the noise model to a rendered depth image in place (kBackgroundDepth and 0 pixels are
// left alone). Deterministic for the generator's state.
void apply_sensor_noise(DepthImage& depth, const SensorNoiseOptions& noise, std::mt19937_64& rng);

// Global rotation that shows the rest-pose hand fingers up in the image (−y) with the palm
// towards the camera (−z); and the hand's length axis (wrist to middle MCP) in the model frame.
Eigen::Matrix3d camera_facing_rotation(const HandModel& model);
Eigen::Vector3d hand_length_axis(const HandModel& model);

struct PosePerturbation {
  double translation_m = 0.010 / 1.7320508;  // per-axis SD (10 mm RMS in 3D)
  double global_rotation_deg = 5.0;          // SD of the rotation angle about a random axis
  double joint_deg = 10.0;                   // per-joint SD
};

struct SyntheticOptions {
  int frames = 40;
  int shape_dims = 5;  // K
  std::uint64_t seed = 1;
  int tile_size = 256;
  // The sensor the frames are seen by (a 640 x 480 depth camera); frames are cropped to a
  // window of `window_radius_m` around the hand and resampled to tiles.
  Intrinsics sensor{640, 480, 475.0, 475.0, 319.5, 239.5, 0.001, Handedness::kRight};
  double window_radius_m = 0.13;
  SensorNoiseOptions noise;
  PosePerturbation perturbation;
};

struct SyntheticSubject {
  Eigen::VectorXd beta_gt;
  std::vector<Pose> poses_gt;
  std::vector<CalibrationFrame> frames;  // observed tiles; initial poses perturbed from gt
};

// β_gt from the population model (β_1 ~ N(1, 0.087²), others ~ N(0, 1)), poses from the prior
// with a random hand placement facing the camera, depth rendered (and noised).
SyntheticSubject make_synthetic_subject(const HandModel& model, const PosePrior& prior,
                                        const SyntheticOptions& options);

struct SyntheticRun {
  SyntheticSubject subject;
  CalibrationResult result;
  double beta1_abs_err = 0;            // |β_1 − β_1^gt|
  double vertex_err_initial_mean = 0;  // metres, V(β_mean) vs V(β_gt), rest pose
  double vertex_err_final_mean = 0;
  double vertex_err_final_max = 0;
  // Per frame: mean distance between the posed coarse vertices of the fit and of the truth
  // (pose and shape errors together), metres; initial: β_mean at the perturbed pose.
  std::vector<double> posed_err_initial, posed_err_final;
  double seconds = 0;  // calibration wall time (not counting data generation)
  // The pipeline's steps when the fit was personalize()'s; default (not run) otherwise.
  PersonalizationResult pipeline;
  bool pipeline_run = false;
};
// The paper's protocol: one calibrate() from β_mean and the perturbed poses.
SyntheticRun run_synthetic_experiment(const HandModel& model, const PosePrior& prior,
                                      const SyntheticOptions& synthetic,
                                      const CalibrationOptions& calibration = {});
// The same subject and frames fitted by `glove calibrate`'s pipeline (personalize(): coarse to
// fine LM, the pose re-search with the fitted β, the polish) from the same perturbed poses. A
// perturbed finger can start in another basin (a thumb folded over the palm), which one LM run
// keeps and the re-search's digit search leaves.
SyntheticRun run_synthetic_experiment(const HandModel& model, const PosePrior& prior,
                                      const SyntheticOptions& synthetic,
                                      const PersonalizationOptions& pipeline);

// Per-vertex distance between V(β) and V(β_gt) in the rest pose (Fig. 7), metres.
Eigen::VectorXd rest_vertex_errors(const HandModel& model, const Eigen::VectorXd& beta,
                                   const Eigen::VectorXd& beta_gt);

// Per-vertex displacement from V(β_ref) to V(β) along V(β_ref)'s outward vertex normal (area
// weighted over the template's triangles), rest pose, metres: > 0 where the shape β lies outside
// the reference surface (flesh added), < 0 inside it.
Eigen::VectorXd rest_normal_displacements(const HandModel& model, const Eigen::VectorXd& beta,
                                          const Eigen::VectorXd& beta_ref);

}  // namespace glove
