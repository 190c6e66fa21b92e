#include "report/heatmap.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "common/error.h"
#include "io/colormap.h"
#include "model/mesh_normals.h"
#include "report/canvas.h"

namespace glove {
namespace {

using namespace report_detail;

constexpr int kSupersample = 3;

// One view: camera axes in model space (x right, y down, z forward = viewing direction).
struct View {
  Eigen::Vector3d x, y, z;
  std::string label;
};

// Rasterizes the mesh into a premultiplied ARGB32 surface of w x h pixels: z-buffered, colours
// from the interpolated value, shaded by the interpolated normal, antialiased by supersampling.
SurfacePtr render_view(const Eigen::Matrix3Xd& verts, const Eigen::Matrix3Xd& normals,
                       const Eigen::Matrix3Xi& tris, const Eigen::VectorXd& value, double vmax,
                       bool signed_values, const View& view, const Eigen::Vector2d& centre,
                       double scale, int w, int h) {
  const int W = w * kSupersample, H = h * kSupersample;
  const double s = scale * kSupersample;
  const int n = int(verts.cols());
  Eigen::Matrix2Xd scr(2, n);
  Eigen::VectorXd depth(n), shade(n);
  // Light from the upper left, mostly from the viewer.
  const Eigen::Vector3d light = Eigen::Vector3d(-0.35, -0.45, -1.0).normalized();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p = verts.col(i);
    scr(0, i) = 0.5 * W + (p.dot(view.x) - centre.x()) * s;
    scr(1, i) = 0.5 * H + (p.dot(view.y) - centre.y()) * s;
    depth[i] = p.dot(view.z);
    const Eigen::Vector3d nc(normals.col(i).dot(view.x), normals.col(i).dot(view.y),
                             normals.col(i).dot(view.z));
    shade[i] = 0.5 + 0.5 * std::max(0.0, nc.dot(light));
  }
  std::vector<float> zbuf(size_t(W) * H, std::numeric_limits<float>::infinity());
  std::vector<float> tbuf(size_t(W) * H, 0), sbuf(size_t(W) * H, 0);
  for (int t = 0; t < tris.cols(); ++t) {
    const int a = tris(0, t), b = tris(1, t), c = tris(2, t);
    const double ax = scr(0, a), ay = scr(1, a), bx = scr(0, b), by = scr(1, b), cx = scr(0, c),
                 cy = scr(1, c);
    const double area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
    if (std::abs(area) < 1e-12) continue;
    const int u0 = std::max(0, int(std::floor(std::min({ax, bx, cx})))),
              u1 = std::min(W - 1, int(std::ceil(std::max({ax, bx, cx})))),
              v0 = std::max(0, int(std::floor(std::min({ay, by, cy})))),
              v1 = std::min(H - 1, int(std::ceil(std::max({ay, by, cy}))));
    for (int v = v0; v <= v1; ++v)
      for (int u = u0; u <= u1; ++u) {
        const double px = u + 0.5, py = v + 0.5;
        // Barycentrics by edge functions; either winding (both sides of the mesh are drawn,
        // the z-buffer keeps the front).
        const double wa = ((bx - px) * (cy - py) - (by - py) * (cx - px)) / area;
        const double wb = ((cx - px) * (ay - py) - (cy - py) * (ax - px)) / area;
        const double wc = 1 - wa - wb;
        if (wa < 0 || wb < 0 || wc < 0) continue;
        const double z = wa * depth[a] + wb * depth[b] + wc * depth[c];
        const size_t i = size_t(v) * W + u;
        if (z >= zbuf[i]) continue;
        zbuf[i] = float(z);
        const double t = (wa * value[a] + wb * value[b] + wc * value[c]) / vmax;
        tbuf[i] = float(signed_values ? 0.5 + 0.5 * t : t);
        sbuf[i] = float(wa * shade[a] + wb * shade[b] + wc * shade[c]);
      }
  }
  // Box-filter down to w x h, premultiplied alpha = covered fraction.
  SurfacePtr out(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, w, h));
  cairo_surface_flush(out.s);
  unsigned char* data = cairo_image_surface_get_data(out.s);
  const int stride = cairo_image_surface_get_stride(out.s);
  std::array<Rgb8, 256> lut;
  const Colormap map = signed_values ? Colormap::kDiverging : Colormap::kTurbo;
  for (int k = 0; k < 256; ++k) lut[k] = colormap(map, k / 255.0);
  constexpr double kSamples = kSupersample * kSupersample;
  for (int v = 0; v < h; ++v) {
    auto* row = reinterpret_cast<std::uint32_t*>(data + size_t(v) * stride);
    for (int u = 0; u < w; ++u) {
      double r = 0, g = 0, bl = 0, cover = 0;
      for (int dv = 0; dv < kSupersample; ++dv)
        for (int du = 0; du < kSupersample; ++du) {
          const size_t i = size_t(v * kSupersample + dv) * W + u * kSupersample + du;
          if (!std::isfinite(zbuf[i])) continue;
          const Rgb8 col = lut[int(std::lround(std::clamp(tbuf[i], 0.0f, 1.0f) * 255))];
          r += col.r * sbuf[i], g += col.g * sbuf[i], bl += col.b * sbuf[i];
          cover += 1;
        }
      const auto byte = [](double x) {
        return std::uint32_t(std::clamp(std::lround(x), 0L, 255L));
      };
      row[u] = (byte(255 * cover / kSamples) << 24) | (byte(r / kSamples) << 16) |
               (byte(g / kSamples) << 8) | byte(bl / kSamples);
    }
  }
  cairo_surface_mark_dirty(out.s);
  return out;
}

}  // namespace

