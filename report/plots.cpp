#include "report/plots.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/error.h"
#include "report/canvas.h"

namespace glove {
namespace report_detail {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Tick {
  double value;                 // in data units
  std::string label, exponent;  // exponent: label is "10" with this superscript
  bool major = true;
};

std::vector<Tick> linear_ticks(double lo, double hi, int target) {
  std::vector<Tick> out;
  const std::vector<double> t = nice_ticks(lo, hi, target);
  const double step = t.size() > 1 ? t[1] - t[0] : std::max(std::abs(lo), 1.0);
  for (double v : t) out.push_back({v, tick_label(v, step), "", true});
  return out;
}

// Decades labelled 10ⁿ with 2..9 × 10ⁿ as minor ticks; for ranges under a decade, 1-2-5 ticks or
// plain linear ticks, so every log axis gets at least two labels.
std::vector<Tick> log_ticks(double lo, double hi) {
  std::vector<Tick> out;
  const int e0 = int(std::floor(std::log10(lo) + 1e-9)), e1 = int(std::ceil(std::log10(hi) - 1e-9));
  const auto inside = [&](double v) { return v >= lo * (1 - 1e-9) && v <= hi * (1 + 1e-9); };
  int decades = 0;
  for (int e = e0; e <= e1; ++e) decades += inside(std::pow(10.0, e));
  if (decades >= 2) {
    const int stride = std::max(1, (e1 - e0 + 7) / 8);  // at most ~8 labelled decades
    for (int e = e0; e <= e1; ++e) {
      const double d = std::pow(10.0, e);
      if (inside(d)) {
        const bool labelled = (e - e0) % stride == 0;
        out.push_back({d, labelled ? "10" : "", labelled ? std::to_string(e) : "", true});
      }
      // With only two decades in view, 2 and 5 × 10ⁿ get labels too.
      if (e1 - e0 <= 6)
        for (int m = 2; m <= 9; ++m)
          if (inside(m * d))
            out.push_back({m * d, decades == 2 && (m == 2 || m == 5) ? format("%d\u00d710", m) : "",
                           decades == 2 && (m == 2 || m == 5) ? std::to_string(e) : "", false});
    }
    return out;
  }
  // Under two decades: mantissa × 10ⁿ labels, 1-2-5 or, for short ranges, every mantissa.
  for (const std::vector<double>& ms :
       {std::vector<double>{1, 2, 5}, std::vector<double>{1, 2, 3, 4, 5, 6, 7, 8, 9}}) {
    out.clear();
    for (int e = e0 - 1; e <= e1; ++e)
      for (double m : ms) {
        const double v = m * std::pow(10.0, e);
        if (!inside(v)) continue;
        if (e >= -2 && e <= 3)
          out.push_back({v, format("%g", v), "", true});
        else
          out.push_back({v, m == 1 ? "10" : format("%g×10", m), std::to_string(e), true});
      }
    if (out.size() >= 3) return out;
  }
  if (out.size() >= 2) return out;
  return linear_ticks(lo, hi, 4);
}

}  // namespace

void draw_line_plot(cairo_t* cr, const LinePlot& plot, double x, double y, double w, double h) {
  // Data ranges.
  double x0 = kInf, x1 = -kInf, y0 = kInf, y1 = -kInf;
  for (const Series& s : plot.series) {
    const size_t n = std::min(s.x.size(), s.y.size());
    for (size_t i = 0; i < n; ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || (plot.log_y && s.y[i] <= 0)) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]);
      y1 = std::max(y1, s.y[i]);
    }
  }
  if (!(x0 <= x1)) x0 = 0, x1 = 1;
  if (!(y0 <= y1)) y0 = plot.log_y ? 0.1 : 0, y1 = 1;
  if (x0 == x1) x0 -= 1, x1 += 1;
  if (!plot.x_range) {  // room for the end markers
    const double pad = 0.02 * (x1 - x0);
    x0 -= pad, x1 += pad;
  }
  if (plot.log_y) {
    double l0 = std::log10(y0), l1 = std::log10(y1);
    const double pad = std::max(0.05 * (l1 - l0), 0.05);
    l0 -= pad, l1 += pad;
    y0 = std::pow(10.0, l0), y1 = std::pow(10.0, l1);
  } else {
    if (y0 == y1) y0 -= std::max(1.0, std::abs(y0) * 0.1), y1 += std::max(1.0, std::abs(y1) * 0.1);
    const double pad = 0.05 * (y1 - y0);
    y0 = (y0 >= 0 && y0 - pad < 0) ? 0 : y0 - pad;  // non-negative data keeps 0 as the floor
    y1 += pad;
  }
  if (plot.x_range) std::tie(x0, x1) = *plot.x_range;
  if (plot.y_range) std::tie(y0, y1) = *plot.y_range;

  const std::vector<Tick> yt = plot.log_y ? log_ticks(y0, y1) : linear_ticks(y0, y1, 6);
  // Layout: title on top, tick labels and axis labels left and below; the left margin fits the
  // widest y tick label.
  double widest = 0;
  for (const Tick& t : yt)
    widest = std::max(widest, text_width(cr, t.label, 12) +
                                  (t.exponent.empty() ? 0 : 1 + text_width(cr, t.exponent, 9)));
  const double left = x + std::max(56.0, widest + 42), right = x + w - 18,
               top = y + (plot.title.empty() ? 16 : 42), bottom = y + h - 54;
  const double pw = right - left, ph = bottom - top;
  const auto px = [&](double v) { return left + (v - x0) / (x1 - x0) * pw; };
  const auto py = [&](double v) {
    const double t = plot.log_y
                         ? (std::log10(v) - std::log10(y0)) / (std::log10(y1) - std::log10(y0))
                         : (v - y0) / (y1 - y0);
    return bottom - t * ph;
  };

  set_colour(cr, kTextColour);
  if (!plot.title.empty()) draw_text(cr, plot.title, x + 0.5 * w + 30, y + 14, 15, 0.5, 0, true);

  // Grid and ticks.
  std::vector<Tick> xt = linear_ticks(x0, x1, std::max(3, int(pw / 80)));
  // Iteration axes: no fractional ticks.
  xt.erase(
      std::remove_if(xt.begin(), xt.end(),
                     [&](const Tick& t) { return t.value < x0 - 1e-9 || t.value > x1 + 1e-9; }),
      xt.end());
  cairo_set_line_width(cr, 1);
  for (const Tick& t : xt) {
    set_colour(cr, kGridColour);
    cairo_move_to(cr, std::round(px(t.value)) + 0.5, top);
    cairo_line_to(cr, std::round(px(t.value)) + 0.5, bottom);
    cairo_stroke(cr);
  }
  for (const Tick& t : yt) {
    if (!t.major) continue;
    set_colour(cr, kGridColour);
    cairo_move_to(cr, left, std::round(py(t.value)) + 0.5);
    cairo_line_to(cr, right, std::round(py(t.value)) + 0.5);
    cairo_stroke(cr);
  }
  set_colour(cr, kTextColour);
  cairo_rectangle(cr, std::round(left) + 0.5, std::round(top) + 0.5, std::round(pw),
                  std::round(ph));
  cairo_stroke(cr);
  for (const Tick& t : xt) {
    const double u = std::round(px(t.value)) + 0.5;
    cairo_move_to(cr, u, bottom);
    cairo_line_to(cr, u, bottom + 5);
    cairo_stroke(cr);
    draw_text(cr, t.label, u, bottom + 9, 12, 0.5, 0);
  }
  for (const Tick& t : yt) {
    const double v = std::round(py(t.value)) + 0.5;
    cairo_move_to(cr, left - (t.major ? 5 : 3), v);
    cairo_line_to(cr, left, v);
    cairo_stroke(cr);
    if (t.label.empty()) continue;
    if (t.exponent.empty()) {
      draw_text(cr, t.label, left - 8, v, 12, 1, 0.5);
    } else {  // 10 with a raised exponent
      const std::string ex = t.exponent[0] == '-' ? "\u2212" + t.exponent.substr(1) : t.exponent;
      const double ew = text_width(cr, ex, 9);
      draw_text(cr, ex, left - 8, v - 5, 9, 1, 0.5);
      draw_text(cr, t.label, left - 9 - ew, v + 1, 12, 1, 0.5);
    }
  }
  if (!plot.xlabel.empty()) draw_text(cr, plot.xlabel, left + 0.5 * pw, bottom + 30, 13, 0.5, 0);
  if (!plot.ylabel.empty())
    draw_text(cr, plot.ylabel, left - 12 - widest - 22, top + 0.5 * ph, 13, 0.5, 0, false,
              -M_PI / 2);

  // Series, clipped to the axes.
  cairo_save(cr);
  cairo_rectangle(cr, left, top, pw, ph);
  cairo_clip(cr);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  for (size_t k = 0; k < plot.series.size(); ++k) {
    const Series& s = plot.series[k];
    const Colour c = palette(s.colour >= 0 ? s.colour : int(k));
    const size_t n = std::min(s.x.size(), s.y.size());
    const auto ok = [&](size_t i) {
      return std::isfinite(s.x[i]) && std::isfinite(s.y[i]) && !(plot.log_y && s.y[i] <= 0);
    };
    if (s.line) {
      set_colour(cr, c);
      cairo_set_line_width(cr, 2);
      bool pen = false;
      for (size_t i = 0; i < n; ++i) {
        if (!ok(i)) {
          pen = false;
          continue;
        }
        if (pen)
          cairo_line_to(cr, px(s.x[i]), py(s.y[i]));
        else
          cairo_move_to(cr, px(s.x[i]), py(s.y[i]));
        pen = true;
      }
      cairo_stroke(cr);
    }
    if (s.dots) {
      for (size_t i = 0; i < n; ++i) {
        if (!ok(i) || (!s.dot_mask.empty() && (i >= s.dot_mask.size() || !s.dot_mask[i]))) continue;
        cairo_arc(cr, px(s.x[i]), py(s.y[i]), 3.6, 0, 2 * M_PI);
        set_colour(cr, c);
        cairo_fill_preserve(cr);
        cairo_set_source_rgb(cr, 1, 1, 1);
        cairo_set_line_width(cr, 1);
        cairo_stroke(cr);
      }
    }
  }
  cairo_restore(cr);

  // Legend, top right inside the axes.
  std::vector<size_t> entries;
  for (size_t k = 0; k < plot.series.size(); ++k)
    if (!plot.series[k].label.empty()) entries.push_back(k);
  if (plot.legend && !entries.empty()) {
    double lw = 0;
    for (size_t k : entries) lw = std::max(lw, text_width(cr, plot.series[k].label, 12));
    // As many columns as it takes to keep the box inside the axes (K = 25 shape curves).
    const double row = 19;
    const size_t rows = std::max<size_t>(
        1, std::min(entries.size(), static_cast<size_t>((bottom - top - 26) / row)));
    const size_t columns = (entries.size() + rows - 1) / rows;
    const double col_w = lw + 52, bw = col_w * columns, bh = row * rows + 10;
    // The corner whose box hides the fewest data points (and line samples).
    double bx = right - bw - 8, by = top + 8;
    long best = -1;
    for (const auto& [cx, cy] :
         {std::pair{right - bw - 8, top + 8}, std::pair{left + 8, top + 8},
          std::pair{right - bw - 8, bottom - bh - 8}, std::pair{left + 8, bottom - bh - 8}}) {
      long covered = 0;
      for (const Series& s : plot.series) {
        const size_t n = std::min(s.x.size(), s.y.size());
        for (size_t i = 0; i < n; ++i) {
          if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || (plot.log_y && s.y[i] <= 0))
            continue;
          // Points and 8 samples along the segment to the next one.
          const int samples =
              (s.line && i + 1 < n && std::isfinite(s.y[i + 1]) && !(plot.log_y && s.y[i + 1] <= 0))
                  ? 8
                  : 1;
          for (int k = 0; k < samples; ++k) {
            const double f = double(k) / samples;
            const double ux = px(s.x[i]) + (samples > 1 ? f * (px(s.x[i + 1]) - px(s.x[i])) : 0);
            const double uy = py(s.y[i]) + (samples > 1 ? f * (py(s.y[i + 1]) - py(s.y[i])) : 0);
            covered += ux >= cx - 6 && ux <= cx + bw + 6 && uy >= cy - 6 && uy <= cy + bh + 6;
          }
        }
      }
      if (best < 0 || covered < best) best = covered, bx = cx, by = cy;
    }
    cairo_rectangle(cr, bx, by, bw, bh);
    cairo_set_source_rgba(cr, 1, 1, 1, 0.88);
    cairo_fill_preserve(cr);
    set_colour(cr, {0.7, 0.7, 0.7});
    cairo_set_line_width(cr, 1);
    cairo_stroke(cr);
    for (size_t i = 0; i < entries.size(); ++i) {
      const Series& s = plot.series[entries[i]];
      const Colour c = palette(s.colour >= 0 ? s.colour : int(entries[i]));
      const double cy = by + 5 + row * (double(i % rows) + 0.5);
      const size_t column = i / rows;  // entries fill a column, then the next
      const double cx = bx + col_w * double(column);
      set_colour(cr, c);
      if (s.line) {
        cairo_set_line_width(cr, 2);
        cairo_move_to(cr, cx + 8, cy);
        cairo_line_to(cr, cx + 36, cy);
        cairo_stroke(cr);
      }
      if (s.dots) {
        cairo_arc(cr, cx + 22, cy, 3.6, 0, 2 * M_PI);
        cairo_fill(cr);
      }
      set_colour(cr, kTextColour);
      draw_text(cr, s.label, cx + 44, cy, 12, 0, 0.5);
    }
  }
}

}  // namespace report_detail

