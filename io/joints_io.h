#pragma once
// Ground-truth marker (joint) positions for the marker-localization evaluation (paper Sec. 8):
// per frame the 3D position of T markers in camera coordinates, in metres.
//
// Two text formats (docs/io.md, "Joint / marker ground truth"):
//   * joints text: one line per frame, x y z for each of T joints (3T numbers), separated by
//     spaces, tabs and/or commas, in a configurable unit (default millimetres); '#' comment lines,
//     blank lines and one optional header line of names are allowed.
//   * NYU uvd CSV: the NYU hand pose dataset's joint_uvd exported one line per frame, u v d for
//     each of its 36 joints (u, v pixels, d millimetres), unprojected with given intrinsics
//     (nyu_kinect_intrinsics() reproduces NYU's convert_uvd_to_xyz, with y pointing down).
//
// Camera frame as everywhere in Glove (render/camera.h): x right, y down, z forward.
// A marker that is not visible in a frame (NYU d = 0, or "nan nan nan" when nan_is_invisible is
// set) has all three coordinates NaN; every other coordinate is finite.
// Every failure is a glove::Error naming the file and, for a bad line, its 1-based line number
// and the 1-based frame number.
#include <array>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "render/camera.h"

namespace glove {

struct MarkerTrack {
  std::string source;                       // the file it was loaded from
  std::vector<std::string> names;           // T marker names
  std::vector<Eigen::Matrix3Xd> positions;  // per frame 3 x T, metres; NaN column = not visible
  std::vector<int> lines;                   // per frame: its 1-based line in the file
  std::vector<std::string> labels;          // per frame: the skipped leading columns (or "")

  int num_frames() const { return static_cast<int>(positions.size()); }
  int num_markers() const { return static_cast<int>(names.size()); }
  bool visible(int frame, int marker) const { return positions[frame].col(marker).allFinite(); }
};

// The farthest a ground-truth joint may lie from the camera along any axis, in metres (as a pose's
// global translation, io/pose_io.h); beyond it a file is refused.
inline constexpr double kMaxJointCoordinateM = 10;
// A visible joint lies in front of the camera, at least this far along its axis (z).
inline constexpr double kMinJointDepthM = 1e-3;

struct JointsTextOptions {
  double unit = 0.001;            // metres per file unit: 0.001 = millimetres, 1 = metres
  bool y_up = false;              // the file's y axis points up (e.g. NYU joint_xyz): y is negated
  int skip_columns = 0;           // leading columns of each line to ignore (frame id, file name)
  bool nan_is_invisible = false;  // "nan nan nan" for a joint = not visible (else NaN is an error)
  std::vector<int> joints;        // 0-based joints of the file to keep, in this order; empty = all
};

// One line per frame, 3T numbers (x y z per joint); all frames must have the same T. The first
// non-comment line is a header if its first (non-skipped) entry is not a number: it gives either
// T names, or 3T column names "<name>_x <name>_y <name>_z" (also ".x" / "x" suffixes, any case).
// Without a header the names are "joint_0" ... "joint_{T-1}".
MarkerTrack load_joints_text(const std::string& path, const JointsTextOptions& options = {});
// The same from text; `what` names the source in errors.
MarkerTrack parse_joints_text(const std::string& text, const std::string& what,
                              const JointsTextOptions& options = {});

// The NYU hand pose dataset (Tompson et al. 2014).
inline constexpr int kNyuJointCount = 36;
// "F1_KNU3_A", ..., "PALM_6": joint_data.mat's joint_names (F1 pinky, F2 ring, F3 middle,
// F4 index, TH thumb; KNU3 distal, KNU2 middle, KNU1 proximal; A/B two points per bone).
const std::array<std::string_view, kNyuJointCount>& nyu_joint_names();
// The 14 joints most NYU evaluations use: {0, 3, 6, 9, 12, 15, 18, 21, 24, 25, 27, 30, 31, 32}.
std::vector<int> nyu_eval_joints_14();
// NYU's Kinect: 640 x 480, fx = 588.036865, fy = 587.075073, cx = 320, cy = 240, depth in mm.
// Unprojecting with it gives NYU's convert_uvd_to_xyz with y negated (NYU's y points up).
Intrinsics nyu_kinect_intrinsics();

struct NyuUvdOptions {
  std::vector<int> joints;        // NYU joint indices 0..35 to keep, in this order; empty = all 36
  int skip_columns = 0;           // leading columns of each line to ignore (frame id, file name)
  bool nan_is_invisible = false;  // "nan nan nan" for a joint = not visible (else an error)
};

// One line per frame, 108 numbers: u v d for each of the 36 NYU joints in nyu_joint_names()
// order, u and v in pixels of `K`, d in K.depth_unit (millimetres for NYU). Each kept joint is
// K.unproject(u, v, d * K.depth_unit); d = 0 (no depth) marks it not visible, d < 0 is an error.
// An optional header line (first entry not a number) is skipped; names come from
// nyu_joint_names().
MarkerTrack load_nyu_uvd_csv(const std::string& path, const Intrinsics& K,
                             const NyuUvdOptions& options = {});
MarkerTrack parse_nyu_uvd_csv(const std::string& text, const std::string& what, const Intrinsics& K,
                              const NyuUvdOptions& options = {});
// The same with the camera of each frame: line f is in cameras[f]'s pixels (a manifest may give
// every frame intrinsics of its own). A file with another number of lines than `cameras` is
// refused, naming both counts.
MarkerTrack load_nyu_uvd_csv(const std::string& path, std::span<const Intrinsics> cameras,
                             const NyuUvdOptions& options = {});
MarkerTrack parse_nyu_uvd_csv(const std::string& text, const std::string& what,
                              std::span<const Intrinsics> cameras,
                              const NyuUvdOptions& options = {});

}  // namespace glove
