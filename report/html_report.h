#pragma once
// The calibration report: a folder with the figures (convergence, shape heat maps, per-frame
// fits) and a self-contained report.html that shows them with the numbers. See docs/report.md.
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "calibrate/calibrator.h"
#include "report/overlay.h"

namespace glove {

struct CalibrationReportInputs {
  std::string title = "Shape calibration";
  const HandModel* model = nullptr;           // required
  std::span<const CalibrationFrame> frames;   // the calibration's frames, in its order
  const CalibrationResult* result = nullptr;  // required
  std::optional<Eigen::VectorXd> beta_gt;     // known ground truth (synthetic runs)
  nlohmann::json metrics;  // extra key/values shown as a table (objects are flattened)
  // Per-frame figures, for frames spread evenly over the sequence: every frame of the demo (5) and
  // of a typical calibration set (hadjust-user1: 8); 8 of a longer one.
  int max_overlays = 8;
  double truncation = 0.1;  // √τ of the golden energy the calibration used, metres
  // Wall time of the whole fit when it is more than the LM's (the fitting pipeline's pose
  // searches and polish), seconds; shown beside the LM's time. 0: not shown.
  double fit_seconds = 0;
  OverlayLabels overlay_labels;  // what "before" and "after" are called in the overlays
  // What the run warned of (plain text, escaped), shown in a box above everything else: a reader
  // of the report may never see the terminal.
  std::vector<std::string> warnings;
  // Result tables the caller computed, shown first, after the summary cards (cells are plain
  // text, escaped; the first column is left-aligned, the others right-aligned).
  struct Table {
    std::string title, caption;
    std::vector<std::string> header;
    std::vector<std::vector<std::string>> rows;
  };
  std::vector<Table> tables;
  // Figures the caller wrote into dir, shown in a section of their own after the frames.
  struct Figure {
    std::string file, caption;  // file relative to dir
  };
  std::string extra_title;  // that section's heading
  std::string extra_text;   // and its paragraph (plain text, escaped)
  std::vector<Figure> extra_figures;
  // Files the caller wrote into dir that hold the result, listed with links under the shape
  // table (file relative to dir; what it is, plain text, escaped).
  struct ResultFile {
    std::string file, what;
  };
  std::vector<ResultFile> result_files;
};

// Writes into `dir` (created if missing): convergence.png, two heat maps, overlay_<f>.png for
// the chosen frames (f = frame index), and report.html, each atomically. With beta_gt the heat
// maps are |V(β) − V(β_gt)| before and after (heatmap_initial.png, heatmap_final.png, one colour
// scale); without, the calibrated shape against the template: |V(β) − V(β_mean)|
// (heatmap_final.png) and the same along the template's normals, signed (heatmap_signed.png),
// on one scale. Returns
// the names of the files the report links, relative to dir: those it wrote and the caller's
// extra_figures. Throws glove::Error.
std::vector<std::string> write_calibration_report(const std::string& dir,
                                                  const CalibrationReportInputs& in);

// Up to `max` frame indices spread evenly over 0..num_frames-1, first and last included.
std::vector<int> evenly_spaced_frames(int num_frames, int max);

// A complete page in the reports' style: title, the shared stylesheet, body inside <main>.
std::string html_document(const std::string& title, const std::string& body);

// HTML-escapes &, <, >, " and '.
std::string html_escape(const std::string& s);
// The report's warning box (the page's .warnings style), "" for none.
std::string warnings_html(const std::vector<std::string>& warnings);

}  // namespace glove
