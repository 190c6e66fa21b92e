#include "model/shape_basis.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <string>

#include "common/error.h"

namespace glove {

namespace {
// The shortest text that reads back as `x`: a value just past a bound (5.0000001) must not print
// as the bound itself, as %g would.
std::string shortest(double x) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}
}  // namespace

std::string shape_vector_problem(const Eigen::VectorXd& beta) {
  char text[160];
  for (Eigen::Index k = 0; k < beta.size(); ++k) {
    const double b = beta[k];
    const bool ok = k == 0 ? b >= kShapeScaleMin && b <= kShapeScaleMax
                           : std::isfinite(b) && std::abs(b) <= kShapeSdMax;
    if (ok) continue;
    if (k == 0)
      std::snprintf(text, sizeof text, "beta_1 (the scale) = %s is not in [%g, %g]",
                    shortest(b).c_str(), kShapeScaleMin, kShapeScaleMax);
    else
      std::snprintf(text, sizeof text, "beta_%d = %s is not within +-%g population SD",
                    static_cast<int>(k + 1), shortest(b).c_str(), kShapeSdMax);
    return text;
  }
  return {};
}
namespace {

// docs/model.md derives these standard deviations (ANSUR II hand length 193.3 ± 9.9 mm men,
// 181.1 ± 10.1 mm women, breadth 88.3 ± 4.4 mm; assumed length–breadth correlation 0.6).
constexpr double kSizeSd = 0.087;         // β_1: overall size
constexpr double kElongationSd = 0.0232;  // β_2: +length, −breadth, each as a fraction
constexpr double kFingerRatioSd = 0.05;   // β_3: phalanx length as a fraction (assumed)
constexpr double kThicknessSd = 0.06;     // β_4: radial thickness as a fraction (assumed)
constexpr double kPalmBreadthSd = 0.040;  // β_5: palm breadth at fixed length, fraction

constexpr std::array<ShapeComponentInfo, kGlobalShapeDims> kGlobalComponents = {{
    {"size", kSizeSd, "uniform scale about the wrist (the template is beta = [1, 0, ...])"},
    {"elongation", 1.0, "hand length up and breadth down by 2.3 % each (1 SD of L/B)"},
    {"finger_palm_ratio", 1.0,
     "phalanges 5 % longer along their bones in Buchholz et al. (1992) proportions, palm "
     "shorter by the middle finger's gain"},
    {"thickness", 1.0, "flesh 6 % further from every bone axis"},
    {"palm_breadth", 1.0, "palm 4 % broader across the knuckles, fingers spread with it"},
}};

// Buchholz, Armstrong & Goldstein (1992), segment lengths as fractions of hand length:
// proximal, middle (thumb: distal), distal phalanx per digit, thumb first. The thumb has two
// phalanges; its third entry is unused.
constexpr double kPhalanx[kDigits][3] = {{0.196, 0.158, 0.0},
                                         {0.245, 0.143, 0.097},
                                         {0.266, 0.170, 0.108},
                                         {0.244, 0.165, 0.107},
                                         {0.204, 0.117, 0.093}};

struct HandFrame {
  Eigen::Vector3d length;   // wrist -> middle MCP
  Eigen::Vector3d breadth;  // pinky side -> thumb side, orthogonal to length
  double centre;            // breadth coordinate of the hand's midline
  double hand_length;       // wrist to middle fingertip along `length`
};

HandFrame hand_frame(const HandTemplate& t) {
  HandFrame f;
  const auto& L = t.joints;
  f.length = (L.col(digit_joint(kMiddle, 1)) - L.col(kWristJoint)).normalized();
  Eigen::Vector3d r = L.col(digit_joint(kIndex, 1)) - L.col(digit_joint(kPinky, 1));
  f.breadth = (r - r.dot(f.length) * f.length).normalized();
  f.centre = 0.5 * f.breadth.dot(L.col(digit_joint(kIndex, 1)) + L.col(digit_joint(kPinky, 1)));
  f.hand_length = f.length.dot(L.col(digit_joint(kMiddle, 4)) - L.col(kWristJoint));
  return f;
}

// Moves vertices with prescribed joint displacements D: a vertex follows each influencing
// bone's displacement, interpolated along the bone between the joint and its child, blended with
// its skin weights. This keeps flesh and bones together (bones stay inside the flesh).
Eigen::Matrix3Xd follow_bones(const HandTemplate& t,
                              const Eigen::Matrix<double, 3, kNumJoints>& D) {
  Eigen::Matrix3Xd out = Eigen::Matrix3Xd::Zero(3, t.vertices.cols());
  for (int v = 0; v < t.vertices.cols(); ++v) {
    const Eigen::Vector3d p = t.vertices.col(v);
    for (int i = 0; i < kMaxInfluences; ++i) {
      const double w = t.skin_weights(i, v);
      if (w == 0) continue;
      const int j = t.skin_joints(i, v);
      const int c = joint_child(j);
      Eigen::Vector3d d = D.col(j);
      if (c >= 0) {
        const Eigen::Vector3d bone = t.joints.col(c) - t.joints.col(j);
        const double s = std::clamp((p - t.joints.col(j)).dot(bone) / bone.squaredNorm(), 0.0, 1.0);
        d = (1 - s) * D.col(j) + s * D.col(c);
      }
      out.col(v) += w * d;
    }
  }
  return out;
}

// The joints with flesh of their own, in joint order: all but the five tips.
std::array<int, kLocalShapeDims> local_joints() {
  std::array<int, kLocalShapeDims> out{};
  int n = 0;
  for (int j = 0; j < kNumJoints; ++j)
    if (j == kWristJoint || joint_child(j) >= 0) out.at(n++) = j;
  return out;
}

// V_4's field, the flesh moved radially away from the axis of each bone it is skinned to, but
// only the parts carried by skin weights of joints with keep(j).
template <class Keep>
Eigen::Matrix3Xd flesh_thickness(const HandTemplate& t, Keep keep) {
  const auto& L = t.joints;
  const auto& parents = joint_parents();
  Eigen::Matrix3Xd V = Eigen::Matrix3Xd::Zero(3, t.vertices.cols());
  for (int v = 0; v < t.vertices.cols(); ++v) {
    const Eigen::Vector3d p = t.vertices.col(v);
    for (int i = 0; i < kMaxInfluences; ++i) {
      const double w = t.skin_weights(i, v);
      const int j = t.skin_joints(i, v);
      if (w == 0 || !keep(j)) continue;
      // A bone runs from joint j to its child; tips use the bone that ends at them, and the
      // wrist (no single child) the bone to the middle finger's metacarpal.
      int a = j, b = joint_child(j);
      if (j == kWristJoint) b = digit_joint(kMiddle, 0);
      if (b < 0) a = parents[j], b = j;
      const Eigen::Vector3d axis = (L.col(b) - L.col(a)).normalized();
      const Eigen::Vector3d rel = p - L.col(a);
      V.col(v) += w * kThicknessSd * (rel - rel.dot(axis) * axis);
    }
  }
  return V;
}

}  // namespace

