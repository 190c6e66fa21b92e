#include "calibrate/handedness_check.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <limits>

#include "common/error.h"
#include "model/hand_model.h"

namespace glove {

HandednessCheck check_handedness(std::span<const LoadedFrame> frames,
                                 std::span<const double> given_energies, int K,
                                 const PoseInitOptions& init,
                                 const HandednessCheckOptions& options) {
  std::vector<const LoadedFrame*> ptrs;
  for (const LoadedFrame& f : frames) ptrs.push_back(&f);
  return check_handedness(std::span<const LoadedFrame* const>(ptrs), given_energies, K, init,
                          options);
}

HandednessCheck check_handedness(std::span<const LoadedFrame* const> frames,
                                 std::span<const double> given_energies, int K,
                                 const PoseInitOptions& init,
                                 const HandednessCheckOptions& options) {
  if (frames.size() != given_energies.size())
    throw Error("handedness check", "needs one initializer energy per frame, got " +
                                        std::to_string(given_energies.size()) + " for " +
                                        std::to_string(frames.size()) + " frames");
  if (options.max_frames < 0 || !(options.ratio > 0))
    throw Error("handedness check", "needs max_frames >= 0 and a positive ratio");
  HandednessCheck c;
  const int n = static_cast<int>(frames.size());
  const int m = std::min(options.max_frames, n);
  if (m == 0) return c;
  c.given = frames.front()->camera.handedness;
  c.other = other_hand(c.given);
  for (const LoadedFrame* f : frames)
    if (f->camera.handedness != c.given)
      throw Error(f->name, std::string("its intrinsics name the ") + handedness_name(c.other) +
                               " hand, " + frames.front()->name + "'s the " +
                               handedness_name(c.given) + "; the check compares one hand's frames");
  const auto t0 = std::chrono::steady_clock::now();
  const HandModel other = HandModel::load_default(K, c.other);
  for (int i = 0; i < m; ++i) {
    // Evenly spaced, the first and the last frame among them: poses vary over a recording.
    const int f = m == 1 ? 0 : (2 * i * (n - 1) + (m - 1)) / (2 * (m - 1));
    PoseInitReport rep;
    initialize_pose(*frames[f], other, other.mean_shape(), init, &rep);
    c.frames.push_back(frames[f]->name);
    c.given_energy.push_back(given_energies[f]);
    c.other_energy.push_back(rep.energy);
    c.given_total += given_energies[f];
    c.other_total += rep.energy;
  }
  c.ran = true;
  c.energy_ratio = c.given_total > 0   ? c.other_total / c.given_total
                   : c.other_total > 0 ? std::numeric_limits<double>::infinity()
                                       : 1.0;
  c.ratio = options.ratio;
  c.other_fits_better = c.other_total < options.ratio * c.given_total;
  c.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return c;
}

std::string handedness_check_line(const HandednessCheck& c) {
  if (!c.ran) return {};
  char line[160];
  std::snprintf(line, sizeof line,
                "handedness check: the %s hand's initializer energy is %.3f of the %s's on %zu "
                "frame(s) (%.2f s)",
                handedness_name(c.other), c.energy_ratio, handedness_name(c.given), c.frames.size(),
                c.seconds);
  return line;
}

std::string handedness_warning(const HandednessCheck& c) {
  if (!c.ran || !c.other_fits_better) return {};
  std::string names;
  for (size_t i = 0; i < c.frames.size(); ++i)
    names += (i == 0 ? "" : i + 1 == c.frames.size() ? " and " : ", ") + c.frames[i];
  char energies[128];
  std::snprintf(energies, sizeof energies, "(initializer energy %.4g against %.4g, %.2f of it)",
                c.other_total, c.given_total, c.energy_ratio);
  const std::string other = handedness_name(c.other);
  return "the " + other + " hand's model fits " + names + " better than the " +
         handedness_name(c.given) + " hand's, which the intrinsics name " + energies +
         "; if this is a " + other + " hand, set \"handedness\": \"" + other +
         "\" in the intrinsics";
}

}  // namespace glove
