#include "calibrate/fit_checks.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <Eigen/Eigenvalues>

#include "calibrate/segmentation.h"
#include "common/error.h"
#include "model/shape_basis.h"
#include "render/tile_renderer.h"

namespace glove {
namespace {

// The checks of a hand region that look at its pixels with depth: enough of them, a plausible
// extent, surface relief, and for the segmentation's region (`segmented`, a frame without a mask)
// an outline that does not carry on into the depth around it. `pixels` and `points_name` name
// them in the messages ("mask pixels", "the masked points"); `source` says where the region came
// from.
void check_hand_region(const LoadedFrame& f, const LabelImage& region, bool segmented,
                       const char* pixels, const char* points_name, const char* source,
                       const FitCheckOptions& options, std::vector<std::string>& out) {
  char buf[400];
  const Intrinsics& K = f.camera;
  const char* cam_file = f.intrinsics_path.empty() ? "its intrinsics" : f.intrinsics_path.c_str();
  std::vector<Eigen::Vector3d> points;  // camera frame
  const int W = region.width, H = region.height;
  const bool has_camera = K.fx > 0 && K.fy > 0 && K.width > 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t p = static_cast<size_t>(y) * W + x;
      if (!region.label[p] || !(f.depth.depth[p] > 0)) continue;
      points.push_back(has_camera ? K.unproject(x, y, f.depth.depth[p]) : Eigen::Vector3d::Zero());
    }
  const long measured = static_cast<long>(points.size());
  if (measured > 0 && measured < options.min_hand_pixels) {
    std::snprintf(buf, sizeof buf,
                  "%s: only %ld %s have depth, too little of a hand's outline to fit a shape "
                  "to (a hand nearer the camera, or a larger image%s; %s)",
                  f.name.c_str(), measured, pixels,
                  segmented ? "; or a depth_unit too large, which breaks the hand's surface "
                              "into pieces: check it"
                            : "",
                  source);
    out.emplace_back(buf);
  }
  if (segmented && measured >= 20) {
    // The share of the region's outline whose outside neighbours carry on the surface.
    long outline = 0, continuing = 0;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const size_t p = static_cast<size_t>(y) * W + x;
        const float z = f.depth.depth[p];
        if (!region.label[p] || !(z > 0)) continue;
        bool edge = false, carries_on = false;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int u = x + dx, v = y + dy;
            if (u < 0 || v < 0 || u >= W || v >= H) {
              edge = true;
              continue;
            }
            const size_t q = static_cast<size_t>(v) * W + u;
            if (region.label[q]) continue;
            edge = true;
            const float zq = f.depth.depth[q];
            carries_on |= zq > 0 && std::abs(zq - z) < options.continuation_step * z;
          }
        outline += edge;
        continuing += carries_on;
      }
    const double share =
        outline > 0 ? static_cast<double>(continuing) / static_cast<double>(outline) : 0;
    if (share > options.max_outline_continuing) {
      std::snprintf(buf, sizeof buf,
                    "%s: %.0f %% of the segmented hand's outline (no mask given) continues into "
                    "the depth around it, where a hand's meets the background or the forearm "
                    "(5-9 %% on hadjust-user1): the segmentation may have cut a piece out of a "
                    "larger surface, a hand touching something or a depth_unit too large "
                    "(%g m per unit), whose depth steps break the hand apart; check it, or give "
                    "a mask",
                    f.name.c_str(), 100 * share, K.depth_unit);
      out.emplace_back(buf);
    }
  }
  if (!has_camera || measured < 20) return;
  // The points' extent along each camera axis, robust to a few stray pixels.
  double span = 0;
  for (int a = 0; a < 3; ++a) {
    std::vector<double> c;
    c.reserve(points.size());
    for (const Eigen::Vector3d& X : points) c.push_back(X[a]);
    const auto at = [&](double q) {
      auto it = c.begin() + static_cast<long>(q * static_cast<double>(c.size() - 1));
      std::nth_element(c.begin(), it, c.end());
      return *it;
    };
    const double lo = at(0.02), hi = at(0.98);
    span = std::max(span, hi - lo);
  }
  const bool span_ok = span >= options.min_hand_span_m && span <= options.max_hand_span_m;
  if (!span_ok) {
    std::snprintf(buf, sizeof buf,
                  "%s: %s span %.2f m, where a hand with a piece of its wrist spans 0.1-0.3 m: "
                  "check depth_unit (%g m per unit) and fx, fy (%s)",
                  f.name.c_str(), points_name, span, K.depth_unit, cam_file);
    out.emplace_back(buf);
  }
  // Relief: the SD of the points along their least principal axis. A wall or a table is a plane
  // to the sensor's noise; a hand is not, even held flat. Said only of a region not named above:
  // a few pixels or a wrong scale make it meaningless.
  if (!span_ok || measured < options.min_hand_pixels) return;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& X : points) mean += X;
  mean /= static_cast<double>(measured);
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& X : points) C += (X - mean) * (X - mean).transpose();
  C /= static_cast<double>(measured);
  const double relief = std::sqrt(std::max(
      0.0,
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C, Eigen::EigenvaluesOnly).eigenvalues()[0]));
  if (!(relief >= options.min_hand_relief_m)) {
    std::snprintf(buf, sizeof buf,
                  "%s: %s lie within %.1f mm (SD) of a plane, where a hand's surface, even "
                  "held flat, has 5 mm of relief or more: is it a wall or a table (%s)?",
                  f.name.c_str(), points_name, 1000 * relief, source);
    out.emplace_back(buf);
  }
}

}  // namespace

