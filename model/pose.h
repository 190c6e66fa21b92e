#pragma once
// The 28 pose parameters θ of the hand model (paper Sec. 3), their names, box limits
// [P_min, P_max] (eq. 10's projection Π) and central-difference steps ε_k (paper Table 1).
// Translations are in metres, angles in radians. All angles are relative to the template's
// rest pose. See docs/model.md for the table with its sources.
#include <array>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include <Eigen/Core>

namespace glove {

inline constexpr int kPoseDims = 28;
inline constexpr int kGlobalPoseDims = 6;  // translation + rotation: no prior on these (Sec. 5)
inline constexpr int kArticulationDims = kPoseDims - kGlobalPoseDims;  // 22
inline constexpr int kDigits = 5;

using Pose = Eigen::Matrix<double, kPoseDims, 1>;

// Index of each parameter in θ. Per digit four parameters, thumb first.
enum PoseIndex : int {
  kTransX = 0,
  kTransY,
  kTransZ,
  kRotX,  // global rotation R = Rz(rz) Ry(ry) Rx(rx), about the wrist, in camera axes
  kRotY,
  kRotZ,
  kWristFlexion,
  kWristDeviation,
  kFirstDigitParam,  // = 8: digit d's parameters are kFirstDigitParam + 4 d + {0,1,2,3}
};

// Per-digit slots: for fingers MCP flexion, MCP abduction, PIP flexion, DIP flexion;
// for the thumb CMC flexion, CMC abduction, MCP flexion, IP flexion.
enum DigitSlot : int {
  kSlotProximalFlexion = 0,
  kSlotAbduction = 1,
  kSlotMiddleFlexion = 2,
  kSlotDistalFlexion = 3
};
enum Digit : int { kThumb = 0, kIndex, kMiddle, kRing, kPinky };

constexpr int digit_param(int digit, int slot) { return kFirstDigitParam + 4 * digit + slot; }

enum class ParamKind { kTranslation, kRotation, kAngle };

struct PoseParamInfo {
  std::string_view name;  // e.g. "index_mcp_flexion"
  ParamKind kind;
  double min;      // P_min (m or rad)
  double max;      // P_max (m or rad)
  double fd_step;  // ε_k of eq. (11)-(12): full width of the central difference (m or rad)
};

// The table, in θ order.
const std::array<PoseParamInfo, kPoseDims>& pose_params();
// Index of a parameter by name, or nullopt.
std::optional<int> pose_param_index(std::string_view name);

// Box limits as vectors, and the projection Π onto them (±inf clamps to the limit; a NaN entry
// stays NaN: callers that take unchecked input test pose_within_limits, and the solver refuses a
// non-finite step before it projects).
Pose pose_lower_bounds();
Pose pose_upper_bounds();
Pose project_pose(const Pose& theta);
// True if every entry is finite and inside its limits.
bool pose_within_limits(const Pose& theta);
// Throws glove::Error naming `what` and the first parameter that is NaN or infinite.
void check_pose_finite(const Pose& theta, const std::string& what);

// θ's global rotation R = Rz(rz) Ry(ry) Rx(rx).
Eigen::Matrix3d global_rotation(const Pose& theta);
// The angles (rx, ry, rz) of θ's global rotation R = Rz(rz) Ry(ry) Rx(rx) for a rotation matrix.
Eigen::Vector3d global_rotation_angles(const Eigen::Matrix3d& R);
// The same, of the two angle triples that give R (and their 2π shifts) the one nearest to
// `near` (rx, ry, rz): a rotation moved a little keeps angles near its old ones.
Eigen::Vector3d global_rotation_angles_near(const Eigen::Matrix3d& R, const Eigen::Vector3d& near);

// The rest pose placed at a camera-space wrist position (no rotation, all joints at rest).
Pose rest_pose(double tx = 0, double ty = 0, double tz = 0);

}  // namespace glove
