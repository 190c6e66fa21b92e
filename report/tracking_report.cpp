#include "report/tracking_report.h"

#include <cstdio>
#include <filesystem>
#include <sstream>

#include "common/error.h"
#include "io/file.h"
#include "report/html_report.h"

namespace glove {
namespace {

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

const char* setting_caption(const std::string& s) {
  if (s == "S1") return "template, every frame on its own";
  if (s == "S2") return "personalized from S1, every frame on its own";
  if (s == "S3") return "template, temporal coherence";
  if (s == "S4") return "personalized from S3 (K = 5), temporal coherence";
  if (s == "GT") return "true shape (oracle), temporal coherence";
  return "personalized from S3, temporal coherence";
}

}  // namespace

Series marker_curve_series(const std::string& label, const std::vector<double>& d_mm,
                           const std::vector<double>& fraction) {
  Series s;
  s.label = label;
  s.x = d_mm;
  s.y = fraction;
  return s;
}

std::vector<std::string> write_tracking_report(const std::string& dir,
                                               const TrackingExperimentResult& r,
                                               const nlohmann::json& metrics) {
  create_output_directories(dir);
  std::vector<std::string> written;
  LinePlot curves;
  curves.title = "Marker localization (paper Fig. 8)";
  curves.xlabel = "D (mm)";
  curves.ylabel = "fraction of frames with worst marker error < D";
  curves.y_range = {0.0, 1.0};
  for (const char* s : {"S1", "S2", "S3", "S4", "GT"})
    if (const PooledSetting* p = r.setting(s))
      curves.series.push_back(
          marker_curve_series(std::string(s) + " " + setting_caption(s), p->d_mm, p->fraction));
  write_line_plot_png(dir + "/marker_curves.png", curves, 720, 480);
  written.push_back("marker_curves.png");

  LinePlot parts;
  parts.title = "Part classification accuracy against K (paper Fig. 11)";
  parts.xlabel = "K (shape components of the personalized model)";
  parts.ylabel = "pixel accuracy";
  Series personalized, templ;
  personalized.label = "personalized (calibrated on S3's poses)";
  personalized.dots = true;
  templ.label = "template (S3)";
  for (int K = 1; K <= 5; ++K) {
    const std::string name = K == 5 ? std::string("S4") : "K" + std::to_string(K);
    if (const PooledSetting* p = r.setting(name)) {
      personalized.x.push_back(K);
      personalized.y.push_back(p->part_accuracy);
    }
  }
  if (const PooledSetting* p = r.setting("S3")) {
    templ.x = {1.0, 5.0};
    templ.y = {p->part_accuracy, p->part_accuracy};
  }
  parts.series = {personalized, templ};
  parts.x_range = {0.8, 5.2};
  write_line_plot_png(dir + "/part_accuracy.png", parts, 640, 440);
  written.push_back("part_accuracy.png");

  std::ostringstream b;
  b << "<h1>Tracking with template and personalized models</h1>\n<p class=\"sub\">"
    << r.subjects.size() << " synthetic subjects, " << r.marker_names.size()
    << " ground-truth markers, " << fmt("%.0f", r.seconds) << " s in all</p>\n";
  b << "<h2>Settings pooled over subjects</h2>\n<table><thead><tr><th>setting</th><th>what</th>"
       "<th>mean marker error (mm)</th><th>held-out frames only (mm)</th><th>part "
       "accuracy</th><th>frames/s</th>"
       "<th>refinements</th><th>re-initializations</th></tr></thead><tbody>\n";
  for (const PooledSetting& p : r.pooled)
    b << "<tr><td>" << p.setting << "</td><td>" << html_escape(setting_caption(p.setting))
      << "</td><td>" << fmt("%.2f", p.marker_mean_mm) << "</td><td>"
      << fmt("%.2f", p.marker_held_out_mean_mm) << "</td><td>" << fmt("%.4f", p.part_accuracy)
      << "</td><td>" << fmt("%.1f", p.frames_per_second) << "</td><td>" << p.refinements
      << "</td><td>" << p.reinitializations << "</td></tr>\n";
  b << "</tbody></table>\n";
  b << "<figure><img src=\"marker_curves.png\" alt=\"marker curves\"><figcaption>For each D, the "
       "fraction of frames whose worst marker is closer than D to its ground truth (higher is "
       "better). Markers are fitted per run on an equally spaced "
    << fmt("%.3g", 100 * r.marker_fraction)
    << " % of its frames (paper Sec. 8).</figcaption></figure>\n";
  b << "<figure><img src=\"part_accuracy.png\" alt=\"part accuracy\"><figcaption>Pixels whose "
       "rendered part label (5 digits, palm, forearm) matches the ground truth, over all "
       "ground-truth hand pixels.</figcaption></figure>\n";
  b << "<h2>Per subject</h2>\n<table><thead><tr><th>subject</th><th>&beta;<sub>gt</sub></th>"
       "<th>setting</th><th>K</th><th>&beta;</th><th>marker error (mm)</th><th>parts</th>"
       "<th>frames/s</th></tr></thead><tbody>\n";
  for (size_t s = 0; s < r.subjects.size(); ++s) {
    const SubjectTracking& st = r.subjects[s];
    auto vec = [](const Eigen::VectorXd& v) {
      std::string out;
      for (Eigen::Index i = 0; i < v.size(); ++i) out += (i ? ", " : "") + fmt("%.3f", v[i]);
      return out;
    };
    for (const TrackingRun& run : st.runs)
      b << "<tr><td>" << s + 1 << "</td><td>" << vec(st.beta_gt) << "</td><td>" << run.setting
        << "</td><td>" << run.K << "</td><td>" << vec(run.beta) << "</td><td>"
        << fmt("%.2f", run.markers.mean_m * 1000) << "</td><td>"
        << fmt("%.4f", run.parts.accuracy()) << "</td><td>" << fmt("%.1f", run.frames_per_second())
        << "</td></tr>\n";
  }
  b << "</tbody></table>\n";
  if (!metrics.empty()) {
    b << "<h2>Metrics</h2>\n<pre>" << html_escape(metrics.dump(2)) << "</pre>\n";
  }
  b << "<footer>Generated by glove (Tan et al., \u201cFits Like a Glove\u201d, CVPR "
       "2016).</footer>\n";
  write_file_atomic(dir + "/report.html", html_document("Glove tracking evaluation", b.str()));
  written.push_back("report.html");
  return written;
}

}  // namespace glove
