#include "track/markers.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <Eigen/Dense>

#include "common/error.h"
#include "track/tracker.h"

namespace glove {

std::vector<int> equally_spaced_subset(int n, double fraction) {
  if (n <= 0) return {};
  const int count = std::clamp(static_cast<int>(std::lround(fraction * n)), 1, n);
  std::vector<int> out(count);
  // Centred in equal parts, so a 5 % sample of 300 frames (15) is 10, 30, ..., 290.
  for (int i = 0; i < count; ++i) out[i] = static_cast<int>((i + 0.5) * n / count);
  return out;
}

MarkerModel fit_marker_model(std::span<const Eigen::Matrix3Xd> posed, const MarkerFrames& truth,
                             std::span<const int> H) {
  if (posed.size() != truth.size())
    throw Error("marker fit", std::to_string(posed.size()) + " posed frames but " +
                                  std::to_string(truth.size()) + " ground-truth frames");
  if (H.empty()) throw Error("marker fit", "no frames to fit the markers on");
  for (const int f : H)
    if (f < 0 || f >= static_cast<int>(posed.size()))
      throw Error("marker fit", "frame " + std::to_string(f) + " is out of range");
  const int T = static_cast<int>(truth[H[0]].cols());
  const int M = static_cast<int>(posed[H[0]].cols());
  if (M < 4)
    throw Error("marker fit", "frame " + std::to_string(H[0]) + " has " + std::to_string(M) +
                                  " posed vertices; each marker is fitted to its 4 nearest");
  MarkerModel m;
  for (int t = 0; t < T; ++t) {
    // Y_t: the four vertices nearest to the marker on average over the frames that see it.
    Eigen::VectorXd dist = Eigen::VectorXd::Zero(M);
    std::vector<int> seen;
    for (const int f : H) {
      if (truth[f].cols() != T || posed[f].cols() != M)
        throw Error("marker fit",
                    "frame " + std::to_string(f) + " has a different marker or " + "vertex count");
      if (!truth[f].col(t).allFinite()) continue;
      seen.push_back(f);
      dist += (posed[f].colwise() - truth[f].col(t)).colwise().norm().transpose();
    }
    if (seen.empty())
      throw Error("marker fit", "marker " + std::to_string(t) +
                                    " is visible in none of the frames it is fitted on (every "
                                    "position missing or NaN)");
    std::vector<int> order(M);
    std::iota(order.begin(), order.end(), 0);
    std::partial_sort(order.begin(), order.begin() + 4, order.end(),
                      [&](int a, int b) { return dist[a] < dist[b]; });
    std::array<int, 4> Y = {order[0], order[1], order[2], order[3]};
    // min ‖A w − b‖² + ε‖w − ¼‖² subject to 1ᵀw = 1 and w >= 0.
    Eigen::Matrix4d AtA = Eigen::Matrix4d::Zero();
    Eigen::Vector4d Atb = Eigen::Vector4d::Zero();
    // With Σw = 1, A w − b = (A − c1ᵀ) w − (b − c) for any c: centring on the four vertices'
    // mean makes AtA measure their spread, so the pull ε is small against what the data decide.
    for (const int f : seen) {
      Eigen::Matrix<double, 3, 4> A;
      for (int k = 0; k < 4; ++k) A.col(k) = posed[f].col(Y[k]);
      const Eigen::Vector3d c = A.rowwise().mean();
      A.colwise() -= c;
      AtA += A.transpose() * A;
      Atb += A.transpose() * (truth[f].col(t) - c);
    }
    // Barycentric: w >= 0 as well. The convex problem's minimizer is, on its support S, the
    // equality-constrained minimizer over S, so the best feasible one of the 15 supports is it.
    const double eps = 1e-9 * std::max(AtA.trace(), 1e-12);
    double best = std::numeric_limits<double>::infinity();
    Eigen::Vector4d w_best = Eigen::Vector4d::Constant(0.25);
    for (int S = 1; S < 16; ++S) {
      int idx[4], n = 0;
      for (int k = 0; k < 4; ++k)
        if (S >> k & 1) idx[n++] = k;
      Eigen::MatrixXd KKT = Eigen::MatrixXd::Zero(n + 1, n + 1);
      Eigen::VectorXd rhs(n + 1);
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) KKT(i, j) = AtA(idx[i], idx[j]) + (i == j ? eps : 0.0);
        KKT(i, n) = KKT(n, i) = 1;
        rhs[i] = Atb[idx[i]] + 0.25 * eps;
      }
      rhs[n] = 1;
      const Eigen::VectorXd sol = KKT.fullPivLu().solve(rhs);
      Eigen::Vector4d w = Eigen::Vector4d::Zero();
      bool feasible = true;
      for (int i = 0; i < n; ++i) {
        feasible = feasible && sol[i] >= -1e-12;
        w[idx[i]] = std::max(sol[i], 0.0);
      }
      if (!feasible) continue;
      w /= w.sum();
      // ‖A w − b‖² + ε‖w − ¼‖² up to a constant.
      const double obj = w.dot(AtA * w) - 2 * Atb.dot(w) + eps * (w.array() - 0.25).square().sum();
      if (obj < best) best = obj, w_best = w;
    }
    const Eigen::Vector4d sol = w_best;
    m.vertices.push_back(Y);
    m.weights.push_back(sol);
  }
  return m;
}

