#pragma once
// The lifted energy of paper eq. (8) as a LeastSquaresProblem over x = [θ_1; …; θ_F; β]:
//   E'(Θ, β) = Σ_f E_gold(θ_f, β; I_f) + λ_prior E_prior(θ_f),
// with the golden-energy Jacobian from central differences with large fixed steps (eq. 12,
// Table 1): all 2(28 + K) perturbed meshes of a frame, and the unperturbed one, are drawn by one
// tiled render call. See docs/calibrate.md.
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "energy/golden_energy.h"
#include "energy/pose_prior.h"
#include "model/hand_model.h"
#include "render/tile_renderer.h"
#include "solve/levenberg_marquardt.h"

namespace glove {

// One depth frame as the energy sees it: a W x H observed tile and the tile's camera.
struct CalibrationFrame {
  std::string name;
  Intrinsics camera;    // tile intrinsics (see tile_intrinsics)
  DepthImage observed;  // W x H, conventions of render/depth_image.h
  Pose initial_pose;    // where the optimization starts for this frame
};

struct LiftedEnergyOptions {
  GoldenEnergyOptions golden;  // √τ = 10 cm (paper Sec. 8)
  // λ_prior of eq. (8). E_gold is a per-pixel mean of squared metres and E_prior a squared
  // Mahalanobis distance. What matters is curvature: a visible finger moved 10° changes ~500
  // pixels by ~1 cm, ~1e-6 in E_gold, while the prior changes by λ·(10°/σ)² with σ ≈ 20-35°,
  // ~1e-8 at λ = 1e-7. So the image decides visible joints and the prior occluded ones (Sec. 6).
  double prior_weight = 1e-7;
  // Central-difference widths for β_k. β_1 (scale): 0.04, which moves a fingertip ~7.5 mm, like
  // the 10 mm translation step; β_2..β_5 are in population SDs: 1 SD moves surfaces by up to
  // 4.4-4.7 mm (β_2, β_3) and 1.5-1.7 mm (β_4, β_5); the local thickness components (K > 5) in
  // SDs as well, 1 SD moving one bone's flesh by up to ~1.5 mm.
  std::array<double, kMaxShapeDims> shape_steps = [] {
    std::array<double, kMaxShapeDims> s{};
    s.fill(1.0);
    s[0] = 0.04;
    return s;
  }();
  // Box for β: scale within ±50 %, β_2..β_5 within ±4 SD, the local components (K > 5) within
  // ±2 SD: one bone's flesh free on its own fits the sensor's edge as readily as the hand, so it
  // is held to the population's 95 % (docs/model.md).
  double beta1_min = 0.5, beta1_max = 1.5, beta_sd_limit = 4.0, local_sd_limit = 2.0;
  bool optimize_shape = true;  // false: poses only (β held at its initial value)
  // Multiplies every central-difference width (the pose's Table 1 steps and shape_steps): 1 is
  // the paper's; CalibrationOptions::step_scales runs finer ones after it.
  double step_scale = 1.0;
  // How the Jacobian sees the global rotation. false (the paper's): central differences of the
  // three Euler angles of R = Rz Ry Rx. Palm or back towards the camera puts the template's
  // volar axis on the view axis, which is ry = ±90°, the angles' singularity: there rx and rz
  // turn the hand about the same axis and one tilt has no angle of its own (docs/calibrate.md).
  // true: the columns are turns of the hand about its own x, y, z axes, R · Rot(e_k, ±ε_k/2),
  // with the same Table 1 widths, and a step composes R · exp([ω]×) (retract()), so no pose is
  // singular. Poses are stored as Euler angles either way.
  bool rotation_increments = false;
};

// The two points of a central difference of width `step` around `value`, both inside
// [min, max]: near a limit the pair slides inwards keeping its width (so the renderer never
// draws an impossible pose); if the box is narrower than the step, the pair spans the box.
std::pair<double, double> central_difference_points(double value, double step, double min,
                                                    double max);

class LiftedEnergy : public LeastSquaresProblem {
 public:
  // model, renderer, frames and prior must outlive this object. The renderer's tiles must be
  // the frames' size. Throws glove::Error naming the frame when its tile camera is unusable
  // (check_intrinsics) or its observed tile is not W x H finite depths >= 0
  // (check_depth_image).
  // Also throws for options that would fit nothing (a truncation, step_scale or shape step that
  // is not a positive number, an empty shape box) and for a tile without a hand pixel. The
  // methods taking x throw unless it has num_parameters() entries.
  LiftedEnergy(const HandModel& model, const TileRenderer& renderer,
               std::span<const CalibrationFrame> frames, const PosePrior& prior,
               const LiftedEnergyOptions& options = {});

