#pragma once
// Internal to glove_report: a cairo image surface with the text, axis and colour-bar helpers the
// figures share. Not part of the public API (the public headers do not expose cairo).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <cairo.h>

#include "io/colormap.h"

namespace glove::report_detail {

// An ARGB32 surface cleared to white, and its context.
class Canvas {
 public:
  Canvas(int width, int height);
  ~Canvas();
  Canvas(const Canvas&) = delete;
  Canvas& operator=(const Canvas&) = delete;

  cairo_t* cr() const { return cr_; }
  cairo_surface_t* surface() const { return surface_; }
  int width() const { return width_; }
  int height() const { return height_; }
  // PNG through cairo, written atomically (io/file.h). Throws glove::Error.
  void write_png(const std::string& path) const;

 private:
  int width_, height_;
  cairo_surface_t* surface_;
  cairo_t* cr_;
};

// An owned image surface (e.g. an RGB tile converted for cairo).
struct SurfacePtr {
  cairo_surface_t* s = nullptr;
  explicit SurfacePtr(cairo_surface_t* p) : s(p) {}
  ~SurfacePtr() {
    if (s) cairo_surface_destroy(s);
  }
  SurfacePtr(SurfacePtr&& o) noexcept : s(o.s) { o.s = nullptr; }
  SurfacePtr& operator=(SurfacePtr&&) = delete;
};

// Row-major 8-bit RGB (3 bytes a pixel) as an opaque cairo image.
SurfacePtr rgb_surface(const std::uint8_t* rgb, int width, int height);
// Paints `img` scaled into the rectangle, with nearest-neighbour (pixels stay visible) or
// bilinear filtering, keeping its aspect ratio (centred).
void paint_image(cairo_t* cr, cairo_surface_t* img, double x, double y, double w, double h,
                 bool nearest);

struct Colour {
  double r = 0, g = 0, b = 0;
};
inline Colour to_colour(Rgb8 c) { return {c.r / 255.0, c.g / 255.0, c.b / 255.0}; }
inline void set_colour(cairo_t* cr, Colour c, double alpha = 1.0) {
  cairo_set_source_rgba(cr, c.r, c.g, c.b, alpha);
}
// Series colours (Tableau 10): distinguishable, colour-blind friendly enough for line plots.
Colour palette(int i);
inline constexpr Colour kTextColour{0.13, 0.13, 0.13};
inline constexpr Colour kGridColour{0.88, 0.88, 0.88};

// Text anchored at (x, y): ax = 0 left, 0.5 centre, 1 right; ay = 0 top, 0.5 middle, 1 baseline.
// `angle` in radians (−π/2 for a vertical axis label reading bottom to top).
void draw_text(cairo_t* cr, const std::string& text, double x, double y, double size, double ax = 0,
               double ay = 1, bool bold = false, double angle = 0);
double text_width(cairo_t* cr, const std::string& text, double size, bool bold = false);

// "Nice" tick values (1, 2, 5 × 10ⁿ) covering [lo, hi], about `target` of them.
std::vector<double> nice_ticks(double lo, double hi, int target = 6);
// A tick label with no more digits than the tick spacing needs.
std::string tick_label(double v, double step);

// A vertical colour bar: t = 0 at the bottom, 1 at the top, coloured by `map`; ticks in
// [vmin, vmax] labelled (in whatever unit the caller scaled to) and `label` beside it.
void draw_colorbar(cairo_t* cr, double x, double y, double w, double h,
                   const std::function<Colour(double)>& map, double vmin, double vmax,
                   const std::string& label);

// printf into a std::string.
std::string format(const char* fmt, ...) __attribute__((format(printf, 1, 2)));

}  // namespace glove::report_detail

namespace glove {
struct LinePlot;
}
namespace glove::report_detail {
// Draws `plot` (title, axes, ticks, grid, series, legend) into the rectangle.
void draw_line_plot(cairo_t* cr, const LinePlot& plot, double x, double y, double w, double h);
}  // namespace glove::report_detail
