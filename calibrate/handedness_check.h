#pragma once
// Does the hand the intrinsics name fit the frames better than its mirror image? "handedness"
// defaults to "right" (docs/io.md), so a left hand whose intrinsics leave it out is fitted with
// the right hand's model, and the fit does not fail: on hadjust-user1 read as a left hand the
// personalized IoU is still 0.891 (0.909 as the right hand it is), yet the depth MAE is 10.3 mm
// (5.9) and β another hand's. The one clear sign is the energy: the initializer, run with the
// other hand's model on a few frames, ends lower there than with the hand named. See
// docs/init.md, "Which hand".
#include <span>
#include <string>
#include <vector>

#include "calibrate/pose_init.h"
#include "common/handedness.h"
#include "io/frame_manifest.h"

namespace glove {

struct HandednessCheckOptions {
  // Frames the initializer runs on again with the other hand, evenly spaced over those given
  // (the first and the last among them); 0: no check. Each costs one initialization (6-7 s at
  // `glove eval real`'s settings on hadjust-user1's 320 x 240 frames).
  int max_frames = 3;
  // The other hand is reported when its summed initializer energy over the checked frames is
  // below `ratio` times the given hand's. On hadjust-user1 (a right hand) the left hand's sum is
  // 1.12-1.31 times the right's, for any three evenly spaced frames, and a single frame can be
  // as close as 1.01: hence a sum over frames, and a margin below 1 so that a near tie is no
  // warning.
  double ratio = 0.9;
};

struct HandednessCheck {
  bool ran = false;  // false: no frame to check, or max_frames = 0
  Handedness given = Handedness::kRight, other = Handedness::kLeft;
  std::vector<std::string> frames;  // the names of the frames checked
  // Initializer energies (golden + λ·prior) per checked frame, and their sums.
  std::vector<double> given_energy, other_energy;
  double given_total = 0, other_total = 0;
  // other_total / given_total; 1 when both are 0 (a λ = 0 fit of a rendered hand can be exact),
  // +inf when only the given hand's is (metrics.json writes null then).
  double energy_ratio = 1;
  double ratio = 0;                // HandednessCheckOptions::ratio, as run
  bool other_fits_better = false;  // other_total < ratio · given_total
  double seconds = 0;              // of the other hand's initializations
};

// `frames` are the frames the caller initialized with the hand of their intrinsics (all one
// hand) and `given_energies` those initializations' energies (PoseInitReport::energy), one per
// frame; `init` the options they ran with, `K` the model's shape dimensions. Runs
// initialize_pose with the other hand's model (β_mean) on options.max_frames of them with the
// same options, so that both energies are one search's. Throws glove::Error when the sizes
// differ or the frames name two hands.
HandednessCheck check_handedness(std::span<const LoadedFrame> frames,
                                 std::span<const double> given_energies, int K,
                                 const PoseInitOptions& init,
                                 const HandednessCheckOptions& options = {});
// The same for frames held elsewhere (`glove calibrate` checks those it initialized, among
// frames that came with a pose, without copying them).
HandednessCheck check_handedness(std::span<const LoadedFrame* const> frames,
                                 std::span<const double> given_energies, int K,
                                 const PoseInitOptions& init,
                                 const HandednessCheckOptions& options = {});

// One line of progress: "handedness check: the left hand's initializer energy is 1.234 of the
// right's on 3 frame(s) (20.82 s)"; "" when the check did not run.
std::string handedness_check_line(const HandednessCheck& check);

// The warning a user reads when the other hand fits better ("" when it does not): which hand
// fits, by how much, on which frames, and what to set.
std::string handedness_warning(const HandednessCheck& check);

}  // namespace glove
