#include "solve/normal_equations.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Cholesky>

#include "common/error.h"

namespace glove {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw Error("BlockArrowNormalEquations", what);
}

// The accumulators keep full symmetric matrices; rank updates write the lower triangle only
// (half the flops), so mirror it afterwards. O(n²), negligible next to the O(rows·n²) update.
void mirror_lower(Eigen::MatrixXd& M) {
  for (int j = 1; j < M.cols(); ++j)
    for (int i = 0; i < j; ++i) M(i, j) = M(j, i);
}

void add_damping(Eigen::MatrixXd& M, double gamma, const DampingOptions& d) {
  for (int i = 0; i < M.rows(); ++i)
    M(i, i) += gamma * std::clamp(M(i, i), d.min_diagonal, d.max_diagonal);
}

// Solves M X = rhs in place for symmetric M. Cholesky first; LDLT (pivoted) when round-off made
// Cholesky fail, accepted only if every pivot is clearly positive, i.e. M is positive definite.
bool spd_solve_in_place(const Eigen::MatrixXd& M, Eigen::MatrixXd& rhs, int& ldlt_fallbacks) {
  if (M.rows() == 0) return true;
  Eigen::LLT<Eigen::MatrixXd> llt(M);
  if (llt.info() == Eigen::Success) {
    llt.solveInPlace(rhs);
    return true;
  }
  ++ldlt_fallbacks;
  Eigen::LDLT<Eigen::MatrixXd> ldlt(M);
  if (ldlt.info() != Eigen::Success) return false;
  const Eigen::VectorXd d = ldlt.vectorD();
  const double floor = std::numeric_limits<double>::epsilon() * d.cwiseAbs().maxCoeff() * d.size();
  if (!(d.minCoeff() > floor)) return false;
  rhs = ldlt.solve(rhs);
  return true;
}

// Removes parameter i from a symmetric system: zero row and column, unit diagonal.
void fix_parameter(Eigen::MatrixXd& M, int i) {
  M.row(i).setZero();
  M.col(i).setZero();
  M(i, i) = 1;
}

}  // namespace

BlockArrowNormalEquations::BlockArrowNormalEquations(int num_frames, int pose_dims,
                                                     int shape_dims) {
  resize(num_frames, pose_dims, shape_dims);
}

void BlockArrowNormalEquations::resize(int num_frames, int pose_dims, int shape_dims) {
  require(num_frames >= 0 && pose_dims >= 0 && shape_dims >= 0, "negative dimension");
  layout_ = {num_frames, pose_dims, shape_dims};
  frames_.assign(num_frames, FrameBlock{});
  for (FrameBlock& b : frames_) {
    b.A.resize(pose_dims, pose_dims);
    b.B.resize(pose_dims, shape_dims);
    b.C.resize(shape_dims, shape_dims);
    b.g.resize(pose_dims);
    b.g_shape.resize(shape_dims);
  }
  shared_.C.resize(shape_dims, shape_dims);
  shared_.g_shape.resize(shape_dims);
  set_zero();
}

void BlockArrowNormalEquations::set_zero() {
  for (FrameBlock& b : frames_) {
    b.A.setZero();
    b.B.setZero();
    b.C.setZero();
    b.g.setZero();
    b.g_shape.setZero();
    b.energy = 0;
  }
  shared_.C.setZero();
  shared_.g_shape.setZero();
  shared_.energy = 0;
}

void BlockArrowNormalEquations::add_rows(int f, const Eigen::Ref<const Eigen::MatrixXd>& J_pose,
                                         const Eigen::Ref<const Eigen::MatrixXd>& J_shape,
                                         const Eigen::Ref<const Eigen::VectorXd>& r) {
  const int P = pose_dims(), K = shape_dims();
  require(f >= 0 && f < num_frames(), "frame index out of range");
  require(J_pose.cols() == P && J_shape.cols() == K, "Jacobian column count != P or K");
  require(J_pose.rows() == r.size() && (K == 0 || J_shape.rows() == r.size()),
          "Jacobian row count != residual count");
  if (r.size() == 0) return;
  FrameBlock& b = frames_[f];
  b.A.selfadjointView<Eigen::Lower>().rankUpdate(J_pose.transpose());
  mirror_lower(b.A);
  b.g.noalias() += J_pose.transpose() * r;
  if (K > 0) {
    b.B.noalias() += J_pose.transpose() * J_shape;
    b.C.selfadjointView<Eigen::Lower>().rankUpdate(J_shape.transpose());
    mirror_lower(b.C);
    b.g_shape.noalias() += J_shape.transpose() * r;
  }
  b.energy += r.squaredNorm();
}

