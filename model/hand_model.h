#pragma once
// Υ(θ, β) = Γ(P(θ; V(β), L(β))) of paper eq. (2): the shape basis, linear blend skinning and
// one step of Loop subdivision, bundled. This is what the renderer and the energies consume.
#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/hand_template.h"
#include "model/pose.h"
#include "model/shape_basis.h"
#include "model/skinning.h"
#include "model/subdivision.h"

namespace glove {

// Scratch memory for one evaluation of Υ; reuse it across calls so the hot path never allocates.
struct UpsilonWorkspace {
  Eigen::Matrix3Xd rest_vertices;  // V(β)
  Eigen::Matrix3Xd rest_joints;    // L(β)
  Eigen::Matrix3Xf posed_coarse;   // P(θ; V(β), L(β))
  JointTransforms transforms;
};

// Immutable once loaded: its const methods may be called from any number of threads at once
// (each with its own UpsilonWorkspace or Batch; one workspace or Batch serves one call at a
// time). Several calibrations or trackers can share one model.
class HandModel {
 public:
  // The right hand compiled into the library (from @webxr-input-profiles/assets), K in 1..25
  // (1..5 the paper's global basis, 6..25 adding local thickness; model/shape_basis.h).
  static HandModel load_default(int num_shape = 5, Handedness hand = Handedness::kRight);
  // A hand from a glb file of a RIGHT hand with the WebXR generic-hand skeleton (names and flat
  // layout); `hand` = kLeft mirrors it.
  static HandModel load_glb(const std::string& path, int num_shape = 5,
                            Handedness hand = Handedness::kRight);

  int num_shape_params() const { return basis_.num_components(); }
  Handedness handedness() const { return template_.handedness; }
  const HandTemplate& hand_template() const { return template_; }
  const ShapeBasis& shape_basis() const { return basis_; }
  const LoopSubdivision& subdivision() const { return subdivision_; }

  // The subdivided mesh: M' = 4630 vertices, 9256 triangles for the right hand.
  int num_vertices() const { return subdivision_.num_fine_vertices(); }
  const Eigen::Matrix3Xi& triangles() const { return subdivision_.fine_triangles(); }
  // Part label (HandPart) of every subdivided triangle, for part-label renders.
  const std::vector<std::uint8_t>& triangle_parts() const { return triangle_parts_; }
  // The template's texture coordinates at every subdivided triangle's corners (column 3f + k:
  // corner k of triangle f), carried by LoopSubdivision::face_varying_linear; empty when the
  // template has none. For exports (io/hand_glb.h, io/mesh_io.h).
  const Eigen::Matrix2Xd& corner_uv() const { return corner_uv_; }

  // Indices of the subdivided triangles that digit d's four pose parameters move: a corner
  // depends, through the subdivision stencil and the skin weights, on a joint they rotate. All
  // other triangles stay the same, bit for bit, when only those parameters change.
  const std::vector<int>& triangles_moved_by_digit(int digit) const;

  // β_mean = [1, 0, ..., 0] of length K.
  Eigen::VectorXd mean_shape() const;

  // Υ(θ, β) written to out (3 x M' floats, column-major, metres). β must have K entries.
  void upsilon(const Pose& theta, const Eigen::VectorXd& beta, UpsilonWorkspace& ws,
               float* out) const;
  Eigen::Matrix3Xf upsilon(const Pose& theta, const Eigen::VectorXd& beta) const;
  // Υ for many (θ_i, β_i) at once, in parallel; out[i] points at 3 x M' floats each.
  // Workspaces are kept per OpenMP thread inside `batch`, so repeated calls do not allocate; a
  // Batch must not be shared by two concurrent calls.
  struct Batch {
    std::vector<UpsilonWorkspace> workspaces;
    UpsilonWorkspace centre;               // upsilon_stencil()'s (θ, β)
    std::vector<std::uint8_t> same_shape;  // upsilon_stencil(): β_i is β, bit for bit
  };
  void upsilon_batch(std::span<const Pose> thetas, std::span<const Eigen::VectorXd> betas,
                     std::span<float* const> out, Batch& batch) const;

  // Υ(θ_i, β_i) for the meshes of a central-difference stencil about (θ, β), in parallel, doing
  // only the work each needs. digits[i] = d >= 0 says that θ_i differs from θ only in digit d's
  // four parameters and β_i is β: then only the vertices of triangles_moved_by_digit(d) are
  // written (the rest of out[i] is left as it was), from θ's posed coarse mesh with the coarse
  // vertices d moves re-skinned. digits[i] = -1: the whole mesh, V(β) reused when β_i is β.
  // Every vertex written is bit-for-bit upsilon(θ_i, β_i)'s. Throws (before any work) when an
  // entry breaks its promise.
  void upsilon_stencil(const Pose& theta, const Eigen::VectorXd& beta, std::span<const Pose> thetas,
                       std::span<const Eigen::VectorXd> betas, std::span<const int> digits,
                       std::span<float* const> out, Batch& batch) const;
  // The subdivided vertices the triangles of triangles_moved_by_digit(d) use (sorted), and the
  // coarse vertices digit d's parameters move (sorted).
  const std::vector<int>& fine_vertices_of_digit(int digit) const;
  const std::vector<int>& coarse_vertices_moved_by_digit(int digit) const;

  // The coarse posed mesh P(θ; V(β), L(β)) (M = 1159 vertices), and posed joint positions.
  Eigen::Matrix3Xd posed_coarse(const Pose& theta, const Eigen::VectorXd& beta) const;
  Eigen::Matrix3Xd posed_joints(const Pose& theta, const Eigen::VectorXd& beta) const;

 private:
  HandModel(HandTemplate t, int num_shape);
  HandTemplate template_;
  ShapeBasis basis_;
  LinearBlendSkinning skinning_;
  LoopSubdivision subdivision_;
  Eigen::Matrix2Xd corner_uv_;
  std::vector<std::uint8_t> triangle_parts_;
  std::array<std::vector<int>, kDigits> moved_by_digit_;
  std::array<std::vector<int>, kDigits> fine_of_digit_, coarse_moved_by_digit_;
  std::vector<bool> find_coarse_moved_by_digit(int digit) const;
  std::vector<int> find_triangles_moved_by_digit(int digit) const;
  void check_batch(std::span<const Pose> thetas, std::span<const Eigen::VectorXd> betas,
                   std::span<float* const> out) const;
};

// Throws glove::Error naming `what` unless `model` is the hand the frames show (their
// intrinsics' handedness): fitted to the other hand, the mirror image finds a plausible, wrong
// fit and nothing fails later.
void check_model_hand(const HandModel& model, Handedness frames, const std::string& what);

}  // namespace glove
