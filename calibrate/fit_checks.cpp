#include "calibrate/fit_checks.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "model/shape_basis.h"

namespace glove {

std::vector<std::string> check_fit(const CalibrationResult& result,
                                   const std::vector<std::string>& frame_names,
                                   const FitCheckOptions& options) {
  std::vector<std::string> out;
  char buf[400];
  const auto& components = shape_components();
  for (int k = 0; k < result.beta.size() && k < static_cast<int>(components.size()); ++k) {
    const double mean = k == 0 ? 1.0 : 0.0;
    const double z = (result.beta[k] - mean) / components[k].population_sd;
    if (!(std::abs(z) <= options.max_shape_sd)) {
      std::snprintf(buf, sizeof buf,
                    "beta_%d (%.*s) = %.3f lies %.1f population SDs %s its mean: a rare hand. "
                    "Check the frames' overlays: a wrong initial pose, a mask of another frame "
                    "or a wrong depth_unit bends the shape this way",
                    k + 1, static_cast<int>(components[k].name.size()), components[k].name.data(),
                    result.beta[k], std::abs(z), z > 0 ? "above" : "below");
      out.emplace_back(buf);
    }
  }
  const size_t F = result.energies_final.size();
  if (F >= 3) {
    std::vector<double> golden;
    for (const auto& e : result.energies_final) golden.push_back(e.golden);
    std::vector<double> sorted = golden;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(F / 2),
                     sorted.end());
    const double median = sorted[F / 2];
    for (size_t f = 0; f < F; ++f) {
      if (!(golden[f] > options.max_frame_energy_ratio * median)) continue;
      const std::string name =
          f < frame_names.size() ? frame_names[f] : "frame " + std::to_string(f + 1);
      std::snprintf(buf, sizeof buf,
                    "%s ends with a golden energy of %.3g, %.1f times the frames' median (%.3g): "
                    "the shape does not explain it; its pose may be wrong or its mask off (see "
                    "its overlay)",
                    name.c_str(), golden[f], golden[f] / median, median);
      out.emplace_back(buf);
    }
  }
  // Not one step taken on the shape: the result is the starting shape, whatever the frames show.
  // Seen at coarse tiles, where a step small enough to trust flips a few silhouette pixels the
  // wrong way and every step the LM tries raises the energy.
  if (result.summary.iterations > 0 && result.summary.accepted_steps == 0 &&
      result.beta.size() > 0 && result.beta == result.beta_initial)
    out.push_back(std::string("the solver accepted no step (") +
                  to_string(result.summary.termination) +
                  "): the shape is the one it started from; a larger --tile or other initial "
                  "poses may let it move");
  // The LM stops there without a step in hand: the result is wherever it stood.
  if (result.summary.termination == TerminationReason::kLinearSolverFailure)
    out.push_back("the solver stopped on a linear solver failure (" + result.summary.message +
                  "): the fit may be far from a minimum; check --step-scales and the frames");
  return out;
}

std::vector<std::string> check_frames(std::span<const LoadedFrame> frames,
                                      const FitCheckOptions& options) {
  std::vector<std::string> out;
  char buf[400];
  for (const LoadedFrame& f : frames) {
    if (!f.mask) continue;
    long hand = 0, missing = 0;
    for (size_t p = 0; p < f.mask->label.size(); ++p) {
      if (!f.mask->label[p]) continue;
      ++hand;
      missing += !(f.depth.depth[p] > 0);
    }
    const char* mask_file = f.mask_path.empty() ? "its mask" : f.mask_path.c_str();
    const double fraction = hand > 0 ? static_cast<double>(missing) / static_cast<double>(hand) : 0;
    if (fraction > options.max_mask_without_depth) {
      std::snprintf(buf, sizeof buf,
                    "%s: %ld of its %ld mask pixels (%.0f %%) have no depth: the mask may be of "
                    "another frame or registered to another camera (%s)",
                    f.name.c_str(), missing, hand, 100.0 * fraction, mask_file);
      out.emplace_back(buf);
    }
    const int W = f.mask->width, H = f.mask->height;
    if (W < 3 || H < 3) continue;
    long border = 0, on_border = 0;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; x += (y == 0 || y == H - 1) ? 1 : W - 1) {
        ++border;
        on_border += f.mask->label[static_cast<size_t>(y) * W + x] != 0;
      }
    const double covered = static_cast<double>(on_border) / static_cast<double>(border);
    if (covered > options.max_mask_border_fraction) {
      std::snprintf(buf, sizeof buf,
                    "%s: the mask covers %.0f %% of the image's border, where a hand leaves the "
                    "image on one side at most: is it inverted (hand = 0), or not a mask (%s)?",
                    f.name.c_str(), 100.0 * covered, mask_file);
      out.emplace_back(buf);
    }
  }
  return out;
}

}  // namespace glove
