// The calibration report: every figure is written as a decodable PNG of plausible content, and
// report.html links them and shows the numbers.
#include <gtest/gtest.h>

#include <cairo.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "calibrate/calibrator.h"
#include "calibrate/synthetic.h"
#include "common/error.h"
#include "io/file.h"
#include "io/png.h"
#include "report/canvas.h"
#include "report/heatmap.h"
#include "report/html_report.h"
#include "report/overlay.h"
#include "report/plots.h"
#include "report/silhouette.h"
#include "report/tracking_report.h"

namespace glove {
namespace {

namespace fs = std::filesystem;

// GLOVE_REPORT_TEST_OUT=<dir> keeps the figures there for looking at.
const char* keep_dir() { return std::getenv("GLOVE_REPORT_TEST_OUT"); }

fs::path temp_dir(const std::string& name) {
  fs::path d = keep_dir() ? fs::path(keep_dir()) / name
                          : fs::temp_directory_path() /
                                ("glove_report_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

void cleanup(const fs::path& d) {
  if (!keep_dir()) fs::remove_all(d);
}

// Decodes the PNG with cairo (it writes RGBA, which io/png.h's RGB reader rejects) and checks
// the signature, the size and that something other than the white background was drawn.
void expect_png(const fs::path& path, int min_w = 100, int min_h = 100) {
  SCOPED_TRACE(path.string());
  ASSERT_TRUE(fs::exists(path));
  const std::string bytes = read_file(path.string());
  ASSERT_GT(bytes.size(), 8u);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  cairo_surface_t* s = cairo_image_surface_create_from_png(path.c_str());
  ASSERT_EQ(cairo_surface_status(s), CAIRO_STATUS_SUCCESS);
  const int w = cairo_image_surface_get_width(s), h = cairo_image_surface_get_height(s);
  EXPECT_GE(w, min_w);
  EXPECT_GE(h, min_h);
  const unsigned char* data = cairo_image_surface_get_data(s);
  const int stride = cairo_image_surface_get_stride(s);
  long coloured = 0;
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const std::uint32_t p = reinterpret_cast<const std::uint32_t*>(data + v * stride)[u];
      const int r = (p >> 16) & 255, g = (p >> 8) & 255, b = p & 255;
      coloured += (std::abs(r - g) > 40 || std::abs(g - b) > 40);
    }
  EXPECT_GT(coloured, 300) << "figure is (almost) colourless";
  cairo_surface_destroy(s);
}

TEST(Report, SyntheticCalibrationReport) {
  const HandModel model = HandModel::load_default(2);
  const PosePrior& prior = PosePrior::default_prior();
  SyntheticOptions so;
  so.frames = 2;
  so.shape_dims = 2;
  so.tile_size = 64;
  so.seed = 3;
  const SyntheticSubject subject = make_synthetic_subject(model, prior, so);
  CalibrationOptions co;
  co.solver.max_iterations = 3;
  const CalibrationResult res = calibrate(model, subject.frames, prior, co);
  ASSERT_FALSE(res.summary.history.empty());

  CalibrationReportInputs in;
  in.title = "Synthetic <test> subject";
  in.model = &model;
  in.frames = subject.frames;
  in.result = &res;
  in.beta_gt = subject.beta_gt;
  in.metrics = {{"vertex_error_mm", {{"mean", 1.25}, {"max", 3.5}}}, {"run", "unit-test"}};
  const fs::path dir = temp_dir("synthetic");
  const std::vector<std::string> files = write_calibration_report(dir.string(), in);

  const std::vector<std::string> expected = {"convergence.png",   "heatmap_initial.png",
                                             "heatmap_final.png", "overlay_0.png",
                                             "overlay_1.png",     "report.html"};
  EXPECT_EQ(files, expected);
  for (const std::string& f : expected) {
    EXPECT_TRUE(fs::exists(dir / f)) << f;
    EXPECT_FALSE(fs::exists(dir / (f + ".tmp"))) << f;
    if (f.ends_with(".png")) expect_png(dir / f);
  }
  const std::string html = read_file((dir / "report.html").string());
  for (const std::string& f : expected) {
    if (f.ends_with(".png")) {
      EXPECT_NE(html.find("src=\"" + f + "\""), std::string::npos) << f;
    }
  }
  char buf[64];
  for (int k = 0; k < 2; ++k)
    for (double v : {res.beta_initial[k], res.beta[k], subject.beta_gt[k]}) {
      std::snprintf(buf, sizeof buf, "%.4f", v);
      EXPECT_NE(html.find(buf), std::string::npos) << buf;
    }
  EXPECT_NE(html.find("Synthetic &lt;test&gt; subject"), std::string::npos);
  EXPECT_NE(html.find("vertex_error_mm.mean"), std::string::npos);
  EXPECT_NE(html.find("unit-test"), std::string::npos);
  // The energies' units, with the truncation the calibration used.
  EXPECT_NE(html.find("in m\u00b2"), std::string::npos);
  EXPECT_NE(html.find("\u221a\u03c4 = 10 cm"), std::string::npos);
  EXPECT_NE(html.find(to_string(res.summary.termination)), std::string::npos);
  EXPECT_EQ(html.find("http://"), std::string::npos);  // self-contained
  EXPECT_EQ(html.find("https://"), std::string::npos);
  // The vertex-error cards: the start's error against the truth, then the fit's.
  const Eigen::VectorXd err0 = rest_vertex_errors(model, res.beta_initial, subject.beta_gt),
                        err1 = rest_vertex_errors(model, res.beta, subject.beta_gt);
  ASSERT_GT(std::abs(err0.mean() - err1.mean()), 1e-5);  // the card could not tell them apart
  for (const auto& [e0, e1] :
       {std::pair(err0.mean(), err1.mean()), std::pair(err0.maxCoeff(), err1.maxCoeff())}) {
    std::snprintf(buf, sizeof buf, "%.2f \u2192 %.2f mm", e0 * 1000, e1 * 1000);
    EXPECT_NE(html.find(buf), std::string::npos) << buf;
  }
  cleanup(dir);
}

// The number of pixels of a PNG whose (r, g, b) satisfy `pick`.
template <class Pick>
long count_pixels(const fs::path& path, Pick pick, int u_from = 0, int u_to = 1 << 30) {
  cairo_surface_t* s = cairo_image_surface_create_from_png(path.c_str());
  EXPECT_EQ(cairo_surface_status(s), CAIRO_STATUS_SUCCESS);
  const int h = cairo_image_surface_get_height(s);
  const int w = std::min(cairo_image_surface_get_width(s), u_to);
  const unsigned char* data = cairo_image_surface_get_data(s);
  const int stride = cairo_image_surface_get_stride(s);
  long n = 0;
  for (int v = 0; v < h; ++v)
    for (int u = u_from; u < w; ++u) {
      const std::uint32_t p = reinterpret_cast<const std::uint32_t*>(data + v * stride)[u];
      n += pick(int((p >> 16) & 255), int((p >> 8) & 255), int(p & 255)) ? 1 : 0;
    }
  cairo_surface_destroy(s);
  return n;
}

// A hand-made result without ground truth: template-difference heat maps, no shape panel.
TEST(Report, HandMadeResultWithoutGroundTruth) {
  const HandModel model = HandModel::load_default(4);
  CalibrationFrame frame;
  frame.name = "hand-made";
  frame.camera = {48, 40, 60.0, 60.0, 23.5, 19.5, 0.001, Handedness::kRight};
  frame.initial_pose = rest_pose(0, 0, 0.5);
  frame.initial_pose[kRotX] = -1.4;  // palm towards the camera
  const TileRenderer r(model.triangles(), {}, 48, 40);
  Eigen::VectorXd beta = model.mean_shape();
  beta[0] = 1.02;
  beta[1] = 0.3;
  beta[3] = 3.0;  // much thicker: the signed map is mostly red
  frame.observed = r.render(model.upsilon(frame.initial_pose, beta), frame.camera);

  CalibrationResult res;
  res.beta_initial = model.mean_shape();
  res.beta = beta;
  res.poses_initial = {frame.initial_pose};
  res.poses = {frame.initial_pose};
  res.energies_initial = {{1e-3, 1e-6}};
  res.energies_final = {{1e-6, 1e-6}};
  for (int i = 0; i < 6; ++i) {
    IterationRecord rec;
    rec.iteration = i;
    rec.energy = 1e-3 * std::pow(0.25, i);
    rec.accepted = i % 3 != 2;
    rec.shape = res.beta_initial + (beta - res.beta_initial) * (i / 5.0);
    res.summary.history.push_back(rec);
  }
  res.summary.iterations = 5;
  res.summary.initial_energy = 1e-3;
  res.summary.final_energy = res.summary.history.back().energy;

  CalibrationReportInputs in;
  in.model = &model;
  std::vector<CalibrationFrame> frames{frame};
  in.frames = frames;
  in.result = &res;
  const fs::path dir = temp_dir("handmade");
  const std::vector<std::string> files = write_calibration_report(dir.string(), in);
  // No ground truth and a template start: no initial map (it would be zero everywhere), the
  // signed one instead.
  const std::vector<std::string> expected = {"convergence.png", "heatmap_final.png",
                                             "heatmap_signed.png", "overlay_0.png", "report.html"};
  EXPECT_EQ(files, expected);
  EXPECT_FALSE(fs::exists(dir / "heatmap_initial.png"));
  for (const std::string& f : files)
    if (f.ends_with(".png")) expect_png(dir / f);
  const std::string html = read_file((dir / "report.html").string());
  EXPECT_NE(html.find("to its template position"), std::string::npos);
  EXPECT_NE(html.find("src=\"heatmap_signed.png\""), std::string::npos);
  const long red = count_pixels(dir / "heatmap_signed.png",
                                [](int r, int, int b) { return r - b >= 60; }),
             blue = count_pixels(dir / "heatmap_signed.png",
                                 [](int r, int, int b) { return b - r >= 60; });
  std::printf("signed map: %ld red, %ld blue pixels\n", red, blue);
  EXPECT_GT(red, 3 * blue);
  EXPECT_NE(html.find("1.0200"), std::string::npos);
  EXPECT_EQ(html.find("ground truth</th>"), std::string::npos);
  EXPECT_EQ(html.find("<div class=\"warnings\">"), std::string::npos);  // none given

  // The run's warnings, escaped, in a box before the summary cards.
  in.warnings = {"the <right> hand's model fits better", "a second one"};
  write_calibration_report(dir.string(), in);
  const std::string warned = read_file((dir / "report.html").string());
  const size_t box =
      warned.find("<div class=\"warnings\"><strong class=\"warn\">Warnings</strong>");
  ASSERT_NE(box, std::string::npos);
  EXPECT_LT(box, warned.find("<div class=\"cards\">"));
  EXPECT_NE(warned.find("<li>the &lt;right&gt; hand&#39;s model fits better</li>"),
            std::string::npos)
      << warned.substr(box, 300);
  EXPECT_NE(warned.find("<li>a second one</li>"), std::string::npos);
  cleanup(dir);
}

// Pixels of a PNG that are dark (Turbo's low end, r + g + b < 150), and those whose red exceeds
// blue by 60 or more (its high end).
std::pair<long, long> dark_and_red_pixels(const fs::path& path) {
  return {count_pixels(path, [](int r, int g, int b) { return r + g + b < 150; }),
          count_pixels(path, [](int r, int, int b) { return r - b >= 60; })};
}

// Axis ticks: multiples of a 1-2-2.5-5 step within the range; a span that overflows a double
// (finite ends near ±1e308) gives its two ends instead of ticks without end.
TEST(Report, NiceTicksStayFewAndFinite) {
  using report_detail::nice_ticks;
  const std::vector<double> unit = nice_ticks(0, 1, 5);
  ASSERT_EQ(unit.size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(unit[i], 0.2 * i, 1e-15) << i;
  EXPECT_EQ(nice_ticks(3, 3), (std::vector<double>{3}));
  EXPECT_TRUE(nice_ticks(1, 0).empty());
  EXPECT_EQ(nice_ticks(-1.7e308, 1.7e308, 5), (std::vector<double>{-1.7e308, 1.7e308}));
  const std::vector<double> tiny = nice_ticks(1, std::nextafter(1.0, 2.0), 5);
  EXPECT_FALSE(tiny.empty());
  EXPECT_LE(tiny.size(), 100u);
}

// The heat map colours the hand by the error: all zero is Turbo's dark end, all at vmax its red
// end (the colour bar and the text, the same in both, cancel in the difference).
TEST(Report, HeatmapColoursTheHandByItsError) {
  const fs::path dir = temp_dir("heat_colours");
  fs::create_directories(dir);
  const HandModel model = HandModel::load_default(2);
  const Eigen::Index M = rest_vertex_errors(model, model.mean_shape(), model.mean_shape()).size();
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(M);
  const Eigen::VectorXd full = Eigen::VectorXd::Constant(M, 0.004);
  write_vertex_heatmap_png((dir / "zero.png").string(), model, model.mean_shape(), zero, 0.004,
                           "zero");
  write_vertex_heatmap_png((dir / "full.png").string(), model, model.mean_shape(), full, 0.004,
                           "full");
  const auto [dark0, red0] = dark_and_red_pixels(dir / "zero.png");
  const auto [dark1, red1] = dark_and_red_pixels(dir / "full.png");
  EXPECT_GT(dark0 - dark1, 5000) << dark0 << " " << dark1;
  EXPECT_GT(red1 - red0, 5000) << red0 << " " << red1;
  cleanup(dir);
}

// A hand broader than it is long (short fingers, a broad palm: β_2 = -10, β_5 = +10 SD) is
// scaled to fit the views' width, not cut at their sides: each view's first and last columns
// (inside its 12 px margin) hold none of the hand's dark colour.
TEST(Report, HeatmapFitsABroadHand) {
  const fs::path dir = temp_dir("heat_broad");
  fs::create_directories(dir);
  const HandModel model = HandModel::load_default(5);
  Eigen::VectorXd beta = model.mean_shape();
  beta[1] = -10;
  beta[4] = 10;
  const Eigen::Index M = rest_vertex_errors(model, beta, beta).size();
  const fs::path png = dir / "broad.png";
  write_vertex_heatmap_png(png.string(), model, beta, Eigen::VectorXd::Zero(M), 0.004, "broad");
  cairo_surface_t* s = cairo_image_surface_create_from_png(png.c_str());
  const int width = cairo_image_surface_get_width(s);
  cairo_surface_destroy(s);
  const int view_w = (width - 140) / 2;  // the canvas: 2 views, 120 px of colour bar, margins
  const auto dark = [](int r, int g, int b) { return r + g + b < 150; };
  EXPECT_GT(count_pixels(png, dark), 20000);
  for (int i = 0; i < 2; ++i) {
    const int x0 = 10 + i * view_w;
    EXPECT_EQ(count_pixels(png, dark, x0, x0 + 4), 0) << "view " << i << ", left";
    EXPECT_EQ(count_pixels(png, dark, x0 + view_w - 4, x0 + view_w), 0) << "view " << i;
  }
  cleanup(dir);
}

// The signed map: a thicker hand (β_4 > 0) is red where the template is grey, a thinner one
// blue; rest_normal_displacements gives the sign.
TEST(Report, SignedHeatmapShowsWhereTheShapeLiesOutsideTheTemplate) {
  const fs::path dir = temp_dir("heat_signed");
  fs::create_directories(dir);
  const HandModel model = HandModel::load_default(4);
  const Eigen::VectorXd mean = model.mean_shape();
  Eigen::VectorXd thick = mean, thin = mean;
  thick[3] = 2.0;
  thin[3] = -2.0;
  const Eigen::VectorXd out = rest_normal_displacements(model, thick, mean);
  const Eigen::VectorXd in = rest_normal_displacements(model, thin, mean);
  // Flesh moves away from the bones: outward nearly everywhere, by about 2 × 6 % of the radius.
  EXPECT_GT(out.mean(), 0.0005);
  EXPECT_GT((out.array() > 0).count(), 0.95 * double(out.size()));
  EXPECT_NEAR(in.mean(), -out.mean(), 1e-9);  // linear in β
  EXPECT_EQ(rest_normal_displacements(model, mean, mean).cwiseAbs().maxCoeff(), 0.0);
  const double vmax = out.cwiseAbs().maxCoeff();
  write_vertex_heatmap_png((dir / "out.png").string(), model, thick, out, vmax, "out", "d", true);
  write_vertex_heatmap_png((dir / "in.png").string(), model, thin, in, vmax, "in", "d", true);
  write_vertex_heatmap_png((dir / "zero.png").string(), model, mean,
                           Eigen::VectorXd::Zero(out.size()), vmax, "zero", "d", true);
  // Pixels clearly red (r − b ≥ 60) and clearly blue (b − r ≥ 60); the colour bar has both.
  auto red_blue = [](const fs::path& path) {
    return std::pair{count_pixels(path, [](int r, int, int b) { return r - b >= 60; }),
                     count_pixels(path, [](int r, int, int b) { return b - r >= 60; })};
  };
  const auto [r0, b0] = red_blue(dir / "zero.png");
  const auto [r1, b1] = red_blue(dir / "out.png");
  const auto [r2, b2] = red_blue(dir / "in.png");
  EXPECT_GT(r1 - r0, 5000) << r0 << " " << r1;
  EXPECT_GT(b2 - b0, 5000) << b0 << " " << b2;
  EXPECT_LT(b1 - b0, 1000) << b0 << " " << b1;
  EXPECT_LT(r2 - r0, 1000) << r0 << " " << r2;
  cleanup(dir);
}

TEST(Report, LinePlotAndHeatmapDirect) {
  const fs::path dir = temp_dir("direct");
  fs::create_directories(dir);
  // A marker-error style curve, and a log plot with a non-positive value (skipped).
  Series a{"ours", {0, 10, 20, 30, 40}, {0, 0.3, 0.7, 0.9, 1.0}, true, true, {}, -1};
  Series b{"template", {0, 10, 20, 30, 40}, {0, 0.1, 0.3, 0.6, 0.8}, true, false, {}, -1};
  write_line_plot_png((dir / "curve.png").string(), "Marker error", "D [mm]", "fraction of frames",
                      {a, b});
  expect_png(dir / "curve.png");
  Series c{"", {0, 1, 2, 3}, {1e-2, 0, 3e-4, 2e-4}, true, true, {}, 3};
  write_line_plot_png((dir / "log.png").string(), "log", "x", "y", {c}, true);
  expect_png(dir / "log.png");

  const HandModel model = HandModel::load_default(2);
  Eigen::VectorXd gt = model.mean_shape();
  gt[0] = 1.1;
  const Eigen::VectorXd err = rest_vertex_errors(model, model.mean_shape(), gt);
  write_vertex_heatmap_png((dir / "heat.png").string(), model, model.mean_shape(), err, 0,
                           "scale error");
  expect_png(dir / "heat.png", 400, 400);
  EXPECT_THROW(write_vertex_heatmap_png((dir / "bad.png").string(), model, model.mean_shape(),
                                        Eigen::VectorXd::Zero(5), 0, "bad"),
               Error);
  LevenbergMarquardtSummary empty;
  EXPECT_THROW(write_convergence_png((dir / "conv.png").string(), empty), Error);
  cleanup(dir);
}

// A fuller synthetic experiment (K = 5, more frames and iterations) for looking at the figures:
//   GLOVE_REPORT_TEST_OUT=/tmp/r report_output_test --gtest_also_run_disabled_tests
//     --gtest_filter='*Showcase*'
TEST(Report, DISABLED_Showcase) {
  const HandModel model = HandModel::load_default(5);
  const PosePrior& prior = PosePrior::default_prior();
  SyntheticOptions so;
  so.frames = 10;
  so.tile_size = 128;
  so.seed = 7;
  const SyntheticSubject subject = make_synthetic_subject(model, prior, so);
  CalibrationOptions co;
  co.solver.max_iterations = 50;
  const CalibrationResult res = calibrate(model, subject.frames, prior, co);
  CalibrationReportInputs in;
  in.title = "Synthetic subject (showcase)";
  in.model = &model;
  in.frames = subject.frames;
  in.result = &res;
  in.beta_gt = subject.beta_gt;
  const Eigen::VectorXd e = rest_vertex_errors(model, res.beta, subject.beta_gt);
  in.metrics = {{"vertex_error_mm", {{"mean", e.mean() * 1000}, {"max", e.maxCoeff() * 1000}}},
                {"frames", so.frames},
                {"tile_size", so.tile_size}};
  const fs::path dir = temp_dir("showcase");
  write_calibration_report(dir.string(), in);
  std::printf("%s\nreport in %s\n", res.summary.brief_report().c_str(), dir.c_str());
  cleanup(dir);
}

// The silhouette agreement classes on a hand-made 4 x 2 image, and the figure.
TEST(Report, SilhouetteAgreement) {
  const float B = kBackgroundDepth;
  LabelImage mask(4, 2);
  mask.label = {255, 255, 0, 0, 255, 0, 0, 0};
  DepthImage observed(4, 2);
  observed.depth = {0.5f, 0.5f, B, 0.0f, 0.5f, B, B, 0.0f};
  DepthImage rendered(4, 2);
  rendered.depth = {0.5f, B, 0.5f, 0.5f, B, B, B, B};
  EXPECT_EQ(silhouette_classes(mask, observed, rendered),
            (std::vector<std::uint8_t>{1, 2, 3, 4, 2, 0, 0, 0}));
  EXPECT_THROW(silhouette_classes(mask, DepthImage(3, 2), rendered), Error);

  // A 60 x 40 frame: a mask rectangle, and the model shifted by 3 pixels.
  LabelImage m(60, 40);
  DepthImage obs(60, 40, B), model(60, 40, B);
  for (int v = 10; v < 30; ++v)
    for (int u = 15; u < 45; ++u) {
      m.label[size_t(v) * 60 + u] = 255;
      obs.depth[size_t(v) * 60 + u] = 0.5f;
      model.depth[size_t(v) * 60 + u + 3] = 0.5f;
    }
  const fs::path dir = temp_dir("silhouette");
  fs::create_directories(dir);
  write_silhouette_png((dir / "s.png").string(), "frame 1", m, obs,
                       {{"template", model, 0.8}, {"personalized", obs, 1.0}},
                       CropWindow{10, 5, 40, 30});
  expect_png(dir / "s.png", 300, 200);
  // An outlined patch (pixels u 20-24, v 12-14) darkens only a ring around it on its own panel.
  SilhouettePanel outlined{"personalized", obs, 1.0, 20, 12, 24, 14};
  write_silhouette_png((dir / "o.png").string(), "frame 1", m, obs,
                       {{"template", model, 0.8}, outlined}, CropWindow{10, 5, 40, 30});
  const Png8 plain = read_png_rgb8((dir / "s.png").string());
  const Png8 ring = read_png_rgb8((dir / "o.png").string());
  ASSERT_EQ(ring.width, plain.width);
  ASSERT_EQ(ring.height, plain.height);
  // The figure's scale: 8 figure pixels per image pixel (300 / 40, rounded); panels 14 apart
  // after a 14-pixel margin, images 62 pixels from the top.
  const int s = 8, x1 = 14 + 40 * s + 14, y = 62;
  long changed = 0;
  for (int py = 0; py < ring.height; ++py)
    for (int px = 0; px < ring.width; ++px) {
      const std::uint8_t* a = &plain.pixels[(size_t(py) * plain.width + px) * 3];
      const std::uint8_t* b = &ring.pixels[(size_t(py) * ring.width + px) * 3];
      if (a[0] == b[0] && a[1] == b[1] && a[2] == b[2]) continue;
      ++changed;
      EXPECT_LT(b[0] + b[1] + b[2], a[0] + a[1] + a[2]) << px << "," << py;
      // Within a pixel of the box's edge, one image pixel (8 figure pixels) out from the patch.
      const int bx0 = x1 + (19 - 10) * s, bx1 = x1 + (25 - 10 + 1) * s;
      const int by0 = y + (11 - 5) * s, by1 = y + (15 - 5 + 1) * s;
      const bool near_edge = (std::abs(px - bx0) <= 1 || std::abs(px - bx1) <= 1 ||
                              std::abs(py - by0) <= 1 || std::abs(py - by1) <= 1) &&
                             px >= bx0 - 1 && px <= bx1 + 1 && py >= by0 - 1 && py <= by1 + 1;
      EXPECT_TRUE(near_edge) << px << "," << py;
    }
  EXPECT_GT(changed, 2 * (7 + 5) * s);  // the ring's four sides, 2 pixels wide
  EXPECT_THROW(write_silhouette_png((dir / "t.png").string(), "frame 1", m, obs, {},
                                    CropWindow{10, 5, 40, 30}),
               Error);
  EXPECT_FALSE(fs::exists(dir / "t.png"));
  cleanup(dir);
}

// The tracking report states the marker fraction the experiment ran with, not a fixed 5 %.
TEST(Report, TrackingReportStatesItsMarkerFraction) {
  TrackingExperimentResult r;
  r.marker_fraction = 0.1;
  PooledSetting p;
  p.setting = "S3";
  p.d_mm = {0, 40, 80};
  p.fraction = {0, 0.6, 1};
  p.part_accuracy = 0.8;
  r.pooled = {p};
  const fs::path dir = temp_dir("tracking");
  write_tracking_report(dir.string(), r, {});
  const std::string html = read_file((dir / "report.html").string());
  EXPECT_NE(html.find("equally spaced 10 % of its frames"), std::string::npos);
  EXPECT_EQ(html.find("equally spaced 5 %"), std::string::npos);
  expect_png(dir / "marker_curves.png");
  cleanup(dir);
}

// The per-subject table gives each run's mean marker error in millimetres.
TEST(Report, TrackingReportGivesMarkerErrorsInMillimetres) {
  TrackingExperimentResult r;
  r.marker_fraction = 0.05;
  SubjectTracking subject;
  subject.beta_gt = Eigen::VectorXd::Ones(1);
  TrackingRun run;
  run.setting = "S3";
  run.beta = Eigen::VectorXd::Ones(1);
  run.markers.mean_m = 0.0123;
  subject.runs.push_back(run);
  r.subjects.push_back(subject);
  const fs::path dir = temp_dir("tracking_mm");
  write_tracking_report(dir.string(), r, {});
  const std::string html = read_file((dir / "report.html").string());
  EXPECT_NE(html.find("<td>12.30</td>"), std::string::npos);
  cleanup(dir);
}

TEST(Report, Helpers) {
  EXPECT_EQ(evenly_spaced_frames(40, 4), (std::vector<int>{0, 13, 26, 39}));
  EXPECT_EQ(evenly_spaced_frames(2, 4), (std::vector<int>{0, 1}));
  EXPECT_EQ(evenly_spaced_frames(5, 1), (std::vector<int>{0}));
  EXPECT_TRUE(evenly_spaced_frames(0, 4).empty());
  EXPECT_EQ(html_escape("a<b & \"c\"'"), "a&lt;b &amp; &quot;c&quot;&#39;");
}

// The energy panel marks accepted steps only: one dot flag per iteration, as recorded.
TEST(Report, EnergyConvergencePlotDotsTheAcceptedSteps) {
  LevenbergMarquardtSummary s;
  for (int i = 0; i < 4; ++i) {
    IterationRecord r;
    r.iteration = i;
    r.energy = 1.0 / (i + 1);
    r.accepted = i != 2;
    s.history.push_back(r);
  }
  const LinePlot p = energy_convergence_plot(s);
  ASSERT_EQ(p.series.size(), 1u);
  EXPECT_TRUE(p.log_y);
  EXPECT_TRUE(p.series[0].dots);
  EXPECT_EQ(p.series[0].x, (std::vector<double>{0, 1, 2, 3}));
  EXPECT_EQ(p.series[0].dot_mask, (std::vector<bool>{true, true, false, true}));
}

// A non-positive or non-finite truncation is refused before anything is drawn or written.
TEST(Report, FrameOverlayRefusesAMeaninglessTruncation) {
  const fs::path dir = temp_dir("overlay_truncation");
  fs::create_directories(dir);
  const HandModel model = HandModel::load_default(1);
  CalibrationFrame frame;
  frame.name = "f";
  frame.camera = Intrinsics{16, 16, 20, 20, 7.5, 7.5, 0.001, Handedness::kRight};
  frame.observed = DepthImage(16, 16, kBackgroundDepth);
  frame.initial_pose = rest_pose(0, 0, 0.5);
  for (double t : {0.0, -0.01, std::nan("")}) {
    SCOPED_TRACE(t);
    const std::string out = (dir / "o.png").string();
    try {
      write_frame_overlay_png(out, model, frame, frame.initial_pose, model.mean_shape(),
                              frame.initial_pose, model.mean_shape(), t);
      ADD_FAILURE() << "no glove::Error for truncation " << t;
    } catch (const Error& e) {
      EXPECT_EQ(e.subject(), out) << e.what();
      EXPECT_NE(std::string(e.what()).find("truncation must be finite and positive"),
                std::string::npos)
          << e.what();
    }
    EXPECT_FALSE(fs::exists(out));
  }
  cleanup(dir);
}

// The shape-error panel plots |β_k − β_gt,k|: errors below and above the truth are both positive
// (the axis is logarithmic, where a negative value would vanish).
TEST(Report, ShapeErrorPlotShowsAbsoluteErrors) {
  LevenbergMarquardtSummary s;
  for (int i = 0; i < 3; ++i) {
    IterationRecord r;
    r.iteration = i;
    r.accepted = true;
    r.shape = Eigen::Vector2d(1.0 - 0.1 / (i + 1), 0.5 + 0.2 / (i + 1));
    s.history.push_back(r);
  }
  const Eigen::VectorXd gt = Eigen::Vector2d(1.0, 0.5);
  const LinePlot p = shape_error_convergence_plot(s, gt);
  ASSERT_EQ(p.series.size(), 2u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(p.series[0].y[i], 0.1 / (i + 1), 1e-12) << i;
    EXPECT_NEAR(p.series[1].y[i], 0.2 / (i + 1), 1e-12) << i;
  }
}

// vmax 0 scales the colours to the largest value (the largest magnitude for a signed map): the
// figure is the one drawn with that vmax given.
TEST(Report, HeatmapAutoScaleIsTheLargestValue) {
  const fs::path dir = temp_dir("heat_auto");
  fs::create_directories(dir);
  const HandModel model = HandModel::load_default(4);
  Eigen::VectorXd thin = model.mean_shape();
  thin[3] = -2.0;
  const Eigen::VectorXd in = rest_normal_displacements(model, thin, model.mean_shape());
  const Eigen::VectorXd err = in.cwiseAbs();
  const auto same = [&](const Eigen::VectorXd& v, double vmax, bool is_signed) {
    const std::string a = (dir / "auto.png").string(), b = (dir / "given.png").string();
    write_vertex_heatmap_png(a, model, thin, v, 0, "t", "d", is_signed);
    write_vertex_heatmap_png(b, model, thin, v, vmax, "t", "d", is_signed);
    return read_file(a) == read_file(b);
  };
  EXPECT_TRUE(same(err, err.maxCoeff(), false));
  EXPECT_TRUE(same(in, in.cwiseAbs().maxCoeff(), true));
  cleanup(dir);
}

}  // namespace
}  // namespace glove
