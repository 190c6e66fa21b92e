#include "report/silhouette.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "report/canvas.h"

namespace glove {

using namespace report_detail;

namespace {

constexpr int kClasses = 5;
constexpr Rgb8 kClassColour[kClasses] = {
    {250, 250, 250},  // neither
    {175, 175, 175},  // both
    {40, 100, 220},   // mask only
    {215, 50, 40},    // model only, measured free space
    {240, 170, 40},   // model only, unknown
};
constexpr const char* kClassName[kClasses] = {"", "model and mask", "mask only (model misses)",
                                              "model only (free space)",
                                              "model only (unknown: wrist, shadow)"};

}  // namespace

std::vector<std::uint8_t> silhouette_classes(const LabelImage& mask, const DepthImage& observed,
                                             const DepthImage& rendered) {
  for (const DepthImage* d : {&observed, &rendered})
    if (d->width != mask.width || d->height != mask.height)
      throw Error("silhouette_classes", "mask, observation and render differ in size");
  std::vector<std::uint8_t> c(mask.label.size());
  for (size_t i = 0; i < c.size(); ++i) {
    const bool hit = rendered.depth[i] < kBackgroundDepth, hand = mask.label[i] != 0;
    c[i] = hand ? (hit ? 1 : 2) : !hit ? 0 : observed.depth[i] == 0 ? 4 : 3;
  }
  return c;
}

void write_silhouette_png(const std::string& path, const std::string& title, const LabelImage& mask,
                          const DepthImage& observed, const std::vector<SilhouettePanel>& panels,
                          const CropWindow& window) {
  if (panels.empty()) throw Error(path, "silhouette figure: no panel");
  // The crop, in whole pixels, clamped to the image.
  const int u0 = std::clamp(int(std::floor(window.u0)), 0, mask.width - 1);
  const int v0 = std::clamp(int(std::floor(window.v0)), 0, mask.height - 1);
  const int u1 = std::clamp(int(std::ceil(window.u0 + window.w)), u0 + 1, mask.width);
  const int v1 = std::clamp(int(std::ceil(window.v0 + window.h)), v0 + 1, mask.height);
  const int cw = u1 - u0, ch = v1 - v0;

  const double s = std::max(1.0, std::round(300.0 / std::max(cw, ch)));
  const double pw = s * cw, ph = s * ch, gap = 14, left = 14, head = 40, label_h = 22, foot = 22,
               key_h = 40;
  const int n = int(panels.size());
  const double W = 2 * left + n * pw + (n - 1) * gap, H = head + label_h + ph + foot + key_h + 8;
  Canvas canvas(int(std::ceil(W)), int(std::ceil(H)));
  cairo_t* cr = canvas.cr();
  set_colour(cr, kTextColour);
  draw_text(cr, title, 0.5 * W, 12, 15, 0.5, 0, true);
  for (int k = 0; k < n; ++k) {
    const std::vector<std::uint8_t> cls = silhouette_classes(mask, observed, panels[k].rendered);
    std::vector<std::uint8_t> rgb(size_t(cw) * ch * 3);
    for (int v = 0; v < ch; ++v)
      for (int u = 0; u < cw; ++u) {
        const Rgb8 c = kClassColour[cls[size_t(v0 + v) * mask.width + u0 + u]];
        std::uint8_t* p = &rgb[(size_t(v) * cw + u) * 3];
        p[0] = c.r, p[1] = c.g, p[2] = c.b;
      }
    const double x = left + k * (pw + gap), y = head;
    set_colour(cr, kTextColour);
    draw_text(cr, panels[k].label, x + 0.5 * pw, y, 13, 0.5, 0);
    const SurfacePtr img = rgb_surface(rgb.data(), cw, ch);
    paint_image(cr, img.s, x, y + label_h, pw, ph, true);
    cairo_set_line_width(cr, 1);
    set_colour(cr, {0.6, 0.6, 0.6});
    cairo_rectangle(cr, x - 0.5, y + label_h - 0.5, pw + 1, ph + 1);
    cairo_stroke(cr);
    const SilhouettePanel& p = panels[k];
    if (p.outline_x1 >= p.outline_x0 && p.outline_y1 >= p.outline_y0) {
      // One pixel of margin so the line covers none of the patch; clipped to the panel.
      cairo_save(cr);
      cairo_rectangle(cr, x, y + label_h, pw, ph);
      cairo_clip(cr);
      cairo_set_line_width(cr, 2);
      set_colour(cr, kTextColour);
      cairo_rectangle(cr, x + (p.outline_x0 - 1 - u0) * s,
                      y + label_h + (p.outline_y0 - 1 - v0) * s,
                      (p.outline_x1 - p.outline_x0 + 3) * s, (p.outline_y1 - p.outline_y0 + 3) * s);
      cairo_stroke(cr);
      cairo_restore(cr);
    }
    set_colour(cr, kTextColour);
    draw_text(cr, format("IoU %.3f", panels[k].iou), x + 0.5 * pw, y + label_h + ph + 12, 12, 0.5,
              0.5);
  }
  // Key: two rows of two.
  for (int c = 1; c < kClasses; ++c) {
    const double kx = left + ((c - 1) % 2) * 0.5 * (W - 2 * left);
    const double ky = head + label_h + ph + foot + 8 + ((c - 1) / 2) * 18;
    set_colour(cr, to_colour(kClassColour[c]));
    cairo_rectangle(cr, kx, ky - 6, 12, 12);
    cairo_fill(cr);
    set_colour(cr, kTextColour);
    draw_text(cr, kClassName[c], kx + 16, ky, 11, 0, 0.5);
  }
  canvas.write_png(path);
}

}  // namespace glove
