#include "calibrate/lifted_energy.h"

#include <algorithm>
#include <cmath>

#include <omp.h>

#include <Eigen/Geometry>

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
  // linearize() leaves the prior out for λ <= 0 while evaluate() adds λ E_prior: the two would
  // disagree, and a NaN λ would reject every step instead of failing.
  if (!(std::isfinite(options.prior_weight) && options.prior_weight >= 0))
    throw Error("calibration", "the prior weight lambda must be a finite number >= 0, got " +
                                   std::to_string(options.prior_weight));
  if (renderer.num_triangles() != model.triangles().cols())
    throw Error("calibration", "the renderer does not draw the model's triangles");
  // Steps of 0, negative or NaN would leave the shape unfitted without a word.
  const auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(options.golden.truncation))
    throw Error("calibration", "the truncation √τ must be a positive number of metres, got " +
                                   std::to_string(options.golden.truncation));
  if (!positive(options.step_scale))
    throw Error("calibration",
                "step_scale must be a positive number, got " + std::to_string(options.step_scale));
  for (int k = 0; k < model.num_shape_params(); ++k)
    if (!positive(options.shape_steps[k]))
      throw Error("calibration", "shape_steps[" + std::to_string(k) +
                                     "] must be a positive number, got " +
                                     std::to_string(options.shape_steps[k]));
  // beta1_min = beta1_max pins the scale (a zero column), which is allowed.
  if (!(options.beta1_min > 0 && options.beta1_min <= options.beta1_max &&
        std::isfinite(options.beta1_max) && positive(options.beta_sd_limit) &&
        positive(options.local_sd_limit)))
    throw Error("calibration",
                "the shape box needs 0 < beta1_min <= beta1_max (finite) and positive SD limits");
  for (int d = 0; d < kDigits; ++d) {
    const std::vector<int>& moving = model.triangles_moved_by_digit(d);
    std::vector<int> still;
    for (int t = 0, j = 0; t < renderer.num_triangles(); ++t) {
      if (j < int(moving.size()) && moving[j] == t) {
        ++j;
        continue;
      }
      still.push_back(t);
    }
    moving_triangles_[d] = renderer.subset(moving);
    still_triangles_[d] = renderer.subset(still);
  }
  for (const auto& fr : frames) {
    if (fr.observed.width != renderer.tile_width() || fr.observed.height != renderer.tile_height())
      throw Error(fr.name, "observed tile is " + std::to_string(fr.observed.width) + "x" +
                               std::to_string(fr.observed.height) + ", the renderer draws " +
                               std::to_string(renderer.tile_width()) + "x" +
                               std::to_string(renderer.tile_height()));
    if (fr.camera.width != fr.observed.width || fr.camera.height != fr.observed.height)
      throw Error(fr.name, "tile camera size differs from the observed tile");
    check_intrinsics(fr.camera, fr.name + " (tile camera)");
    check_depth_image(fr.observed, fr.camera.width, fr.camera.height, fr.name + " (observed tile)");
    // Box of the observed pixels an absent model is charged for: the hand's, and any beyond the
    // background's depth (neither hand nor free space: golden_energy() charges them τ, so
    // linearize(), which scores only this box and the model's, must see them too).
    TileRenderer::Workspace::HitBounds box;
    box.u0 = fr.observed.width, box.v0 = fr.observed.height;
    bool hand = false;
    for (int v = 0; v < fr.observed.height; ++v)
      for (int u = 0; u < fr.observed.width; ++u) {
        const float z = fr.observed.at(u, v);
        if (z > 0 && z != kBackgroundDepth) {
          box.u0 = std::min(box.u0, u), box.u1 = std::max(box.u1, u);
          box.v0 = std::min(box.v0, v), box.v1 = std::max(box.v1, v);
          hand = hand || z < kBackgroundDepth;
        }
      }
    if (!hand)
      throw Error(fr.name,
                  "the observed tile has no hand pixel (a depth > 0 in front of the "
                  "background): nothing to fit");
    observed_bounds_.push_back(box);
  }
}

