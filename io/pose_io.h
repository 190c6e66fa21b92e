#pragma once
// Poses θ and shape coefficients β as text.
//
// Pose JSON. In the file translations are in metres and ALL ANGLES IN DEGREES (readable and
// editable by hand); in memory (model/pose.h) angles are radians. Either form is accepted:
//   {"pose": {"global_tx": 0.0, "global_ty": 0.0, ..., "pinky_dip_flexion": 10.0}}
//     every one of the 28 names of pose_params(), each exactly once;
//   {"theta": [28 numbers]}  in θ order (pose_params()).
// An optional "units": {"translation": "m", "angle": "deg"} is checked if present (the writer
// emits it). Values must be finite and inside the parameter's limits.
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "io/model_file.h"
#include "model/pose.h"

namespace glove {

Pose read_pose_json(const std::string& path);
// `what` names the source in errors.
Pose parse_pose_json(const std::string& text, const std::string& what);
// The named form, with "units".
std::string pose_to_json(const Pose& theta);
void write_pose_json(const std::string& path, const Pose& theta);

// A pose per frame, and the shape they were fitted with when the file records it.
struct PoseSequence {
  std::vector<Pose> poses;
  // A pose means joints only with its shape: `glove track` and `glove synth-sequence` record
  // the model (K, β, handedness) their poses belong to; a manifest or a hand-written file may not.
  std::optional<PersonalizedModel> model;
  // Each frame's "name" as the file gives it ("" where it gives none), so a caller can check the
  // poses against the frames they are for.
  std::vector<std::string> names;
};

// A pose per frame from an object {"model": {"K", "beta", "handedness"} (optional), "frames":
// [{..., "pose": ...}]} (`glove track`'s poses.json, `glove synth-sequence`'s truth/poses.json,
// a frame manifest such as glove init's output), or from a bare JSON array of such frames.
// Every frame needs a "pose": an object in the form above, or a pose file's path (relative to
// the file's folder, as in a manifest). "model" is read as a model file (io/model_file.h).
// Fields other than those of these writers are refused, as is a NUL in a pose path. Errors name
// the file and the entry.
PoseSequence read_pose_sequence(const std::string& path);
// read_pose_sequence(path).poses.
std::vector<Pose> read_pose_sequence_json(const std::string& path);

// β from a comma-separated list such as "1,0.5,-0.2" (spaces around entries allowed). At most K
// entries; missing trailing entries take β_mean's values (1 for β_1, 0 for the rest).
// `what` names the source (e.g. "--beta") in errors.
Eigen::VectorXd parse_beta(const std::string& csv, int K, const std::string& what);
// Finite numbers from a comma-separated list (spaces around entries allowed). Throws
// glove::Error(what, ...) naming the entry that is empty, not a number, out of range or not
// finite, or when the list is empty.
std::vector<double> parse_number_list(const std::string& csv, const std::string& what);
// The inverse: "1,0.5,0.25", each the shortest text that parses back to the same double.
std::string format_number_list(std::span<const double> values);
// "1,0.5,-0.2": shortest text that parses back to the same doubles.
std::string format_beta(const Eigen::VectorXd& beta);

}  // namespace glove
