#pragma once
// The input of `glove calibrate`: a set of real depth frames with their camera, optional hand
// masks and optional initial poses, described by a manifest JSON or by a folder layout.
//
// Manifest (paths relative to the manifest's folder; see docs/cli.md):
//   {"intrinsics": "cam.json" | {inline intrinsics object},
//    "depth_format": "png16" (default) | "nyu",
//    "frames": [{"depth": "1/depth.png", "mask": "1/mask.png", "pose": "1/pose.json",
//                "intrinsics": ..., "name": "open palm"}, ...]}
// "mask", "pose" (a path or an inline pose object, io/pose_io.h), per-frame "intrinsics" and
// "name" are optional. Unknown fields are errors, so a misspelt key is never silently ignored.
//
// Folder: FOLDER/intrinsics.json and FOLDER/N/depth.png (+ optional N/mask.png, N/pose.json) for
// numbered subfolders N, taken in numeric order (the layout of the hadjust data).
//
// Everything is validated on load; every failure is a glove::Error naming the offending file
// (the manifest itself for a bad entry, with the entry's index).
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "model/pose.h"
#include "render/camera.h"
#include "render/depth_image.h"

namespace glove {

enum class DepthFormat { kPng16, kNyu };

struct LoadedFrame {
  std::string name;   // "frame N" (N: 1-based manifest index or folder number) or the given name
  Intrinsics camera;  // full-resolution intrinsics of this frame
  DepthImage depth;   // full resolution, metres; 0 = no measurement
  std::optional<LabelImage> mask;  // kMaskHand = hand, 0 = other; same size as depth
  std::optional<Pose> initial_pose;
  std::string depth_path, mask_path, pose_path;  // as resolved; mask/pose empty when absent/inline
  std::string intrinsics_path;                   // the intrinsics file read; empty when inline
};

struct FrameSet {
  std::string source;                              // the manifest or folder it was loaded from
  DepthFormat depth_format = DepthFormat::kPng16;  // how its depth PNGs were decoded
  std::vector<LoadedFrame> frames;                 // at least one
  // What the loader noticed that is not an error but may be a mistake: a gap in a folder's frame
  // numbers, a "Mask.png" that is not read as the mask. The CLI prints them as warnings.
  std::vector<std::string> notices;
};

// The fields a manifest may hold at its top level and in each frame; any other is refused. A
// manifest with a pose for every frame is a pose sequence too (io/pose_io.h), which takes these.
inline constexpr std::array<std::string_view, 3> kManifestFields = {"intrinsics", "frames",
                                                                    "depth_format"};
inline constexpr std::array<std::string_view, 5> kManifestFrameFields = {"depth", "mask", "pose",
                                                                         "intrinsics", "name"};

// Throws glove::Error naming frame.name unless the frame is what the loaders make: usable
// intrinsics (check_intrinsics), a depth image of the camera's size with finite depths >= 0, a
// mask (if any) of that size, a finite initial pose (if any). Every function that takes a
// LoadedFrame built by a program rather than a loader calls it first.
void check_loaded_frame(const LoadedFrame& frame);

// A manifest JSON file.
FrameSet load_frame_manifest(const std::string& path);
// A folder in the layout above.
FrameSet load_frame_folder(const std::string& dir);
// A folder if `path` is a directory, else a manifest.
FrameSet load_frames(const std::string& path);

// The distances a depth camera sees a hand at: a frame whose hand_distance_m lies outside them is
// refused by the loaders, since a wrong depth_unit is the likelier cause (within the pose's
// ±10 m), and `glove render` writes no such frame.
inline constexpr double kNearestHandM = 0.05, kFarthestHandM = 8.0;

// How far from the camera a frame shows its hand, in metres: the median of the measured depths
// under the mask, or without a mask the nearest percent of all measured depths (where
// segmentation looks). Neither a loaded frame's 0 (no measurement) nor a render's
// kBackgroundDepth (nothing hit) counts; nullopt when no pixel does.
std::optional<double> hand_distance_m(const DepthImage& depth, const LabelImage* mask = nullptr);

// The hand every frame of `set` shows: one shape, or one track, is one hand's. Throws
// glove::Error naming set.source and the first frame whose intrinsics name the other hand;
// `advice` ends the message ("calibrate one hand at a time").
Handedness frame_set_handedness(const FrameSet& set, const std::string& advice);

}  // namespace glove