  int num_frames() const override { return static_cast<int>(frames_.size()); }
  int pose_dims() const override { return kPoseDims; }
  int shape_dims() const override {
    return options_.optimize_shape ? model_.num_shape_params() : 0;
  }
  Eigen::VectorXd lower_bounds() const override;
  Eigen::VectorXd upper_bounds() const override;
  double evaluate(const Eigen::VectorXd& x) override;
  double linearize(const Eigen::VectorXd& x, BlockArrowNormalEquations& neq) override;
  // x + step, but with rotation_increments each frame's rotation part is a turn about the hand's
  // own axes, composed with its rotation.
  Eigen::VectorXd retract(const Eigen::VectorXd& x, const Eigen::VectorXd& step) const override;

  // x from poses and β, and back. When the shape is not optimized, β is `fixed_shape`.
  Eigen::VectorXd pack(std::span<const Pose> poses, const Eigen::VectorXd& beta) const;
  Pose pose(const Eigen::VectorXd& x, int f) const;
  Eigen::VectorXd beta(const Eigen::VectorXd& x) const;
  void set_fixed_shape(const Eigen::VectorXd& beta) { fixed_shape_ = beta; }

  // Per-frame parts of E' at x: golden energy and λ·prior.
  struct FrameEnergy {
    double golden = 0;
    double prior = 0;
  };
  std::vector<FrameEnergy> frame_energies(const Eigen::VectorXd& x);
  // The rendered tile of frame f at x.
  DepthImage render_frame(const Eigen::VectorXd& x, int f) const;

  // Counters for benchmarks.
  long long tiles_rendered() const { return tiles_rendered_; }

 private:
  void check_x(const Eigen::VectorXd& x) const;  // throws unless x has num_parameters() entries
  // The 2(P + K) + 1 parameter vectors of one frame's central differences, box-respecting.
  void stencil(const Pose& theta, const Eigen::VectorXd& beta);

  const HandModel& model_;
  const TileRenderer& renderer_;
  std::span<const CalibrationFrame> frames_;
  const PosePrior& prior_;
  LiftedEnergyOptions options_;
  Eigen::VectorXd fixed_shape_;
  Pose lower_, upper_;
  int tile_pixels_;
  long long tiles_rendered_ = 0;

  // Scratch reused across calls (no allocation after the first linearization).
  std::vector<Pose> thetas_;
  std::vector<Eigen::VectorXd> betas_;
  std::vector<double> widths_;  // actual central-difference width of each column
  std::vector<Eigen::Matrix3Xf> meshes_;
  std::vector<float*> mesh_ptrs_;
  std::vector<float> depth_;  // tiles, one after another
  std::vector<float*> depth_ptrs_;
  // Per digit: the triangles its parameters move, and the rest.
  std::array<TileRenderer::TriangleSubset, kDigits> moving_triangles_, still_triangles_;
  std::vector<const TileRenderer::TriangleSubset*> tile_subsets_;  // per tile, nullptr = all
  std::vector<int> base_tile_;       // per stencil tile: the still-part tile under it, or -1
  std::vector<int> stencil_digits_;  // per stencil tile: the digit its mesh moves alone, or -1
  // Per column: the box outside which its two ends are the same tile (the difference is 0).
  std::vector<TileRenderer::Workspace::HitBounds> column_box_;
  // Over the region of interest (row-major, compact): centre residuals, whether a pixel is
  // informative, and per column the scaled central differences.
  std::vector<float> roi_residual_;
  std::vector<std::uint8_t> roi_active_;
  std::vector<float> roi_difference_;
  std::vector<std::vector<float>> row_scratch_;  // per thread: depth and residual rows
  std::vector<TileRenderer::Workspace::HitBounds> observed_bounds_;  // per frame
  std::vector<TileRenderer::Workspace::HitBounds> hit_bounds_;       // per tile of a frame
  TileRenderer::Workspace::HitBounds roi_;
  std::vector<int> rows_;
  Eigen::MatrixXf jacobian_;  // active pixels x (P + K), column-major
  Eigen::VectorXf pixel_residual_;
  HandModel::Batch upsilon_batch_;
  std::vector<const float*> meshes_in_;
  std::vector<TileRenderer::Workspace> render_ws_;
};

}  // namespace glove