void BlockArrowNormalEquations::add_rows(int f, const Eigen::Ref<const Eigen::MatrixXf>& J,
                                         const Eigen::Ref<const Eigen::VectorXf>& r) {
  const int P = pose_dims(), K = shape_dims(), N = P + K;
  require(f >= 0 && f < num_frames(), "frame index out of range");
  require(J.cols() == N, "Jacobian column count != P + K");
  require(J.rows() == r.size(), "Jacobian row count != residual count");
  const Eigen::Index rows = J.rows();
  if (rows == 0) return;
  // [J r]ᵀ[J r] would need a copy to append r; two products on a cache-resident chunk are
  // cheaper than that copy. The chunks' float products are formed in parallel, each exactly as
  // a serial loop forms it (its own rows, its own buffers), then summed in double in chunk
  // order: the result does not depend on the thread count, to the bit.
  // The buffers are the call's own: calls naming different frames may run concurrently.
  const Eigen::Index chunks = (rows + kFloatChunkRows - 1) / kFloatChunkRows;
  std::vector<Eigen::MatrixXf> chunk_gram(chunks);
  std::vector<Eigen::VectorXf> chunk_jtr(chunks);
  std::vector<double> chunk_energy(chunks);
#pragma omp parallel for schedule(dynamic) if (chunks > 1)
  for (Eigen::Index c = 0; c < chunks; ++c) {
    const Eigen::Index s = c * kFloatChunkRows;
    const Eigen::Index n = std::min<Eigen::Index>(kFloatChunkRows, rows - s);
    const auto Jc = J.middleRows(s, n);
    const auto rc = r.segment(s, n);
    Eigen::MatrixXf& Gc = chunk_gram[c];
    Gc.setZero(N, N);
    Gc.selfadjointView<Eigen::Lower>().rankUpdate(Jc.transpose());
    chunk_jtr[c].noalias() = Jc.transpose() * rc;
    chunk_energy[c] = rc.cast<double>().squaredNorm();
  }
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(N, N);
  Eigen::VectorXd h = Eigen::VectorXd::Zero(N);
  double e = 0;
  for (Eigen::Index c = 0; c < chunks; ++c) {
    G.triangularView<Eigen::Lower>() += chunk_gram[c].cast<double>();
    h += chunk_jtr[c].cast<double>();
    e += chunk_energy[c];
  }
  mirror_lower(G);
  FrameBlock& b = frames_[f];
  b.A += G.topLeftCorner(P, P);
  b.B += G.topRightCorner(P, K);
  b.C += G.bottomRightCorner(K, K);
  b.g += h.head(P);
  b.g_shape += h.tail(K);
  b.energy += e;
}

void BlockArrowNormalEquations::add_pose_only_rows(int f,
                                                   const Eigen::Ref<const Eigen::MatrixXd>& J_pose,
                                                   const Eigen::Ref<const Eigen::VectorXd>& r) {
  require(f >= 0 && f < num_frames(), "frame index out of range");
  require(J_pose.cols() == pose_dims(), "Jacobian column count != P");
  require(J_pose.rows() == r.size(), "Jacobian row count != residual count");
  if (r.size() == 0) return;
  FrameBlock& b = frames_[f];
  b.A.selfadjointView<Eigen::Lower>().rankUpdate(J_pose.transpose());
  mirror_lower(b.A);
  b.g.noalias() += J_pose.transpose() * r;
  b.energy += r.squaredNorm();
}

