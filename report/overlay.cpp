#include "report/overlay.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "common/error.h"
#include "energy/golden_energy.h"
#include "energy/residual_image.h"
#include "io/colormap.h"
#include "render/tile_renderer.h"
#include "report/canvas.h"

namespace glove {
namespace {

using namespace report_detail;

bool hit(float d) { return d > 0 && d < kBackgroundDepth && std::isfinite(d); }

// The boundary between covered and uncovered pixels of `img`, as unit segments along pixel
// edges, drawn into a panel that shows the image at `s` pixels per tile pixel.
void trace_silhouette(cairo_t* cr, const DepthImage& img, double x0, double y0, double s) {
  const int w = img.width, h = img.height;
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const bool in = hit(img.at(u, v));
      if (u + 1 < w && in != hit(img.at(u + 1, v))) {
        cairo_move_to(cr, x0 + (u + 1) * s, y0 + v * s);
        cairo_line_to(cr, x0 + (u + 1) * s, y0 + (v + 1) * s);
      }
      if (v + 1 < h && in != hit(img.at(u, v + 1))) {
        cairo_move_to(cr, x0 + u * s, y0 + (v + 1) * s);
        cairo_line_to(cr, x0 + (u + 1) * s, y0 + (v + 1) * s);
      }
    }
  cairo_stroke(cr);
}

}  // namespace

