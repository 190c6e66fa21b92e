#include "calibrate/segmentation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Eigenvalues>

#include "common/error.h"
#include "common/option_checks.h"
#include "io/depth_io.h"

namespace glove {
namespace {

// 8-connected components of `in` (pixels with in[i] != 0) where neighbouring depths differ by
// less than `step`. Returns the component id per pixel (-1 outside) and the component count.
int depth_components(const DepthImage& d, const std::vector<char>& in, float step,
                     std::vector<int>& comp) {
  const int W = d.width, H = d.height;
  comp.assign(in.size(), -1);
  std::vector<int> stack;
  int n = 0;
  for (int start = 0; start < W * H; ++start) {
    if (!in[start] || comp[start] >= 0) continue;
    comp[start] = n;
    stack.push_back(start);
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      const int u = i % W, v = i / W;
      for (int dv = -1; dv <= 1; ++dv)
        for (int du = -1; du <= 1; ++du) {
          const int uu = u + du, vv = v + dv;
          if (uu < 0 || uu >= W || vv < 0 || vv >= H) continue;
          const int j = vv * W + uu;
          if (!in[j] || comp[j] >= 0 || std::abs(d.depth[j] - d.depth[i]) >= step) continue;
          comp[j] = n;
          stack.push_back(j);
        }
    }
    ++n;
  }
  return n;
}

// The median of t over the blob's surface: each pixel weighted by the area it covers, z² / (fx fy)
// (the constant dropped), so that the nearer end's denser pixels do not pull it.
double surface_median(const Eigen::VectorXd& t, const Eigen::VectorXd& z) {
  std::vector<std::pair<double, double>> tw(t.size());
  double total = 0;
  for (Eigen::Index j = 0; j < t.size(); ++j) {
    tw[j] = {t[j], z[j] * z[j]};
    total += z[j] * z[j];
  }
  std::sort(tw.begin(), tw.end());
  double below = 0;
  for (const auto& [tj, wj] : tw)
    if ((below += wj) >= 0.5 * total) return tj;
  return tw.back().first;
}

}  // namespace

void check_options(const SegmentationOptions& o, const std::string& what) {
  const OptionChecks c(what, "SegmentationOptions");
  const auto positive = [&](double v, const char* name) { c.positive(v, name); };
  const auto length = [&](double v, const char* name) { c.nonnegative(v, name); };
  positive(o.min_depth_m, "min_depth_m");
  positive(o.max_depth_m, "max_depth_m");
  if (!(o.min_depth_m < o.max_depth_m))
    c.fail(o.min_depth_m, "min_depth_m", "not below max_depth_m");
  // 1 would seed from the farthest pixels, and the band would take the background.
  if (!(o.seed_fraction > 0 && o.seed_fraction < 1))
    c.fail(o.seed_fraction, "seed_fraction", "a fraction in (0, 1) is needed");
  positive(o.depth_band_m, "depth_band_m");
  positive(o.step_m, "step_m");
  c.count(o.min_blob_pixels, 1, 1 << 30, "min_blob_pixels");
  length(o.min_blob_area_m2, "min_blob_area_m2");
  positive(o.max_hand_area_m2, "max_hand_area_m2");
  positive(o.max_hand_width_m, "max_hand_width_m");
  c.count(o.max_attempts, 1, 1 << 16, "max_attempts");
  // Finer bins than 0.1 mm only cost memory: a hand is 0.2 m long.
  c.number(o.bin_m, 1e-4, 0.1, "bin_m");
  positive(o.palm_zone_m, "palm_zone_m");
  positive(o.hand_length_m, "hand_length_m");
  length(o.min_forearm_m, "min_forearm_m");
  positive(o.narrow_ratio, "narrow_ratio");
  length(o.wrist_offset_m, "wrist_offset_m");
}

