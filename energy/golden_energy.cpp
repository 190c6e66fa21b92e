#include "energy/golden_energy.h"

#include <cmath>
#include <string>

#include <Eigen/Core>

#include "common/error.h"

namespace glove {
namespace {

// ρ(I − R) with the missing-depth rule. Written with selects rather than branches so the loops
// below vectorize. `d < t ? d : t` (not std::min) sends a NaN difference to t: full penalty.
inline float residual(float observed, float rendered, float t) {
  const float d = std::fabs(observed - rendered);
  const float r = d < t ? d : t;
  return observed > 0.0f ? r : 0.0f;  // 0 = missing: ignored; !(NaN > 0) also ignores NaN
}

void check_same_size(const DepthImage& observed, const DepthImage& rendered) {
  check_image_buffer(observed, "golden energy: the observed tile");
  check_image_buffer(rendered, "golden energy: the rendered tile");
  if (observed.width != rendered.width || observed.height != rendered.height)
    throw Error("golden energy", "observed tile is " + std::to_string(observed.width) + "x" +
                                     std::to_string(observed.height) + " but rendered tile is " +
                                     std::to_string(rendered.width) + "x" +
                                     std::to_string(rendered.height));
}

// A NaN truncation would make every energy NaN; 0 or less, every energy 0 or nonsense.
void check_truncation(const GoldenEnergyOptions& options) {
  if (!(options.truncation > 0) || !std::isfinite(options.truncation))
    throw Error("golden energy", "truncation √τ must be a positive number of metres, got " +
                                     std::to_string(options.truncation));
}

}  // namespace

void golden_residuals(const float* __restrict observed, const float* __restrict rendered, int n,
                      float truncation, float* __restrict r_out) {
#pragma omp simd
  for (int i = 0; i < n; ++i) r_out[i] = residual(observed[i], rendered[i], truncation);
}

void golden_residuals_signed(const float* __restrict observed, const float* __restrict rendered,
                             int n, float truncation, float* __restrict r_out) {
#pragma omp simd
  for (int i = 0; i < n; ++i) {
    const float o = observed[i];
    const float e = o - rendered[i];
    // In range keeps e; anything else (including a NaN rendered depth) is a full residual.
    const float c = (e >= -truncation && e <= truncation) ? e : (e < 0 ? -truncation : truncation);
    r_out[i] = o > 0.0f ? c : 0.0f;
  }
}

double golden_energy(const float* __restrict observed, const float* __restrict rendered, int n,
                     const GoldenEnergyOptions& options) {
  check_truncation(options);
  if (n <= 0) return 0.0;
  const float t = static_cast<float>(options.truncation);
  // Squared and summed in double: W H = 65536 float terms would lose digits that the
  // finite differences of the solver need, and the result equals the mean of the squared
  // residuals golden_residuals returns (a full residual costs exactly double(√τ)² = τ).
  // Term i goes into partial sum i mod kLanes, the partial sums are added in lane order at the
  // end: a fixed order, so the result does not depend on the compiler, and independent sums
  // that vectorize. A single running sum was one dependent add per pixel, a quarter of the
  // initializer's time. (r² of a float r is exact in double, so fused or not, each add rounds
  // once.)
  constexpr int kLanes = 16;
  using Floats = Eigen::Array<float, kLanes, 1>;
  using Doubles = Eigen::Array<double, kLanes, 1>;
  Doubles acc = Doubles::Zero();
  const Floats tt = Floats::Constant(t), zero = Floats::Zero();
  int i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    // residual() on kLanes pixels at once, the same selects.
    const Eigen::Map<const Floats> o(observed + i), r(rendered + i);
    const Floats d = (o - r).abs();
    const Doubles rr = (o > 0.0f).select((d < tt).select(d, tt), zero).template cast<double>();
    acc += rr * rr;
  }
  double lane[kLanes];
  for (int j = 0; j < kLanes; ++j) lane[j] = acc[j];
  for (int j = 0; i < n; ++i, ++j) {
    const double r = residual(observed[i], rendered[i], t);
    lane[j] += r * r;
  }
  double sum = 0.0;
  for (int j = 0; j < kLanes; ++j) sum += lane[j];
  return sum / n;
}
double golden_energy(const DepthImage& observed, const DepthImage& rendered,
                     const GoldenEnergyOptions& options) {
  check_same_size(observed, rendered);
  return golden_energy(observed.depth.data(), rendered.depth.data(),
                       static_cast<int>(observed.depth.size()), options);
}

void golden_residuals(const DepthImage& observed, const DepthImage& rendered,
                      const GoldenEnergyOptions& options, std::vector<float>& r_out) {
  check_same_size(observed, rendered);
  r_out.resize(observed.depth.size());
  golden_residuals(observed.depth.data(), rendered.depth.data(),
                   static_cast<int>(observed.depth.size()), static_cast<float>(options.truncation),
                   r_out.data());
}

GoldenEnergy::GoldenEnergy(const GoldenEnergyOptions& options) : options_(options) {
  check_truncation(options);
}

}  // namespace glove