const std::array<ShapeComponentInfo, kMaxShapeDims>& shape_components() {
  static const std::array<std::string, kLocalShapeDims> names = [] {
    std::array<std::string, kLocalShapeDims> n;
    const std::array<int, kLocalShapeDims> joints = local_joints();
    for (int k = 0; k < kLocalShapeDims; ++k)
      n[k] = std::string("thickness_") + joint_names()[joints[k]];
    return n;
  }();
  static const std::array<ShapeComponentInfo, kMaxShapeDims> all = [] {
    std::array<ShapeComponentInfo, kMaxShapeDims> a{};
    for (int k = 0; k < kGlobalShapeDims; ++k) a[k] = kGlobalComponents[k];
    for (int k = 0; k < kLocalShapeDims; ++k)
      a[kGlobalShapeDims + k] = {names[k], 1.0,
                                 "flesh 6 % further from the bone axis, on this joint's skin "
                                 "weights only (a part of thickness)"};
    return a;
  }();
  return all;
}

int ShapeBasis::local_component_joint(int k) {
  if (k < kGlobalShapeDims || k >= kMaxShapeDims)
    throw Error("shape basis", "component " + std::to_string(k) + " is not a local one");
  return local_joints()[k - kGlobalShapeDims];
}

ShapeBasis::ShapeBasis(const HandTemplate& t, int num_components) {
  if (num_components < 1 || num_components > kMaxShapeDims)
    throw Error("shape basis", "K must be in 1.." + std::to_string(kMaxShapeDims) + ", got " +
                                   std::to_string(num_components));
  const HandFrame f = hand_frame(t);
  const auto& L = t.joints;
  using JointMat = Eigen::Matrix<double, 3, kNumJoints>;
  auto point_map = [&](const auto& P, double s_len, double s_br) {
    // Linear map about the wrist (length) and the midline (breadth).
    Eigen::Matrix3Xd out(3, P.cols());
    for (int i = 0; i < P.cols(); ++i) {
      const Eigen::Vector3d p = P.col(i);
      out.col(i) =
          s_len * f.length.dot(p) * f.length + s_br * (f.breadth.dot(p) - f.centre) * f.breadth;
    }
    return out;
  };

  // 1: the template itself.
  vertex_basis_.push_back(t.vertices);
  joint_basis_.push_back(L);
  // 2: elongation.
  vertex_basis_.push_back(point_map(t.vertices, kElongationSd, -kElongationSd));
  joint_basis_.push_back(point_map(L, kElongationSd, -kElongationSd));
  // 3: finger-to-palm ratio. Phalanges grow by Buchholz fractions of hand length; the palm
  // shortens linearly from wrist to knuckles so the middle finger's total length is unchanged.
  {
    JointMat D = JointMat::Zero();
    const double H = f.hand_length;
    const double middle_gain =
        kFingerRatioSd * H * (kPhalanx[kMiddle][0] + kPhalanx[kMiddle][1] + kPhalanx[kMiddle][2]);
    const double knuckle = f.length.dot(L.col(digit_joint(kMiddle, 1)));
    auto palm = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d {
      return -middle_gain * std::clamp(f.length.dot(p) / knuckle, 0.0, 1.0) * f.length;
    };
    for (int d = 0; d < kDigits; ++d) {
      const int first = 1;                    // phalanges start at the MCP (thumb: MCP too)
      const int count = d == kThumb ? 2 : 3;  // number of phalanges
      const int base = digit_joint(d, 0);
      D.col(base) = d == kThumb ? Eigen::Vector3d::Zero() : palm(L.col(base));
      Eigen::Vector3d acc =
          d == kThumb ? Eigen::Vector3d::Zero() : palm(L.col(digit_joint(d, first)));
      D.col(digit_joint(d, first)) = acc;
      for (int k = 0; k < count; ++k) {
        const int a = digit_joint(d, first + k), b = digit_joint(d, first + k + 1);
        const Eigen::Vector3d dir = (L.col(b) - L.col(a)).normalized();
        acc += kFingerRatioSd * H * kPhalanx[d][k] * dir;
        D.col(b) = acc;
      }
    }
    vertex_basis_.push_back(follow_bones(t, D));
    joint_basis_.push_back(D);
  }
  // 4: thickness: flesh moves radially away from the axis of each bone it is skinned to.
  vertex_basis_.push_back(flesh_thickness(t, [](int) { return true; }));
  joint_basis_.push_back(JointMat::Zero());
  // 5: palm breadth: knuckles (and whole fingers with them) spread about the midline.
  {
    JointMat D = JointMat::Zero();
    auto spread = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d {
      return kPalmBreadthSd * (f.breadth.dot(p) - f.centre) * f.breadth;
    };
    D.col(kWristJoint) = spread(L.col(kWristJoint));
    for (int d = 0; d < kDigits; ++d) {
      const int n = d == kThumb ? 4 : 5;
      // The thumb moves with its CMC; fingers with their MCP; metacarpal bases with themselves.
      const Eigen::Vector3d finger = spread(L.col(digit_joint(d, d == kThumb ? 0 : 1)));
      for (int k = 0; k < n; ++k)
        D.col(digit_joint(d, k)) =
            (k == 0 && d != kThumb) ? spread(L.col(digit_joint(d, 0))) : finger;
    }
    Eigen::Matrix3Xd V = follow_bones(t, D);
    // Wrist-skinned flesh (no single bone) follows the linear spread directly.
    for (int v = 0; v < t.vertices.cols(); ++v)
      for (int i = 0; i < kMaxInfluences; ++i)
        if (t.skin_weights(i, v) > 0 && t.skin_joints(i, v) == kWristJoint)
          V.col(v) += t.skin_weights(i, v) * (spread(t.vertices.col(v)) - D.col(kWristJoint));
    vertex_basis_.push_back(V);
    joint_basis_.push_back(D);
  }
  // 6..25: thickness bone by bone. Their sum is component 4, tips included: a tip's weights
  // belong to the last phalanx, whose bone ends at it (flesh_thickness), so they go with it.
  for (const int j : local_joints()) {
    const int tip = joint_child(j) >= 0 && joint_child(joint_child(j)) < 0 && j != kWristJoint
                        ? joint_child(j)
                        : -1;
    vertex_basis_.push_back(flesh_thickness(t, [&](int i) { return i == j || i == tip; }));
    joint_basis_.push_back(JointMat::Zero());
  }
  // β_1 scales about the wrist; keep the wrist fixed under every other component too, so the
  // global pose always pivots at the shaped wrist (a constant shift is still a linear field).
  for (int k = 1; k < kMaxShapeDims; ++k) {
    const Eigen::Vector3d w = joint_basis_[k].col(kWristJoint);
    vertex_basis_[k].colwise() -= w;
    joint_basis_[k].colwise() -= w;
  }
  vertex_basis_.resize(num_components);
  joint_basis_.resize(num_components);
}

void ShapeBasis::shape(const Eigen::VectorXd& beta, Eigen::Matrix3Xd& V,
                       Eigen::Matrix3Xd& L) const {
  if (beta.size() != num_components())
    throw Error("shape basis", "beta has " + std::to_string(beta.size()) +
                                   " entries, K = " + std::to_string(num_components()));
  V = beta[0] * vertex_basis_[0];
  L = beta[0] * joint_basis_[0];
  for (int k = 1; k < num_components(); ++k) {
    V.noalias() += beta[k] * vertex_basis_[k];
    L.noalias() += beta[k] * joint_basis_[k];
  }
}

Eigen::Matrix3Xd ShapeBasis::vertices(const Eigen::VectorXd& beta) const {
  Eigen::Matrix3Xd V, L;
  shape(beta, V, L);
  return V;
}

Eigen::Matrix3Xd ShapeBasis::joints(const Eigen::VectorXd& beta) const {
  Eigen::Matrix3Xd V, L;
  shape(beta, V, L);
  return L;
}

}  // namespace glove
