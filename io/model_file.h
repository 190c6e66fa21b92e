#pragma once
// The personalized model file `glove calibrate` writes (DIR/personalized.json) and `glove track`
// reads: {"K": 5, "beta": [K numbers], "handedness": "right"|"left", ...}. The fit's record
// (frames, poses, energies, summary), which calibrate writes beside them, is allowed and not read;
// any other key is refused as a typo.
#include <string>

#include <Eigen/Core>

#include "common/handedness.h"

namespace glove {

struct PersonalizedModel {
  int K = 5;
  Eigen::VectorXd beta;  // K entries
  Handedness handedness = Handedness::kRight;
};

// Throws glove::Error naming the file: missing or unreadable, not JSON, K not in 1..25
// (kMaxShapeDims), beta not K finite numbers, a shape no hand has (β_1 outside [0.2, 5], another
// β_k beyond ±10 SD: shape_vector_problem), handedness not "right"/"left".
PersonalizedModel read_personalized_model(const std::string& path);
PersonalizedModel parse_personalized_model(const std::string& text, const std::string& what);

// The model as a file's JSON text: {"K": .., "beta": [..], "handedness": ..}; K is beta's size.
// `glove calibrate` adds the fit's record to it.
std::string personalized_model_to_json(const PersonalizedModel& m);
// Writes personalized_model_to_json(m) atomically (io/file.h). Throws glove::Error naming `path`
// when m is a model read_personalized_model would refuse (the same checks; m.K is beta's size),
// or when the file cannot be written.
void write_personalized_model(const std::string& path, const PersonalizedModel& m);

}  // namespace glove
