#pragma once
// One step of Loop subdivision Γ (Loop 1987) as a precomputed sparse stencil matrix S:
// fine vertices = S * coarse vertices, M' = M + #edges; each triangle splits into four.
#include <span>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace glove {

class LoopSubdivision {
 public:
  LoopSubdivision() = default;
  // The mesh must be a closed 2-manifold (no boundary rules are needed).
  LoopSubdivision(const Eigen::Matrix3Xi& coarse_triangles, int num_coarse_vertices);

  int num_coarse_vertices() const { return num_coarse_; }
  int num_fine_vertices() const { return static_cast<int>(stencil_.rows()); }
  const Eigen::Matrix3Xi& fine_triangles() const { return fine_triangles_; }
  // Which coarse triangle each fine triangle came from.
  const std::vector<int>& fine_triangle_parent() const { return fine_parent_; }
  const Eigen::SparseMatrix<double, Eigen::RowMajor>& stencil() const { return stencil_; }

  // fine (3 x M') = coarse (3 x M) * Sᵀ, for float and double.
  void apply(const Eigen::Matrix3Xf& coarse, float* fine) const;
  Eigen::Matrix3Xd apply(const Eigen::Matrix3Xd& coarse) const;
  // Only the listed fine vertices (rows of S), each bit-for-bit what apply() writes there; the
  // other columns of fine are left as they are.
  void apply_rows(const Eigen::Matrix3Xf& coarse, std::span<const int> rows, float* fine) const;
  // A per-corner (face-varying) attribute such as texture coordinates, subdivided linearly
  // within each triangle: column 3t + k holds corner k of coarse triangle t (r rows, any r); the
  // result holds corner k of fine triangle f in column 3f + k. A fine corner on a coarse corner
  // keeps its value and one on an edge's midpoint takes the mean of the edge's two corners in
  // that triangle, so a seam (an edge whose two triangles disagree) stays a seam. Throws
  // glove::Error unless there are 3 columns per coarse triangle.
  Eigen::MatrixXd face_varying_linear(const Eigen::MatrixXd& coarse_corners) const;

 private:
  int num_coarse_ = 0;
  Eigen::SparseMatrix<double, Eigen::RowMajor> stencil_;
  // The same stencil flattened for the float hot path.
  std::vector<int> row_start_, col_;
  std::vector<float> weight_;
  Eigen::Matrix3Xi fine_triangles_;
  std::vector<int> fine_parent_;
};

}  // namespace glove