Eigen::Matrix3Xd predict_markers(const MarkerModel& m, const Eigen::Matrix3Xd& posed) {
  Eigen::Matrix3Xd out(3, m.num_markers());
  for (int t = 0; t < m.num_markers(); ++t) {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int k = 0; k < 4; ++k) {
      const int v = m.vertices[t][k];
      if (v < 0 || v >= posed.cols()) throw Error("marker model", "vertex index out of range");
      p += m.weights[t][k] * posed.col(v);
    }
    out.col(t) = p;
  }
  return out;
}

MarkerErrors marker_errors(const MarkerFrames& predicted, const MarkerFrames& truth, double max_mm,
                           double step_mm, std::span<const int> fitted) {
  if (predicted.size() != truth.size())
    throw Error("marker errors", "predicted and ground-truth frame counts differ");
  if (!(step_mm > 0) || !(max_mm >= 0)) throw Error("marker errors", "bad threshold range");
  const int N = static_cast<int>(truth.size());
  const int T = N > 0 ? static_cast<int>(truth[0].cols()) : 0;
  MarkerErrors e;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  e.error_m = Eigen::MatrixXd::Constant(N, T, nan);
  e.worst_m.assign(N, nan);
  e.fitted.assign(N, false);
  for (const int f : fitted) {
    if (f < 0 || f >= N)
      throw Error("marker errors", "fitted frame " + std::to_string(f) + " is out of range");
    e.fitted[f] = true;
  }
  double sum = 0, held_sum = 0;
  long count = 0, held_count = 0;
  for (int f = 0; f < N; ++f) {
    if (truth[f].cols() != T || predicted[f].cols() != T)
      throw Error("marker errors", "frame " + std::to_string(f) + " has a different marker count");
    for (int t = 0; t < T; ++t) {
      if (!truth[f].col(t).allFinite()) continue;
      const double d = (predicted[f].col(t) - truth[f].col(t)).norm();
      e.error_m(f, t) = d;
      sum += d, ++count;
      if (!e.fitted[f]) held_sum += d, ++held_count;
      e.worst_m[f] = std::isnan(e.worst_m[f]) ? d : std::max(e.worst_m[f], d);
    }
  }
  e.mean_m = count > 0 ? sum / count : nan;
  e.held_out_mean_m = held_count > 0 ? held_sum / static_cast<double>(held_count) : nan;
  // D = i · step_mm, not a running sum: the curve's abscissae carry no accumulated rounding.
  for (int i = 0;; ++i) {
    const double D = i * step_mm;
    if (D > max_mm + 1e-9) break;
    int below = 0, frames = 0;
    for (const double w : e.worst_m) {
      if (std::isnan(w)) continue;
      ++frames;
      below += w * 1000 < D;
    }
    e.d_mm.push_back(D);
    e.fraction.push_back(frames > 0 ? double(below) / frames : 0);
  }
  return e;
}

MarkerEvaluation evaluate_markers(const HandModel& model, const Eigen::VectorXd& beta,
                                  std::span<const Pose> poses, const MarkerFrames& truth,
                                  double fraction) {
  if (poses.size() != truth.size())
    throw Error("marker evaluation", std::to_string(poses.size()) + " poses but " +
                                         std::to_string(truth.size()) + " ground-truth frames");
  const int n = static_cast<int>(poses.size());
  std::vector<Eigen::Matrix3Xd> posed(n);
  for (int i = 0; i < n; ++i) posed[i] = model.posed_coarse(poses[i], beta);
  MarkerEvaluation ev;
  ev.fitted_frames = equally_spaced_subset(n, fraction);
  ev.model = fit_marker_model(posed, truth, ev.fitted_frames);
  ev.predicted.resize(n);
  for (int i = 0; i < n; ++i) ev.predicted[i] = predict_markers(ev.model, posed[i]);
  ev.errors = marker_errors(ev.predicted, truth, 80, 1, ev.fitted_frames);
  return ev;
}

MarkerEvaluation evaluate_markers(const HandModel& model, const Eigen::VectorXd& beta,
                                  std::span<const TrackedFrame> frames, const MarkerFrames& truth,
                                  double fraction) {
  std::vector<Pose> poses;
  poses.reserve(frames.size());
  for (const TrackedFrame& f : frames) poses.push_back(f.pose);
  return evaluate_markers(model, beta, poses, truth, fraction);
}

}  // namespace glove
