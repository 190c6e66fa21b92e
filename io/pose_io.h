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
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/pose.h"

namespace glove {

Pose read_pose_json(const std::string& path);
// `what` names the source in errors.
Pose parse_pose_json(const std::string& text, const std::string& what);
// The named form, with "units".
std::string pose_to_json(const Pose& theta);
void write_pose_json(const std::string& path, const Pose& theta);

// A pose per frame from `glove track`'s poses.json (a JSON array of objects, each with a "pose"
// in the form above) or from a frame manifest ({"frames": [{..., "pose": ...}]}, e.g. glove
// init's output; every frame needs an inline pose). Errors name the file and the entry.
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
