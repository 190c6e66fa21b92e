#pragma once
// prior.json: the pose prior's μ and Σ over the 22 articulation parameters (radians), as
// `glove prior fit` writes it and `glove calibrate --prior` reads it.
#include <string>

#include <nlohmann/json.hpp>

#include "energy/pose_prior.h"

namespace glove::cli {

nlohmann::json prior_to_json(const PosePrior& prior);
// Throws glove::Error naming the file for a missing file, bad JSON, wrong parameter names or
// sizes, NaN, or a covariance that is not positive definite.
PosePrior read_prior_json(const std::string& path);
// The same checks on a parsed file; `path` names it in messages.
PosePrior prior_from_json(const nlohmann::json& j, const std::string& path);

}  // namespace glove::cli
