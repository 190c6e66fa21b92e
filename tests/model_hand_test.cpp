// Hand template loading, skeleton, pose table, skinning and shape basis.
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <random>
#include <set>
#include <tuple>

#include <gtest/gtest.h>
#include <omp.h>

#include <tiny_gltf.h>

#include "common/error.h"
#include "model/hand_model.h"

namespace glove {
namespace {

const HandModel& model5() {
  static const HandModel m = HandModel::load_default(5);
  return m;
}

// Generalized winding number of a closed mesh around p: 1 inside, 0 outside.
double winding_number(const Eigen::Matrix3Xd& V, const Eigen::Matrix3Xi& T,
                      const Eigen::Vector3d& p) {
  double total = 0;
  for (int t = 0; t < T.cols(); ++t) {
    const Eigen::Vector3d a = V.col(T(0, t)) - p, b = V.col(T(1, t)) - p, c = V.col(T(2, t)) - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double det = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    total += 2 * std::atan2(det, den);
  }
  return total / (4 * std::numbers::pi);
}

double signed_volume(const Eigen::Matrix3Xd& V, const Eigen::Matrix3Xi& T) {
  double vol = 0;
  for (int t = 0; t < T.cols(); ++t)
    vol += V.col(T(0, t)).dot(V.col(T(1, t)).cross(V.col(T(2, t)))) / 6.0;
  return vol;
}

TEST(HandTemplate, RightHandIsTheDocumentedClosedManifold) {
  const HandTemplate& t = model5().hand_template();
  EXPECT_EQ(t.vertices.cols(), 1159);
  EXPECT_EQ(t.triangles.cols(), 2314);
  EXPECT_EQ(check_closed_manifold(t.triangles, 1159), "");
  EXPECT_GT(signed_volume(t.vertices, t.triangles), 0) << "triangles must face outwards";
  EXPECT_NEAR(t.joints.col(kWristJoint).norm(), 0.0, 1e-12) << "wrist at the origin";
  for (int v = 0; v < t.vertices.cols(); ++v) {
    EXPECT_NEAR(t.skin_weights.col(v).sum(), 1.0, 1e-9);
    EXPECT_GE(t.skin_weights.col(v).minCoeff(), 0.0);
  }
  // A plausible adult hand: wrist to middle fingertip 15-22 cm.
  const double length = t.joints.col(digit_joint(kMiddle, 4)).norm();
  EXPECT_GT(length, 0.15);
  EXPECT_LT(length, 0.22);
}

TEST(HandTemplate, SkeletonNamesAndParents) {
  EXPECT_EQ(joint_names().size(), 25u);
  EXPECT_STREQ(joint_names()[0], "wrist");
  EXPECT_EQ(joint_parents()[kWristJoint], -1);
  EXPECT_EQ(joint_parents()[digit_joint(kIndex, 2)], digit_joint(kIndex, 1));
  EXPECT_EQ(joint_child(digit_joint(kThumb, 2)), digit_joint(kThumb, 3));
  EXPECT_EQ(joint_child(digit_joint(kPinky, 4)), -1);
  std::set<std::string> names(joint_names().begin(), joint_names().end());
  EXPECT_EQ(names.size(), 25u);
}

TEST(HandTemplate, MirroredLeftHandIsOutwardOriented) {
  const HandModel left = HandModel::load_default(5, Handedness::kLeft);
  const HandTemplate& t = left.hand_template();
  EXPECT_EQ(t.handedness, Handedness::kLeft);
  EXPECT_EQ(check_closed_manifold(t.triangles, static_cast<int>(t.vertices.cols())), "");
  EXPECT_GT(signed_volume(t.vertices, t.triangles), 0);
  // Flexing the index finger bends it to the palm side in both hands: mirror images.
  Pose th = rest_pose();
  th[digit_param(kIndex, kSlotProximalFlexion)] = 1.0;
  const Eigen::Matrix3Xd jr = model5().posed_joints(th, model5().mean_shape());
  const Eigen::Matrix3Xd jl = left.posed_joints(th, left.mean_shape());
  Eigen::Matrix3Xd mirrored = jr;
  mirrored.row(0) *= -1;
  EXPECT_LT((mirrored - jl).cwiseAbs().maxCoeff(), 1e-9);
}

// At any shape and pose, not only the mean shape and one flexion: the left hand is the right
// hand mirrored in x (x ↦ −x flips the sign of a translation in x and of rotations about y and
// z; the fingers' and the wrist's angles are anatomical, the same in both). Joints and coarse
// vertices match one to one; the subdivided mesh, numbered differently, as a set of points.
TEST(HandTemplate, LeftHandIsTheMirrorAtEveryShapeAndPose) {
  const HandModel left = HandModel::load_default(5, Handedness::kLeft);
  Eigen::VectorXd beta(5);
  beta << 1.07, 1.5, -1.2, 0.8, -0.6;
  Pose right_pose = rest_pose(0.03, -0.02, 0.5);
  right_pose[3] = 0.3;   // rotation about x
  right_pose[4] = -0.4;  // about y
  right_pose[5] = 0.25;  // about z
  for (int p = 6; p < kPoseDims; ++p) right_pose[p] = 0.6 * pose_params()[p].max;
  ASSERT_TRUE(pose_within_limits(right_pose));
  Pose left_pose = right_pose;
  for (const int p : {0, 4, 5}) left_pose[p] = -right_pose[p];
  Eigen::Matrix3Xd jr = model5().posed_joints(right_pose, beta);
  jr.row(0) *= -1;
  EXPECT_LT((jr - left.posed_joints(left_pose, beta)).cwiseAbs().maxCoeff(), 1e-9);
  Eigen::Matrix3Xd cr = model5().posed_coarse(right_pose, beta);
  cr.row(0) *= -1;
  EXPECT_LT((cr - left.posed_coarse(left_pose, beta)).cwiseAbs().maxCoeff(), 1e-9);
  // Each fine vertex of one has its mirror image among the other's (nearest, brute force).
  Eigen::Matrix3Xf fr = model5().upsilon(right_pose, beta);
  fr.row(0) *= -1;
  const Eigen::Matrix3Xf fl = left.upsilon(left_pose, beta);
  ASSERT_EQ(fr.cols(), fl.cols());
  float worst = 0;
  for (int i = 0; i < fl.cols(); ++i)
    worst = std::max(worst, (fr.colwise() - fl.col(i)).colwise().squaredNorm().minCoeff());
  worst = std::sqrt(worst);
  EXPECT_LT(worst, 1e-5f);
}

TEST(PoseTable, NamesLimitsAndPaperSteps) {
  const auto& table = pose_params();
  std::set<std::string_view> names;
  for (const auto& p : table) {
    names.insert(p.name);
    EXPECT_LT(p.min, p.max) << p.name;
    EXPECT_GT(p.fd_step, 0) << p.name;
    EXPECT_LE(p.fd_step, p.max - p.min) << p.name;
  }
  EXPECT_EQ(names.size(), 28u);
  const double deg = std::numbers::pi / 180;
  EXPECT_DOUBLE_EQ(table[kTransX].fd_step, 0.010);  // Table 1: 10 mm
  EXPECT_DOUBLE_EQ(table[kRotX].fd_step, 5 * deg);
  EXPECT_DOUBLE_EQ(table[kRotY].fd_step, 2.5 * deg);
  EXPECT_DOUBLE_EQ(table[kRotZ].fd_step, 2.5 * deg);
  EXPECT_DOUBLE_EQ(table[*pose_param_index("ring_mcp_flexion")].fd_step, 5 * deg);
  EXPECT_DOUBLE_EQ(table[*pose_param_index("ring_mcp_abduction")].fd_step, 5 * deg);
  EXPECT_DOUBLE_EQ(table[*pose_param_index("ring_pip_flexion")].fd_step, 10 * deg);
  EXPECT_DOUBLE_EQ(table[*pose_param_index("ring_dip_flexion")].fd_step, 15 * deg);
  EXPECT_EQ(*pose_param_index("index_mcp_flexion"), digit_param(kIndex, kSlotProximalFlexion));
  EXPECT_EQ(*pose_param_index("thumb_ip_flexion"), digit_param(kThumb, kSlotDistalFlexion));
  EXPECT_FALSE(pose_param_index("elbow").has_value());
  Pose wild = Pose::Constant(100.0);
  EXPECT_FALSE(pose_within_limits(wild));
  const Pose proj = project_pose(wild);
  EXPECT_TRUE(pose_within_limits(proj));
  EXPECT_DOUBLE_EQ(proj[digit_param(kIndex, kSlotProximalFlexion)], 90 * deg);
  Pose nan_pose = rest_pose();
  nan_pose[3] = std::nan("");
  EXPECT_FALSE(pose_within_limits(nan_pose));
}

// The Euler angles of a rotation, nearest to given ones: the same rotation, on either of the two
// angle triples and any 2π shift, whichever is closer; at the singularity (ry = 90°) still the
// same rotation.
TEST(PoseTable, RotationAnglesNearAGivenTriple) {
  Pose p = Pose::Zero();
  for (const Eigen::Vector3d& want :
       {Eigen::Vector3d(0.3, -1.2, 2.9), Eigen::Vector3d(-3.0, 2.5, 7.0),
        Eigen::Vector3d(0.2, std::numbers::pi / 2, -0.4)}) {
    p.segment<3>(kRotX) = want;
    const Eigen::Matrix3d R = global_rotation(p);
    const Eigen::Vector3d got =
        global_rotation_angles_near(R, want + Eigen::Vector3d::Constant(0.01));
    Pose q = Pose::Zero();
    q.segment<3>(kRotX) = got;
    EXPECT_LT((global_rotation(q) - R).norm(), 1e-9) << want.transpose();
    if (std::abs(std::cos(want[1])) > 1e-6) {
      EXPECT_LT((got - want).norm(), 1e-9) << got.transpose();
    }
  }
}

TEST(Skinning, RestPoseReturnsRestMesh) {
  const HandModel& m = model5();
  const Eigen::Matrix3Xd posed = m.posed_coarse(rest_pose(), m.mean_shape());
  EXPECT_LT((posed - m.hand_template().vertices).cwiseAbs().maxCoeff(), 1e-6);
  // Translation moves everything rigidly.
  const Eigen::Matrix3Xd moved = m.posed_coarse(rest_pose(0.1, -0.2, 0.5), m.mean_shape());
  const Eigen::Matrix3Xd diff = moved - posed;
  EXPECT_LT((diff.colwise() - Eigen::Vector3d(0.1, -0.2, 0.5)).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(Skinning, JointsFollowTheirBones) {
  const HandModel& m = model5();
  std::mt19937 rng(7);
  const Pose lo = pose_lower_bounds(), hi = pose_upper_bounds();
  const Eigen::Matrix3Xd rest = m.hand_template().joints;
  for (int trial = 0; trial < 20; ++trial) {
    Pose th = rest_pose(0.01, 0.02, 0.4);
    for (int i = kRotX; i < kPoseDims; ++i) {
      const double a = i < kWristFlexion ? -3.0 : lo[i], b = i < kWristFlexion ? 3.0 : hi[i];
      th[i] = std::uniform_real_distribution<double>(a, b)(rng);
    }
    const Eigen::Matrix3Xd J = m.posed_joints(th, m.mean_shape());
    for (int j = 1; j < kNumJoints; ++j) {
      const int p = joint_parents()[j];
      EXPECT_NEAR((J.col(j) - J.col(p)).norm(), (rest.col(j) - rest.col(p)).norm(), 1e-9)
          << "bone " << joint_names()[j];
    }
  }
}

// The chain of docs/model.md §3, joint by joint at random poses: R_0 = Rz Ry Rx and t_0 = θ_t;
// the palm frame R_palm = R_0 R(a_0, deviation) R(e_0, flexion) carries the wrist's children;
// each joint's rotation is its parent's times R(a, abduction) R(e, flexion) at a digit's first
// articulated joint, R(e, flexion) at the next two, I elsewhere; and t_j − t_p = R_p (l_j − l_p).
TEST(Skinning, TheChainComposesAsDocumented) {
  const HandModel& m = model5();
  const HandTemplate& t = m.hand_template();
  const LinearBlendSkinning lbs(t);
  const Eigen::Matrix3Xd& L = t.joints;
  const auto R = [](const Eigen::Vector3d& axis, double angle) {
    return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  };
  std::mt19937 rng(3);
  const Pose lo = pose_lower_bounds(), hi = pose_upper_bounds();
  for (int trial = 0; trial < 10; ++trial) {
    Pose th = rest_pose(0.01, -0.02, 0.4);
    for (int i = kRotX; i < kPoseDims; ++i) {
      const double a = i < kWristFlexion ? -3.0 : lo[i], b = i < kWristFlexion ? 3.0 : hi[i];
      th[i] = std::uniform_real_distribution<double>(a, b)(rng);
    }
    JointTransforms tf;
    lbs.joint_transforms(th, L, tf);
    const Eigen::Matrix3d R0 = R(Eigen::Vector3d::UnitZ(), th[kRotZ]) *
                               R(Eigen::Vector3d::UnitY(), th[kRotY]) *
                               R(Eigen::Vector3d::UnitX(), th[kRotX]);
    EXPECT_LT((tf.rotation[kWristJoint] - R0).norm(), 1e-12);
    EXPECT_LT((tf.position[kWristJoint] - th.head<3>()).norm(), 1e-12);
    const Eigen::Matrix3d palm = R0 * R(lbs.abduction_axis(kWristJoint), th[kWristDeviation]) *
                                 R(lbs.flexion_axis(kWristJoint), th[kWristFlexion]);
    for (int d = 0; d < kDigits; ++d) {
      const int first = d == kThumb ? 0 : 1;  // the digit's first articulated joint
      const int count = d == kThumb ? 4 : 5;
      for (int k = 0; k < count; ++k) {
        const int j = digit_joint(d, k), p = joint_parents()[j];
        const Eigen::Matrix3d& Rp = p == kWristJoint ? palm : tf.rotation[p];
        Eigen::Matrix3d local = Eigen::Matrix3d::Identity();
        if (k == first)
          local = R(lbs.abduction_axis(j), th[digit_param(d, kSlotAbduction)]) *
                  R(lbs.flexion_axis(j), th[digit_param(d, kSlotProximalFlexion)]);
        else if (k == first + 1)
          local = R(lbs.flexion_axis(j), th[digit_param(d, kSlotMiddleFlexion)]);
        else if (k == first + 2)
          local = R(lbs.flexion_axis(j), th[digit_param(d, kSlotDistalFlexion)]);
        EXPECT_LT((tf.rotation[j] - Rp * local).norm(), 1e-12) << joint_names()[j];
        EXPECT_LT((tf.position[j] - tf.position[p] - Rp * (L.col(j) - L.col(p))).norm(), 1e-12)
            << joint_names()[j];
      }
    }
  }
}

// The signs docs/model.md §3 gives the wrist and the thumb, each seen at the child of the joint
// that turns (0.3 rad): positive flexion moves it to the joint's volar side, positive wrist
// deviation towards the thumb, positive thumb CMC abduction out of the palm's plane to the palm
// side.
TEST(Skinning, WristAndThumbAnglesHaveTheDocumentedSigns) {
  const HandModel& m = model5();
  const HandTemplate& t = m.hand_template();
  const Eigen::Matrix3Xd& L = t.joints;
  const auto moved = [&](int param, int joint) {
    Pose th = rest_pose();
    th[param] = 0.3;
    return Eigen::Vector3d(m.posed_joints(th, m.mean_shape()).col(joint) - L.col(joint));
  };
  // Minus the part of a joint's dorsal direction across its bone.
  const auto volar = [&](int j, int child) {
    const Eigen::Vector3d bone = (L.col(child) - L.col(j)).normalized();
    const Eigen::Vector3d n = t.dorsal.col(j);
    return Eigen::Vector3d(-(n - n.dot(bone) * bone).normalized());
  };
  const int knuckle = digit_joint(kMiddle, 1);  // the wrist's bone ends here
  EXPECT_GT(moved(kWristFlexion, knuckle).dot(volar(kWristJoint, knuckle)), 0.02);
  const Eigen::Vector3d radial =
      (L.col(digit_joint(kIndex, 1)) - L.col(digit_joint(kPinky, 1))).normalized();
  EXPECT_GT(moved(kWristDeviation, knuckle).dot(radial), 0.02);
  const int slots[3] = {kSlotProximalFlexion, kSlotMiddleFlexion, kSlotDistalFlexion};
  for (int k = 0; k < 3; ++k) {  // CMC, MCP and IP flexion
    const int j = digit_joint(kThumb, k), child = digit_joint(kThumb, k + 1);
    // A turn of 0.3 rad moves the child across its bone by sin(0.3) of the bone's length.
    const double across = std::sin(0.3) * (L.col(child) - L.col(j)).norm();
    EXPECT_GT(moved(digit_param(kThumb, slots[k]), child).dot(volar(j, child)), 0.9 * across)
        << joint_names()[j];
  }
  const int thumb_mcp = digit_joint(kThumb, 1);
  EXPECT_GT(moved(digit_param(kThumb, kSlotAbduction), thumb_mcp).dot(-t.dorsal.col(kWristJoint)),
            0.002);
}

TEST(Skinning, FlexionCurlsTowardsThePalm) {
  const HandModel& m = model5();
  const HandTemplate& t = m.hand_template();
  const Eigen::Vector3d volar = -t.dorsal.col(kWristJoint);
  for (int d = kIndex; d <= kPinky; ++d) {
    Pose th = rest_pose();
    th[digit_param(d, kSlotProximalFlexion)] = 0.5;
    const Eigen::Matrix3Xd J = m.posed_joints(th, m.mean_shape());
    const Eigen::Vector3d tip_move = J.col(digit_joint(d, 4)) - t.joints.col(digit_joint(d, 4));
    EXPECT_GT(tip_move.dot(volar), 0.02) << "digit " << d;
    // Positive abduction moves the tip towards the thumb side.
    Pose ab = rest_pose();
    ab[digit_param(d, kSlotAbduction)] = 0.3;
    const Eigen::Matrix3Xd Ja = m.posed_joints(ab, m.mean_shape());
    const Eigen::Vector3d radial =
        (t.joints.col(digit_joint(kIndex, 1)) - t.joints.col(digit_joint(kPinky, 1))).normalized();
    EXPECT_GT((Ja.col(digit_joint(d, 4)) - t.joints.col(digit_joint(d, 4))).dot(radial), 0.01);
  }
  // The whole fist: every fingertip ends up on the palm side and near the palm.
  Pose fist = rest_pose();
  for (int d = kIndex; d <= kPinky; ++d) {
    fist[digit_param(d, kSlotProximalFlexion)] = 80 * std::numbers::pi / 180;
    fist[digit_param(d, kSlotMiddleFlexion)] = 95 * std::numbers::pi / 180;
    fist[digit_param(d, kSlotDistalFlexion)] = 60 * std::numbers::pi / 180;
  }
  const Eigen::Matrix3Xd J = m.posed_joints(fist, m.mean_shape());
  for (int d = kIndex; d <= kPinky; ++d) {
    EXPECT_LT((J.col(digit_joint(d, 4)) - t.joints.col(digit_joint(d, 1))).norm(),
              (t.joints.col(digit_joint(d, 4)) - t.joints.col(digit_joint(d, 1))).norm() * 0.6);
  }
}

// No component moves the wrist joint, so the global pose pivots at the shaped wrist
// (docs/model.md): the template's wrist is the origin, which β_1 scales about, and every other
// L_k has its wrist column taken out, exactly.
TEST(ShapeBasis, NoComponentMovesTheWrist) {
  const HandModel model = HandModel::load_default(kMaxShapeDims);
  EXPECT_EQ(model.hand_template().joints.col(kWristJoint).norm(), 0.0);
  const ShapeBasis& basis = model.shape_basis();
  for (int k = 0; k < basis.num_components(); ++k)
    EXPECT_EQ(basis.joint_component(k).col(kWristJoint).norm(), 0.0) << "component " << k + 1;
}

// The fields of docs/model.md §4 where they have a closed form, on the rest template (wrist at
// the origin, so "less the wrist's displacement" is a shift by L_k's wrist column):
//   V_2: p ↦ s (ℓ·p) ℓ − s (b·p) b, s = 0.0232, at every vertex and joint;
//   V_3: a vertex with one influence j follows its bone, (1 − s) L_3(j) + s L_3(child), s its
//        clamped position along the bone (the follow-the-bones rule);
//   V_4: a vertex with one influence moves 6 % of its offset across its bone's axis, outwards;
//   L_5: the knuckles and metacarpal bases spread 4 % about the wrist across the hand, and flesh
//        skinned to the wrist alone spreads linearly with them.
TEST(ShapeBasis, FieldsFollowTheirDefinitions) {
  const HandModel& m = model5();
  const HandTemplate& t = m.hand_template();
  const ShapeBasis& basis = m.shape_basis();
  const Eigen::Matrix3Xd& L = t.joints;
  ASSERT_EQ(L.col(kWristJoint).norm(), 0.0);
  const Eigen::Vector3d ell = L.col(digit_joint(kMiddle, 1)).normalized();
  Eigen::Vector3d b = L.col(digit_joint(kIndex, 1)) - L.col(digit_joint(kPinky, 1));
  b = (b - b.dot(ell) * ell).normalized();
  const auto single_influence = [&](int v) {
    for (int i = 0; i < kMaxInfluences; ++i)
      if (t.skin_weights(i, v) == 1.0) return t.skin_joints(i, v);
    return -1;
  };
  // V_2 and L_2.
  const auto elongate = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d {
    return 0.0232 * (ell.dot(p) * ell - b.dot(p) * b);
  };
  for (int v = 0; v < t.vertices.cols(); ++v)
    ASSERT_LT((basis.vertex_component(1).col(v) - elongate(t.vertices.col(v))).norm(), 1e-12) << v;
  for (int j = 0; j < kNumJoints; ++j)
    ASSERT_LT((basis.joint_component(1).col(j) - elongate(L.col(j))).norm(), 1e-12) << j;
  // V_3 on single-influence vertices, V_4 likewise.
  int followed = 0, wrist_only = 0;
  for (int v = 0; v < t.vertices.cols(); ++v) {
    const int j = single_influence(v);
    if (j < 0) continue;
    const Eigen::Vector3d p = t.vertices.col(v);
    if (j == kWristJoint) {
      ++wrist_only;
      const Eigen::Vector3d spread = 0.04 * b.dot(p) * b;
      EXPECT_LT((basis.vertex_component(4).col(v) - spread).norm(), 1e-12) << v;
      continue;
    }
    int a = j, c = joint_child(j);
    if (c >= 0) {
      const Eigen::Vector3d bone = L.col(c) - L.col(j);
      const double s = std::clamp((p - L.col(j)).dot(bone) / bone.squaredNorm(), 0.0, 1.0);
      const Eigen::Vector3d want =
          (1 - s) * basis.joint_component(2).col(j) + s * basis.joint_component(2).col(c);
      EXPECT_LT((basis.vertex_component(2).col(v) - want).norm(), 1e-12) << v;
      ++followed;
    } else {
      a = joint_parents()[j], c = j;  // a tip: the bone that ends at it
    }
    const Eigen::Vector3d axis = (L.col(c) - L.col(a)).normalized();
    const Eigen::Vector3d r = p - L.col(a), across = r - r.dot(axis) * axis;
    EXPECT_LT((basis.vertex_component(3).col(v) - 0.06 * across).norm(), 1e-12) << v;
  }
  EXPECT_GT(followed, 100);
  EXPECT_GT(wrist_only, 0);
  EXPECT_EQ(basis.joint_component(3).norm(), 0.0);
  // L_5 at the knuckles and the metacarpal bases.
  for (int d = kIndex; d <= kPinky; ++d)
    for (const int k : {0, 1}) {
      const int j = digit_joint(d, k);
      EXPECT_LT((basis.joint_component(4).col(j) - 0.04 * b.dot(L.col(j)) * b).norm(), 1e-12)
          << joint_names()[j];
    }
}

TEST(ShapeBasis, MeanShapeIsTheTemplateAndBeta1Scales) {
  const HandModel& m = model5();
  const auto& basis = m.shape_basis();
  EXPECT_EQ(basis.num_components(), 5);
  EXPECT_LT((basis.vertices(m.mean_shape()) - m.hand_template().vertices).cwiseAbs().maxCoeff(),
            1e-12);
  Eigen::VectorXd b = m.mean_shape();
  b[0] = 1.1;
  EXPECT_LT((basis.vertices(b) - 1.1 * m.hand_template().vertices).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((basis.joints(b) - 1.1 * m.hand_template().joints).cwiseAbs().maxCoeff(), 1e-12);
  for (int k = 1; k <= 5; ++k) EXPECT_EQ(HandModel::load_default(k).num_shape_params(), k);
  EXPECT_EQ(HandModel::load_default(kMaxShapeDims).num_shape_params(), kMaxShapeDims);
  EXPECT_THROW(HandModel::load_default(kMaxShapeDims + 1), Error);
  EXPECT_THROW(HandModel::load_default(0), Error);
  EXPECT_THROW(basis.vertices(Eigen::VectorXd::Ones(6)), Error);
}

// The local components (K > 5) split thickness (β_4) bone by bone: they add up to it exactly,
// each moves only flesh skinned to its joint (or to the tip its last phalanx ends at), radially,
// and none moves a joint.
TEST(ShapeBasis, LocalComponentsSplitThicknessByBone) {
  const HandModel m = HandModel::load_default(kMaxShapeDims);
  const HandTemplate& t = m.hand_template();
  const ShapeBasis& basis = m.shape_basis();
  Eigen::Matrix3Xd sum = Eigen::Matrix3Xd::Zero(3, t.vertices.cols());
  std::set<int> joints;
  for (int k = kGlobalShapeDims; k < kMaxShapeDims; ++k) {
    const int j = ShapeBasis::local_component_joint(k);
    joints.insert(j);
    EXPECT_TRUE(j == kWristJoint || joint_child(j) >= 0) << "a tip has no flesh of its own: " << j;
    EXPECT_EQ(std::string(shape_components()[k].name),
              std::string("thickness_") + joint_names()[j]);
    const Eigen::Matrix3Xd& V = basis.vertex_component(k);
    EXPECT_EQ(basis.joint_component(k).cwiseAbs().maxCoeff(), 0.0) << k;
    EXPECT_GT(V.colwise().norm().maxCoeff(), 1e-4) << "component " << k << " moves nothing";
    const int child = joint_child(j);
    const int tip = j != kWristJoint && child >= 0 && joint_child(child) < 0 ? child : -1;
    for (int v = 0; v < t.vertices.cols(); ++v) {
      double w = 0;
      for (int i = 0; i < kMaxInfluences; ++i)
        if (t.skin_joints(i, v) == j || t.skin_joints(i, v) == tip) w += t.skin_weights(i, v);
      if (w == 0) {
        EXPECT_EQ(V.col(v).norm(), 0.0) << "component " << k << ", vertex " << v;
      }
    }
    sum += V;
  }
  EXPECT_EQ(int(joints.size()), kLocalShapeDims);
  EXPECT_LT((sum - basis.vertex_component(3)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_THROW(ShapeBasis::local_component_joint(2), Error);
  EXPECT_THROW(ShapeBasis::local_component_joint(kMaxShapeDims), Error);
}

TEST(ShapeBasis, ComponentsChangeTheDocumentedMeasurements) {
  const HandModel& m = model5();
  const auto& L0 = m.hand_template().joints;
  auto measure = [&](const Eigen::VectorXd& beta) {
    const Eigen::Matrix3Xd L = m.shape_basis().joints(beta);
    const Eigen::Vector3d axis = L0.col(digit_joint(kMiddle, 1)).normalized();
    struct {
      double length, breadth, finger;
    } r{L.col(digit_joint(kMiddle, 4)).dot(axis),
        (L.col(digit_joint(kIndex, 1)) - L.col(digit_joint(kPinky, 1))).norm(),
        (L.col(digit_joint(kMiddle, 4)) - L.col(digit_joint(kMiddle, 1))).norm()};
    return r;
  };
  const auto base = measure(m.mean_shape());
  Eigen::VectorXd b = m.mean_shape();
  b[1] = 1;  // elongation: length up 2.3 %, breadth down
  auto e = measure(b);
  EXPECT_NEAR(e.length / base.length, 1.0232, 0.003);
  EXPECT_LT(e.breadth, base.breadth);
  b = m.mean_shape();
  b[2] = 1;  // finger/palm ratio: fingers longer, total length about the same
  e = measure(b);
  EXPECT_GT(e.finger / base.finger, 1.03);
  EXPECT_NEAR(e.length / base.length, 1.0, 0.01);
  b = m.mean_shape();
  b[4] = 1;  // palm breadth: knuckles spread by about 4 %
  e = measure(b);
  EXPECT_NEAR(e.breadth / base.breadth, 1.04, 0.01);
  EXPECT_NEAR(e.length / base.length, 1.0, 0.005);
  // Thickness moves flesh, not bones.
  EXPECT_LT(m.shape_basis().joint_component(3).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_GT(m.shape_basis().vertex_component(3).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(ShapeBasis, BonesStayInsideTheFleshForPopulationShapes) {
  const HandModel& m = model5();
  std::mt19937 rng(3);
  std::normal_distribution<double> n01(0, 1);
  for (int trial = 0; trial < 6; ++trial) {
    Eigen::VectorXd b(5);
    b << 1 + 0.087 * 2 * n01(rng), 2 * n01(rng), 2 * n01(rng), 2 * n01(rng), 2 * n01(rng);
    b = b.cwiseMax(-2.5).cwiseMin(2.5);
    if (trial == 0) b << 1, -2.5, -2.5, -2.5, -2.5;  // the thinnest extreme
    Eigen::Matrix3Xd V, L;
    m.shape_basis().shape(b, V, L);
    for (int j = 0; j < kNumJoints; ++j) {
      if (joint_child(j) < 0 && j != kWristJoint) continue;  // tips lie on the surface
      if (j == kWristJoint) continue;  // the wrist joint sits at the open end of the stub
      EXPECT_GT(winding_number(V, m.hand_template().triangles, L.col(j)), 0.5)
          << joint_names()[j] << " outside the flesh at beta " << b.transpose();
    }
  }
}

TEST(Upsilon, SubdividedCountsAndBatchAgree) {
  const HandModel& m = model5();
  EXPECT_EQ(m.num_vertices(), 4630);
  EXPECT_EQ(m.triangles().cols(), 9256);
  EXPECT_EQ(check_closed_manifold(m.triangles(), 4630), "");
  EXPECT_EQ(m.triangle_parts().size(), 9256u);
  std::vector<Pose> poses(5, rest_pose(0, 0, 0.5));
  for (int i = 0; i < 5; ++i) poses[i][digit_param(kIndex, kSlotMiddleFlexion)] = 0.2 * i;
  std::vector<Eigen::VectorXd> betas = {m.mean_shape()};
  std::vector<Eigen::Matrix3Xf> out(5, Eigen::Matrix3Xf(3, m.num_vertices()));
  std::vector<float*> ptrs;
  for (auto& o : out) ptrs.push_back(o.data());
  HandModel::Batch batch;
  m.upsilon_batch(poses, betas, ptrs, batch);
  for (int i = 0; i < 5; ++i)
    EXPECT_LT((out[i] - m.upsilon(poses[i], m.mean_shape())).cwiseAbs().maxCoeff(), 1e-7);
  // Bad arguments throw before the parallel loop (a throw inside it would end the process).
  std::vector<Eigen::VectorXd> short_beta = {Eigen::VectorXd::Ones(3)};
  EXPECT_THROW(m.upsilon_batch(poses, short_beta, ptrs, batch), Error);
  std::vector<float*> with_null = ptrs;
  with_null[2] = nullptr;
  EXPECT_THROW(m.upsilon_batch(poses, betas, with_null, batch), Error);
}

// The batch path with a shape per pose (the calibration's shape columns) at more threads than
// cores: each thread poses in its own workspace, so every mesh equals the serial Υ(θ_i, β_i).
// A shared workspace races here (preempted threads overwrite each other's skinned vertices).
TEST(Upsilon, BatchWithAShapePerPoseEqualsTheSerialPathAtAnyThreadCount) {
  const HandModel& m = model5();
  std::mt19937 rng(17);
  const Pose lo = pose_lower_bounds(), hi = pose_upper_bounds();
  constexpr int kPoses = 24;
  std::vector<Pose> poses(kPoses, rest_pose(0, 0, 0.5));
  std::vector<Eigen::VectorXd> betas(kPoses, m.mean_shape());
  for (int i = 0; i < kPoses; ++i) {
    for (int k = kRotX; k < kPoseDims; ++k)
      poses[i][k] = std::uniform_real_distribution<double>(k < kWristFlexion ? -1.0 : lo[k],
                                                           k < kWristFlexion ? 1.0 : hi[k])(rng);
    betas[i][0] = std::uniform_real_distribution<double>(0.9, 1.1)(rng);
    for (int k = 1; k < m.num_shape_params(); ++k)
      betas[i][k] = std::uniform_real_distribution<double>(-2, 2)(rng);
  }
  std::vector<Eigen::Matrix3Xf> want;
  for (int i = 0; i < kPoses; ++i) want.push_back(m.upsilon(poses[i], betas[i]));
  const int threads_before = omp_get_max_threads();
  for (const int threads : {1, 2, 4, 7}) {
    omp_set_num_threads(threads);
    for (int round = 0; round < 3; ++round) {
      std::vector<Eigen::Matrix3Xf> out(kPoses, Eigen::Matrix3Xf(3, m.num_vertices()));
      std::vector<float*> ptrs;
      for (auto& o : out) ptrs.push_back(o.data());
      HandModel::Batch batch;
      m.upsilon_batch(poses, betas, ptrs, batch);
      for (int i = 0; i < kPoses; ++i)
        ASSERT_EQ(out[i], want[i]) << "pose " << i << ", " << threads << " threads";
    }
  }
  omp_set_num_threads(threads_before);
}

// The split the calibration's fast Jacobian relies on: moving one digit's parameters leaves the
// vertices of every triangle outside triangles_moved_by_digit bit-for-bit unchanged, and moves
// some of the listed ones.
TEST(Upsilon, TrianglesMovedByDigitAreExactlyThoseThatMove) {
  const HandModel& m = model5();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(0, 1);
  const Pose lo = pose_lower_bounds(), hi = pose_upper_bounds();
  auto random_pose = [&] {
    Pose p = rest_pose(0.01, -0.02, 0.45);
    for (int k = kRotX; k < kPoseDims; ++k) p[k] = lo[k] + (hi[k] - lo[k]) * U(rng);
    return p;
  };
  EXPECT_THROW(m.triangles_moved_by_digit(5), Error);
  const Eigen::Matrix3Xi& T = m.triangles();
  for (int d = 0; d < kDigits; ++d) {
    const std::vector<int>& moved = m.triangles_moved_by_digit(d);
    ASSERT_GT(moved.size(), 200u) << "digit " << d;
    ASSERT_LT(moved.size(), T.cols() / 3) << "digit " << d;
    ASSERT_TRUE(std::is_sorted(moved.begin(), moved.end()));
    std::vector<bool> in(T.cols(), false);
    for (int t : moved) in[t] = true;
    for (int trial = 0; trial < 3; ++trial) {
      const Pose a = random_pose();
      Pose b = a;
      for (int slot = 0; slot < 4; ++slot) {
        const int k = digit_param(d, slot);
        b[k] = lo[k] + (hi[k] - lo[k]) * U(rng);
      }
      const Eigen::VectorXd beta = m.mean_shape() * 1.05;
      const Eigen::Matrix3Xf Va = m.upsilon(a, beta), Vb = m.upsilon(b, beta);
      int still_changed = 0, moved_changed = 0;
      for (int t = 0; t < T.cols(); ++t) {
        bool changed = false;
        for (int c = 0; c < 3; ++c)
          changed |= (Va.col(T(c, t)).array() != Vb.col(T(c, t)).array()).any();
        (in[t] ? moved_changed : still_changed) += changed;
      }
      EXPECT_EQ(still_changed, 0) << "digit " << d;
      EXPECT_GT(moved_changed, int(moved.size()) / 2) << "digit " << d;
    }
  }
}

// The calibration's stencil of meshes, each posed with only the work it needs: a digit entry's
// written vertices, and every vertex of a whole entry, are bit-for-bit upsilon()'s, at any
// thread count; a digit entry leaves the vertices outside its digit's triangles as they were.
TEST(Upsilon, StencilWritesWhatUpsilonWritesBitForBit) {
  const HandModel& m = model5();
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> U(0, 1);
  const Pose lo = pose_lower_bounds(), hi = pose_upper_bounds();
  Pose centre = rest_pose(0.01, -0.02, 0.45);
  for (int k = kRotX; k < kPoseDims; ++k) centre[k] = lo[k] + (hi[k] - lo[k]) * U(rng);
  Eigen::VectorXd beta = m.mean_shape();
  beta << 1.04, 0.7, -0.4, 0.2, -1.1;
  std::vector<Pose> thetas = {centre};
  std::vector<Eigen::VectorXd> betas = {beta};
  std::vector<int> digits = {-1};
  // A global turn and a translation (whole meshes, V(β) reused), a shape change (a new V(β)).
  thetas.push_back(centre), thetas.back()[kRotY] += 0.05, betas.push_back(beta),
      digits.push_back(-1);
  thetas.push_back(centre), thetas.back()[0] += 0.003, betas.push_back(beta), digits.push_back(-1);
  thetas.push_back(centre), betas.push_back(beta), betas.back()[2] += 0.25, digits.push_back(-1);
  for (int d = 0; d < kDigits; ++d)
    for (int slot = 0; slot < 4; ++slot) {
      Pose p = centre;
      const int k = digit_param(d, slot);
      p[k] = lo[k] + (hi[k] - lo[k]) * U(rng);
      thetas.push_back(p), betas.push_back(beta), digits.push_back(d);
    }
  const int n = static_cast<int>(thetas.size());
  std::vector<Eigen::Matrix3Xf> want;
  for (int i = 0; i < n; ++i) want.push_back(m.upsilon(thetas[i], betas[i]));
  const float sentinel = -12345.0f;
  const int threads_before = omp_get_max_threads();
  for (const int threads : {1, 2, 3}) {
    omp_set_num_threads(threads);
    std::vector<Eigen::Matrix3Xf> out(n, Eigen::Matrix3Xf::Constant(3, m.num_vertices(), sentinel));
    std::vector<float*> ptrs;
    for (auto& o : out) ptrs.push_back(o.data());
    HandModel::Batch batch;
    m.upsilon_stencil(centre, beta, thetas, betas, digits, ptrs, batch);
    for (int i = 0; i < n; ++i) {
      if (digits[i] < 0) {
        ASSERT_EQ(out[i], want[i]) << "entry " << i << ", " << threads << " threads";
        continue;
      }
      const std::vector<int>& written = m.fine_vertices_of_digit(digits[i]);
      std::vector<bool> is_written(m.num_vertices(), false);
      for (const int v : written) is_written[v] = true;
      int moved = 0;
      for (int v = 0; v < m.num_vertices(); ++v) {
        if (is_written[v]) {
          ASSERT_TRUE((out[i].col(v).array() == want[i].col(v).array()).all())
              << "entry " << i << " vertex " << v << ", " << threads << " threads";
          moved += (want[i].col(v).array() != want[0].col(v).array()).any();
        } else {
          ASSERT_TRUE((out[i].col(v).array() == sentinel).all())
              << "entry " << i << " vertex " << v;
        }
      }
      EXPECT_GT(moved, 0) << "entry " << i << " moves nothing: the test would prove nothing";
    }
  }
  omp_set_num_threads(threads_before);
  // The written vertices are exactly those of the digit's triangles, and the re-skinned coarse
  // vertices a part of the coarse mesh.
  for (int d = 0; d < kDigits; ++d) {
    std::set<int> of_triangles;
    for (const int t : m.triangles_moved_by_digit(d))
      for (int c = 0; c < 3; ++c) of_triangles.insert(m.triangles()(c, t));
    const std::vector<int>& fine = m.fine_vertices_of_digit(d);
    EXPECT_EQ(std::vector<int>(of_triangles.begin(), of_triangles.end()), fine) << "digit " << d;
    const std::vector<int>& coarse = m.coarse_vertices_moved_by_digit(d);
    EXPECT_GT(coarse.size(), 20u) << "digit " << d;
    EXPECT_LT(coarse.size(), m.hand_template().vertices.cols() / 3) << "digit " << d;
    EXPECT_TRUE(std::is_sorted(coarse.begin(), coarse.end()));
  }
  EXPECT_THROW(m.fine_vertices_of_digit(5), Error);
  EXPECT_THROW(m.coarse_vertices_moved_by_digit(-1), Error);
}

// An entry that breaks its promise is refused before any work, naming what is wrong.
TEST(Upsilon, StencilRefusesAnEntryThatBreaksItsPromise) {
  const HandModel& m = model5();
  const Pose centre = rest_pose(0, 0, 0.5);
  const Eigen::VectorXd beta = m.mean_shape();
  Eigen::Matrix3Xf buffer(3, m.num_vertices());
  std::vector<float*> out = {buffer.data()};
  std::vector<Eigen::VectorXd> betas = {beta};
  HandModel::Batch batch;
  const auto message = [&](std::vector<Pose> thetas, std::vector<Eigen::VectorXd> b,
                           std::vector<int> digits, const Eigen::VectorXd& c_beta) {
    try {
      m.upsilon_stencil(centre, c_beta, thetas, b, digits, out, batch);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  Pose wrist = centre;
  wrist[kWristFlexion] += 0.1;  // not the index finger's
  EXPECT_NE(message({wrist}, betas, {kIndex}, beta).find("outside digit 1"), std::string::npos);
  Pose index = centre;
  index[digit_param(kIndex, kSlotMiddleFlexion)] += 0.1;
  EXPECT_EQ(message({index}, betas, {kIndex}, beta), "");
  EXPECT_NE(message({index}, betas, {kMiddle}, beta).find("outside digit 2"), std::string::npos);
  Eigen::VectorXd other = beta;
  other[1] = 0.5;
  EXPECT_NE(message({index}, {other}, {kIndex}, beta).find("beta is not the centre's"),
            std::string::npos);
  EXPECT_NE(message({index}, betas, {5}, beta).find("not in -1..4"), std::string::npos);
  EXPECT_NE(message({index}, betas, {}, beta).find("one digit entry"), std::string::npos);
  EXPECT_NE(message({index}, betas, {-1}, Eigen::VectorXd::Ones(3)).find("centre's beta"),
            std::string::npos);
  // -0.0 is not 0.0 to the bit: V(β) is not reused, and a digit entry may not claim it.
  Eigen::VectorXd negative_zero = beta;
  negative_zero[1] = -0.0;
  EXPECT_NE(message({index}, {negative_zero}, {kIndex}, beta).find("beta is not the centre's"),
            std::string::npos);
}

// The partial skinning and subdivision: each listed column is what the whole pass writes, the
// others are untouched, and an index outside the mesh is an error rather than a stray write.
TEST(Skinning, ListedVerticesAreTheWholePassesAndNoOthers) {
  const HandModel& m = model5();
  const HandTemplate& t = m.hand_template();
  const LinearBlendSkinning skinning(t);
  Pose theta = rest_pose(0.01, 0.0, 0.5);
  theta[digit_param(kThumb, kSlotProximalFlexion)] = 0.4;
  theta[kWristDeviation] = 0.1;
  JointTransforms tf;
  skinning.joint_transforms(theta, t.joints, tf);
  Eigen::Matrix3Xf whole;
  skinning.skin(tf, t.vertices, t.joints, whole);
  const int M = static_cast<int>(t.vertices.cols());
  Eigen::Matrix3Xf part = Eigen::Matrix3Xf::Zero(3, M);
  const std::vector<int> listed = {0, 7, 300, M - 1};
  skinning.skin_vertices(tf, t.vertices, t.joints, listed, part);
  for (int v = 0; v < M; ++v) {
    const bool is_listed = std::find(listed.begin(), listed.end(), v) != listed.end();
    ASSERT_TRUE(is_listed ? (part.col(v).array() == whole.col(v).array()).all()
                          : (part.col(v).array() == 0.0f).all())
        << "vertex " << v;
  }
  const std::vector<int> outside = {M};
  EXPECT_THROW(skinning.skin_vertices(tf, t.vertices, t.joints, outside, part), Error);
  Eigen::Matrix3Xf short_out = Eigen::Matrix3Xf::Zero(3, M - 1);
  EXPECT_THROW(skinning.skin_vertices(tf, t.vertices, t.joints, listed, short_out), Error);

  const LoopSubdivision& sub = m.subdivision();
  Eigen::Matrix3Xf fine_whole(3, sub.num_fine_vertices());
  sub.apply(whole, fine_whole.data());
  Eigen::Matrix3Xf fine_part = Eigen::Matrix3Xf::Zero(3, sub.num_fine_vertices());
  const std::vector<int> rows = {1, M, sub.num_fine_vertices() - 1};  // an old and edge vertices
  sub.apply_rows(whole, rows, fine_part.data());
  for (int r = 0; r < sub.num_fine_vertices(); ++r) {
    const bool is_listed = std::find(rows.begin(), rows.end(), r) != rows.end();
    ASSERT_TRUE(is_listed ? (fine_part.col(r).array() == fine_whole.col(r).array()).all()
                          : (fine_part.col(r).array() == 0.0f).all())
        << "fine vertex " << r;
  }
  const std::vector<int> past_end = {sub.num_fine_vertices()};
  EXPECT_THROW(sub.apply_rows(whole, past_end, fine_part.data()), Error);
  EXPECT_THROW(sub.apply_rows(short_out, rows, fine_part.data()), Error);
}

TEST(Subdivision, TetrahedronStencil) {
  Eigen::Matrix3Xi T(3, 4);
  T << 0, 0, 0, 1,  //
      1, 2, 3, 3,   //
      2, 3, 1, 2;
  ASSERT_EQ(check_closed_manifold(T, 4), "");
  const LoopSubdivision s(T, 4);
  EXPECT_EQ(s.num_fine_vertices(), 4 + 6);
  EXPECT_EQ(s.fine_triangles().cols(), 16);
  EXPECT_EQ(check_closed_manifold(s.fine_triangles(), 10), "");
  const auto S = Eigen::MatrixXd(s.stencil());
  // Valence 3: Loop's weight is 3/16 per neighbour, 7/16 for the vertex itself.
  for (int v = 0; v < 4; ++v)
    for (int u = 0; u < 4; ++u) EXPECT_NEAR(S(v, u), u == v ? 7.0 / 16 : 3.0 / 16, 1e-12);
  // Edge vertices: 3/8 per end, 1/8 per opposite vertex (on a tetrahedron: the other two).
  for (int e = 4; e < 10; ++e) {
    std::multiset<double> w;
    for (int u = 0; u < 4; ++u) w.insert(S(e, u));
    EXPECT_EQ(w, (std::multiset<double>{1.0 / 8, 1.0 / 8, 3.0 / 8, 3.0 / 8}));
  }
  for (int r = 0; r < 10; ++r) EXPECT_NEAR(S.row(r).sum(), 1.0, 1e-12);
}

// Valence 4 (an octahedron), where Loop's weight (5/8 − (3/8 + cos(2π/n)/4)²)/n = 0.12109375
// differs from Warren's simpler 3/(8n) = 0.09375; at valence 3 both give 3/16.
TEST(Subdivision, OctahedronStencilHasLoopsWeight) {
  Eigen::Matrix3Xi T(3, 8);     // vertices 0/1 = ±x, 2/3 = ±y, 4/5 = ±z
  T << 0, 2, 1, 3, 2, 0, 3, 1,  //
      2, 1, 3, 0, 0, 3, 1, 2,   //
      4, 4, 4, 4, 5, 5, 5, 5;
  ASSERT_EQ(check_closed_manifold(T, 6), "");
  const LoopSubdivision s(T, 6);
  const auto S = Eigen::MatrixXd(s.stencil());
  const double w = (5.0 / 8 - 0.375 * 0.375) / 4;
  ASSERT_DOUBLE_EQ(w, 0.12109375);
  for (int v = 0; v < 6; ++v)
    for (int u = 0; u < 6; ++u) {
      const bool opposite = u / 2 == v / 2 && u != v;  // ±x, ±y, ±z pairs are not neighbours
      EXPECT_NEAR(S(v, u), u == v ? 1 - 4 * w : (opposite ? 0.0 : w), 1e-15) << v << "," << u;
    }
}

// Both paths of Γ are the stencil S: the double one and the float one every render takes
// (x, y, z interleaved per fine vertex), on the posed template.
TEST(Subdivision, BothPathsApplyTheStencil) {
  const HandModel& m = model5();
  const LoopSubdivision& s = m.subdivision();
  Pose th = rest_pose(0.01, 0.02, 0.45);
  th[kRotY] = 0.7;
  th[digit_param(kIndex, kSlotMiddleFlexion)] = 0.9;
  const Eigen::Matrix3Xd coarse = m.posed_coarse(th, m.mean_shape());
  const Eigen::MatrixXd want = s.stencil() * coarse.transpose();  // fine x 3
  ASSERT_EQ(want.rows(), m.num_vertices());
  const Eigen::Matrix3Xd fine = s.apply(coarse);
  EXPECT_LT((fine.transpose() - want).cwiseAbs().maxCoeff(), 1e-12);
  std::vector<float> out(3 * size_t(want.rows()));
  s.apply(Eigen::Matrix3Xf(coarse.cast<float>()), out.data());
  double worst = 0;
  for (Eigen::Index v = 0; v < want.rows(); ++v)
    for (int c = 0; c < 3; ++c)
      worst = std::max(worst, std::abs(out[3 * size_t(v) + c] - want(v, c)));
  EXPECT_LT(worst, 1e-6);  // float rounding of coordinates below 0.6 m
}

TEST(ManifoldCheck, RejectsHolesFinsAndFlips) {
  const Eigen::Matrix3Xi& T = model5().hand_template().triangles;
  Eigen::Matrix3Xi hole = T.leftCols(T.cols() - 1);
  EXPECT_NE(check_closed_manifold(hole, 1159).find("hole"), std::string::npos);
  Eigen::Matrix3Xi flipped = T;
  std::swap(flipped(1, 10), flipped(2, 10));
  EXPECT_NE(check_closed_manifold(flipped, 1159), "");
  Eigen::Matrix3Xi fin(3, T.cols() + 1);
  fin << T, T.col(0);
  EXPECT_NE(check_closed_manifold(fin, 1159), "");
}

// --- bad input ---------------------------------------------------------------------------

// In a folder of this process's own (two runs of the suite at once, from two build trees, stay
// apart), removed when the tests end.
std::string temp_path(const std::string& name) {
  static const struct Dir {
    std::filesystem::path path =
        std::filesystem::temp_directory_path() / ("glove_model_test_" + std::to_string(::getpid()));
    Dir() { std::filesystem::create_directories(path); }
    ~Dir() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  } dir;
  return (dir.path / name).string();
}

void write_bytes(const std::string& path, const std::vector<unsigned char>& bytes) {
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
}

void expect_error(const std::string& path, const std::string& fragment) {
  try {
    HandModel::load_glb(path);
    ADD_FAILURE() << "no error for " << path;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(HandTemplateErrors, MissingEmptyCorruptAndTruncated) {
  expect_error(temp_path("does_not_exist.glb"), "cannot open");
  const std::string empty = temp_path("empty.glb");
  write_bytes(empty, {});
  expect_error(empty, "empty");
  const std::string text = temp_path("text.glb");
  write_bytes(text, {'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd', '!', '!'});
  expect_error(text, "not a binary glTF");
  auto glb = embedded_template_glb();
  std::vector<unsigned char> truncated(glb.begin(), glb.begin() + glb.size() / 2);
  const std::string trunc = temp_path("truncated.glb");
  write_bytes(trunc, truncated);
  expect_error(trunc, "corrupt glb");
  std::vector<unsigned char> garbled(glb.begin(), glb.end());
  for (size_t i = 20; i < 400; ++i) garbled[i] = static_cast<unsigned char>(i * 37);
  const std::string garb = temp_path("garbled.glb");
  write_bytes(garb, garbled);
  expect_error(garb, "corrupt glb");
}

// The real template, edited by `edit`, written to `name` and loaded: refused with `message`.
void expect_edited_template_refused(const std::function<void(tinygltf::Model&)>& edit,
                                    const std::string& name, const std::string& message) {
  tinygltf::Model gm;
  tinygltf::TinyGLTF io;
  std::string err, warn;
  auto glb = embedded_template_glb();
  ASSERT_TRUE(
      io.LoadBinaryFromMemory(&gm, &err, &warn, glb.data(), static_cast<unsigned>(glb.size())));
  edit(gm);
  const std::string path = temp_path(name);
  ASSERT_TRUE(io.WriteGltfSceneToFile(&gm, path, true, true, false, true));
  expect_error(path, message);
}

TEST(HandTemplateErrors, NonManifoldMeshIsRefused) {
  // One triangle dropped: a hole.
  expect_edited_template_refused(
      [](tinygltf::Model& gm) { gm.accessors[gm.meshes[0].primitives[0].indices].count -= 3; },
      "holed.glb", "not a closed, consistently oriented 2-manifold");
}

// An accessor's count is checked against its own buffer view without wrapping: a count near
// 2^64 / 3 once passed a check written as a sum and overflowed the output (found by a review
// under ASan); one element too many, or a view past its buffer, are refused as well.
TEST(HandTemplateErrors, AccessorBeyondItsViewIsRefused) {
  const auto position = [](tinygltf::Model& gm) -> tinygltf::Accessor& {
    return gm.accessors[gm.meshes[0].primitives[0].attributes.at("POSITION")];
  };
  expect_edited_template_refused(
      [&](tinygltf::Model& gm) { position(gm).count = (~size_t(0)) / 3 + 1; }, "wrap.glb",
      "POSITION reaches past the end of its buffer view");
  expect_edited_template_refused(
      [&](tinygltf::Model& gm) {
        tinygltf::Accessor& a = position(gm);
        const tinygltf::BufferView& v = gm.bufferViews[a.bufferView];
        a.count = (v.byteLength - a.byteOffset) / (v.byteStride ? v.byteStride : 12) + 1;
      },
      "one_more.glb", "POSITION reaches past the end of its buffer view");
  expect_edited_template_refused(
      [&](tinygltf::Model& gm) { gm.bufferViews[position(gm).bufferView].byteLength += 1u << 30; },
      "long_view.glb", "POSITION's buffer view reaches past the end of its buffer");
}

// Joint positions are read as the joints' own translations, which holds only when nothing above
// them in the node tree moves them: a rotated and scaled parent is refused, not ignored.
TEST(HandTemplateErrors, TransformedParentOfTheJointsIsRefused) {
  expect_edited_template_refused(
      [](tinygltf::Model& gm) {
        const int joint = gm.skins[0].joints[0];
        int parent = -1;
        for (size_t i = 0; i < gm.nodes.size(); ++i)
          for (int c : gm.nodes[i].children)
            if (c == joint) parent = static_cast<int>(i);
        ASSERT_GE(parent, 0) << "the template's joints hang under a node";
        gm.nodes[parent].rotation = {0, 0, 0.7071067811865476, 0.7071067811865476};
        gm.nodes[parent].scale = {2, 2, 2};
      },
      "transformed.glb", "which has a transform");
}

// A fine triangle is labelled with the part most of its coarse parent's corners belong to
// (hand_model.cpp): where two or three corners agree, that part.
TEST(Upsilon, FineTrianglePartIsTheMajorityOfItsParentsCorners) {
  const HandModel& m = model5();
  const HandTemplate& t = m.hand_template();
  const std::vector<int>& parent = m.subdivision().fine_triangle_parent();
  ASSERT_EQ(m.triangle_parts().size(), parent.size());
  int checked = 0;
  for (size_t f = 0; f < parent.size(); ++f) {
    const auto c = t.triangles.col(parent[f]);
    const std::uint8_t a = t.vertex_parts[c[0]], b = t.vertex_parts[c[1]], d = t.vertex_parts[c[2]];
    const int majority = (a == b || a == d) ? a : (b == d) ? b : -1;
    if (majority < 0) continue;
    ++checked;
    EXPECT_EQ(m.triangle_parts()[f], majority) << "fine triangle " << f;
  }
  EXPECT_GT(checked, 9000);
}

// The thumb's metacarpal lies inside the palm: flesh skinned mostly to it is palm, not thumb,
// as the finger metacarpals' is; the thumb's phalanges are thumb.
TEST(HandTemplate, MetacarpalFleshIsPalm) {
  const HandTemplate& t = model5().hand_template();
  int metacarpal = 0, phalanx = 0;
  for (int v = 0; v < t.vertices.cols(); ++v) {
    Eigen::Index best = 0;
    t.skin_weights.col(v).maxCoeff(&best);
    const int joint = t.skin_joints(best, v);
    if (joint == digit_joint(kThumb, 0)) {
      ++metacarpal;
      EXPECT_EQ(t.vertex_parts[v], static_cast<std::uint8_t>(HandPart::kPalm)) << v;
    } else if (joint == digit_joint(kThumb, 1)) {
      ++phalanx;
      EXPECT_EQ(t.vertex_parts[v], static_cast<std::uint8_t>(HandPart::kThumb)) << v;
    }
  }
  EXPECT_GT(metacarpal, 0);
  EXPECT_GT(phalanx, 0);
}

// A vertex where two otherwise closed surfaces touch (its triangles form two fans) is not a
// 2-manifold: two tetrahedra sharing one corner.
TEST(ManifoldCheck, RejectsAPinchedVertex) {
  Eigen::Matrix3Xi tet(3, 4);
  tet << 0, 0, 0, 1,  //
      2, 1, 3, 2,     //
      1, 3, 2, 3;
  ASSERT_EQ(check_closed_manifold(tet, 4), "");
  Eigen::Matrix3Xi two(3, 8);
  two.leftCols(4) = tet;
  two.rightCols(4) = tet.unaryExpr([](int v) { return v == 0 ? 0 : v + 3; });
  const std::string why = check_closed_manifold(two, 7);
  EXPECT_NE(why.find("vertex 0"), std::string::npos) << why;
  EXPECT_NE(why.find("several fans"), std::string::npos) << why;
}

// A negative skin weight in the glb is refused, not normalized into the others.
TEST(HandTemplateErrors, NegativeSkinWeightIsRefused) {
  expect_edited_template_refused(
      [](tinygltf::Model& gm) {
        const tinygltf::Accessor& acc =
            gm.accessors[gm.meshes[0].primitives[0].attributes.at("WEIGHTS_0")];
        ASSERT_EQ(acc.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
        const tinygltf::BufferView& view = gm.bufferViews[acc.bufferView];
        unsigned char* p = gm.buffers[view.buffer].data.data() + view.byteOffset + acc.byteOffset;
        // Vertex 0: its largest weight stays, a second weight becomes negative.
        float w[4];
        std::memcpy(w, p, sizeof w);
        w[1] = -0.25f;
        std::memcpy(p, w, sizeof w);
      },
      "negative_weight.glb", "negative skin weight");
}

// A joint node with a scale is refused: its translation would not be its rest position.
TEST(HandTemplateErrors, ScaledJointIsRefused) {
  expect_edited_template_refused(
      [](tinygltf::Model& gm) {
        gm.nodes[gm.skins[0].joints[3]].scale = {2, 2, 2};
      },
      "scaled_joint.glb", "a matrix or a scale");
}

// Accessor `index` of a glb as doubles (float, or unsigned integer indices), tightly packed or not.
std::vector<double> accessor_values(const tinygltf::Model& gm, int index) {
  const tinygltf::Accessor& a = gm.accessors.at(index);
  const tinygltf::BufferView& v = gm.bufferViews.at(a.bufferView);
  const int comps = tinygltf::GetNumComponentsInType(a.type);
  const int size = tinygltf::GetComponentSizeInBytes(a.componentType);
  const size_t stride = v.byteStride ? v.byteStride : size_t(size) * comps;
  std::vector<double> out;
  for (size_t i = 0; i < a.count; ++i)
    for (int c = 0; c < comps; ++c) {
      const unsigned char* p =
          gm.buffers.at(v.buffer).data.data() + v.byteOffset + a.byteOffset + i * stride + c * size;
      if (a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT) {
        float f;
        std::memcpy(&f, p, 4);
        out.push_back(f);
      } else if (a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
        std::uint16_t u;
        std::memcpy(&u, p, 2);
        out.push_back(u);
      } else {
        EXPECT_EQ(a.componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
        std::uint32_t u;
        std::memcpy(&u, p, 4);
        out.push_back(u);
      }
    }
  return out;
}

// The merge keeps one vertex per position, but each triangle corner keeps the file's UV, so the
// seams between UV islands survive (and reach the exported glb, io/hand_glb.h).
// Checks that corner k of t's triangle f is the corner of the file's triangle f at the same place
// (the loader may have turned the winding) and has that corner's UV; returns the distinct
// (vertex, UV) pairs.
std::set<std::tuple<int, double, double>> expect_corner_uvs_of_file(const HandTemplate& t,
                                                                    const tinygltf::Model& gm) {
  const tinygltf::Primitive& prim = gm.meshes.at(0).primitives.at(0);
  const std::vector<double> pos = accessor_values(gm, prim.attributes.at("POSITION"));
  const std::vector<double> uv = accessor_values(gm, prim.attributes.at("TEXCOORD_0"));
  const std::vector<double> idx = accessor_values(gm, prim.indices);
  std::set<std::tuple<int, double, double>> distinct;
  if (idx.size() != size_t(3 * t.triangles.cols()) ||
      t.corner_uv.cols() != 3 * t.triangles.cols()) {
    ADD_FAILURE() << idx.size() << " indices, " << t.corner_uv.cols() << " corner UVs, "
                  << t.triangles.cols() << " triangles";
    return distinct;
  }
  for (Eigen::Index f = 0; f < t.triangles.cols(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p = t.vertices.col(t.triangles(k, f)) + t.glb_wrist;
      int found = -1;
      for (int q = 0; q < 3; ++q) {
        const size_t i = size_t(idx[3 * f + q]);
        if ((Eigen::Vector3d(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]) - p).norm() < 1e-12)
          found = static_cast<int>(i);
      }
      if (found < 0) {
        ADD_FAILURE() << "triangle " << f << " corner " << k << " is not in the file's triangle";
        return distinct;
      }
      EXPECT_EQ(t.corner_uv(0, 3 * f + k), uv[2 * size_t(found)]);
      EXPECT_EQ(t.corner_uv(1, 3 * f + k), uv[2 * size_t(found) + 1]);
      distinct.insert({t.triangles(k, f), t.corner_uv(0, 3 * f + k), t.corner_uv(1, 3 * f + k)});
    }
  return distinct;
}

tinygltf::Model embedded_template_gltf() {
  tinygltf::Model gm;
  tinygltf::TinyGLTF io;
  std::string err, warn;
  const auto glb = embedded_template_glb();
  EXPECT_TRUE(
      io.LoadBinaryFromMemory(&gm, &err, &warn, glb.data(), static_cast<unsigned>(glb.size())))
      << err;
  return gm;
}

TEST(HandTemplate, KeepsEveryCornersTextureCoordinate) {
  const tinygltf::Model gm = embedded_template_gltf();
  const HandTemplate& t = model5().hand_template();
  const auto distinct = expect_corner_uvs_of_file(t, gm);
  const std::vector<double> pos =
      accessor_values(gm, gm.meshes.at(0).primitives.at(0).attributes.at("POSITION"));
  // The 1159 merged vertices carry 1360 (vertex, UV) pairs: as many as the file has vertices,
  // so every duplicate the merge removed lay on a UV seam.
  EXPECT_EQ(distinct.size(), pos.size() / 3);
  EXPECT_EQ(distinct.size(), 1360u);
  EXPECT_GE(t.corner_uv.minCoeff(), 0.0);
  EXPECT_LE(t.corner_uv.maxCoeff(), 1.0);

  // The mirror image turns every winding and keeps each corner's UV with its vertex.
  const HandTemplate left = mirror_hand(t);
  ASSERT_EQ(left.corner_uv.cols(), t.corner_uv.cols());
  for (Eigen::Index f = 0; f < left.triangles.cols(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int right_corner = k == 0 ? 0 : 3 - k;
      EXPECT_EQ(left.triangles(k, f), t.triangles(right_corner, f));
      EXPECT_EQ(left.corner_uv.col(3 * f + k), t.corner_uv.col(3 * f + right_corner));
    }
}

// A file wound inwards: the loader turns every triangle, and every corner's UV with it.
TEST(HandTemplate, TurningAnInwardWindingKeepsEachCornersTextureCoordinate) {
  tinygltf::Model gm = embedded_template_gltf();
  const tinygltf::Accessor& acc = gm.accessors.at(gm.meshes.at(0).primitives.at(0).indices);
  const tinygltf::BufferView& view = gm.bufferViews.at(acc.bufferView);
  const int size = tinygltf::GetComponentSizeInBytes(acc.componentType);
  ASSERT_TRUE(size == 2 || size == 4);
  const size_t stride = view.byteStride ? view.byteStride : size_t(size);
  unsigned char* base = gm.buffers.at(view.buffer).data.data() + view.byteOffset + acc.byteOffset;
  for (size_t f = 0; f < acc.count / 3; ++f) {  // corners 1 and 2 of every triangle swapped
    std::array<unsigned char, 4> tmp{};
    unsigned char* b = base + (3 * f + 1) * stride;
    unsigned char* c = base + (3 * f + 2) * stride;
    std::memcpy(tmp.data(), b, size);
    std::memcpy(b, c, size);
    std::memcpy(c, tmp.data(), size);
  }
  const std::string path = temp_path("inward.glb");
  tinygltf::TinyGLTF io;
  ASSERT_TRUE(io.WriteGltfSceneToFile(&gm, path, true, true, false, true));
  const HandTemplate inward = load_hand_glb(path);
  const HandTemplate& t = model5().hand_template();
  EXPECT_EQ(inward.triangles, t.triangles);  // turned back outwards
  EXPECT_EQ(inward.corner_uv, t.corner_uv);
  EXPECT_EQ(expect_corner_uvs_of_file(inward, gm).size(), 1360u);
}

TEST(HandTemplateErrors, TextureCoordinatesOfAnotherCountAreRefused) {
  expect_edited_template_refused(
      [](tinygltf::Model& gm) {
        gm.accessors[gm.meshes[0].primitives[0].attributes.at("TEXCOORD_0")].count -= 1;
      },
      "short_uv.glb", "TEXCOORD_0 has 1359 entries, POSITION 1360");
}

// Face-varying values split linearly inside each triangle: a fine corner on a coarse corner
// keeps that corner's value, one on an edge takes the mean of the edge's two corners in the
// same triangle. So a seam stays a seam and a per-vertex attribute stays one.
TEST(Subdivision, FaceVaryingValuesSplitLinearlyWithinEachTriangle) {
  Eigen::Matrix3Xi T(3, 4);
  T << 0, 0, 0, 1,  //
      1, 2, 3, 3,   //
      2, 3, 1, 2;
  const LoopSubdivision s(T, 4);
  const auto S = Eigen::MatrixXd(s.stencil());
  // A seam everywhere: each corner's value names its triangle and its vertex.
  Eigen::MatrixXd corners(2, 12);
  for (int t = 0; t < 4; ++t)
    for (int k = 0; k < 3; ++k) corners.col(3 * t + k) << 10.0 * t, T(k, t);
  const Eigen::MatrixXd fine = s.face_varying_linear(corners);
  ASSERT_EQ(fine.rows(), 2);
  ASSERT_EQ(fine.cols(), 48);
  auto corner_of = [&](int t, int v) -> Eigen::Vector2d {
    for (int k = 0; k < 3; ++k)
      if (T(k, t) == v) return corners.col(3 * t + k);
    ADD_FAILURE() << "vertex " << v << " is not in triangle " << t;
    return Eigen::Vector2d::Zero();
  };
  for (int f = 0; f < 16; ++f)
    for (int k = 0; k < 3; ++k) {
      const int t = s.fine_triangle_parent()[f], v = s.fine_triangles()(k, f);
      Eigen::Vector2d want = Eigen::Vector2d::Zero();
      if (v < 4) {
        want = corner_of(t, v);
      } else {  // an edge vertex: its ends carry Loop's 3/8
        for (int u = 0; u < 4; ++u)
          if (S(v, u) == 3.0 / 8) want += 0.5 * corner_of(t, u);
      }
      EXPECT_EQ(Eigen::Vector2d(fine.col(3 * f + k)), want) << "fine triangle " << f << ", " << k;
    }
  // No seam: a value per vertex gives every corner of a fine vertex the same value.
  Eigen::MatrixXd per_vertex(1, 12);
  for (int c = 0; c < 12; ++c) per_vertex(0, c) = 1.0 + T.data()[c] * T.data()[c];
  const Eigen::MatrixXd smooth = s.face_varying_linear(per_vertex);
  std::vector<double> at(10, -1);
  for (int c = 0; c < 48; ++c) {
    const int v = s.fine_triangles().data()[c];
    if (at[v] < 0) at[v] = smooth(0, c);
    EXPECT_EQ(smooth(0, c), at[v]) << "fine vertex " << v;
  }
  EXPECT_THROW(s.face_varying_linear(Eigen::MatrixXd(2, 11)), Error);
}

}  // namespace
}  // namespace glove