LabelImage segment_hand(const DepthImage& depth, const Intrinsics& K, const SegmentationOptions& o,
                        SegmentationReport* report, const std::string& frame_name) {
  const int W = depth.width, H = depth.height;
  check_image_buffer(depth, frame_name + " (depth image)");
  check_options(o, frame_name);
  if (W != K.width || H != K.height)
    throw Error(frame_name, "depth image is " + std::to_string(W) + "x" + std::to_string(H) +
                                ", the intrinsics say " + std::to_string(K.width) + "x" +
                                std::to_string(K.height));
  auto valid = [&](float z) { return z >= o.min_depth_m && z <= o.max_depth_m; };
  std::vector<char> rejected(depth.depth.size(), 0);  // blobs too small to be a hand
  std::vector<int> comp;
  float z0 = 0;
  int best = -1;
  for (int attempt = 0; attempt < o.max_attempts && best < 0; ++attempt) {
    std::vector<float> zs;
    for (size_t i = 0; i < depth.depth.size(); ++i)
      if (!rejected[i] && valid(depth.depth[i])) zs.push_back(depth.depth[i]);
    if (zs.empty()) {
      if (attempt == 0) {
        char msg[256];
        std::snprintf(msg, sizeof msg,
                      "no valid depth (all pixels missing or outside the segmentation's %g-%g m): "
                      "nothing to segment; give a mask for a hand nearer or farther than that",
                      o.min_depth_m, o.max_depth_m);
        throw Error(frame_name, msg);
      }
      break;
    }
    // A quantile, not the minimum: single flying pixels in front of the hand are common.
    const size_t k = std::min(
        zs.size() - 1, std::max<size_t>(10, static_cast<size_t>(o.seed_fraction * zs.size())));
    std::nth_element(zs.begin(), zs.begin() + k, zs.end());
    z0 = zs[k];
    std::vector<char> in(depth.depth.size());
    for (size_t i = 0; i < in.size(); ++i)
      in[i] = !rejected[i] && valid(depth.depth[i]) && depth.depth[i] <= z0 + o.depth_band_m;
    const int n = depth_components(depth, in, static_cast<float>(o.step_m), comp);
    // The blob holding most of the pixels in front of z0 (the nearest surface, not a speck).
    std::vector<int> front(n, 0), size(n, 0);
    std::vector<double> area(n, 0);  // m², each pixel covering z² / (fx fy)
    for (size_t i = 0; i < comp.size(); ++i) {
      if (comp[i] < 0) continue;
      ++size[comp[i]];
      const double z = depth.depth[i];
      area[comp[i]] += z * z / (K.fx * K.fy);
      if (z <= z0) ++front[comp[i]];
    }
    int c_best = -1;
    for (int c = 0; c < n; ++c)
      if (c_best < 0 || front[c] > front[c_best] ||
          (front[c] == front[c_best] && size[c] > size[c_best]))
        c_best = c;
    if (c_best < 0) break;
    if (size[c_best] >= o.min_blob_pixels && area[c_best] >= o.min_blob_area_m2) {
      best = c_best;
    } else {
      // Something small in front of the hand (an edge of the desk, a sensor artefact): drop it
      // and seed again behind it.
      for (size_t i = 0; i < comp.size(); ++i)
        if (comp[i] == c_best) rejected[i] = 1;
    }
  }
  if (best < 0) {
    char msg[160];
    std::snprintf(msg, sizeof msg,
                  "no connected depth blob of at least %d pixels and %g cm² within %g m of the "
                  "nearest depth",
                  o.min_blob_pixels, o.min_blob_area_m2 * 1e4, o.depth_band_m);
    throw Error(frame_name, msg);
  }

  LabelImage mask(W, H);
  std::vector<int> idx;
  for (size_t i = 0; i < comp.size(); ++i)
    if (comp[i] == best) {
      mask.label[i] = kMaskHand;
      idx.push_back(static_cast<int>(i));
    }
  SegmentationReport rep;
  rep.seed_depth_m = z0;
  rep.blob_pixels = static_cast<int>(idx.size());

  // Principal axis of the blob's 3D points (hand + forearm: elongated along the arm).
  Eigen::Matrix3Xd P(3, idx.size());
  for (size_t j = 0; j < idx.size(); ++j)
    P.col(j) = K.unproject(idx[j] % W, idx[j] / W, depth.depth[idx[j]]);
  const Eigen::Vector3d mean = P.rowwise().mean();
  const Eigen::Matrix3Xd Q = P.colwise() - mean;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(Q * Q.transpose());
  Eigen::Vector3d axis = eig.eigenvectors().col(2), side = eig.eigenvectors().col(1);
  Eigen::VectorXd t = axis.transpose() * Q;
  // Cross-section width per bin along t from `t_start` in direction `dir` (±1): the extent
  // across the axis, along the second principal direction.
  const Eigen::VectorXd side_s = side.transpose() * Q;
  const double t_lo = t.minCoeff(), t_hi = t.maxCoeff();
  const int bins = static_cast<int>(std::ceil((t_hi - t_lo) / o.bin_m)) + 1;
  auto profile = [&](double t_start, double dir) {
    std::vector<double> lo(bins, std::numeric_limits<double>::infinity()),
        hi(bins, -std::numeric_limits<double>::infinity()), w(bins, 0);
    for (Eigen::Index j = 0; j < t.size(); ++j) {
      const int b = std::clamp(static_cast<int>(dir * (t[j] - t_start) / o.bin_m), 0, bins - 1);
      lo[b] = std::min(lo[b], side_s[j]);
      hi[b] = std::max(hi[b], side_s[j]);
    }
    for (int b = 0; b < bins; ++b) w[b] = hi[b] > lo[b] ? hi[b] - lo[b] : 0;
    return w;
  };
  auto max_width = [&](const std::vector<double>& w, double upto_m) {
    double m = 0;
    for (int b = 0; b < bins && b * o.bin_m < upto_m; ++b) m = std::max(m, w[b]);
    return m;
  };
  // Which end holds the fingertips: the end with the palm, clearly wider than a forearm in view;
  // when the two ends are alike or there is no forearm, the end away from the image border
  // (the arm leaves the image); else the end farther from the median of the blob's surface
  // along the axis (the palm's flesh lies towards the wrist, the thin fingers reach out).
  const std::vector<double> w_lo = profile(t_lo, 1), w_hi = profile(t_hi, -1);
  const double palm_lo = max_width(w_lo, o.palm_zone_m), palm_hi = max_width(w_hi, o.palm_zone_m);
  const double end_zone = 0.03;
  int border_lo = 0, border_hi = 0;
  for (size_t j = 0; j < idx.size(); ++j) {
    const int u = idx[j] % W, v = idx[j] / W;
    const bool border = u <= 1 || v <= 1 || u >= W - 2 || v >= H - 2;
    if (t[j] < t_lo + end_zone) border_lo += border;
    if (t[j] > t_hi - end_zone) border_hi += border;
  }
  bool flip;  // true: the fingertips are at t_hi
  const bool forearm_in_view = t_hi - t_lo > o.hand_length_m + o.min_forearm_m;
  if (forearm_in_view && (palm_hi > 1.2 * palm_lo || palm_lo > 1.2 * palm_hi))
    flip = palm_hi > palm_lo;
  else if ((border_lo > 0) != (border_hi > 0))
    flip = border_lo > 0;
  else {
    const double t_mid = surface_median(t, P.row(2).transpose());
    flip = t_mid - t_lo < t_hi - t_mid;
  }
  if (flip) axis = -axis, t = -t;
  rep.centroid = mean;
  rep.axis = axis;
  rep.blob_length_m = t_hi - t_lo;
  rep.width_profile_m = flip ? w_hi : w_lo;
  const double t_tip = t.minCoeff();

  if (o.cut_wrist && rep.blob_length_m > o.hand_length_m) {
    // The wrist: past the palm's widest bin, the first bin narrowed to the forearm's width
    // (the median width beyond hand_length_m), plus wrist_offset_m (the heel of the hand lies
    // between that narrowing and the wrist crease); never beyond hand_length_m.
    const std::vector<double>& w = rep.width_profile_m;
    const int b_hand = static_cast<int>(o.hand_length_m / o.bin_m);
    std::vector<double> arm;
    for (int b = b_hand; b < bins; ++b)
      if (w[b] > 0) arm.push_back(w[b]);
    double cut = o.hand_length_m;
    if (arm.size() >= 3) {
      std::nth_element(arm.begin(), arm.begin() + arm.size() / 2, arm.end());
      const double forearm = arm[arm.size() / 2];
      int b_palm = 0;
      for (int b = 0; b < bins && b * o.bin_m < o.palm_zone_m; ++b)
        if (w[b] > w[b_palm]) b_palm = b;
      for (int b = b_palm; b < b_hand; ++b)
        if (w[b] > 0 && w[b] <= o.narrow_ratio * forearm) {
          cut = std::min(cut, (b + 1) * o.bin_m + o.wrist_offset_m);
          break;
        }
    }
    rep.cut_at_m = cut;
    for (size_t j = 0; j < idx.size(); ++j)
      if (t[j] - t_tip > cut) {
        mask.label[idx[j]] = 0;
        rep.wrist_cut = true;
      }
  }
  rep.hand_pixels = static_cast<int>(
      std::count(mask.label.begin(), mask.label.end(), static_cast<std::uint8_t>(kMaskHand)));
  // What the cut kept must be a hand's size: a wall with nothing in front of it is one blob,
  // and the cut keeps a slab of it the wall's height across.
  double hand_area = 0, hand_width = 0;
  for (const int i : idx)
    if (mask.label[i]) hand_area += double(depth.depth[i]) * depth.depth[i] / (K.fx * K.fy);
  for (size_t b = 0; b < rep.width_profile_m.size(); ++b)
    if (!rep.wrist_cut || double(b) * o.bin_m <= rep.cut_at_m)
      hand_width = std::max(hand_width, rep.width_profile_m[b]);
  if (hand_area > o.max_hand_area_m2 || hand_width > o.max_hand_width_m) {
    char msg[360];
    std::snprintf(msg, sizeof msg,
                  "the nearest depth blob (at %.2f m) is %.0f cm across and covers %.0f cm² "
                  "after the wrist cut, more than any hand (at most %.0f cm and %.0f cm²): a "
                  "wall, a table or a body with no hand in front of it, or a hand touching one; "
                  "give the frame a mask",
                  z0, hand_width * 100, hand_area * 1e4, o.max_hand_width_m * 100,
                  o.max_hand_area_m2 * 1e4);
    throw Error(frame_name, msg);
  }
  if (report) *report = std::move(rep);
  return mask;
}

double mask_iou(const LabelImage& a, const LabelImage& b) {
  check_image_buffer(a, "mask_iou: the first mask");
  check_image_buffer(b, "mask_iou: the second mask");
  if (a.width != b.width || a.height != b.height) throw Error("mask_iou", "masks differ in size");
  long inter = 0, uni = 0;
  for (size_t i = 0; i < a.label.size(); ++i) {
    inter += a.label[i] && b.label[i];
    uni += a.label[i] || b.label[i];
  }
  return uni ? static_cast<double>(inter) / uni : 1.0;
}

}  // namespace glove
