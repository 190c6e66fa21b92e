#include "model/pose.h"

#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

#include "common/error.h"

namespace glove {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
// Translation and global rotation are in effect unbounded; the box only rules out nonsense.
constexpr double kTransLimit = 10.0;  // m
constexpr double kRotLimit = 4.0 * std::numbers::pi;

// Paper Table 1 steps. Thumb CMC uses the MCP row, thumb MCP the PIP row and thumb IP the DIP
// row (first, second and third joint of each chain); wrist uses the MCP row.
constexpr double kStepTrans = 0.010;
constexpr double kStepRotX = 5 * kDeg;
constexpr double kStepRotYZ = 2.5 * kDeg;
constexpr double kStepMcp = 5 * kDeg;
constexpr double kStepPip = 10 * kDeg;
constexpr double kStepDip = 15 * kDeg;

// Anatomical ranges of motion relative to a flat, open rest hand (docs/model.md, after the
// AAOS joint-motion tables; thumb ranges relative to the template's rest thumb).
constexpr std::array<PoseParamInfo, kPoseDims> kTable = {{
    {"global_tx", ParamKind::kTranslation, -kTransLimit, kTransLimit, kStepTrans},
    {"global_ty", ParamKind::kTranslation, -kTransLimit, kTransLimit, kStepTrans},
    {"global_tz", ParamKind::kTranslation, -kTransLimit, kTransLimit, kStepTrans},
    {"global_rx", ParamKind::kRotation, -kRotLimit, kRotLimit, kStepRotX},
    {"global_ry", ParamKind::kRotation, -kRotLimit, kRotLimit, kStepRotYZ},
    {"global_rz", ParamKind::kRotation, -kRotLimit, kRotLimit, kStepRotYZ},
    {"wrist_flexion", ParamKind::kAngle, -70 * kDeg, 80 * kDeg, kStepMcp},
    {"wrist_deviation", ParamKind::kAngle, -30 * kDeg, 20 * kDeg, kStepMcp},
    {"thumb_cmc_flexion", ParamKind::kAngle, -30 * kDeg, 45 * kDeg, kStepMcp},
    {"thumb_cmc_abduction", ParamKind::kAngle, -30 * kDeg, 40 * kDeg, kStepMcp},
    {"thumb_mcp_flexion", ParamKind::kAngle, -10 * kDeg, 60 * kDeg, kStepPip},
    {"thumb_ip_flexion", ParamKind::kAngle, -15 * kDeg, 80 * kDeg, kStepDip},
    {"index_mcp_flexion", ParamKind::kAngle, -30 * kDeg, 90 * kDeg, kStepMcp},
    {"index_mcp_abduction", ParamKind::kAngle, -20 * kDeg, 20 * kDeg, kStepMcp},
    {"index_pip_flexion", ParamKind::kAngle, -5 * kDeg, 110 * kDeg, kStepPip},
    {"index_dip_flexion", ParamKind::kAngle, -5 * kDeg, 90 * kDeg, kStepDip},
    {"middle_mcp_flexion", ParamKind::kAngle, -30 * kDeg, 90 * kDeg, kStepMcp},
    {"middle_mcp_abduction", ParamKind::kAngle, -15 * kDeg, 15 * kDeg, kStepMcp},
    {"middle_pip_flexion", ParamKind::kAngle, -5 * kDeg, 110 * kDeg, kStepPip},
    {"middle_dip_flexion", ParamKind::kAngle, -5 * kDeg, 90 * kDeg, kStepDip},
    {"ring_mcp_flexion", ParamKind::kAngle, -30 * kDeg, 90 * kDeg, kStepMcp},
    {"ring_mcp_abduction", ParamKind::kAngle, -20 * kDeg, 20 * kDeg, kStepMcp},
    {"ring_pip_flexion", ParamKind::kAngle, -5 * kDeg, 110 * kDeg, kStepPip},
    {"ring_dip_flexion", ParamKind::kAngle, -5 * kDeg, 90 * kDeg, kStepDip},
    {"pinky_mcp_flexion", ParamKind::kAngle, -30 * kDeg, 90 * kDeg, kStepMcp},
    {"pinky_mcp_abduction", ParamKind::kAngle, -25 * kDeg, 25 * kDeg, kStepMcp},
    {"pinky_pip_flexion", ParamKind::kAngle, -5 * kDeg, 110 * kDeg, kStepPip},
    {"pinky_dip_flexion", ParamKind::kAngle, -5 * kDeg, 90 * kDeg, kStepDip},
}};

}  // namespace

const std::array<PoseParamInfo, kPoseDims>& pose_params() { return kTable; }

std::optional<int> pose_param_index(std::string_view name) {
  for (int i = 0; i < kPoseDims; ++i)
    if (kTable[i].name == name) return i;
  return std::nullopt;
}

Pose pose_lower_bounds() {
  Pose p;
  for (int i = 0; i < kPoseDims; ++i) p[i] = kTable[i].min;
  return p;
}

Pose pose_upper_bounds() {
  Pose p;
  for (int i = 0; i < kPoseDims; ++i) p[i] = kTable[i].max;
  return p;
}

Pose project_pose(const Pose& theta) {
  return theta.cwiseMax(pose_lower_bounds()).cwiseMin(pose_upper_bounds());
}

bool pose_within_limits(const Pose& theta) {
  for (int i = 0; i < kPoseDims; ++i)
    if (!std::isfinite(theta[i]) || theta[i] < kTable[i].min || theta[i] > kTable[i].max)
      return false;
  return true;
}

void check_pose_finite(const Pose& theta, const std::string& what) {
  for (int i = 0; i < kPoseDims; ++i)
    if (!std::isfinite(theta[i]))
      throw Error(what, "pose parameter " + std::string(kTable[i].name) + " is " +
                            (std::isnan(theta[i]) ? "NaN" : "infinite"));
}

Eigen::Vector3d global_rotation_angles(const Eigen::Matrix3d& R) {
  const Eigen::Vector3d cba = R.eulerAngles(2, 1, 0);  // (rz, ry, rx)
  return {cba[2], cba[1], cba[0]};
}

Eigen::Matrix3d global_rotation(const Pose& theta) {
  return (Eigen::AngleAxisd(theta[kRotZ], Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(theta[kRotY], Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(theta[kRotX], Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d global_rotation_angles_near(const Eigen::Matrix3d& R, const Eigen::Vector3d& near) {
  constexpr double kPi = std::numbers::pi;
  const Eigen::Vector3d a = global_rotation_angles(R);
  // Rz(c) Ry(b) Rx(a) = Rz(c + π) Ry(π − b) Rx(a + π): the other triple of the same R.
  const Eigen::Vector3d b(a[0] + kPi, kPi - a[1], a[2] + kPi);
  auto shifted = [&](Eigen::Vector3d v) {
    for (int i = 0; i < 3; ++i) v[i] += 2 * kPi * std::round((near[i] - v[i]) / (2 * kPi));
    return v;
  };
  const Eigen::Vector3d sa = shifted(a), sb = shifted(b);
  return (sa - near).squaredNorm() <= (sb - near).squaredNorm() ? sa : sb;
}

Pose rest_pose(double tx, double ty, double tz) {
  Pose p = Pose::Zero();
  p[kTransX] = tx;
  p[kTransY] = ty;
  p[kTransZ] = tz;
  return p;
}

}  // namespace glove