void write_vertex_heatmap_png(const std::string& path, const HandModel& model,
                              const Eigen::VectorXd& beta,
                              const Eigen::VectorXd& per_vertex_error_m, double vmax_m,
                              const std::string& title, const std::string& value_name,
                              bool signed_values) {
  const int m = model.subdivision().num_coarse_vertices();
  if (beta.size() != model.num_shape_params())
    throw Error(path, format("heat map needs %d shape parameters, got %d", model.num_shape_params(),
                             int(beta.size())));
  if (per_vertex_error_m.size() != m)
    throw Error(path, format("heat map needs one value per coarse vertex (%d), got %d", m,
                             int(per_vertex_error_m.size())));
  if (!per_vertex_error_m.allFinite()) throw Error(path, "heat map values must be finite");

  // The subdivided mesh, with the values subdivided alongside: smooth colours and silhouette.
  const Eigen::Matrix3Xd coarse = model.shape_basis().vertices(beta);
  const Eigen::Matrix3Xd verts = model.subdivision().apply(coarse);
  const Eigen::VectorXd value = model.subdivision().stencil() * per_vertex_error_m;
  const Eigen::Matrix3Xi& tris = model.triangles();
  const Eigen::Matrix3Xd normals = vertex_normals(verts, tris);

  // Camera axes from the hand itself: up = wrist to middle fingertip, the back of the hand
  // along the wrist's dorsal direction, so the views do not depend on the template's frame.
  const Eigen::Matrix3Xd joints = model.shape_basis().joints(beta);
  const Eigen::Vector3d up =
      (joints.col(digit_joint(kMiddle, 4)) - joints.col(kWristJoint)).normalized();
  Eigen::Vector3d dorsal = model.hand_template().dorsal.col(kWristJoint);
  dorsal = (dorsal - dorsal.dot(up) * up).normalized();
  std::vector<View> views;
  const Eigen::Vector3d palmar = -dorsal;
  for (const auto& [dir, label] : {std::pair{dorsal, "palm"}, std::pair{palmar, "back"}}) {
    View v;
    v.z = dir;             // palm view: the camera sits on the palm side, looking along +dorsal
    v.y = -up;             // fingers up in the image
    v.x = v.y.cross(v.z);  // right-handed camera frame: no mirrored views
    v.label = label;
    views.push_back(v);
  }

  // One scale for both views, fitted to the larger extent.
  double wmax = 0, hmax = 0;
  std::vector<Eigen::Vector2d> centres;
  for (const View& v : views) {
    const Eigen::VectorXd px = verts.transpose() * v.x, py = verts.transpose() * v.y;
    centres.emplace_back(0.5 * (px.minCoeff() + px.maxCoeff()),
                         0.5 * (py.minCoeff() + py.maxCoeff()));
    wmax = std::max(wmax, px.maxCoeff() - px.minCoeff());
    hmax = std::max(hmax, py.maxCoeff() - py.minCoeff());
  }
  // Views at most 440 px a side: the height sets the scale unless the hand is so broad that its
  // width would pass 440 px (a spread hand seen from the side), which then sets it.
  const int view_h = 440;
  const double scale = std::min((view_h - 24) / hmax, (440 - 24) / std::max(wmax, 1e-9));
  const int view_w = std::clamp(int(std::ceil(wmax * scale)) + 24, 200, 440);

  const double largest =
      signed_values ? per_vertex_error_m.cwiseAbs().maxCoeff() : per_vertex_error_m.maxCoeff();
  const double vmax = vmax_m > 0 ? vmax_m : std::max(largest, 1e-6);
  const int top = 54, bar_w = 120, bottom = 62;
  Canvas canvas(2 * view_w + bar_w + 20, top + view_h + bottom);
  cairo_t* cr = canvas.cr();
  set_colour(cr, kTextColour);
  {
    const double tw = text_width(cr, title, 16, true);
    const double size = std::min(16.0, 16.0 * (canvas.width() - 24) / std::max(tw, 1.0));
    draw_text(cr, title, 0.5 * canvas.width(), 16, size, 0.5, 0, true);
  }
  for (size_t i = 0; i < views.size(); ++i) {
    const SurfacePtr img = render_view(verts, normals, tris, value, vmax, signed_values, views[i],
                                       centres[i], scale, view_w, view_h);
    const double x0 = 10 + double(i) * view_w;
    cairo_set_source_surface(cr, img.s, x0, top);
    cairo_paint(cr);
    set_colour(cr, kTextColour);
    draw_text(cr, views[i].label, x0 + 0.5 * view_w, top + view_h + 6, 13, 0.5, 0);
  }
  const Colormap map = signed_values ? Colormap::kDiverging : Colormap::kTurbo;
  draw_colorbar(
      cr, 2 * view_w + 30, top + 20, 20, view_h - 40,
      [map](double t) { return to_colour(colormap(map, t)); }, signed_values ? -vmax * 1000 : 0,
      vmax * 1000, value_name + " [mm]");
  set_colour(cr, kTextColour);
  const std::string clipped = largest > vmax * (1 + 1e-9)
                                  ? format("; colours clipped at %.2f mm", vmax * 1000)
                                  : std::string();
  std::string stats;
  if (signed_values) {
    stats = format(
        "mean %+.2f mm    most negative %+.2f mm    most positive %+.2f mm    (%d "
        "vertices)%s",
        per_vertex_error_m.mean() * 1000, per_vertex_error_m.minCoeff() * 1000,
        per_vertex_error_m.maxCoeff() * 1000, m, clipped.c_str());
  } else {
    std::vector<double> v(per_vertex_error_m.data(), per_vertex_error_m.data() + m);
    std::nth_element(v.begin(), v.begin() + m / 2, v.end());
    stats = format("mean %.2f mm    median %.2f mm    max %.2f mm    (%d vertices)%s",
                   per_vertex_error_m.mean() * 1000, v[m / 2] * 1000,
                   per_vertex_error_m.maxCoeff() * 1000, m, clipped.c_str());
  }
  draw_text(cr, stats, 0.5 * canvas.width(), top + view_h + 34, 12, 0.5, 0);
  canvas.write_png(path);
}

}  // namespace glove
