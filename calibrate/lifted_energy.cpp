#include "calibrate/lifted_energy.h"

#include <algorithm>
#include <cmath>

#include <omp.h>

#include "common/error.h"

namespace glove {

LiftedEnergy::LiftedEnergy(const HandModel& model, const TileRenderer& renderer,
                           std::span<const CalibrationFrame> frames, const PosePrior& prior,
                           const LiftedEnergyOptions& options)
    : model_(model),
      renderer_(renderer),
      frames_(frames),
      prior_(prior),
      options_(options),
      fixed_shape_(model.mean_shape()),
      lower_(pose_lower_bounds()),
      upper_(pose_upper_bounds()),
      tile_pixels_(renderer.tile_width() * renderer.tile_height()),
      render_ws_(1) {
  if (frames.empty()) throw Error("calibration", "no frames");
  for (const auto& fr : frames) {
    if (fr.observed.width != renderer.tile_width() || fr.observed.height != renderer.tile_height())
      throw Error(fr.name, "observed tile is " + std::to_string(fr.observed.width) + "x" +
                               std::to_string(fr.observed.height) + ", the renderer draws " +
                               std::to_string(renderer.tile_width()) + "x" +
                               std::to_string(renderer.tile_height()));
    if (fr.camera.width != fr.observed.width || fr.camera.height != fr.observed.height)
      throw Error(fr.name, "tile camera size differs from the observed tile");
    // Box of the observed hand pixels: only there can an uncovered hand cost anything.
    TileRenderer::Workspace::HitBounds box;
    box.u0 = fr.observed.width, box.v0 = fr.observed.height;
    for (int v = 0; v < fr.observed.height; ++v)
      for (int u = 0; u < fr.observed.width; ++u) {
        const float z = fr.observed.at(u, v);
        if (z > 0 && z < kBackgroundDepth) {
          box.u0 = std::min(box.u0, u), box.u1 = std::max(box.u1, u);
          box.v0 = std::min(box.v0, v), box.v1 = std::max(box.v1, v);
        }
      }
    if (box.empty()) box = {};
    observed_bounds_.push_back(box);
  }
}

Eigen::VectorXd LiftedEnergy::lower_bounds() const {
  Eigen::VectorXd lo(num_parameters());
  for (int f = 0; f < num_frames(); ++f) lo.segment<kPoseDims>(f * kPoseDims) = lower_;
  if (shape_dims() > 0) {
    lo.tail(shape_dims()).setConstant(-options_.beta_sd_limit);
    lo[num_frames() * kPoseDims] = options_.beta1_min;
  }
  return lo;
}

Eigen::VectorXd LiftedEnergy::upper_bounds() const {
  Eigen::VectorXd hi(num_parameters());
  for (int f = 0; f < num_frames(); ++f) hi.segment<kPoseDims>(f * kPoseDims) = upper_;
  if (shape_dims() > 0) {
    hi.tail(shape_dims()).setConstant(options_.beta_sd_limit);
    hi[num_frames() * kPoseDims] = options_.beta1_max;
  }
  return hi;
}

Eigen::VectorXd LiftedEnergy::pack(std::span<const Pose> poses, const Eigen::VectorXd& beta) const {
  Eigen::VectorXd x(num_parameters());
  for (int f = 0; f < num_frames(); ++f) x.segment<kPoseDims>(f * kPoseDims) = poses[f];
  if (shape_dims() > 0) x.tail(shape_dims()) = beta;
  return x;
}

Pose LiftedEnergy::pose(const Eigen::VectorXd& x, int f) const {
  return x.segment<kPoseDims>(f * kPoseDims);
}

Eigen::VectorXd LiftedEnergy::beta(const Eigen::VectorXd& x) const {
  return shape_dims() > 0 ? Eigen::VectorXd(x.tail(shape_dims())) : fixed_shape_;
}

double LiftedEnergy::evaluate(const Eigen::VectorXd& x) {
  double total = 0;
  for (const auto& e : frame_energies(x)) total += e.golden + e.prior;
  return total;
}

std::vector<LiftedEnergy::FrameEnergy> LiftedEnergy::frame_energies(const Eigen::VectorXd& x) {
  const int F = num_frames();
  const int m = model_.num_vertices();
  thetas_.resize(F);
  for (int f = 0; f < F; ++f) thetas_[f] = pose(x, f);
  const Eigen::VectorXd b = beta(x);
  if (static_cast<int>(meshes_.size()) < F) meshes_.resize(F, Eigen::Matrix3Xf(3, m));
  mesh_ptrs_.resize(F);
  for (int f = 0; f < F; ++f) mesh_ptrs_[f] = meshes_[f].data();
  model_.upsilon_batch(std::span(thetas_.data(), F), std::span(&b, 1), mesh_ptrs_, upsilon_batch_);
  depth_.resize(size_t(F) * tile_pixels_);
  depth_ptrs_.resize(F);
  std::vector<Intrinsics> cams(F);
  for (int f = 0; f < F; ++f) {
    depth_ptrs_[f] = depth_.data() + size_t(f) * tile_pixels_;
    cams[f] = frames_[f].camera;
  }
  std::vector<const float*> in(mesh_ptrs_.begin(), mesh_ptrs_.end());
  renderer_.render(in, cams, depth_ptrs_, {}, render_ws_[0]);
  tiles_rendered_ += F;
  std::vector<FrameEnergy> out(F);
  for (int f = 0; f < F; ++f) {
    out[f].golden = golden_energy(frames_[f].observed.depth.data(), depth_ptrs_[f], tile_pixels_,
                                  options_.golden);
    out[f].prior = options_.prior_weight * prior_.energy(thetas_[f]);
  }
  return out;
}

std::pair<double, double> central_difference_points(double value, double step, double min,
                                                    double max) {
  double a = value - step / 2, c = value + step / 2;
  if (c > max) c = max, a = std::max(min, max - step);
  if (a < min) a = min, c = std::min(max, min + step);
  return {a, c};
}

void LiftedEnergy::stencil(const Pose& theta, const Eigen::VectorXd& b) {
  const int K = shape_dims();
  const int cols = kPoseDims + K;
  thetas_.assign(2 * cols + 1, theta);
  betas_.assign(2 * cols + 1, b);
  widths_.resize(cols);
  const Eigen::VectorXd lo = lower_bounds(), hi = upper_bounds();
  const auto& params = pose_params();
  for (int k = 0; k < cols; ++k) {
    const bool shape = k >= kPoseDims;
    const double v = shape ? b[k - kPoseDims] : theta[k];
    const double eps = shape ? options_.shape_steps[k - kPoseDims] : params[k].fd_step;
    const double pmin = shape ? lo[num_frames() * kPoseDims + k - kPoseDims] : params[k].min;
    const double pmax = shape ? hi[num_frames() * kPoseDims + k - kPoseDims] : params[k].max;
    const auto [a, c] = central_difference_points(v, eps, pmin, pmax);
    widths_[k] = c - a;
    if (shape) {
      betas_[1 + 2 * k][k - kPoseDims] = a;
      betas_[2 + 2 * k][k - kPoseDims] = c;
    } else {
      thetas_[1 + 2 * k][k] = a;
      thetas_[2 + 2 * k][k] = c;
    }
  }
}

double LiftedEnergy::linearize(const Eigen::VectorXd& x, BlockArrowNormalEquations& neq) {
  const int K = shape_dims();
  const int cols = kPoseDims + K;
  const int n_tiles = 2 * cols + 1;
  const int m = model_.num_vertices();
  const int P = tile_pixels_;
  const float scale = 1.0f / std::sqrt(static_cast<float>(P));  // E_gold = (1/WH) Σ r²
  const float trunc = static_cast<float>(options_.golden.truncation);
  const Eigen::VectorXd b = beta(x);
  if (static_cast<int>(meshes_.size()) < n_tiles) meshes_.resize(n_tiles, Eigen::Matrix3Xf(3, m));
  mesh_ptrs_.resize(n_tiles);
  for (int i = 0; i < n_tiles; ++i) mesh_ptrs_[i] = meshes_[i].data();
  depth_.resize(size_t(n_tiles) * P);
  residual_.resize(size_t(n_tiles) * P);
  depth_ptrs_.resize(n_tiles);
  for (int i = 0; i < n_tiles; ++i) depth_ptrs_[i] = depth_.data() + size_t(i) * P;
  active_.resize(P);
  hit_bounds_.resize(n_tiles);
  const int W = renderer_.tile_width();
  background_row_.assign(W, kBackgroundDepth);
  meshes_in_.resize(n_tiles);
  double total = 0;
  const double sqrt_lambda = std::sqrt(options_.prior_weight);
  for (int f = 0; f < num_frames(); ++f) {
    const Pose theta = pose(x, f);
    stencil(theta, b);
    const Intrinsics& cam = frames_[f].camera;
    const float* obs = frames_[f].observed.depth.data();
    const float* r0 = residual_.data();
    // One parallel region per frame: each thread poses, renders and scores whole tiles with its
    // own workspaces, then the threads mark informative pixels over disjoint pixel ranges.
    // All 2(P + K) + 1 meshes of the frame: posed in parallel, then drawn by one tiled render
    // call (parallel over tiles).
    model_.upsilon_batch(
        thetas_,
        K > 0 ? std::span<const Eigen::VectorXd>(betas_) : std::span<const Eigen::VectorXd>(&b, 1),
        mesh_ptrs_, upsilon_batch_);
    for (int i = 0; i < n_tiles; ++i) meshes_in_[i] = mesh_ptrs_[i];
    renderer_.render(meshes_in_, std::span(&cam, 1), depth_ptrs_, {}, render_ws_[0], hit_bounds_,
                     /*hit_bounds_only=*/true);
#pragma omp parallel
    {
      // Outside the observed hand's box and every tile's hit box all residuals are 0
      // (background against background): only this region of interest is scored.
#pragma omp single
      {
        roi_ = observed_bounds_[f];
        for (int i = 0; i < n_tiles; ++i) {
          const auto& h = hit_bounds_[i];
          if (h.empty()) continue;
          if (roi_.empty()) {
            roi_ = h;
            continue;
          }
          roi_.u0 = std::min(roi_.u0, h.u0), roi_.u1 = std::max(roi_.u1, h.u1);
          roi_.v0 = std::min(roi_.v0, h.v0), roi_.v1 = std::max(roi_.v1, h.v1);
        }
      }
      const int u0 = roi_.u0, len = roi_.u1 - roi_.u0 + 1;
      // Signed truncated residuals: the same energy as eq. (5) (r² = min(τ, e²)), but a
      // central difference across the fit (e changing sign) keeps its slope.
#pragma omp for schedule(dynamic)
      for (int i = 0; i < n_tiles; ++i) {
        // The renderer wrote only inside this tile's hit box: elsewhere the model is absent.
        const auto& h = hit_bounds_[i];
        float* res = residual_.data() + size_t(i) * P;
        for (int v = roi_.v0; v <= roi_.v1; ++v) {
          const size_t o = size_t(v) * W;
          const bool row_hit = !h.empty() && v >= h.v0 && v <= h.v1;
          const int a = row_hit ? std::max(h.u0, u0) : u0 + len;  // [u0, a) background
          const int c = row_hit ? std::min(h.u1, u0 + len - 1) + 1 : u0 + len;  // [a, c) drawn
          if (a > u0)
            golden_residuals_signed(obs + o + u0, background_row_.data(), a - u0, trunc,
                                    res + o + u0);
          if (c > a)
            golden_residuals_signed(obs + o + a, depth_ptrs_[i] + o + a, c - a, trunc, res + o + a);
          if (u0 + len > c)
            golden_residuals_signed(obs + o + c, background_row_.data(), u0 + len - c, trunc,
                                    res + o + c);
        }
      }
      // Pixel rows: only pixels where the residual or one of its differences is non-zero carry
      // information (mostly the hand and its surroundings).
#pragma omp for schedule(static)
      for (int v = roi_.v0; v <= roi_.v1; ++v) {
        const size_t o = size_t(v) * W + u0;
        float* act = active_.data() + o;
        for (int p = 0; p < len; ++p) act[p] = r0[o + p];
        for (int k = 0; k < cols; ++k) {
          const float* lo = residual_.data() + size_t(1 + 2 * k) * P + o;
          const float* hi = residual_.data() + size_t(2 + 2 * k) * P + o;
          for (int p = 0; p < len; ++p) act[p] = (act[p] != 0.0f || lo[p] != hi[p]) ? 1.0f : 0.0f;
        }
      }
    }
    tiles_rendered_ += n_tiles;
    rows_.clear();
    if (!roi_.empty())
      for (int v = roi_.v0; v <= roi_.v1; ++v)
        for (int u = roi_.u0; u <= roi_.u1; ++u)
          if (active_[size_t(v) * W + u] != 0.0f) rows_.push_back(v * W + u);
    const int rows = static_cast<int>(rows_.size());
    jacobian_.resize(rows, cols);
    pixel_residual_.resize(rows);
    for (int i = 0; i < rows; ++i) pixel_residual_[i] = r0[rows_[i]] * scale;
#pragma omp parallel for schedule(static)
    for (int k = 0; k < cols; ++k) {
      const float* lo = residual_.data() + size_t(1 + 2 * k) * P;
      const float* hi = residual_.data() + size_t(2 + 2 * k) * P;
      const float s = scale / static_cast<float>(widths_[k]);
      for (int i = 0; i < rows; ++i) jacobian_(i, k) = (hi[rows_[i]] - lo[rows_[i]]) * s;
    }
    neq.add_rows(f, jacobian_, pixel_residual_);
    double frame_energy = 0;
    for (int p = 0; p < rows; ++p) frame_energy += double(pixel_residual_[p]) * pixel_residual_[p];
    // Pose prior rows: sqrt(λ) Lᵀ (θ_a − μ), Jacobian sqrt(λ) Lᵀ on the articulation columns.
    if (options_.prior_weight > 0) {
      Eigen::MatrixXd Jp = Eigen::MatrixXd::Zero(kArticulationDims, kPoseDims);
      Jp.rightCols<kArticulationDims>() = sqrt_lambda * prior_.sqrt_information();
      const Eigen::VectorXd rp = sqrt_lambda * prior_.residuals(theta);
      neq.add_pose_only_rows(f, Jp, rp);
      frame_energy += rp.squaredNorm();
    }
    total += frame_energy;
  }
  return total;
}

DepthImage LiftedEnergy::render_frame(const Eigen::VectorXd& x, int f) const {
  return renderer_.render(model_.upsilon(pose(x, f), beta(x)), frames_[f].camera);
}

}  // namespace glove
