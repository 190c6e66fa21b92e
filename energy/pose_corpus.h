#pragma once
// A generated corpus of plausible hand poses (docs/prior.md) that the default pose prior is
// fitted to: grasp and gesture key poses with anatomical couplings, interpolations between them
// and noise, all inside the box limits.
#include <cstdint>
#include <string>
#include <vector>

#include "model/pose.h"

namespace glove {

struct KeyPose {
  std::string name;
  Pose theta;  // global part zero
};

// The key poses: open, relaxed, fist, point, pinch, tripod, lateral, hook, spread, thumbs-up,
// victory, ok, claw, flat-together.
const std::vector<KeyPose>& key_poses();

struct PoseCorpusOptions {
  int num_poses = 4000;           // corpus size
  std::uint64_t seed = 20160627;  // generation is deterministic for a seed
  double noise_deg = 6.0;         // SD of independent per-joint noise, degrees
};

std::vector<Pose> generate_pose_corpus(const PoseCorpusOptions& options = {});

}  // namespace glove
