// The HTML report of a calibration, through the report layer.
#include "apps/output.h"
#include "report/html_report.h"

namespace glove::cli {

void write_report(const std::string& dir, const std::string& title, const HandModel& model,
                  std::span<const CalibrationFrame> frames, const CalibrationResult& result,
                  const Eigen::VectorXd& beta_gt, const nlohmann::json& metrics, double fit_seconds,
                  const std::vector<std::string>& warnings,
                  const std::vector<CalibrationReportInputs::ResultFile>& result_files) {
  CalibrationReportInputs in;
  in.title = title;
  in.model = &model;
  in.frames = frames;
  in.result = &result;
  if (beta_gt.size()) in.beta_gt = beta_gt;
  in.metrics = metrics;
  in.fit_seconds = fit_seconds;
  in.warnings = warnings;
  in.result_files = result_files;
  write_calibration_report(dir, in);
}

}  // namespace glove::cli