void BlockArrowNormalEquations::add_shape_only_rows(
    const Eigen::Ref<const Eigen::MatrixXd>& J_shape, const Eigen::Ref<const Eigen::VectorXd>& r) {
  require(J_shape.cols() == shape_dims(), "Jacobian column count != K");
  require(J_shape.rows() == r.size(), "Jacobian row count != residual count");
  if (r.size() == 0) return;
  if (shape_dims() > 0) {
    shared_.C.selfadjointView<Eigen::Lower>().rankUpdate(J_shape.transpose());
    mirror_lower(shared_.C);
    shared_.g_shape.noalias() += J_shape.transpose() * r;
  }
  shared_.energy += r.squaredNorm();
}

void BlockArrowNormalEquations::merge(const BlockArrowNormalEquations& other) {
  require(other.num_frames() == num_frames() && other.pose_dims() == pose_dims() &&
              other.shape_dims() == shape_dims(),
          "merge of structures with different layouts");
  for (int f = 0; f < num_frames(); ++f) {
    FrameBlock& b = frames_[f];
    const FrameBlock& o = other.frames_[f];
    b.A += o.A;
    b.B += o.B;
    b.C += o.C;
    b.g += o.g;
    b.g_shape += o.g_shape;
    b.energy += o.energy;
  }
  shared_.C += other.shared_.C;
  shared_.g_shape += other.shared_.g_shape;
  shared_.energy += other.shared_.energy;
}

Eigen::MatrixXd BlockArrowNormalEquations::C() const {
  Eigen::MatrixXd c = shared_.C;
  for (const FrameBlock& b : frames_) c += b.C;
  return c;
}

Eigen::VectorXd BlockArrowNormalEquations::g_shape() const {
  Eigen::VectorXd g = shared_.g_shape;
  for (const FrameBlock& b : frames_) g += b.g_shape;
  return g;
}

double BlockArrowNormalEquations::energy() const {
  double e = shared_.energy;
  for (const FrameBlock& b : frames_) e += b.energy;
  return e;
}

Eigen::MatrixXd BlockArrowNormalEquations::dense() const {
  const int P = pose_dims(), K = shape_dims(), s = layout_.shape_offset();
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(num_parameters(), num_parameters());
  for (int f = 0; f < num_frames(); ++f) {
    const int o = layout_.pose_offset(f);
    M.block(o, o, P, P) = frames_[f].A;
    M.block(o, s, P, K) = frames_[f].B;
    M.block(s, o, K, P) = frames_[f].B.transpose();
  }
  M.block(s, s, K, K) = C();
  return M;
}

Eigen::VectorXd BlockArrowNormalEquations::dense_rhs() const {
  Eigen::VectorXd v(num_parameters());
  for (int f = 0; f < num_frames(); ++f) v.segment(layout_.pose_offset(f), pose_dims()) = g(f);
  v.tail(shape_dims()) = g_shape();
  return v;
}