std::vector<std::string> check_fit(const CalibrationResult& result,
                                   const std::vector<std::string>& frame_names,
                                   const FitCheckOptions& options) {
  std::vector<std::string> out;
  char buf[400];
  const auto& components = shape_components();
  for (int k = 0; k < result.beta.size() && k < static_cast<int>(components.size()); ++k) {
    const double mean = k == 0 ? 1.0 : 0.0;
    const double z = (result.beta[k] - mean) / components[k].population_sd;
    if (!(std::abs(z) <= options.max_shape_sd)) {
      std::snprintf(buf, sizeof buf,
                    "beta_%d (%.*s) = %.3f lies %.1f population SDs %s its mean: a rare hand. "
                    "Check the frames' overlays: a wrong initial pose, a mask of another frame "
                    "or a wrong depth_unit bends the shape this way",
                    k + 1, static_cast<int>(components[k].name.size()), components[k].name.data(),
                    result.beta[k], std::abs(z), z > 0 ? "above" : "below");
      out.emplace_back(buf);
    }
  }
  const size_t F = result.energies_final.size();
  if (F >= 3) {
    std::vector<double> golden;
    for (const auto& e : result.energies_final) golden.push_back(e.golden);
    std::vector<double> sorted = golden;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(F / 2),
                     sorted.end());
    const double median = sorted[F / 2];
    for (size_t f = 0; f < F; ++f) {
      if (!(golden[f] > options.max_frame_energy_ratio * median)) continue;
      const std::string name =
          f < frame_names.size() ? frame_names[f] : "frame " + std::to_string(f + 1);
      std::snprintf(buf, sizeof buf,
                    "%s ends with a golden energy of %.3g, %.1f times the frames' median (%.3g): "
                    "the shape does not explain it; its pose may be wrong or its mask off (see "
                    "its overlay)",
                    name.c_str(), golden[f], golden[f] / median, median);
      out.emplace_back(buf);
    }
  }
  // The shape (nearly) where it began: the result is the starting shape, whatever the frames
  // show. Seen at coarse tiles, where a step small enough to trust flips a few silhouette pixels
  // the wrong way and every step the LM tries raises the energy; a step or two of a millionth of
  // an SD before that defeats a test for "no step" but leaves the same shape.
  if (result.summary.iterations > 0 && result.beta.size() > 0 &&
      result.beta_initial.size() == result.beta.size()) {
    double moved = 0;  // the largest change of a component, in population SDs
    for (int k = 0; k < result.beta.size() && k < static_cast<int>(components.size()); ++k)
      moved = std::max(
          moved, std::abs(result.beta[k] - result.beta_initial[k]) / components[k].population_sd);
    if (!(moved >= options.min_shape_change_sd)) {
      if (result.summary.accepted_steps == 0)
        std::snprintf(buf, sizeof buf, "the solver accepted no step (%s)",
                      to_string(result.summary.termination));
      else
        std::snprintf(buf, sizeof buf,
                      "the shape moved by %.2g population SDs at most (%d steps accepted, %s)",
                      moved, result.summary.accepted_steps, to_string(result.summary.termination));
      out.push_back(std::string(buf) +
                    ": the shape is in effect the one it started from; a larger --tile or other "
                    "initial poses may let it move");
    }
  }
  // The LM stops there without a step in hand: the result is wherever it stood.
  if (result.summary.termination == TerminationReason::kLinearSolverFailure)
    out.push_back("the solver stopped on a linear solver failure (" + result.summary.message +
                  "): the fit may be far from a minimum; check --step-scales and the frames");
  return out;
}

std::vector<double> tile_silhouette_ious(const HandModel& model,
                                         std::span<const CalibrationFrame> frames,
                                         const CalibrationResult& result) {
  std::vector<double> ious;
  for (size_t f = 0; f < frames.size() && f < result.poses.size(); ++f) {
    const DepthImage& o = frames[f].observed;
    const TileRenderer renderer(model.triangles(), {}, o.width, o.height);
    const DepthImage d =
        renderer.render(model.upsilon(result.poses[f], result.beta), frames[f].camera);
    long inter = 0, uni = 0;
    for (size_t i = 0; i < d.depth.size(); ++i) {
      const bool hand = o.depth[i] > 0 && o.depth[i] < kBackgroundDepth;
      const bool drawn = d.depth[i] > 0 && d.depth[i] < kBackgroundDepth;
      inter += hand && drawn;
      uni += hand || (drawn && o.depth[i] != 0);
    }
    ious.push_back(uni > 0 ? static_cast<double>(inter) / static_cast<double>(uni) : 0);
  }
  return ious;
}

