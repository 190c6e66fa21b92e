#pragma once
// The linear shape basis of paper eq. (1): V(β) = Σ β_k V_k, L(β) = Σ β_k L_k, K = 1..5.
// V_1, L_1 is the template; V_2..V_5 are displacement fields built from hand anthropometry,
// scaled so that β_k = 1 is one population standard deviation (docs/model.md).
#include <array>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "model/hand_template.h"
#include "model/pose.h"

namespace glove {

inline constexpr int kMaxShapeDims = 5;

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
