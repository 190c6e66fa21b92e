#include "report/html_report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "calibrate/synthetic.h"
#include "common/error.h"
#include "io/file.h"
#include "report/canvas.h"
#include "report/heatmap.h"
#include "report/overlay.h"
#include "report/plots.h"

namespace glove {
namespace {

using report_detail::format;

// Everything inline: the report must open from disk with no network and no other files besides
// the PNGs next to it.
constexpr const char* kCss = R"css(
:root { --fg: #222; --muted: #666; --line: #ddd; --accent: #1f77b4; --bg: #fafafa; }
* { box-sizing: border-box; }
body { font: 15px/1.45 -apple-system, "Segoe UI", "DejaVu Sans", Helvetica, Arial, sans-serif;
       color: var(--fg); background: var(--bg); margin: 0; }
main { max-width: 1240px; margin: 0 auto; padding: 24px 28px 48px; }
h1 { font-size: 26px; margin: 8px 0 4px; }
h2 { font-size: 19px; margin: 36px 0 10px; padding-bottom: 4px; border-bottom: 2px solid var(--line); }
p.sub { color: var(--muted); margin: 0 0 18px; }
.cards { display: flex; flex-wrap: wrap; gap: 12px; }
.card { background: #fff; border: 1px solid var(--line); border-radius: 8px; padding: 10px 16px;
        min-width: 170px; }
.card .k { color: var(--muted); font-size: 12px; text-transform: uppercase; letter-spacing: .04em; }
.card .v { font-size: 20px; font-weight: 600; }
.ok { color: #2a7d2a; } .warn { color: #b35c00; }
.warnings { background: #fff6e8; border: 1px solid #e8b774; border-radius: 8px;
            padding: 8px 16px; margin: 0 0 18px; }
.warnings ul { margin: 4px 0; padding-left: 20px; }
table { border-collapse: collapse; background: #fff; margin: 6px 0 14px; font-size: 14px; }
th, td { border: 1px solid var(--line); padding: 4px 10px; text-align: right; }
th { background: #f0f3f7; font-weight: 600; }
td.l, th.l { text-align: left; }
tbody tr:nth-child(even) td { background: #fbfcfd; }
figure { margin: 10px 0 18px; background: #fff; border: 1px solid var(--line); border-radius: 8px;
         padding: 10px; display: inline-block; max-width: 100%; }
figure img { max-width: 100%; height: auto; display: block; }
figcaption { color: var(--muted); font-size: 13px; margin-top: 6px; max-width: 1100px; }
.row { display: flex; flex-wrap: wrap; gap: 14px; align-items: flex-start; }
code { background: #eef1f4; padding: 1px 4px; border-radius: 3px; }
footer { color: var(--muted); font-size: 12px; margin-top: 40px; }
)css";

std::string num(double v, int digits = 4) {
  if (!std::isfinite(v)) return std::isnan(v) ? "NaN" : (v > 0 ? "∞" : "−∞");
  return format("%.*g", digits, v);
}

std::string beta_name(int k) {
  return k < kMaxShapeDims ? std::string(shape_components()[k].name) : "";
}

// Flattens a JSON value to (dotted key, text) rows: objects recurse, everything else is shown
// as compact JSON (strings without quotes).
void flatten(const nlohmann::json& j, const std::string& prefix,
             std::vector<std::pair<std::string, std::string>>& rows) {
  if (j.is_object() && !j.empty()) {
    for (auto it = j.begin(); it != j.end(); ++it)
      flatten(it.value(), prefix.empty() ? it.key() : prefix + "." + it.key(), rows);
  } else if (j.is_string()) {
    rows.emplace_back(prefix, j.get<std::string>());
  } else if (j.is_number_float()) {
    rows.emplace_back(prefix, num(j.get<double>(), 6));
  } else {
    rows.emplace_back(prefix, j.dump());
  }
}

void row(std::ostringstream& h, std::initializer_list<std::string> cells, bool first_left = true) {
  h << "<tr>";
  bool first = true;
  for (const std::string& c : cells) {
    h << (first && first_left ? "<td class=\"l\">" : "<td>") << c << "</td>";
    first = false;
  }
  h << "</tr>\n";
}

void card(std::ostringstream& h, const std::string& key, const std::string& value,
          const std::string& cls = "") {
  h << "<div class=\"card\"><div class=\"k\">" << html_escape(key) << "</div><div class=\"v"
    << (cls.empty() ? "" : " " + cls) << "\">" << value << "</div></div>\n";
}

}  // namespace

std::string warnings_html(const std::vector<std::string>& warnings) {
  if (warnings.empty()) return "";
  std::string h = std::string("<div class=\"warnings\"><strong class=\"warn\">Warning") +
                  (warnings.size() == 1 ? "" : "s") + "</strong>\n<ul>\n";
  for (const std::string& w : warnings) h += "<li>" + html_escape(w) + "</li>\n";
  return h + "</ul></div>\n";
}

std::string html_escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string html_document(const std::string& title, const std::string& body) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
    << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>"
    << html_escape(title) << "</title>\n<style>" << kCss << "</style>\n</head>\n<body>\n<main>\n"
    << body << "</main>\n</body>\n</html>\n";
  return h.str();
}

std::vector<int> evenly_spaced_frames(int num_frames, int max) {
  std::vector<int> out;
  if (num_frames <= 0 || max <= 0) return out;
  const int n = std::min(num_frames, max);
  if (n == 1) return {0};
  for (int i = 0; i < n; ++i)
    out.push_back(int(std::lround(double(i) * (num_frames - 1) / (n - 1))));
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<std::string> write_calibration_report(const std::string& dir,
                                                  const CalibrationReportInputs& in) {
  if (!in.model || !in.result) throw Error(dir, "report needs a model and a calibration result");
  const HandModel& model = *in.model;
  const CalibrationResult& res = *in.result;
  const int K = model.num_shape_params(), F = int(in.frames.size());
  if (res.beta.size() != K || res.beta_initial.size() != K)
    throw Error(dir, format("result has %d (initial %d) shape parameters, the model %d",
                            int(res.beta.size()), int(res.beta_initial.size()), K));
  if (in.beta_gt && in.beta_gt->size() != K)
    throw Error(dir, format("beta_gt has %d entries, the model %d", int(in.beta_gt->size()), K));
  if (int(res.poses.size()) != F || int(res.poses_initial.size()) != F)
    throw Error(dir, format("result has %d (initial %d) poses for %d frames", int(res.poses.size()),
                            int(res.poses_initial.size()), F));
  create_output_directories(dir);
  const auto at = [&](const std::string& f) { return (std::filesystem::path(dir) / f).string(); };
  std::vector<std::string> written;

  // Figures.
  const bool have_history = !res.summary.history.empty();
  if (have_history) {
    const Eigen::VectorXd* gt = in.beta_gt ? &*in.beta_gt : nullptr;
    // The shape panel needs β in every record (absent when the shape was held fixed).
    if (gt && res.summary.history.front().shape.size() != K) gt = nullptr;
    write_convergence_png(at("convergence.png"), res.summary, gt);
    written.push_back("convergence.png");
  }
  // With ground truth: the error before and after (paper Fig. 7), on one colour scale. Without
  // it the start is the template, whose distance to itself is zero everywhere: the calibrated
  // shape's distance to the template and, signed along the template's normals, where it lies
  // outside (flesh added) or inside the template's surface.
  const Eigen::VectorXd reference = in.beta_gt ? *in.beta_gt : model.mean_shape();
  const Eigen::VectorXd err0 = rest_vertex_errors(model, res.beta_initial, reference);
  const Eigen::VectorXd err1 = rest_vertex_errors(model, res.beta, reference);
  if (in.beta_gt) {
    const double vmax = std::max({err0.maxCoeff(), err1.maxCoeff(), 1e-4});
    const std::string what = "distance to ground truth |V(\u03b2) \u2212 V(\u03b2_gt)|";
    write_vertex_heatmap_png(at("heatmap_initial.png"), model, res.beta_initial, err0, vmax,
                             "Initial shape: " + what, "vertex error");
    write_vertex_heatmap_png(at("heatmap_final.png"), model, res.beta, err1, vmax,
                             "Calibrated shape: " + what, "vertex error");
    written.push_back("heatmap_initial.png");
    written.push_back("heatmap_final.png");
  } else {
    const Eigen::VectorXd along = rest_normal_displacements(model, res.beta, reference);
    const double vmax = std::max(err1.maxCoeff(), 1e-4);
    write_vertex_heatmap_png(at("heatmap_final.png"), model, res.beta, err1, vmax,
                             "Calibrated shape: distance to the template |V(\u03b2) \u2212 "
                             "V(\u03b2_mean)|",
                             "distance to template");
    write_vertex_heatmap_png(at("heatmap_signed.png"), model, res.beta, along, vmax,
                             "Calibrated shape: outside (+) or inside (\u2212) the template",
                             "along the template's normal", true);
    written.push_back("heatmap_final.png");
    written.push_back("heatmap_signed.png");
  }
  const std::vector<int> shown = evenly_spaced_frames(F, in.max_overlays);
  for (int f : shown) {
    const std::string name = format("overlay_%d.png", f);
    write_frame_overlay_png(at(name), model, in.frames[f], res.poses_initial[f], res.beta_initial,
                            res.poses[f], res.beta, in.truncation, in.overlay_labels);
    written.push_back(name);
  }

  // The page.
  const LevenbergMarquardtSummary& s = res.summary;
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
    << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>"
    << html_escape(in.title) << "</title>\n<style>" << kCss << "</style>\n</head>\n<body>\n<main>\n"
    << "<h1>" << html_escape(in.title) << "</h1>\n<p class=\"sub\">" << F << " frame"
    << (F == 1 ? "" : "s") << ", K = " << K << " shape parameters"
    << (F > 0 ? format(", %dx%d tiles", in.frames[0].observed.width, in.frames[0].observed.height)
              : "")
    << ", truncation \u221a\u03c4 = " << num(in.truncation * 1000, 3) << " mm"
    << (in.beta_gt ? ", ground truth known" : "") << "</p>\n";
  h << warnings_html(in.warnings);

  // Rule 5 of docs/calibrate.md, the usual end of a fit: the undamped step stopped lowering E.
  // Not a failure, so not coloured as one.
  const bool normal_stop = s.termination == TerminationReason::kTooManyRejections;
  h << "<div class=\"cards\">\n";
  card(h, "E\u2032 " + in.overlay_labels.before + " \u2192 " + in.overlay_labels.after,
       num(s.initial_energy) + " \u2192 " + num(s.final_energy));
  card(h, "iterations", format("%d (%d accepted)", s.iterations, s.accepted_steps));
  card(h, "termination", html_escape(to_string(s.termination)),
       s.converged() ? "ok" : (normal_stop ? "" : "warn"));
  card(h, "LM time", format("%.2f s", s.seconds_total));
  if (in.fit_seconds > 0)
    card(h, "fit time (LM and pose searches)", format("%.2f s", in.fit_seconds));
  if (in.beta_gt) {
    card(h, "mean vertex error",
         format("%.2f \u2192 %.2f mm", err0.mean() * 1000, err1.mean() * 1000));
    card(h, "max vertex error",
         format("%.2f \u2192 %.2f mm", err0.maxCoeff() * 1000, err1.maxCoeff() * 1000));
  } else {
    card(h, "mean change from template", format("%.2f mm", err1.mean() * 1000));
  }
  h << "</div>\n";
  if (normal_stop)
    h << "<p class=\"sub\">\u201cToo many rejected steps\u201d is how a fit usually ends: after "
         "its accepted steps the damping is at its floor, so each rejected proposal is the same "
         "undamped step, and the run stops once that no longer lowers E\u2032 "
         "(docs/calibrate.md, stopping rule 5).</p>\n";

  for (const auto& t : in.tables) {
    h << "<h2>" << html_escape(t.title) << "</h2>\n<table><thead><tr>";
    for (size_t c = 0; c < t.header.size(); ++c)
      h << (c == 0 ? "<th class=\"l\">" : "<th>") << html_escape(t.header[c]) << "</th>";
    h << "</tr></thead><tbody>\n";
    for (const auto& r : t.rows) {
      h << "<tr>";
      for (size_t c = 0; c < r.size(); ++c)
        h << (c == 0 ? "<td class=\"l\">" : "<td>") << html_escape(r[c]) << "</td>";
      h << "</tr>\n";
    }
    h << "</tbody></table>\n";
    if (!t.caption.empty()) h << "<p class=\"sub\">" << html_escape(t.caption) << "</p>\n";
  }

  if (have_history) {
    h << "<h2>Convergence</h2>\n<figure><img src=\"convergence.png\" alt=\"convergence\">"
      << "<figcaption>E\u2032 at the current iterate per Levenberg\u2013Marquardt iteration (log "
         "scale); dots mark accepted steps, flat stretches rejected ones (paper Fig. 5)."
      << (in.beta_gt ? " Right: |\u03b2<sub>k</sub> \u2212 \u03b2<sub>k</sub><sup>gt</sup>| per "
                       "component (Fig. 6)."
                     : "")
      << (in.fit_seconds > 0
              ? " The fitting pipeline's LM runs (one per finite-difference step scale, and "
                "the same again after the pose re-search when that was kept) are drawn one "
                "after the other; a run that starts from re-searched poses starts with a jump."
              : "")
      << "</figcaption></figure>\n";
  }

  h << "<h2>Shape</h2>\n<table><thead><tr><th class=\"l\">k</th><th class=\"l\">component</th>"
    << "<th>initial</th><th>estimated</th>"
    << (in.beta_gt ? "<th>ground truth</th><th>|error| initial</th><th>|error| final</th>" : "")
    << "</tr></thead><tbody>\n";
  for (int k = 0; k < K; ++k) {
    h << "<tr><td class=\"l\">\u03b2<sub>" << k + 1 << "</sub></td><td class=\"l\">"
      << html_escape(beta_name(k)) << "</td><td>" << format("%.4f", res.beta_initial[k])
      << "</td><td>" << format("%.4f", res.beta[k]) << "</td>";
    if (in.beta_gt)
      h << "<td>" << format("%.4f", (*in.beta_gt)[k]) << "</td><td>"
        << format("%.4f", std::abs(res.beta_initial[k] - (*in.beta_gt)[k])) << "</td><td>"
        << format("%.4f", std::abs(res.beta[k] - (*in.beta_gt)[k])) << "</td>";
    h << "</tr>\n";
  }
  h << "</tbody></table>\n<div class=\"row\">\n";
  if (in.beta_gt)
    h << "<figure><img src=\"heatmap_initial.png\" alt=\"initial shape heat map\"></figure>\n"
      << "<figure><img src=\"heatmap_final.png\" alt=\"calibrated shape heat map\"></figure>\n"
      << "</div>\n<p class=\"sub\">Rest-pose mesh V(\u03b2), palm and back, coloured by the "
      << "distance of each vertex to its ground-truth position (paper Fig. 7); both maps share "
         "one colour scale.</p>\n";
  else
    h << "<figure><img src=\"heatmap_final.png\" alt=\"distance to the template\"></figure>\n"
      << "<figure><img src=\"heatmap_signed.png\" alt=\"signed difference from the "
         "template\"></figure>\n"
      << "</div>\n<p class=\"sub\">The calibrated rest-pose mesh V(\u03b2), palm and back. Left: "
         "the distance of each vertex to its template position. Right: the same difference "
         "along the template's outward normal, red where the calibrated surface lies outside "
         "the template's (a larger or thicker hand there), blue where inside, grey where they "
         "agree; both on one scale in mm.</p>\n";
  if (!in.result_files.empty()) {
    h << "<p>The calibrated hand as files: ";
    for (size_t i = 0; i < in.result_files.size(); ++i)
      h << (i ? "; " : "") << "<a href=\"" << html_escape(in.result_files[i].file) << "\">"
        << html_escape(in.result_files[i].file) << "</a> (" << html_escape(in.result_files[i].what)
        << ")";
    h << ".</p>\n";
  }

  h << "<h2>Solver</h2>\n<table><tbody>\n";
  row(h, {"termination", html_escape(to_string(s.termination))});
  if (!s.message.empty()) row(h, {"message", html_escape(s.message)});
  row(h, {"converged by a tolerance",
          s.converged() ? "yes"
                        : (normal_stop ? "no: stopping rule 5, the usual end (above)" : "no")});
  row(h, {"iterations", std::to_string(s.iterations)});
  row(h, {"accepted / rejected steps", format("%d / %d", s.accepted_steps, s.rejected_steps)});
  row(h, {"linearizations / evaluations", format("%d / %d", s.linearizations, s.evaluations)});
  row(h, {"linear solver failures", std::to_string(s.linear_solver_failures)});
  row(h, {"active bounds at the end", std::to_string(s.active_bounds)});
  row(h, {"energy E\u2032, " + html_escape(in.overlay_labels.before), num(s.initial_energy, 6)});
  row(h, {"energy E\u2032, " + html_escape(in.overlay_labels.after), num(s.final_energy, 6)});
  row(h, {"final damping \u03b3", num(s.final_damping, 3)});
  row(h, {"time: LM, total", format("%.3f s", s.seconds_total)});
  row(h, {"time: linearize / evaluate / solve", format("%.3f / %.3f / %.3f s", s.seconds_linearize,
                                                       s.seconds_evaluate, s.seconds_solve)});
  if (in.fit_seconds > 0)
    row(h, {"time: the whole fit (LM, pose re-search, polish)", format("%.3f s", in.fit_seconds)});
  row(h, {"tiles rendered by the LM", std::to_string(res.tiles_rendered)});
  h << "</tbody></table>\n";

  h << "<h2>Frames</h2>\n<table><thead><tr><th class=\"l\">#</th><th class=\"l\">frame</th>"
    << "<th>E<sub>gold</sub> initial</th><th>E<sub>gold</sub> final</th><th>final / initial</th>"
    << "<th>\u03bb E<sub>prior</sub> initial</th><th>\u03bb E<sub>prior</sub> final</th>"
    << "</tr></thead><tbody>\n";
  for (int f = 0; f < F; ++f) {
    const bool have0 = f < int(res.energies_initial.size()),
               have1 = f < int(res.energies_final.size());
    const double g0 = have0 ? res.energies_initial[f].golden : NAN,
                 g1 = have1 ? res.energies_final[f].golden : NAN;
    const std::string link =
        std::find(shown.begin(), shown.end(), f) != shown.end()
            ? format("<a href=\"#frame%d\">", f) + html_escape(in.frames[f].name) + "</a>"
            : html_escape(in.frames[f].name);
    h << "<tr><td class=\"l\">" << f << "</td><td class=\"l\">" << link << "</td><td>"
      << (have0 ? num(g0) : "\u2013") << "</td><td>" << (have1 ? num(g1) : "\u2013") << "</td><td>"
      << (have0 && have1 && g0 > 0 ? format("%.3f", g1 / g0) : "\u2013") << "</td><td>"
      << (have0 ? num(res.energies_initial[f].prior) : "\u2013") << "</td><td>"
      << (have1 ? num(res.energies_final[f].prior) : "\u2013") << "</td></tr>\n";
  }
  h << "</tbody></table>\n";
  // What the energies' numbers are, so that 1.7e-3 means something.
  h << "<p class=\"sub\">Units: E<sub>gold</sub> (eq. 4-5) is the mean over the tile's pixels of "
       "the squared depth residual truncated at \u221a\u03c4 = "
    << format("%.3g", in.truncation * 100)
    << " cm, in m\u00b2: a pixel where model and data disagree by \u221a\u03c4 or more, or where "
       "only one of them has the hand, adds \u03c4 = "
    << format("%.3g", in.truncation * in.truncation)
    << " m\u00b2 before the mean, one off by 5 mm adds 2.5e-5 m\u00b2. \u03bb E<sub>prior</sub> "
       "is the squared Mahalanobis distance of the joint angles from the prior's mean (eq. 7) "
       "times \u03bb. E\u2032 (eq. 8) is their sum over all frames.</p>\n";
  if (!shown.empty())
    h << "<p class=\"sub\">Per-frame fits (paper Fig. 12): top, the observed depth and the model "
         "before and after calibration on one depth scale; bottom, the model silhouettes over the "
         "observation and the signed residual I\u2212R clamped to \u00b1\u221a\u03c4 (red: "
         "the model is in front of the data or outside it; blue: behind it, or missing where "
         "the hand is).</p>\n";
  for (int f : shown)
    h << "<figure id=\"frame" << f << "\"><img src=\"" << format("overlay_%d.png", f) << "\" alt=\""
      << html_escape(in.frames[f].name) << "\"><figcaption>" << html_escape(in.frames[f].name)
      << " (overlay_" << f << ".png)</figcaption></figure>\n";
  if (!in.extra_figures.empty()) {
    h << "<h2>" << html_escape(in.extra_title) << "</h2>\n";
    if (!in.extra_text.empty()) h << "<p class=\"sub\">" << html_escape(in.extra_text) << "</p>\n";
    for (const auto& fig : in.extra_figures) {
      h << "<figure><img src=\"" << html_escape(fig.file) << "\" alt=\"" << html_escape(fig.caption)
        << "\"><figcaption>" << html_escape(fig.caption) << "</figcaption></figure>\n";
      written.push_back(fig.file);
    }
  }

  std::vector<std::pair<std::string, std::string>> metrics;
  if (!in.metrics.is_null()) flatten(in.metrics, "", metrics);
  if (!metrics.empty()) {
    h << "<h2>Metrics</h2>\n<table><tbody>\n";
    for (const auto& [k, v] : metrics)
      row(h, {"<code>" + html_escape(k.empty() ? "value" : k) + "</code>", html_escape(v)});
    h << "</tbody></table>\n";
  }
  h << "<footer>Generated by glove (Tan et al., \u201cFits Like a Glove\u201d, CVPR 2016). "
       "Figures: ";
  for (size_t i = 0; i < written.size(); ++i)
    h << (i ? ", " : "") << "<a href=\"" << html_escape(written[i]) << "\">"
      << html_escape(written[i]) << "</a>";
  h << ".</footer>\n</main>\n</body>\n</html>\n";
  write_file_atomic(at("report.html"), h.str());
  written.push_back("report.html");
  return written;
}

}  // namespace glove
