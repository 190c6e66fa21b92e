#pragma once
// The personalized model file `glove calibrate` writes (DIR/personalized.json) and `glove track`
// reads: {"K": 5, "beta": [K numbers], "handedness": "right"|"left", ...}. Further keys (the
// calibration's poses, energies, summary) are kept by the writer and ignored by the reader.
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

}  // namespace glove