Eigen::VectorXd LiftedEnergy::lower_bounds() const {
  Eigen::VectorXd lo(num_parameters());
  for (int f = 0; f < num_frames(); ++f) lo.segment<kPoseDims>(f * kPoseDims) = lower_;
  if (shape_dims() > 0) {
    lo.tail(shape_dims()).setConstant(-options_.beta_sd_limit);
    for (int k = kGlobalShapeDims; k < shape_dims(); ++k)
      lo[num_frames() * kPoseDims + k] = -options_.local_sd_limit;
    lo[num_frames() * kPoseDims] = options_.beta1_min;
  }
  return lo;
}

Eigen::VectorXd LiftedEnergy::upper_bounds() const {
  Eigen::VectorXd hi(num_parameters());
  for (int f = 0; f < num_frames(); ++f) hi.segment<kPoseDims>(f * kPoseDims) = upper_;
  if (shape_dims() > 0) {
    hi.tail(shape_dims()).setConstant(options_.beta_sd_limit);
    for (int k = kGlobalShapeDims; k < shape_dims(); ++k)
      hi[num_frames() * kPoseDims + k] = options_.local_sd_limit;
    hi[num_frames() * kPoseDims] = options_.beta1_max;
  }
  return hi;
}

void LiftedEnergy::check_x(const Eigen::VectorXd& x) const {
  if (x.size() != num_parameters())
    throw Error("calibration", "the parameter vector has " + std::to_string(x.size()) +
                                   " entries, the problem " + std::to_string(num_parameters()) +
                                   " (28 per frame and K)");
}

Eigen::VectorXd LiftedEnergy::pack(std::span<const Pose> poses, const Eigen::VectorXd& beta) const {
  if (static_cast<int>(poses.size()) != num_frames())
    throw Error("calibration", std::to_string(poses.size()) + " poses for " +
                                   std::to_string(num_frames()) + " frames");
  if (shape_dims() > 0 && beta.size() != shape_dims())
    throw Error("calibration", "beta has " + std::to_string(beta.size()) +
                                   " entries, K = " + std::to_string(shape_dims()));
  Eigen::VectorXd x(num_parameters());
  for (int f = 0; f < num_frames(); ++f) x.segment<kPoseDims>(f * kPoseDims) = poses[f];
  if (shape_dims() > 0) x.tail(shape_dims()) = beta;
  return x;
}

Pose LiftedEnergy::pose(const Eigen::VectorXd& x, int f) const {
  check_x(x);
  if (f < 0 || f >= num_frames())
    throw Error("calibration", "frame index " + std::to_string(f) + " is not in 0.." +
                                   std::to_string(num_frames() - 1));
  return x.segment<kPoseDims>(f * kPoseDims);
}

Eigen::VectorXd LiftedEnergy::beta(const Eigen::VectorXd& x) const {
  check_x(x);
  return shape_dims() > 0 ? Eigen::VectorXd(x.tail(shape_dims())) : fixed_shape_;
}

Eigen::VectorXd LiftedEnergy::retract(const Eigen::VectorXd& x, const Eigen::VectorXd& step) const {
  Eigen::VectorXd out = x + step;
  if (!options_.rotation_increments) return out;
  for (int f = 0; f < num_frames(); ++f) {
    const int r = f * kPoseDims + kRotX;
    const Eigen::Vector3d omega = step.segment<3>(r);
    const double turn = omega.norm();
    if (!(turn > 0)) {
      out.segment<3>(r) = x.segment<3>(r);
      continue;
    }
    const Eigen::Matrix3d R = global_rotation(pose(x, f)) * Eigen::AngleAxisd(turn, omega / turn);
    out.segment<3>(r) = global_rotation_angles_near(R, x.segment<3>(r));
  }
  return out;
}

double LiftedEnergy::evaluate(const Eigen::VectorXd& x) {
  double total = 0;
  for (const auto& e : frame_energies(x)) total += e.golden + e.prior;
  return total;
}

