#include "model/subdivision.h"

#include <array>
#include <cmath>
#include <map>
#include <numbers>
#include <string>

#include "common/error.h"

namespace glove {

LoopSubdivision::LoopSubdivision(const Eigen::Matrix3Xi& tris, int num_coarse)
    : num_coarse_(num_coarse) {
  // Number the edges; remember the vertex opposite each edge in its two triangles.
  struct EdgeInfo {
    int index;
    int opposite[2];
    int count;
  };
  std::map<std::pair<int, int>, EdgeInfo> edges;
  std::vector<std::vector<int>> neighbours(num_coarse);
  const int num_tris = static_cast<int>(tris.cols());
  for (int t = 0; t < num_tris; ++t)
    for (int e = 0; e < 3; ++e) {
      int a = tris(e, t), b = tris((e + 1) % 3, t), c = tris((e + 2) % 3, t);
      auto key = std::minmax(a, b);
      auto [it, fresh] = edges.try_emplace(key, EdgeInfo{0, {c, -1}, 0});
      if (fresh) {
        it->second.index = num_coarse + static_cast<int>(edges.size()) - 1;
        neighbours[a].push_back(b);
        neighbours[b].push_back(a);
      } else {
        it->second.opposite[1] = c;
      }
      if (++it->second.count > 2) throw Error("Loop subdivision", "edge shared by >2 triangles");
    }
  const int num_fine = num_coarse + static_cast<int>(edges.size());

  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(num_coarse * 8 + edges.size() * 4);
  // Even (old) vertices: (1 - n w) v + w Σ neighbours, Loop's weight
  // w = (5/8 - (3/8 + cos(2π/n)/4)^2) / n.
  for (int v = 0; v < num_coarse; ++v) {
    const int n = static_cast<int>(neighbours[v].size());
    if (n < 3) throw Error("Loop subdivision", "vertex with fewer than 3 neighbours");
    const double c = 3.0 / 8.0 + 0.25 * std::cos(2.0 * std::numbers::pi / n);
    const double w = (5.0 / 8.0 - c * c) / n;
    trip.emplace_back(v, v, 1.0 - n * w);
    for (int u : neighbours[v]) trip.emplace_back(v, u, w);
  }
  // Odd (edge) vertices: 3/8 of each end, 1/8 of each opposite vertex.
  for (const auto& [key, info] : edges) {
    if (info.count != 2) throw Error("Loop subdivision", "mesh is not closed (boundary edge)");
    trip.emplace_back(info.index, key.first, 3.0 / 8.0);
    trip.emplace_back(info.index, key.second, 3.0 / 8.0);
    trip.emplace_back(info.index, info.opposite[0], 1.0 / 8.0);
    trip.emplace_back(info.index, info.opposite[1], 1.0 / 8.0);
  }
  stencil_.resize(num_fine, num_coarse);
  stencil_.setFromTriplets(trip.begin(), trip.end());
  stencil_.makeCompressed();
  row_start_.assign(stencil_.outerIndexPtr(), stencil_.outerIndexPtr() + num_fine + 1);
  col_.assign(stencil_.innerIndexPtr(), stencil_.innerIndexPtr() + stencil_.nonZeros());
  weight_.assign(stencil_.valuePtr(), stencil_.valuePtr() + stencil_.nonZeros());

  // Each triangle splits into three corner triangles and the middle one, keeping orientation.
  fine_triangles_.resize(3, 4 * num_tris);
  fine_parent_.resize(4 * num_tris);
  auto mid = [&](int a, int b) { return edges.at(std::minmax(a, b)).index; };
  for (int t = 0; t < num_tris; ++t) {
    const int a = tris(0, t), b = tris(1, t), c = tris(2, t);
    const int ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
    fine_triangles_.col(4 * t + 0) << a, ab, ca;
    fine_triangles_.col(4 * t + 1) << ab, b, bc;
    fine_triangles_.col(4 * t + 2) << ca, bc, c;
    fine_triangles_.col(4 * t + 3) << ab, bc, ca;
    for (int k = 0; k < 4; ++k) fine_parent_[4 * t + k] = t;
  }
}

Eigen::MatrixXd LoopSubdivision::face_varying_linear(const Eigen::MatrixXd& coarse) const {
  const Eigen::Index num_tris = fine_triangles_.cols() / 4;
  if (coarse.cols() != 3 * num_tris)
    throw Error("face_varying_linear", "expected 3 corners for each of the " +
                                           std::to_string(num_tris) + " coarse triangles, got " +
                                           std::to_string(coarse.cols()) + " columns");
  Eigen::MatrixXd fine(coarse.rows(), 4 * coarse.cols());
  for (Eigen::Index t = 0; t < num_tris; ++t) {
    const Eigen::VectorXd a = coarse.col(3 * t), b = coarse.col(3 * t + 1),
                          c = coarse.col(3 * t + 2);
    const Eigen::VectorXd ab = 0.5 * (a + b), bc = 0.5 * (b + c), ca = 0.5 * (c + a);
    // The four children of t in fine_triangles_' order, corner by corner.
    const std::array<const Eigen::VectorXd*, 12> corners = {&a,  &ab, &ca, &ab, &b,  &bc,
                                                            &ca, &bc, &c,  &ab, &bc, &ca};
    for (int k = 0; k < 12; ++k) fine.col(12 * t + k) = *corners[k];
  }
  return fine;
}

namespace {

// Fine vertex r = Σ_k w_k coarse[col_k] over row r of the stencil; apply() and apply_rows() share
// it so that they agree bit for bit.
inline void stencil_row(const int* row_start, const int* col, const float* weight, const float* src,
                        int r, float* fine) {
  float x = 0, y = 0, z = 0;
  for (int k = row_start[r]; k < row_start[r + 1]; ++k) {
    const float w = weight[k];
    const float* p = src + 3 * col[k];
    x += w * p[0];
    y += w * p[1];
    z += w * p[2];
  }
  fine[3 * r] = x;
  fine[3 * r + 1] = y;
  fine[3 * r + 2] = z;
}

}  // namespace

void LoopSubdivision::apply(const Eigen::Matrix3Xf& coarse, float* fine) const {
  if (coarse.cols() != num_coarse_) throw Error("Loop subdivision", "the coarse mesh is not 3 x M");
  const int rows = num_fine_vertices();
  for (int r = 0; r < rows; ++r)
    stencil_row(row_start_.data(), col_.data(), weight_.data(), coarse.data(), r, fine);
}

void LoopSubdivision::apply_rows(const Eigen::Matrix3Xf& coarse, std::span<const int> rows,
                                 float* fine) const {
  if (coarse.cols() != num_coarse_) throw Error("Loop subdivision", "the coarse mesh is not 3 x M");
  const int n = num_fine_vertices();
  for (const int r : rows) {
    if (r < 0 || r >= n)
      throw Error("Loop subdivision",
                  "fine vertex " + std::to_string(r) + " is not in 0.." + std::to_string(n - 1));
    stencil_row(row_start_.data(), col_.data(), weight_.data(), coarse.data(), r, fine);
  }
}

Eigen::Matrix3Xd LoopSubdivision::apply(const Eigen::Matrix3Xd& coarse) const {
  return (stencil_ * coarse.transpose()).transpose();
}

}  // namespace glove
