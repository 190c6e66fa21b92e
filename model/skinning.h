#pragma once
// Linear blend skinning P(θ; V, L) (paper Sec. 3): each joint's rigid transform from the pose,
// applied to the rest vertices with their skin weights.
#include <array>
#include <span>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "model/hand_template.h"
#include "model/pose.h"

namespace glove {

// Posed rigid transform of every joint: x_posed = R_j (x_rest - l_j) + t_j.
struct JointTransforms {
  std::array<Eigen::Matrix3d, kNumJoints> rotation;
  std::array<Eigen::Vector3d, kNumJoints> position;  // t_j: the posed joint position
};

// True if digit d's four pose parameters rotate joint j: the digit's joints from its first
// articulated one on (fingers: MCP, PIP, DIP, tip; thumb: CMC, MCP, IP, tip). A finger's
// metacarpal is rigid with the palm.
bool joint_moved_by_digit(int joint, int digit);

class LinearBlendSkinning {
 public:
  LinearBlendSkinning() = default;
  // Joint axes (flexion, abduction) come from the template's rest skeleton, so the meaning of
  // each angle does not depend on β.
  explicit LinearBlendSkinning(const HandTemplate& t);

  // Joint transforms for pose θ and rest joint positions L (3 x 25).
  void joint_transforms(const Pose& theta, const Eigen::Matrix3Xd& joints,
                        JointTransforms& out) const;
  // P(θ; V, L) into out (3 x M floats).
  void skin(const JointTransforms& tf, const Eigen::Matrix3Xd& rest_vertices,
            const Eigen::Matrix3Xd& rest_joints, Eigen::Matrix3Xf& out) const;
  // The same for the listed vertices only, into out (3 x M, already that size): each listed
  // column is bit-for-bit what skin() writes there, the others are left as they are.
  void skin_vertices(const JointTransforms& tf, const Eigen::Matrix3Xd& rest_vertices,
                     const Eigen::Matrix3Xd& rest_joints, std::span<const int> vertices,
                     Eigen::Matrix3Xf& out) const;

  // Rest-frame axes of each joint: rotation axes used by its pose parameters.
  const Eigen::Vector3d& flexion_axis(int joint) const { return flex_axis_[joint]; }
  const Eigen::Vector3d& abduction_axis(int joint) const { return abd_axis_[joint]; }

 private:
  Eigen::Matrix<int, kMaxInfluences, Eigen::Dynamic> skin_joints_;
  Eigen::Matrix<double, kMaxInfluences, Eigen::Dynamic> skin_weights_;
  std::array<Eigen::Vector3d, kNumJoints> flex_axis_;
  std::array<Eigen::Vector3d, kNumJoints> abd_axis_;
};

}  // namespace glove