std::vector<std::string> check_fit_silhouettes(const HandModel& model,
                                               std::span<const CalibrationFrame> frames,
                                               const CalibrationResult& result,
                                               const std::vector<std::string>& frame_names,
                                               const FitCheckOptions& options) {
  std::vector<std::string> out;
  const std::vector<double> ious = tile_silhouette_ious(model, frames, result);
  for (size_t f = 0; f < ious.size(); ++f) {
    if (ious[f] >= options.min_silhouette_iou) continue;
    const std::string name =
        f < frame_names.size() ? frame_names[f] : "frame " + std::to_string(f + 1);
    char buf[400];
    std::snprintf(
        buf, sizeof buf,
        "%s: the fitted model overlaps the hand's pixels by an IoU of only %.2f "
        "(hadjust-user1's fits: 0.886 or more): its pose is likely wrong, the hand perhaps "
        "seen from the other side or its fingers where the wrist is; see its overlay, "
        "and give it an initial pose or a mask",
        name.c_str(), ious[f]);
    out.emplace_back(buf);
  }
  return out;
}

std::vector<std::string> check_frames(std::span<const LoadedFrame> frames,
                                      const FitCheckOptions& options) {
  std::vector<std::string> out;
  char buf[400];
  const auto add_once = [&](const char* text) {
    if (std::find(out.begin(), out.end(), text) == out.end()) out.emplace_back(text);
  };
  for (const LoadedFrame& f : frames) {
    const Intrinsics& K = f.camera;
    const char* cam_file = f.intrinsics_path.empty() ? "its intrinsics" : f.intrinsics_path.c_str();
    // The loaders refuse a non-positive focal length; a frame built without a camera has none.
    const bool has_camera = K.fx > 0 && K.fy > 0 && K.width > 0;
    const double ratio = has_camera ? std::max(K.fx, K.fy) / std::min(K.fx, K.fy) : 1;
    if (!(ratio <= options.max_focal_ratio)) {
      std::snprintf(buf, sizeof buf,
                    "fx = %g and fy = %g differ by a factor of %.2f, where depth cameras have "
                    "square pixels: check the intrinsics (%s)",
                    K.fx, K.fy, ratio, cam_file);
      add_once(buf);
    }
    const double fov = 2 * std::atan(K.width / (2 * K.fx)) * 180 / std::numbers::pi;
    if (has_camera &&
        !(fov >= options.min_field_of_view_deg && fov <= options.max_field_of_view_deg)) {
      std::snprintf(buf, sizeof buf,
                    "fx = %g gives a %d-pixel-wide image a field of view of %.0f°, where depth "
                    "cameras see 30-120°: check the intrinsics (%s; fx is in pixels)",
                    K.fx, K.width, fov, cam_file);
      add_once(buf);
    }
    if (!f.mask) {
      if (!has_camera) continue;
      // No mask: the fit uses the segmentation's region (calibrate/segmentation.h, with the
      // defaults every command uses), so that is what must look like a hand. A frame it finds
      // no blob in is refused with a reason when it is prepared.
      try {
        const LabelImage region = segment_hand(f.depth, f.camera, {}, nullptr, f.name);
        check_hand_region(f, region, true, "pixels of the segmented hand",
                          "the points of the segmented hand (no mask given)",
                          "no mask: give one to say where the hand is", options, out);
      } catch (const Error&) {
      }
      continue;
    }
    long hand = 0, missing = 0;
    for (size_t p = 0; p < f.mask->label.size(); ++p) {
      if (!f.mask->label[p]) continue;
      ++hand;
      missing += !(f.depth.depth[p] > 0);
    }
    const char* mask_file = f.mask_path.empty() ? "its mask" : f.mask_path.c_str();
    const double fraction = hand > 0 ? static_cast<double>(missing) / static_cast<double>(hand) : 0;
    if (fraction > options.max_mask_without_depth) {
      std::snprintf(buf, sizeof buf,
                    "%s: %ld of its %ld mask pixels (%.0f %%) have no depth: the mask may be of "
                    "another frame or registered to another camera (%s)",
                    f.name.c_str(), missing, hand, 100.0 * fraction, mask_file);
      out.emplace_back(buf);
    }
    check_hand_region(f, *f.mask, false, "mask pixels", "the masked points", mask_file, options,
                      out);
    const int W = f.mask->width, H = f.mask->height;
    if (W < 3 || H < 3) continue;
    long border = 0, on_border = 0;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; x += (y == 0 || y == H - 1) ? 1 : W - 1) {
        ++border;
        on_border += f.mask->label[static_cast<size_t>(y) * W + x] != 0;
      }
    const double covered = static_cast<double>(on_border) / static_cast<double>(border);
    if (covered > options.max_mask_border_fraction) {
      std::snprintf(buf, sizeof buf,
                    "%s: the mask covers %.0f %% of the image's border, where a hand leaves the "
                    "image on one side at most: is it inverted (hand = 0), or not a mask (%s)?",
                    f.name.c_str(), 100.0 * covered, mask_file);
      out.emplace_back(buf);
    }
  }
  return out;
}

}  // namespace glove