void write_frame_overlay_png(const std::string& path, const HandModel& model,
                             const CalibrationFrame& frame, const Pose& before,
                             const Eigen::VectorXd& beta_before, const Pose& after,
                             const Eigen::VectorXd& beta_after, double truncation,
                             const OverlayLabels& labels) {
  const DepthImage& obs = frame.observed;
  if (obs.width <= 0 || obs.height <= 0 || obs.depth.size() != size_t(obs.width) * obs.height)
    throw Error(path, "frame '" + frame.name + "' has an empty or inconsistent observed tile");
  if (frame.camera.width != obs.width || frame.camera.height != obs.height)
    throw Error(path, format("frame '%s': camera is %dx%d, tile %dx%d", frame.name.c_str(),
                             frame.camera.width, frame.camera.height, obs.width, obs.height));
  if (!(truncation > 0 && std::isfinite(truncation)))
    throw Error(path, "truncation must be finite and positive");

  const TileRenderer renderer(model.triangles(), {}, obs.width, obs.height);
  const DepthImage r0 = renderer.render(model.upsilon(before, beta_before), frame.camera);
  const DepthImage r1 = renderer.render(model.upsilon(after, beta_after), frame.camera);

  // One depth range for the three depth panels, from everything any of them shows.
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (const DepthImage* d : {&obs, &r0, &r1})
    for (float z : d->depth)
      if (hit(z)) lo = std::min(lo, z), hi = std::max(hi, z);
  if (!(lo < hi)) lo = 0.2f, hi = 1.0f;
  const float pad = 0.02f * (hi - lo);
  lo -= pad, hi += pad;

  GoldenEnergyOptions go;
  go.truncation = truncation;
  const double e0 = golden_energy(obs, r0, go), e1 = golden_energy(obs, r1, go);
  const std::vector<std::uint8_t> obs_rgb = depth_to_rgb(obs, lo, hi),
                                  r0_rgb = depth_to_rgb(r0, lo, hi),
                                  r1_rgb = depth_to_rgb(r1, lo, hi),
                                  res0 = residual_rgb(obs, r0, go, ResidualView::kSigned),
                                  res1 = residual_rgb(obs, r1, go, ResidualView::kSigned);

  // Layout: panels of ~260 px (whole multiples of the tile for crisp nearest-neighbour pixels).
  const double s = std::max(1.0, std::round(260.0 / std::max(obs.width, obs.height)));
  const double pw = s * obs.width, ph = s * obs.height;
  const double gap = 14, left = 14, head = 46, label_h = 24, foot = 22, bar_w = 110;
  const double W = left + 3 * pw + 2 * gap + bar_w, H = head + 2 * (label_h + ph + foot) + 6;
  Canvas canvas(int(std::ceil(W)), int(std::ceil(H)));
  cairo_t* cr = canvas.cr();
  set_colour(cr, kTextColour);
  const std::string title = frame.name.empty() ? std::string("frame") : frame.name;
  draw_text(cr, title, 0.5 * W, 14, 16, 0.5, 0, true);

  struct Panel {
    const std::vector<std::uint8_t>* rgb;
    std::string label, note;
  };
  const Panel panels[2][3] = {{{&obs_rgb, "observed depth", ""},
                               {&r0_rgb, "model, " + labels.before, ""},
                               {&r1_rgb, "model, " + labels.after, ""}},
                              {{&obs_rgb, "silhouettes over observation", ""},
                               {&res0, "residual, " + labels.before, format("E_gold = %.3g", e0)},
                               {&res1, "residual, " + labels.after, format("E_gold = %.3g", e1)}}};
  for (int row = 0; row < 2; ++row) {
    const double y = head + row * (label_h + ph + foot);
    for (int col = 0; col < 3; ++col) {
      const Panel& p = panels[row][col];
      const double x = left + col * (pw + gap);
      set_colour(cr, kTextColour);
      draw_text(cr, p.label, x + 0.5 * pw, y + 2, 13, 0.5, 0);
      const SurfacePtr img = rgb_surface(p.rgb->data(), obs.width, obs.height);
      paint_image(cr, img.s, x, y + label_h, pw, ph, true);
      if (row == 1 && col == 0) {
        // Dim the depth so the outlines stand out.
        cairo_set_source_rgba(cr, 0, 0, 0, 0.35);
        cairo_rectangle(cr, x, y + label_h, pw, ph);
        cairo_fill(cr);
        cairo_set_line_width(cr, 1.6);
        const double dash[] = {4, 3};
        cairo_set_dash(cr, dash, 2, 0);
        cairo_set_source_rgb(cr, 1.0, 0.35, 0.85);
        trace_silhouette(cr, r0, x, y + label_h, s);
        cairo_set_dash(cr, nullptr, 0, 0);
        cairo_set_source_rgb(cr, 1, 1, 1);
        trace_silhouette(cr, r1, x, y + label_h, s);
        // Key, on dark swatches like the panel the outlines are drawn on.
        const double ky = y + label_h + ph + 12;
        cairo_set_source_rgb(cr, 0.25, 0.25, 0.25);
        cairo_rectangle(cr, x + 1, ky - 6, 28, 12);
        cairo_rectangle(cr, x + 0.5 * pw + 1, ky - 6, 28, 12);
        cairo_fill(cr);
        cairo_set_line_width(cr, 2);
        cairo_set_dash(cr, dash, 2, 0);
        cairo_set_source_rgb(cr, 1.0, 0.35, 0.85);
        cairo_move_to(cr, x + 4, ky);
        cairo_line_to(cr, x + 26, ky);
        cairo_stroke(cr);
        cairo_set_dash(cr, nullptr, 0, 0);
        set_colour(cr, kTextColour);
        draw_text(cr, labels.before, x + 34, ky, 12, 0, 0.5);
        cairo_set_source_rgb(cr, 1, 1, 1);
        cairo_move_to(cr, x + 0.5 * pw + 4, ky);
        cairo_line_to(cr, x + 0.5 * pw + 26, ky);
        cairo_stroke(cr);
        set_colour(cr, kTextColour);
        draw_text(cr, labels.after, x + 0.5 * pw + 34, ky, 12, 0, 0.5);
      }
      cairo_set_line_width(cr, 1);
      set_colour(cr, {0.6, 0.6, 0.6});
      cairo_rectangle(cr, x - 0.5, y + label_h - 0.5, pw + 1, ph + 1);
      cairo_stroke(cr);
      if (!p.note.empty()) {
        set_colour(cr, kTextColour);
        draw_text(cr, p.note, x + 0.5 * pw, y + label_h + ph + 12, 12, 0.5, 0.5);
      }
    }
    const double bx = left + 3 * pw + 2 * gap + 4;
    if (row == 0) {
      draw_colorbar(
          cr, bx, y + label_h + 8, 16, ph - 16,
          [](double t) { return to_colour(colormap(Colormap::kTurbo, t)); }, lo * 1000, hi * 1000,
          "depth [mm]");
    } else {
      const float tr = float(truncation);
      draw_colorbar(
          cr, bx, y + label_h + 8, 16, ph - 16,
          [tr](double t) {
            std::uint8_t c[3];
            diverging_colour(float((2 * t - 1) * tr), tr, c);
            return Colour{c[0] / 255.0, c[1] / 255.0, c[2] / 255.0};
          },
          -truncation * 1000, truncation * 1000, "observed \u2212 model [mm]");
    }
  }
  canvas.write_png(path);
}

}  // namespace glove