std::vector<LiftedEnergy::FrameEnergy> LiftedEnergy::frame_energies(const Eigen::VectorXd& x) {
  check_x(x);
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
  std::vector<FrameEnergy> out(F);
  // Each frame is scored by the thread that drew it, while its tile is in cache; each energy is
  // its own sum, so the results are the serial ones to the last bit.
  const GoldenEnergy golden(options_.golden);
  const auto score_frame = [&](int f) {
    out[f].golden = golden(frames_[f].observed.depth.data(), depth_ptrs_[f], tile_pixels_);
    out[f].prior = options_.prior_weight * prior_.energy(thetas_[f]);
  };
  renderer_.render(in, cams, depth_ptrs_, {}, render_ws_[0], {}, false, {}, score_frame);
  tiles_rendered_ += F;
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
  // Only the rotation-increment columns need R (computed once per frame, not per column).
  const Eigen::Matrix3d R =
      options_.rotation_increments ? global_rotation(theta) : Eigen::Matrix3d::Identity();
  const Eigen::Vector3d angles = theta.segment<3>(kRotX);
  for (int k = 0; k < cols; ++k) {
    const bool shape = k >= kPoseDims;
    if (options_.rotation_increments && k >= kRotX && k <= kRotZ) {
      // A turn of ±ε/2 about the hand's own axis k - kRotX: unbounded, so always centred.
      const double eps = options_.step_scale * params[k].fd_step;
      const Eigen::Vector3d axis = Eigen::Vector3d::Unit(k - kRotX);
      for (int side = 0; side < 2; ++side) {
        const Eigen::Matrix3d Rs = R * Eigen::AngleAxisd((side ? 0.5 : -0.5) * eps, axis);
        thetas_[1 + side + 2 * k].segment<3>(kRotX) = global_rotation_angles_near(Rs, angles);
      }
      widths_[k] = eps;
      continue;
    }
    const double v = shape ? b[k - kPoseDims] : theta[k];
    const double eps =
        options_.step_scale * (shape ? options_.shape_steps[k - kPoseDims] : params[k].fd_step);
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

namespace {

// Digit whose parameters column k of the stencil moves, or -1 (global, wrist, shape columns).
int column_digit(int k) {
  return k >= kFirstDigitParam && k < kPoseDims ? (k - kFirstDigitParam) / 4 : -1;
}

// out[0, len) = min(out, tile) over the part of row v, columns [u0, u0 + len), inside the tile's
// hit box h; the tile means kBackgroundDepth outside h (it was drawn with hit_bounds_only).
void overlay_row(const float* tile, const TileRenderer::Workspace::HitBounds& h, int W, int v,
                 int u0, int len, float* out) {
  if (h.empty() || v < h.v0 || v > h.v1) return;
  const int a = std::max(h.u0, u0), c = std::min(h.u1, u0 + len - 1);
  const float* row = tile + size_t(v) * W;
  for (int u = a; u <= c; ++u) out[u - u0] = std::min(out[u - u0], row[u]);
}

}  // namespace

double LiftedEnergy::linearize(const Eigen::VectorXd& x, BlockArrowNormalEquations& neq) {
  check_x(x);
  const int K = shape_dims();
  const int cols = kPoseDims + K;
  const int n_stencil = 2 * cols + 1;
  // The stencil's tiles, then per digit the triangles its parameters do not move, drawn once
  // from the centre mesh: a digit column's tile is only the moving triangles, and its depth is
  // the per-pixel minimum of the two (exactly the full render, at a fraction of the cost).
  const int n_tiles = n_stencil + kDigits;
  const int m = model_.num_vertices();
  const int P = tile_pixels_;
  const int W = renderer_.tile_width();
  const float scale = 1.0f / std::sqrt(static_cast<float>(P));  // E_gold = (1/WH) Σ r²
  const float trunc = static_cast<float>(options_.golden.truncation);
  const Eigen::VectorXd b = beta(x);
  if (static_cast<int>(meshes_.size()) < n_stencil)
    meshes_.resize(n_stencil, Eigen::Matrix3Xf(3, m));
  mesh_ptrs_.resize(n_stencil);
  for (int i = 0; i < n_stencil; ++i) mesh_ptrs_[i] = meshes_[i].data();
  depth_.resize(size_t(n_tiles) * P);
  depth_ptrs_.resize(n_tiles);
  for (int i = 0; i < n_tiles; ++i) depth_ptrs_[i] = depth_.data() + size_t(i) * P;
  hit_bounds_.resize(n_tiles);
  meshes_in_.resize(n_tiles);
  tile_subsets_.assign(n_tiles, nullptr);
  base_tile_.assign(n_stencil, -1);
  stencil_digits_.assign(n_stencil, -1);
  for (int k = 0; k < cols; ++k) {
    const int d = column_digit(k);
    if (d < 0) continue;
    for (int side = 1; side <= 2; ++side) {
      tile_subsets_[side + 2 * k] = &moving_triangles_[d];
      base_tile_[side + 2 * k] = n_stencil + d;
      stencil_digits_[side + 2 * k] = d;
    }
  }
  for (int d = 0; d < kDigits; ++d) tile_subsets_[n_stencil + d] = &still_triangles_[d];
  double total = 0;
  const double sqrt_lambda = std::sqrt(options_.prior_weight);
  for (int f = 0; f < num_frames(); ++f) {
    const Pose theta = pose(x, f);
    stencil(theta, b);
    const Intrinsics& cam = frames_[f].camera;
    const float* obs = frames_[f].observed.depth.data();
    // All 2(P + K) + 1 meshes of the frame posed in parallel, then drawn by one tiled render
    // call (parallel over tiles).
    // A digit column's meshes are needed only where its tile draws them: the moving triangles.
    model_.upsilon_stencil(
        theta, b, thetas_,
        K > 0 ? std::span<const Eigen::VectorXd>(betas_) : std::span<const Eigen::VectorXd>(&b, 1),
        stencil_digits_, mesh_ptrs_, upsilon_batch_);
    for (int i = 0; i < n_tiles; ++i) meshes_in_[i] = mesh_ptrs_[i < n_stencil ? i : 0];
    renderer_.render(meshes_in_, std::span(&cam, 1), depth_ptrs_, {}, render_ws_[0], hit_bounds_,
                     /*hit_bounds_only=*/true, tile_subsets_);
    tiles_rendered_ += n_stencil;
    // Outside the observed box (the pixels an absent model is charged for) and every tile's hit
    // box all residuals are 0 (background against background): only this region is scored.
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
    // Where a column's two ends can differ: a digit column's ends are the same still part under
    // their own moving triangles, so outside the union of those two hit boxes they are equal to
    // the bit and the difference is exactly 0; any other column draws the whole hand.
    column_box_.assign(cols, roi_);
    for (int k = 0; k < cols; ++k) {
      if (column_digit(k) < 0) continue;
      const auto &lo = hit_bounds_[1 + 2 * k], &hi = hit_bounds_[2 + 2 * k];
      auto& box = column_box_[k];
      box = {};  // empty
      for (const auto* h : {&lo, &hi}) {
        if (h->empty()) continue;
        if (box.empty()) {
          box = *h;
          continue;
        }
        box.u0 = std::min(box.u0, h->u0), box.u1 = std::max(box.u1, h->u1);
        box.v0 = std::min(box.v0, h->v0), box.v1 = std::max(box.v1, h->v1);
      }
    }
    rows_.clear();
    if (!roi_.empty()) {
      const int u0 = roi_.u0, len = roi_.u1 - roi_.u0 + 1, height = roi_.v1 - roi_.v0 + 1;
      const size_t n_roi = size_t(len) * height;
      roi_residual_.resize(n_roi);
      roi_active_.resize(n_roi);
      roi_difference_.resize(n_roi * cols);
      // One pass over the region: each tile's depth row (its drawn box, background
      // elsewhere, the digit's still part under it), the signed truncated residuals (the same
      // energy as eq. (5), r² = min(τ, e²), but a central difference across the fit keeps its
      // slope), the central differences of eq. (12) per column, and whether the pixel carries
      // information (its residual or a difference is non-zero).
      if (static_cast<int>(row_scratch_.size()) < omp_get_max_threads())
        row_scratch_.resize(omp_get_max_threads());
#pragma omp parallel
      {
        std::vector<float>& scratch = row_scratch_[omp_get_thread_num()];
        if (scratch.size() < 4 * size_t(len)) scratch.resize(4 * size_t(len));
        float* d_lo = scratch.data();
        float* d_hi = d_lo + len;
        float* r_lo = d_hi + len;
        float* r_hi = r_lo + len;
        // Tile i's depth on row v, columns [ua, ua + n).
        auto tile_row = [&](int i, int v, int ua, int n, float* out) {
          std::fill(out, out + n, kBackgroundDepth);
          overlay_row(depth_ptrs_[i], hit_bounds_[i], W, v, ua, n, out);
          if (i < n_stencil && base_tile_[i] >= 0)
            overlay_row(depth_ptrs_[base_tile_[i]], hit_bounds_[base_tile_[i]], W, v, ua, n, out);
        };
        // Each thread takes a block of rows and goes through it tile by tile: a tile's rows are
        // then read one after another at a fixed stride (a few tiles in cache at a time), where
        // a row-by-row pass reads a row of every tile, some hundred streams. The order changes
        // no value: each pixel's residuals and differences are its own.
        const int threads = omp_get_num_threads(), t = omp_get_thread_num();
        const int block_rows = roi_.v1 - roi_.v0 + 1;
        const int va = roi_.v0 + block_rows * t / threads;
        const int vb = roi_.v0 + block_rows * (t + 1) / threads;  // rows [va, vb)
        for (int v = va; v < vb; ++v) {
          const size_t idx = size_t(v - roi_.v0) * len;
          const float* o = obs + size_t(v) * W + u0;
          float* r0 = roi_residual_.data() + idx;
          std::uint8_t* act = roi_active_.data() + idx;
          tile_row(0, v, u0, len, d_lo);
          golden_residuals_signed(o, d_lo, len, trunc, r0);
          for (int p = 0; p < len; ++p) act[p] = r0[p] != 0.0f;
        }
        for (int k = 0; k < cols; ++k) {
          // A parameter whose box has no width (β_1 pinned by beta1_min = beta1_max) has no
          // derivative: a zero column, not 0 · ∞.
          const float s = widths_[k] > 0 ? scale / static_cast<float>(widths_[k]) : 0.0f;
          const auto& box = column_box_[k];
          const int a = std::max(box.u0, u0), c = std::min(box.u1, u0 + len - 1);
          for (int v = va; v < vb; ++v) {
            const size_t idx = size_t(v - roi_.v0) * len;
            float* dk = roi_difference_.data() + size_t(k) * n_roi + idx;
            if (box.empty() || v < box.v0 || v > box.v1 || a > c) {
              std::fill(dk, dk + len, 0.0f);
              continue;
            }
            const float* o = obs + size_t(v) * W + u0;
            std::uint8_t* act = roi_active_.data() + idx;
            const int n = c - a + 1, off = a - u0;
            std::fill(dk, dk + off, 0.0f);
            std::fill(dk + off + n, dk + len, 0.0f);
            tile_row(1 + 2 * k, v, a, n, d_lo);
            tile_row(2 + 2 * k, v, a, n, d_hi);
            golden_residuals_signed(o + off, d_lo, n, trunc, r_lo);
            golden_residuals_signed(o + off, d_hi, n, trunc, r_hi);
            for (int p = 0; p < n; ++p) {
              // The signed difference, also where both ends are saturated from opposite sides
              // (the model > √τ in front at one, missing at the other) and ρ has no slope: see
              // docs/calibrate.md for why (measured).
              const float d = r_hi[p] - r_lo[p];
              dk[off + p] = d * s;
              act[off + p] |= d != 0.0f;
            }
          }
        }
      }
      for (size_t i = 0; i < n_roi; ++i)
        if (roi_active_[i]) rows_.push_back(static_cast<int>(i));
    }
    const int rows = static_cast<int>(rows_.size());
    jacobian_.resize(rows, cols);
    pixel_residual_.resize(rows);
    for (int i = 0; i < rows; ++i) pixel_residual_[i] = roi_residual_[rows_[i]] * scale;
    const size_t n_roi = roi_residual_.size();
#pragma omp parallel for schedule(static)
    for (int k = 0; k < cols; ++k) {
      const float* dk = roi_difference_.data() + size_t(k) * n_roi;
      float* jk = jacobian_.col(k).data();
      for (int i = 0; i < rows; ++i) jk[i] = dk[rows_[i]];
    }
    neq.add_rows(f, jacobian_, pixel_residual_);
    // From the unscaled residuals, squared in double and divided by WH, as golden_energy() does:
    // the solver compares this E(x) with evaluate()'s, and the float 1/√(WH) is exact only when
    // WH is a power of four.
    double golden = 0;
    for (int p = 0; p < rows; ++p) {
      const double r = roi_residual_[rows_[p]];
      golden += r * r;
    }
    double frame_energy = golden / P;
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
