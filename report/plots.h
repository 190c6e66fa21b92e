#pragma once
// Line plots as PNG figures (cairo): the LM convergence plots of paper Fig. 5 and 6, and a
// generic plot for later curves (e.g. the fraction of frames with marker error below D).
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "solve/levenberg_marquardt.h"

namespace glove {

struct Series {
  std::string label;  // legend entry; series with an empty label are left out of the legend
  std::vector<double> x, y;
  bool line = true;            // connect the points
  bool dots = false;           // a dot at the points (all, or those `dot_mask` marks)
  std::vector<bool> dot_mask;  // empty, or one entry per point
  int colour = -1;             // palette index; -1: the series' position in the plot
};

struct LinePlot {
  std::string title, xlabel, ylabel;
  std::vector<Series> series;
  bool log_y = false;  // points with y <= 0 are skipped (the line breaks there)
  // Axis ranges; unset: the data's range (y padded by 5 %, or to whole decades when log_y).
  std::optional<std::pair<double, double>> x_range, y_range;
  bool legend = true;  // drawn when some series has a label
};

// One plot, width x height pixels. Throws glove::Error if the file cannot be written.
void write_line_plot_png(const std::string& path, const LinePlot& plot, int width = 640,
                         int height = 440);
void write_line_plot_png(const std::string& path, const std::string& title,
                         const std::string& xlabel, const std::string& ylabel,
                         std::vector<Series> series, bool log_y = false);
// Several plots side by side (one row), each panel_width x panel_height, under a common
// title (none when empty).
void write_line_plots_png(const std::string& path, std::span<const LinePlot> panels,
                          const std::string& title = "", int panel_width = 560,
                          int panel_height = 420);

// The panels of write_convergence_png, for callers that compose their own figures.
// Energy: E' at the current x per iteration (log y), dots at accepted steps (Fig. 5).
LinePlot energy_convergence_plot(const LevenbergMarquardtSummary& summary);
// |β_k − β_k^gt| per iteration, one line per k (Fig. 6), dots at accepted steps. Needs the
// summary's history with shape entries of beta_gt's size (glove::Error otherwise).
LinePlot shape_error_convergence_plot(const LevenbergMarquardtSummary& summary,
                                      const Eigen::VectorXd& beta_gt);

// Fig. 5 / 6: the energy panel, and beside it the shape-error panel when beta_gt is given.
// Needs summary.history (LevenbergMarquardtOptions::record_history); glove::Error if empty.
void write_convergence_png(const std::string& path, const LevenbergMarquardtSummary& summary,
                           const Eigen::VectorXd* beta_gt = nullptr);

}  // namespace glove
