#pragma once
// Figures and report.html of the tracking experiment (`glove eval tracking`) and of marker
// evaluations: the fraction of frames whose worst marker error is below D (paper Fig. 8, 9) and
// the part accuracy against K (Fig. 11). See docs/track.md.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "report/plots.h"
#include "track/markers.h"
#include "track/tracking_experiment.h"

namespace glove {

// The Fig. 8 curve of one setting as a plot series (x: D in mm, y: fraction of frames).
Series marker_curve_series(const std::string& label, const std::vector<double>& d_mm,
                           const std::vector<double>& fraction);

// Writes marker_curves.png, part_accuracy.png and report.html into dir (created if missing).
// metrics is shown as a table. Returns the written file names. Throws glove::Error.
std::vector<std::string> write_tracking_report(const std::string& dir,
                                               const TrackingExperimentResult& result,
                                               const nlohmann::json& metrics);

}  // namespace glove