using namespace report_detail;

void write_line_plot_png(const std::string& path, const LinePlot& plot, int width, int height) {
  Canvas canvas(width, height);
  draw_line_plot(canvas.cr(), plot, 0, 0, width, height);
  canvas.write_png(path);
}

void write_line_plot_png(const std::string& path, const std::string& title,
                         const std::string& xlabel, const std::string& ylabel,
                         std::vector<Series> series, bool log_y) {
  LinePlot plot;
  plot.title = title;
  plot.xlabel = xlabel;
  plot.ylabel = ylabel;
  plot.series = std::move(series);
  plot.log_y = log_y;
  write_line_plot_png(path, plot);
}

void write_line_plots_png(const std::string& path, std::span<const LinePlot> panels,
                          const std::string& title, int panel_width, int panel_height) {
  if (panels.empty()) throw Error(path, "no plots to draw");
  const double head = title.empty() ? 0 : 40;
  Canvas canvas(panel_width * int(panels.size()), panel_height + int(head));
  if (!title.empty()) {
    // Shrink a long title to the figure's width rather than clip it.
    const double tw = text_width(canvas.cr(), title, 16, true);
    const double size = std::min(16.0, 16.0 * (canvas.width() - 24) / std::max(tw, 1.0));
    draw_text(canvas.cr(), title, 0.5 * canvas.width(), 14, size, 0.5, 0, true);
  }
  for (size_t i = 0; i < panels.size(); ++i)
    draw_line_plot(canvas.cr(), panels[i], double(i) * panel_width, head, panel_width,
                   panel_height);
  canvas.write_png(path);
}

