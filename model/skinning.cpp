#include "model/skinning.h"

#include <cmath>
#include <string>

#include "common/error.h"

namespace glove {
namespace {

Eigen::Vector3d unit(const Eigen::Vector3d& v) { return v.normalized(); }

Eigen::Matrix3d axis_angle(const Eigen::Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
}

}  // namespace

LinearBlendSkinning::LinearBlendSkinning(const HandTemplate& t)
    : skin_joints_(t.skin_joints), skin_weights_(t.skin_weights) {
  const auto& L = t.joints;
  // Radial direction across the palm (towards the thumb side) and the palm's volar normal.
  const Eigen::Vector3d index_mcp = L.col(digit_joint(kIndex, 1));
  const Eigen::Vector3d pinky_mcp = L.col(digit_joint(kPinky, 1));
  const Eigen::Vector3d radial = unit(index_mcp - pinky_mcp);
  for (int j = 0; j < kNumJoints; ++j) {
    flex_axis_[j] = Eigen::Vector3d::UnitX();
    abd_axis_[j] = Eigen::Vector3d::UnitY();
    int c = joint_child(j);
    // The wrist bends the palm: its "bone" points to the middle finger's MCP.
    if (j == kWristJoint) c = digit_joint(kMiddle, 1);
    if (c < 0) continue;  // tips carry no parameters
    const Eigen::Vector3d d = unit(L.col(c) - L.col(j));
    // Dorsal direction of the joint frame, made orthogonal to the bone.
    Eigen::Vector3d dorsal = t.dorsal.col(j) - t.dorsal.col(j).dot(d) * d;
    if (dorsal.norm() < 1e-6) dorsal = d.unitOrthogonal();
    dorsal.normalize();
    const Eigen::Vector3d volar = -dorsal;
    // Positive flexion turns the bone towards the volar side: axis e with e x d = volar.
    flex_axis_[j] = d.cross(volar);
    // Abduction turns about the dorsal axis; positive moves the bone towards the thumb side
    // (radial) for the fingers and the wrist, and towards the palm's volar side for the thumb.
    const Eigen::Vector3d moves = dorsal.cross(d);  // where +angle about `dorsal` moves d
    const bool thumb = j >= 1 && j <= 4;
    const Eigen::Vector3d target = thumb ? Eigen::Vector3d(-t.dorsal.col(kWristJoint)) : radial;
    abd_axis_[j] = moves.dot(target) >= 0 ? dorsal : Eigen::Vector3d(-dorsal);
  }
}

bool joint_moved_by_digit(int joint, int digit) {
  const int first = digit == kThumb ? 0 : 1;
  const int chain = digit == kThumb ? 4 : 5;
  for (int j = first; j < chain; ++j)
    if (digit_joint(digit, j) == joint) return true;
  return false;
}

void LinearBlendSkinning::joint_transforms(const Pose& theta, const Eigen::Matrix3Xd& L,
                                           JointTransforms& out) const {
  // Root: global rotation R = Rz Ry Rx about the wrist, then translation to the wrist position.
  const Eigen::Matrix3d global = global_rotation(theta);
  out.rotation[kWristJoint] = global;
  out.position[kWristJoint] = theta.head<3>() + global * L.col(kWristJoint);
  // The palm hangs off the wrist through wrist flexion and deviation, pivoting at the wrist.
  const Eigen::Matrix3d palm = global * axis_angle(abd_axis_[kWristJoint], theta[kWristDeviation]) *
                               axis_angle(flex_axis_[kWristJoint], theta[kWristFlexion]);
  const auto& parents = joint_parents();
  for (int j = 1; j < kNumJoints; ++j) {
    const int p = parents[j];
    const Eigen::Matrix3d& parent_rot = p == kWristJoint ? palm : out.rotation[p];
    Eigen::Matrix3d local = Eigen::Matrix3d::Identity();
    const int digit = j <= 4 ? 0 : (j - 5) / 5 + 1;
    const int k = j <= 4 ? j - 1 : (j - 5) % 5;  // position along the chain
    // Fingers: metacarpal rigid (k=0), MCP k=1 (flexion + abduction), PIP k=2, DIP k=3.
    // Thumb:   CMC k=0 (flexion + abduction), MCP k=1, IP k=2.
    const int proximal = digit == 0 ? 0 : 1;
    const int base = digit_param(digit, 0);
    if (k == proximal) {
      local = axis_angle(abd_axis_[j], theta[base + kSlotAbduction]) *
              axis_angle(flex_axis_[j], theta[base + kSlotProximalFlexion]);
    } else if (k == proximal + 1) {
      local = axis_angle(flex_axis_[j], theta[base + kSlotMiddleFlexion]);
    } else if (k == proximal + 2) {
      local = axis_angle(flex_axis_[j], theta[base + kSlotDistalFlexion]);
    }
    out.rotation[j] = parent_rot * local;
    out.position[j] = out.position[p] + parent_rot * (L.col(j) - L.col(p));
  }
}

namespace {

// x' = Σ_i w_i (R_j (x - l_j) + t_j) = (Σ w_i R_j) x + Σ w_i (t_j - R_j l_j): the offsets
// t_j - R_j l_j, once per pose.
using JointOffsets = std::array<Eigen::Vector3d, kNumJoints>;

void joint_offsets(const JointTransforms& tf, const Eigen::Matrix3Xd& L, JointOffsets& offset) {
  for (int j = 0; j < kNumJoints; ++j) offset[j] = tf.position[j] - tf.rotation[j] * L.col(j);
}

// One vertex, the one expression both skin() and skin_vertices() use, so they agree bit for bit.
inline void skin_vertex(const Eigen::Matrix<int, kMaxInfluences, Eigen::Dynamic>& joints,
                        const Eigen::Matrix<double, kMaxInfluences, Eigen::Dynamic>& weights,
                        const JointTransforms& tf, const JointOffsets& offset,
                        const Eigen::Matrix3Xd& V, int v, Eigen::Matrix3Xf& out) {
  Eigen::Matrix3d R = Eigen::Matrix3d::Zero();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  for (int i = 0; i < kMaxInfluences; ++i) {
    const double w = weights(i, v);
    if (w == 0) continue;
    const int j = joints(i, v);
    R.noalias() += w * tf.rotation[j];
    t.noalias() += w * offset[j];
  }
  out.col(v) = (R * V.col(v) + t).cast<float>();
}

}  // namespace

void LinearBlendSkinning::skin(const JointTransforms& tf, const Eigen::Matrix3Xd& V,
                               const Eigen::Matrix3Xd& L, Eigen::Matrix3Xf& out) const {
  JointOffsets offset;
  joint_offsets(tf, L, offset);
  const int m = static_cast<int>(V.cols());
  out.resize(3, m);
  for (int v = 0; v < m; ++v) skin_vertex(skin_joints_, skin_weights_, tf, offset, V, v, out);
}

void LinearBlendSkinning::skin_vertices(const JointTransforms& tf, const Eigen::Matrix3Xd& V,
                                        const Eigen::Matrix3Xd& L, std::span<const int> vertices,
                                        Eigen::Matrix3Xf& out) const {
  if (out.cols() != V.cols()) throw Error("skinning", "the output is not 3 x M");
  JointOffsets offset;
  joint_offsets(tf, L, offset);
  for (const int v : vertices) {
    if (v < 0 || v >= V.cols())
      throw Error("skinning",
                  "vertex " + std::to_string(v) + " is not in 0.." + std::to_string(V.cols() - 1));
    skin_vertex(skin_joints_, skin_weights_, tf, offset, V, v, out);
  }
}

}  // namespace glove
