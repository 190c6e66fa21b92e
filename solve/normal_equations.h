#pragma once
// Gauss-Newton normal equations JᵀJ δ = Jᵀr with the block-arrow sparsity of paper Fig. 3(d):
// parameters x = [θ_1; …; θ_F; β], F frames of P pose parameters each and K shared shape
// parameters. Residuals of frame f depend only on θ_f and β, so
//
//   JᵀJ = [ A_1           B_1 ]      Jᵀr = [ g_1 ]
//         [      ⋱         ⋮  ]            [  ⋮  ]
//         [          A_F  B_F ]            [ g_F ]
//         [ B_1ᵀ … B_Fᵀ   C   ]            [ g_β ]
//
// with A_f P×P, B_f P×K, C K×K. Energy terms add their rows into this structure (honline style)
// and the solver never sees the terms. See docs/solve.md for the derivation and conventions.
#include <vector>

#include <Eigen/Core>

namespace glove {

// Where each block of x lives: x = [θ_1; …; θ_F; β].
struct BlockArrowLayout {
  int num_frames = 0;  // F
  int pose_dims = 0;   // P
  int shape_dims = 0;  // K (0: pose-only problem, e.g. tracking)

  int pose_offset(int f) const { return f * pose_dims; }
  int shape_offset() const { return num_frames * pose_dims; }
  int size() const { return num_frames * pose_dims + shape_dims; }
};

// How diag(JᵀJ) is turned into the Levenberg-Marquardt damping matrix (Ceres' rule): each
// diagonal entry is clamped to [min_diagonal, max_diagonal] before scaling by γ, so a parameter
// with no effect on any residual (an occluded finger: a zero column of J) still gets a positive
// damping γ·min_diagonal and the damped system stays positive definite for γ > 0.
struct DampingOptions {
  double min_diagonal = 1e-6;  // absolute floor on diag(JᵀJ) used for damping
  double max_diagonal = 1e32;  // ceiling, so one huge column cannot freeze its parameter
};

// What happened inside BlockArrowNormalEquations::solve.
struct LinearSolveStats {
  bool ok = false;
  int failed_block = -1;  // frame index whose D_f failed, F for the Schur complement, -1 if none
  // The failed block (or the solution) holds NaN or Inf: no damping can mend it.
  bool non_finite = false;
  int ldlt_fallbacks = 0;  // blocks where Cholesky failed (round-off) and LDLT was used instead
};

class BlockArrowNormalEquations {
 public:
  BlockArrowNormalEquations() = default;
  BlockArrowNormalEquations(int num_frames, int pose_dims, int shape_dims);
  explicit BlockArrowNormalEquations(const BlockArrowLayout& layout)
      : BlockArrowNormalEquations(layout.num_frames, layout.pose_dims, layout.shape_dims) {}

  // Reallocates for new sizes; all blocks zero.
  void resize(int num_frames, int pose_dims, int shape_dims);
  void set_zero();

  const BlockArrowLayout& layout() const { return layout_; }
  int num_frames() const { return layout_.num_frames; }
  int pose_dims() const { return layout_.pose_dims; }
  int shape_dims() const { return layout_.shape_dims; }
  int num_parameters() const { return layout_.size(); }

  // --- Accumulation. Every add_* also adds rᵀr to the energy bookkeeping.
  //
  // Thread safety: calls that name different frames f may run concurrently (each frame keeps its
  // own partial C and g_β, reduced by C() / g_shape() / solve()). add_shape_only_rows,
  // add_energy without a frame and merge must not run concurrently with anything else.