namespace {
void check_history(const LevenbergMarquardtSummary& summary) {
  if (summary.history.empty())
    throw Error("convergence plot",
                "the solver summary has no history (LevenbergMarquardtOptions::record_history)");
}
std::vector<bool> accepted_mask(const LevenbergMarquardtSummary& summary) {
  std::vector<bool> m;
  for (const IterationRecord& r : summary.history) m.push_back(r.accepted);
  return m;
}
}  // namespace

LinePlot energy_convergence_plot(const LevenbergMarquardtSummary& summary) {
  check_history(summary);
  Series s;
  s.label = "E\u2032 (dots: accepted steps)";
  s.dots = true;
  s.dot_mask = accepted_mask(summary);
  for (const IterationRecord& r : summary.history) {
    s.x.push_back(r.iteration);
    s.y.push_back(r.energy);
  }
  LinePlot plot;
  plot.title = "Energy";
  plot.xlabel = "iteration";
  plot.ylabel = "E\u2032 (lifted energy)";
  plot.log_y = true;
  plot.series.push_back(std::move(s));
  return plot;
}

LinePlot shape_error_convergence_plot(const LevenbergMarquardtSummary& summary,
                                      const Eigen::VectorXd& beta_gt) {
  check_history(summary);
  LinePlot plot;
  plot.title = "Shape error";
  plot.xlabel = "iteration";
  plot.ylabel = "|\u03b2\u2096 \u2212 \u03b2\u2096\u1d4d\u1d57|";
  const std::vector<bool> mask = accepted_mask(summary);
  static const char* kSub[] = {"\u2081", "\u2082", "\u2083", "\u2084", "\u2085",
                               "\u2086", "\u2087", "\u2088", "\u2089"};
  for (int k = 0; k < beta_gt.size(); ++k) {
    Series s;
    s.label = std::string("\u03b2") + (k < 9 ? kSub[k] : std::to_string(k + 1).c_str());
    if (k == 0) s.label += " (scale)";
    s.dots = true;
    s.dot_mask = mask;
    for (const IterationRecord& r : summary.history) {
      if (r.shape.size() != beta_gt.size())
        throw Error("convergence plot",
                    format("iteration %d records %d shape parameters, beta_gt has %d", r.iteration,
                           int(r.shape.size()), int(beta_gt.size())));
      s.x.push_back(r.iteration);
      s.y.push_back(std::abs(r.shape[k] - beta_gt[k]));
    }
    plot.series.push_back(std::move(s));
  }
  return plot;
}

void write_convergence_png(const std::string& path, const LevenbergMarquardtSummary& summary,
                           const Eigen::VectorXd* beta_gt) {
  std::vector<LinePlot> panels{energy_convergence_plot(summary)};
  if (beta_gt) panels.push_back(shape_error_convergence_plot(summary, *beta_gt));
  const std::string title =
      format("Levenberg\u2013Marquardt: %d iterations, %d accepted, %d rejected \u2014 %s",
             summary.iterations, summary.accepted_steps, summary.rejected_steps,
             to_string(summary.termination));
  write_line_plots_png(path, panels, title);
}

}  // namespace glove
