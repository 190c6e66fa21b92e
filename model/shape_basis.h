#pragma once
// The linear shape basis of paper eq. (1): V(β) = Σ β_k V_k, L(β) = Σ β_k L_k.
// V_1, L_1 is the template; V_2..V_5 are global displacement fields built from hand
// anthropometry, scaled so that β_k = 1 is one population standard deviation (docs/model.md).
// K = 1..5 is the paper's basis. K = 6..25 appends local components, one per bone: the flesh
// thickness of V_4 split by the joint each vertex is skinned to (wrist, then digit by digit), so
// single phalanges and metacarpals can be thinner or thicker than the rest of the hand.
#include <array>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "model/hand_template.h"
#include "model/pose.h"

namespace glove {

inline constexpr int kGlobalShapeDims = 5;  // the paper's K = 5
inline constexpr int kLocalShapeDims = 20;  // one per joint with flesh: every joint but the tips
inline constexpr int kMaxShapeDims = kGlobalShapeDims + kLocalShapeDims;

// What any shape vector read from a user (a model file, --beta) must satisfy: a scale β_1 from
// 0.2 to 5 times the template, every other β_k within ±10 population SD (the calibration's box is
// far inside: β_1 ∈ [0.5, 1.5], ±4 / ±2 SD). Beyond that the mesh turns inside out or overflows.
inline constexpr double kShapeScaleMin = 0.2, kShapeScaleMax = 5.0, kShapeSdMax = 10.0;
// Empty if beta is such a shape, else what is wrong with it ("β_1 = 1e+300 is not in ...").
std::string shape_vector_problem(const Eigen::VectorXd& beta);

struct ShapeComponentInfo {
  std::string_view name;
  double population_sd;  // SD of β_k in the population (β_1 ~ N(1, sd^2), others ~ N(0, sd^2))
  std::string_view description;
};
const std::array<ShapeComponentInfo, kMaxShapeDims>& shape_components();

class ShapeBasis {
 public:
  ShapeBasis() = default;
  ShapeBasis(const HandTemplate& t, int num_components);
  // The template joint whose flesh local component k (0-based, k >= kGlobalShapeDims) thickens.
  static int local_component_joint(int k);

  int num_components() const { return static_cast<int>(vertex_basis_.size()); }
  const Eigen::Matrix3Xd& vertex_component(int k) const { return vertex_basis_[k]; }  // V_{k+1}
  const Eigen::Matrix<double, 3, kNumJoints>& joint_component(int k) const {
    return joint_basis_[k];
  }
  // V(β) and L(β); β must have num_components() entries.
  void shape(const Eigen::VectorXd& beta, Eigen::Matrix3Xd& vertices,
             Eigen::Matrix3Xd& joints) const;
  Eigen::Matrix3Xd vertices(const Eigen::VectorXd& beta) const;
  Eigen::Matrix3Xd joints(const Eigen::VectorXd& beta) const;

 private:
  std::vector<Eigen::Matrix3Xd> vertex_basis_;
  std::vector<Eigen::Matrix<double, 3, kNumJoints>> joint_basis_;
};

}  // namespace glove