bool BlockArrowNormalEquations::solve(double gamma, Eigen::VectorXd& delta,
                                      const DampingOptions& damping, LinearSolveStats* stats,
                                      const std::vector<bool>* fixed) const {
  LinearSolveStats local;
  LinearSolveStats& st = stats ? *stats : local;
  st = {};
  const int F = num_frames(), P = pose_dims(), K = shape_dims(), s0 = layout_.shape_offset();
  require(!fixed || static_cast<int>(fixed->size()) == num_parameters(),
          "fixed mask size != number of parameters");
  delta.resize(num_parameters());
  auto is_fixed = [&](int i) { return fixed && (*fixed)[i]; };
  // B_f with fixed pose rows and fixed shape columns zeroed (a copy only when something is fixed).
  auto effective_B = [&](int f) {
    Eigen::MatrixXd B = frames_[f].B;
    for (int i = 0; i < P; ++i)
      if (is_fixed(layout_.pose_offset(f) + i)) B.row(i).setZero();
    for (int k = 0; k < K; ++k)
      if (is_fixed(s0 + k)) B.col(k).setZero();
    return B;
  };

  // Per frame: D_f = A_f + γ·clamp(diag A_f); Y_f = D_f⁻¹ [B_f g_f] (P×(K+1)).
  std::vector<Eigen::MatrixXd> Y(F);
  std::vector<char> ok(F, 1), non_finite(F, 0);
  std::vector<int> fallbacks(F, 0);
  // Serial on purpose: a frame costs ~3 µs (P = 28), so an OpenMP fork costs more than it saves
  // and thrashes on a loaded machine; the callers' parallel work is in linearize().
  for (int f = 0; f < F; ++f) {
    Eigen::MatrixXd D = frames_[f].A;
    add_damping(D, gamma, damping);
    Y[f].resize(P, K + 1);
    Y[f].col(K) = frames_[f].g;
    if (fixed) {
      Y[f].leftCols(K) = effective_B(f);
      for (int i = 0; i < P; ++i) {
        if (!is_fixed(layout_.pose_offset(f) + i)) continue;
        fix_parameter(D, i);
        Y[f](i, K) = 0;
      }
    } else {
      Y[f].leftCols(K) = frames_[f].B;
    }
    // LLT passes NaN pivots (it tests x <= 0), so non-finite input is caught here, by frame.
    if (!D.allFinite() || !Y[f].allFinite()) {
      ok[f] = 0;
      non_finite[f] = 1;
      continue;
    }
    ok[f] = spd_solve_in_place(D, Y[f], fallbacks[f]);
  }
  for (int f = 0; f < F; ++f) {
    st.ldlt_fallbacks += fallbacks[f];
    if (!ok[f] && st.failed_block < 0) {
      st.failed_block = f;
      st.non_finite = non_finite[f] != 0;
    }
  }
  if (st.failed_block >= 0) return false;

  // Reduced system on β: S = C_d − Σ B_fᵀ D_f⁻¹ B_f, g_s = g_β − Σ B_fᵀ D_f⁻¹ g_f.
  Eigen::VectorXd d_shape = Eigen::VectorXd::Zero(K);
  if (K > 0) {
    Eigen::MatrixXd S = C();
    add_damping(S, gamma, damping);
    Eigen::MatrixXd rhs = g_shape();
    for (int k = 0; k < K; ++k) {
      if (!is_fixed(s0 + k)) continue;
      fix_parameter(S, k);
      rhs(k, 0) = 0;
    }
    for (int f = 0; f < F; ++f) {
      if (fixed) {
        const Eigen::MatrixXd B = effective_B(f);
        S.noalias() -= B.transpose() * Y[f].leftCols(K);
        rhs.noalias() -= B.transpose() * Y[f].col(K);
      } else {
        S.noalias() -= frames_[f].B.transpose() * Y[f].leftCols(K);
        rhs.noalias() -= frames_[f].B.transpose() * Y[f].col(K);
      }
    }
    if (!S.allFinite() || !rhs.allFinite()) {
      st.failed_block = F;
      st.non_finite = true;
      return false;
    }
    // Round-off leaves S slightly asymmetric; the factorizations read one triangle only.
    if (!spd_solve_in_place(S, rhs, st.ldlt_fallbacks)) {
      st.failed_block = F;
      return false;
    }
    d_shape = rhs.col(0);
  }
  // Back-substitution: δθ_f = D_f⁻¹(g_f − B_f δβ) = Y_f[:,K] − Y_f[:,0:K] δβ.
  for (int f = 0; f < F; ++f) {
    auto d = delta.segment(layout_.pose_offset(f), P);
    d = Y[f].col(K);
    if (K > 0) d.noalias() -= Y[f].leftCols(K) * d_shape;
  }
  delta.tail(K) = d_shape;
  if (!delta.allFinite()) {  // finite blocks, yet an overflow: name the first frame it shows in
    st.failed_block = F;
    for (int f = 0; f < F && st.failed_block == F; ++f)
      if (!delta.segment(layout_.pose_offset(f), P).allFinite()) st.failed_block = f;
    st.non_finite = true;
    return false;
  }
  st.ok = true;
  return true;
}

}  // namespace glove
