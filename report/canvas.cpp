#include "report/canvas.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>

#include "common/error.h"
#include "io/file.h"

namespace glove::report_detail {

Canvas::Canvas(int width, int height) : width_(width), height_(height) {
  if (width <= 0 || height <= 0)
    throw Error("report", format("cannot draw a %dx%d figure", width, height));
  surface_ = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, width, height);
  cr_ = cairo_create(surface_);
  cairo_set_source_rgb(cr_, 1, 1, 1);
  cairo_paint(cr_);
  set_colour(cr_, kTextColour);
}

Canvas::~Canvas() {
  cairo_destroy(cr_);
  cairo_surface_destroy(surface_);
}

namespace {
cairo_status_t append_bytes(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}
}  // namespace

void Canvas::write_png(const std::string& path) const {
  cairo_surface_flush(surface_);
  if (cairo_status(cr_) != CAIRO_STATUS_SUCCESS)
    throw Error(path, std::string("drawing failed: ") + cairo_status_to_string(cairo_status(cr_)));
  // Encode to memory, then write atomically: a failed report never leaves half a PNG behind.
  std::string bytes;
  const cairo_status_t st = cairo_surface_write_to_png_stream(surface_, append_bytes, &bytes);
  if (st != CAIRO_STATUS_SUCCESS)
    throw Error(path, std::string("PNG encoding failed: ") + cairo_status_to_string(st));
  write_file_atomic(path, bytes);
}

SurfacePtr rgb_surface(const std::uint8_t* rgb, int width, int height) {
  SurfacePtr out(cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height));
  cairo_surface_flush(out.s);
  unsigned char* data = cairo_image_surface_get_data(out.s);
  const int stride = cairo_image_surface_get_stride(out.s);
  for (int v = 0; v < height; ++v) {
    auto* row = reinterpret_cast<std::uint32_t*>(data + size_t(v) * stride);
    for (int u = 0; u < width; ++u) {
      const std::uint8_t* p = rgb + 3 * (size_t(v) * width + u);
      row[u] = 0xff000000u | (std::uint32_t(p[0]) << 16) | (std::uint32_t(p[1]) << 8) | p[2];
    }
  }
  cairo_surface_mark_dirty(out.s);
  return out;
}

void paint_image(cairo_t* cr, cairo_surface_t* img, double x, double y, double w, double h,
                 bool nearest) {
  const double iw = cairo_image_surface_get_width(img), ih = cairo_image_surface_get_height(img);
  const double s = std::min(w / iw, h / ih);
  cairo_save(cr);
  cairo_translate(cr, x + 0.5 * (w - s * iw), y + 0.5 * (h - s * ih));
  cairo_scale(cr, s, s);
  cairo_set_source_surface(cr, img, 0, 0);
  cairo_pattern_set_filter(cairo_get_source(cr),
                           nearest ? CAIRO_FILTER_NEAREST : CAIRO_FILTER_GOOD);
  cairo_rectangle(cr, 0, 0, iw, ih);
  cairo_fill(cr);
  cairo_restore(cr);
}

Colour palette(int i) {
  static constexpr Colour kTab10[10] = {
      {0.122, 0.467, 0.706}, {1.000, 0.498, 0.055}, {0.173, 0.627, 0.173}, {0.839, 0.153, 0.157},
      {0.580, 0.404, 0.741}, {0.549, 0.337, 0.294}, {0.890, 0.467, 0.761}, {0.498, 0.498, 0.498},
      {0.737, 0.741, 0.133}, {0.090, 0.745, 0.812}};
  return kTab10[((i % 10) + 10) % 10];
}

namespace {
void select_font(cairo_t* cr, double size, bool bold) {
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
}
}  // namespace

double text_width(cairo_t* cr, const std::string& text, double size, bool bold) {
  select_font(cr, size, bold);
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  return e.x_advance;
}

void draw_text(cairo_t* cr, const std::string& text, double x, double y, double size, double ax,
               double ay, bool bold, double angle) {
  cairo_save(cr);
  select_font(cr, size, bold);
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  cairo_translate(cr, x, y);
  cairo_rotate(cr, angle);
  // Vertical anchoring by the cap height, not the string's ink, so labels of one row line up.
  cairo_move_to(cr, -ax * e.x_advance, (1 - ay) * 0.73 * size);
  cairo_show_text(cr, text.c_str());
  cairo_restore(cr);
}

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!(std::isfinite(lo) && std::isfinite(hi)) || hi < lo) return ticks;
  if (hi == lo) return {lo};
  const double raw = (hi - lo) / std::max(target, 1);
  // A span that overflows (finite ends near ±1e308) or underflows has no step to count in.
  if (!std::isfinite(raw) || !(raw > 0)) return {lo, hi};
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    step = m * mag;
    if (step >= raw) break;
  }
  // Ticks are integer multiples of the step, so none carries a summed rounding error.
  const double first = std::ceil(lo / step - 1e-9);
  for (int i = 0; i < 100; ++i) {  // about `target`; the bound guards a step lost in rounding
    const double t = (first + i) * step;
    if (t > hi + 1e-9 * step) break;
    ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
  }
  return ticks;
}

std::string tick_label(double v, double step) {
  const double a = std::abs(v);
  if (a != 0 && (a >= 1e5 || a < 1e-3)) return format("%.3g", v);
  int decimals = 0;
  if (step > 0) decimals = std::clamp(int(std::ceil(-std::log10(step) - 1e-9)), 0, 6);
  // 2.5-steps need one more digit than their magnitude.
  if (step > 0 && std::abs(std::round(step * std::pow(10.0, decimals)) -
                           step * std::pow(10.0, decimals)) > 1e-6)
    ++decimals;
  return format("%.*f", decimals, v);
}

void draw_colorbar(cairo_t* cr, double x, double y, double w, double h,
                   const std::function<Colour(double)>& map, double vmin, double vmax,
                   const std::string& label) {
  const int steps = std::max(2, int(h));
  for (int i = 0; i < steps; ++i) {
    const double t = (i + 0.5) / steps;
    set_colour(cr, map(t));
    // Overlap the bands by a pixel so no seams show between them.
    cairo_rectangle(cr, x, y + h - (i + 1) * h / steps, w, h / steps + 1);
    cairo_fill(cr);
  }
  cairo_set_line_width(cr, 1);
  set_colour(cr, kTextColour);
  cairo_rectangle(cr, x + 0.5, y + 0.5, w - 1, h - 1);
  cairo_stroke(cr);
  const std::vector<double> ticks = nice_ticks(vmin, vmax, 5);
  const double step = ticks.size() > 1 ? ticks[1] - ticks[0] : 1;
  double label_x = x + w + 8;
  for (double t : ticks) {
    const double py = y + h - (t - vmin) / (vmax - vmin) * h;
    cairo_move_to(cr, x + w, py);
    cairo_line_to(cr, x + w + 4, py);
    cairo_stroke(cr);
    const std::string s = tick_label(t, step);
    draw_text(cr, s, x + w + 7, py, 12, 0, 0.5);
    label_x = std::max(label_x, x + w + 7 + text_width(cr, s, 12) + 6);
  }
  draw_text(cr, label, label_x + 4, y + 0.5 * h, 13, 0.5, 0, false, -M_PI / 2);
}

std::string format(const char* fmt, ...) {
  va_list args;
  va_start(args, fmt);
  char buf[512];
  const int n = std::vsnprintf(buf, sizeof buf, fmt, args);
  va_end(args);
  return std::string(buf, std::clamp(n, 0, int(sizeof buf) - 1));
}

}  // namespace glove::report_detail
