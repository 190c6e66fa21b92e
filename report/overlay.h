#pragma once
// Per-frame fit figures (paper Fig. 12): the observed tile, the model before and after
// calibration, and the golden-energy residuals of both.
#include <string>

#include <Eigen/Core>

#include "calibrate/lifted_energy.h"
#include "model/hand_model.h"

namespace glove {

// A 3 x 2 grid: top row the observed depth, the model rendered at (before, beta_before) and at
// (after, beta_after), all on one Turbo depth scale with a colour bar in mm; bottom row the
// observation with the model silhouettes drawn over it (before dashed, after solid), and the
// signed residual maps before and after (energy/residual_image.h, ±truncation, colour bar in mm)
// with each one's golden energy. Renders at the frame's tile size with its camera.
// Throws glove::Error on bad inputs or write failures.
// What the two fits are called in the panel titles and the outline key.
struct OverlayLabels {
  std::string before = "initial";    // e.g. "template" (eval real), "start pose" (track)
  std::string after = "calibrated";  // e.g. "personalized", "tracked"
};
void write_frame_overlay_png(const std::string& path, const HandModel& model,
                             const CalibrationFrame& frame, const Pose& before,
                             const Eigen::VectorXd& beta_before, const Pose& after,
                             const Eigen::VectorXd& beta_after, double truncation = 0.1,
                             const OverlayLabels& labels = {});

}  // namespace glove
