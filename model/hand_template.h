#pragma once
// The template hand of the shape basis (V_1, L_1): mesh, skin weights and the 25-joint skeleton,
// loaded from the WebXR generic-hand glb and cleaned into a closed 2-manifold.
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/handedness.h"

namespace glove {

inline constexpr int kNumJoints = 25;
inline constexpr int kMaxInfluences = 4;

// Skeleton joints, in the glb's order: wrist, then per digit (thumb, index, middle, ring, pinky)
// five joints. For fingers: metacarpal (CMC), proximal (MCP), intermediate (PIP), distal (DIP),
// tip. For the thumb: metacarpal (CMC), proximal (MCP), distal (IP), tip, and no fifth joint.
enum JointIndex : int { kWristJoint = 0 };
// Joint j of digit d (j = 0 metacarpal .. 4 tip; the thumb has 4, j = 0..3).
int digit_joint(int digit, int j);
const std::array<const char*, kNumJoints>& joint_names();
// Parent of each joint (-1 for the wrist).
const std::array<int, kNumJoints>& joint_parents();
// The next joint along joint j's digit (its bone points there); -1 for tips and for the wrist,
// which has five children.
int joint_child(int j);

// What a pixel or triangle shows, for part-label renders and evaluation (FingerPaint's classes).
enum class HandPart : std::uint8_t {
  kBackground = 0,
  kThumb = 1,
  kIndex = 2,
  kMiddle = 3,
  kRing = 4,
  kPinky = 5,
  kPalm = 6,
  kForearm = 7,
};
inline constexpr int kNumHandParts = 8;
const char* hand_part_name(HandPart p);

struct HandTemplate {
  Handedness handedness = Handedness::kRight;
  Eigen::Matrix3Xd vertices;   // 3 x M, metres, wrist joint at the origin
  Eigen::Matrix3Xi triangles;  // 3 x T, counter-clockwise seen from outside
  Eigen::Matrix<int, kMaxInfluences, Eigen::Dynamic> skin_joints;      // joint index per influence
  Eigen::Matrix<double, kMaxInfluences, Eigen::Dynamic> skin_weights;  // sum to 1 per vertex
  Eigen::Matrix<double, 3, kNumJoints> joints;                         // joint positions, metres
  // Unit dorsal direction of each joint's rest frame (the WebXR joint frame's +Y: out of the
  // back of the hand or the nail), used to orient flexion and abduction axes.
  Eigen::Matrix<double, 3, kNumJoints> dorsal;
  // Each joint's rest frame from the glb (columns: its x, y, z axes; y is `dorsal`, and -z points
  // along the bone, within 6° in the WebXR template), kept so that an exported hand
  // (io/hand_glb.h) has the template's joint frames.
  std::array<Eigen::Matrix3d, kNumJoints> rest_frame;
  // Where the glb has the wrist joint (metres; mirrored with the hand): the vertices and joints
  // above are relative to it, and an exported hand puts it back.
  Eigen::Vector3d glb_wrist = Eigen::Vector3d::Zero();
  // What it was read from (the embedded package's file or a glb's path), for an export's record.
  std::string source;
  std::vector<std::uint8_t> vertex_parts;  // HandPart of each vertex (largest skin weight)
  // The glb's TEXCOORD_0 at each triangle corner: column 3t + k is corner k of triangle t. Kept
  // per corner, not per vertex, because the merge makes one vertex of a UV seam's duplicates,
  // which differ only here. Empty when the glb has no TEXCOORD_0.
  Eigen::Matrix2Xd corner_uv;
};

// Swaps corners 1 and 2 of every triangle in a per-corner attribute laid out as
// HandTemplate::corner_uv, as turning every triangle's winding with rows 1 and 2 does.
void swap_corners_1_2(Eigen::Matrix2Xd& per_corner);

// Parses a glb (file contents) into a template: merges UV-seam duplicates by position, recentres
// on the wrist, checks it is a closed, consistently oriented 2-manifold. `what` names the source
// in errors. Throws glove::Error.
HandTemplate parse_hand_glb(std::span<const unsigned char> glb, const std::string& what);
HandTemplate load_hand_glb(const std::string& path);
// The right hand compiled into the library.
std::span<const unsigned char> embedded_template_glb();
HandTemplate default_hand_template();
// The left hand as the mirror image x -> -x of a right hand (triangle winding flipped).
HandTemplate mirror_hand(const HandTemplate& right);

// Checks that triangles form a closed, consistently oriented 2-manifold over `num_vertices`
// vertices; returns an empty string if so, else what is wrong.
std::string check_closed_manifold(const Eigen::Matrix3Xi& triangles, int num_vertices);

}  // namespace glove
