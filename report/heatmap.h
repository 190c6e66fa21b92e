#pragma once
// Per-vertex heat maps on the rest-pose mesh V(β) (paper Fig. 7).
#include <string>

#include <Eigen/Core>

#include "model/hand_model.h"

namespace glove {

// Draws V(β) from the palm side and from the back, side by side (orthographic, z-buffered,
// Lambert-shaded, supersampled), coloured by `per_vertex_error_m` (one value per coarse vertex,
// metres; Loop-subdivided with the mesh so the colours vary smoothly) on Turbo from 0 to
// `vmax_m` (<= 0: the largest error), with a colour bar in millimetres and the mean and maximum
// below; `value_name` names the quantity on the colour bar ("<value_name> [mm]").
// `signed_values`: the values carry a sign; they are drawn blue (negative) through grey (0) to
// red (positive) from −vmax to +vmax (vmax <= 0: the largest magnitude), with the largest value
// of each sign below.
// Throws glove::Error on size mismatches or write failures.
void write_vertex_heatmap_png(const std::string& path, const HandModel& model,
                              const Eigen::VectorXd& beta,
                              const Eigen::VectorXd& per_vertex_error_m, double vmax_m,
                              const std::string& title,
                              const std::string& value_name = "vertex error",
                              bool signed_values = false);

}  // namespace glove