  // Rows of one frame: J_pose (rows×P) = ∂r/∂θ_f, J_shape (rows×K) = ∂r/∂β, residuals r.
  void add_rows(int f, const Eigen::Ref<const Eigen::MatrixXd>& J_pose,
                const Eigen::Ref<const Eigen::MatrixXd>& J_shape,
                const Eigen::Ref<const Eigen::VectorXd>& r);
  // Float pixel rows: J is rows×(P+K) (pose columns, then shape columns), column-major: the
  // central differences of one parameter over all pixels are contiguous. Products
  // are formed in float over chunks of kFloatChunkRows rows and summed across chunks in double,
  // so the error stays ~1e-6 relative, far below the finite-difference error of eq. (12).
  void add_rows(int f, const Eigen::Ref<const Eigen::MatrixXf>& J,
                const Eigen::Ref<const Eigen::VectorXf>& r);
  // Rows whose residuals depend on θ_f alone, e.g. the pose prior of eq. (9): Jacobian L and
  // residual L(θ_f − μ). Scale both by sqrt(λ) for a weighted term.
  void add_pose_only_rows(int f, const Eigen::Ref<const Eigen::MatrixXd>& J_pose,
                          const Eigen::Ref<const Eigen::VectorXd>& r);
  // Rows whose residuals depend on β alone (a shape prior).
  void add_shape_only_rows(const Eigen::Ref<const Eigen::MatrixXd>& J_shape,
                           const Eigen::Ref<const Eigen::VectorXd>& r);
  // Energy of residuals that add nothing to JᵀJ (e.g. constant terms).
  void add_energy(double e) { shared_.energy += e; }
  void add_energy(int f, double e) { frames_[f].energy += e; }
  // Adds another structure of the same layout (for callers that accumulate into separate
  // structures per thread).
  void merge(const BlockArrowNormalEquations& other);

  // --- Blocks. A, B, g are per frame and final; C and g_β are sums over per-frame partials
  // plus the shared (shape-only) part, so C() and g_shape() return by value.
  Eigen::MatrixXd& A(int f) { return frames_[f].A; }
  const Eigen::MatrixXd& A(int f) const { return frames_[f].A; }
  Eigen::MatrixXd& B(int f) { return frames_[f].B; }
  const Eigen::MatrixXd& B(int f) const { return frames_[f].B; }
  Eigen::VectorXd& g(int f) { return frames_[f].g; }
  const Eigen::VectorXd& g(int f) const { return frames_[f].g; }
  // Frame f's contribution to C and g_β (writable for terms that fill blocks directly).
  Eigen::MatrixXd& frame_C(int f) { return frames_[f].C; }
  Eigen::VectorXd& frame_g_shape(int f) { return frames_[f].g_shape; }
  // The part of C and g_β not attributed to a frame.
  Eigen::MatrixXd& shared_C() { return shared_.C; }
  Eigen::VectorXd& shared_g_shape() { return shared_.g_shape; }

  Eigen::MatrixXd C() const;
  Eigen::VectorXd g_shape() const;
  // Σ rᵀr over everything added: E(x) when the residuals of all terms were added.
  double energy() const;
  double frame_energy(int f) const { return frames_[f].energy; }

  // Dense JᵀJ (n×n, symmetric) and Jᵀr, n = F·P + K. For tests and small problems.
  Eigen::MatrixXd dense() const;
  Eigen::VectorXd dense_rhs() const;

  // Solves (JᵀJ + γ·D) δ = Jᵀr, D = clamp(diag(JᵀJ)) (see DampingOptions), by the Schur
  // complement onto β; cost O(F·(P³ + P²K + PK²) + K³). The Gauss-Newton/LM step of eq. (10) is
  // x − δ: δ is SUBTRACTED. Returns false (delta undefined) when a block is not positive
  // definite even after the LDLT fallback or the result is not finite. Does not modify *this,
  // so a rejected LM step can re-solve with a larger γ.
  //
  // fixed (size n or null): parameters held still, i.e. removed from the system with δ_i = 0
  // (the LM's active bound set; see docs/solve.md).
  bool solve(double gamma, Eigen::VectorXd& delta, const DampingOptions& damping = {},
             LinearSolveStats* stats = nullptr, const std::vector<bool>* fixed = nullptr) const;

  static constexpr int kFloatChunkRows = 1024;

 private:
  struct FrameBlock {
    Eigen::MatrixXd A, B, C;
    Eigen::VectorXd g, g_shape;
    double energy = 0;
  };
  struct SharedBlock {
    Eigen::MatrixXd C;
    Eigen::VectorXd g_shape;
    double energy = 0;
  };

  BlockArrowLayout layout_;
  std::vector<FrameBlock> frames_;
  SharedBlock shared_;
};

}  // namespace glove
