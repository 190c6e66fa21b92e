// BlockArrowNormalEquations: accumulation against a dense JᵀJ, and the damped Schur solve against
// a dense LDLT of the same damped system.
#include <algorithm>
#include <cmath>
#include <random>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <omp.h>
#include <Eigen/Cholesky>

#include "common/error.h"
#include "solve/normal_equations.h"

namespace glove {
namespace {

struct RandomSystem {
  BlockArrowNormalEquations neq;
  Eigen::MatrixXd J;  // dense Jacobian of all rows, columns in x order
  Eigen::VectorXd r;
};

// Random block-arrow Jacobian: rows_per_frame rows per frame touching θ_f and β, plus a pose-only
// block per frame (like the prior) and a shape-only block.
RandomSystem make_system(int F, int P, int K, int rows_per_frame, std::mt19937& rng) {
  std::normal_distribution<double> N(0, 1);
  auto randn = [&](int r, int c) {
    return Eigen::MatrixXd(Eigen::MatrixXd::NullaryExpr(r, c, [&] { return N(rng); }));
  };
  RandomSystem s;
  s.neq.resize(F, P, K);
  const BlockArrowLayout L = s.neq.layout();
  const int prior_rows = std::max(1, P / 2), shape_rows = K;
  const int total = F * (rows_per_frame + prior_rows) + shape_rows;
  s.J = Eigen::MatrixXd::Zero(total, L.size());
  s.r = randn(total, 1);
  int row = 0;
  for (int f = 0; f < F; ++f) {
    const Eigen::MatrixXd Jp = randn(rows_per_frame, P), Js = randn(rows_per_frame, K);
    s.J.block(row, L.pose_offset(f), rows_per_frame, P) = Jp;
    s.J.block(row, L.shape_offset(), rows_per_frame, K) = Js;
    s.neq.add_rows(f, Jp, Js, s.r.segment(row, rows_per_frame));
    row += rows_per_frame;
    const Eigen::MatrixXd Lp = randn(prior_rows, P);
    s.J.block(row, L.pose_offset(f), prior_rows, P) = Lp;
    s.neq.add_pose_only_rows(f, Lp, s.r.segment(row, prior_rows));
    row += prior_rows;
  }
  const Eigen::MatrixXd Jsh = randn(shape_rows, K);
  s.J.block(row, L.shape_offset(), shape_rows, K) = Jsh;
  s.neq.add_shape_only_rows(Jsh, s.r.segment(row, shape_rows));
  return s;
}

Eigen::MatrixXd damped(Eigen::MatrixXd M, double gamma, const DampingOptions& d = {}) {
  for (int i = 0; i < M.rows(); ++i)
    M(i, i) += gamma * std::clamp(M(i, i), d.min_diagonal, d.max_diagonal);
  return M;
}

double rel_err(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return (a - b).norm() / std::max(1e-300, b.norm());
}

TEST(BlockArrow, AccumulationMatchesDenseJtJ) {
  std::mt19937 rng(1);
  for (int F : {1, 3, 7})
    for (int P : {3, 28})
      for (int K : {0, 1, 5}) {
        RandomSystem s = make_system(F, P, K, P + K + 4, rng);
        const Eigen::MatrixXd JtJ = s.J.transpose() * s.J;
        const Eigen::VectorXd Jtr = s.J.transpose() * s.r;
        EXPECT_LE((s.neq.dense() - JtJ).norm(), 1e-12 * JtJ.norm()) << F << " " << P << " " << K;
        EXPECT_LE((s.neq.dense_rhs() - Jtr).norm(), 1e-12 * Jtr.norm());
        EXPECT_NEAR(s.neq.energy(), s.r.squaredNorm(), 1e-12 * s.r.squaredNorm());
      }
}

TEST(BlockArrow, SchurSolveMatchesDenseSolve) {
  std::mt19937 rng(2);
  for (int F = 1; F <= 7; F += 2)
    for (int P : {3, 7, 28})
      for (int K = 0; K <= 5; ++K)
        for (double gamma : {1e-6, 1e-3, 1.0, 1e3}) {
          RandomSystem s = make_system(F, P, K, P + 3, rng);
          Eigen::VectorXd delta;
          LinearSolveStats st;
          ASSERT_TRUE(s.neq.solve(gamma, delta, {}, &st));
          EXPECT_TRUE(st.ok);
          EXPECT_EQ(st.failed_block, -1);
          const Eigen::VectorXd ref = damped(s.neq.dense(), gamma).ldlt().solve(s.neq.dense_rhs());
          EXPECT_LE(rel_err(delta, ref), 1e-8)
              << "F=" << F << " P=" << P << " K=" << K << " gamma=" << gamma;
        }
}

TEST(BlockArrow, FloatRowsMatchDouble) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> U(-1, 1);
  const int F = 2, P = 28, K = 5, rows = 3 * BlockArrowNormalEquations::kFloatChunkRows + 17;
  BlockArrowNormalEquations a(F, P, K), b(F, P, K);
  for (int f = 0; f < F; ++f) {
    Eigen::MatrixXf J = Eigen::MatrixXf::NullaryExpr(rows, P + K, [&] { return U(rng); });
    Eigen::VectorXf r = Eigen::VectorXf::NullaryExpr(rows, [&] { return U(rng); });
    a.add_rows(f, J, r);
    const Eigen::MatrixXd Jd = J.cast<double>();
    b.add_rows(f, Jd.leftCols(P), Jd.rightCols(K), r.cast<double>());
  }
  EXPECT_LE((a.dense() - b.dense()).norm(), 1e-6 * b.dense().norm());
  EXPECT_LE((a.dense_rhs() - b.dense_rhs()).norm(), 1e-5 * b.dense_rhs().norm());
  EXPECT_NEAR(a.energy(), b.energy(), 1e-9 * b.energy());
  // Rows of a larger column-major buffer (outer stride > rows) and a row-major matrix (copied
  // to column-major) give the same sums as the double path.
  Eigen::MatrixXf tall = Eigen::MatrixXf::NullaryExpr(130, P + K, [&] { return U(rng); });
  Eigen::VectorXf r = Eigen::VectorXf::NullaryExpr(100, [&] { return U(rng); });
  const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> row_major =
      tall.middleRows(20, 100);
  BlockArrowNormalEquations c(1, P, K), d(1, P, K), e(1, P, K);
  ASSERT_GT(tall.middleRows(20, 100).outerStride(), 100);
  c.add_rows(0, tall.middleRows(20, 100), r);
  e.add_rows(0, row_major, r);
  const Eigen::MatrixXd Wd = tall.middleRows(20, 100).cast<double>();
  d.add_rows(0, Wd.leftCols(P), Wd.rightCols(K), r.cast<double>());
  EXPECT_LE((c.dense() - d.dense()).norm(), 1e-6 * d.dense().norm());
  EXPECT_LE((e.dense() - d.dense()).norm(), 1e-6 * d.dense().norm());
  EXPECT_LE((c.dense_rhs() - d.dense_rhs()).norm(), 1e-5 * d.dense_rhs().norm());
}

// The float rows' chunks are formed in parallel and summed in chunk order: the same bits at any
// thread count, and a frame's sums do not depend on another frame's call.
TEST(BlockArrow, FloatRowsAreTheSameBitsAtAnyThreadCount) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> U(-1, 1);
  const int P = 28, K = 5, rows = 5 * BlockArrowNormalEquations::kFloatChunkRows + 3;
  const Eigen::MatrixXf J = Eigen::MatrixXf::NullaryExpr(rows, P + K, [&] { return U(rng); });
  const Eigen::VectorXf r = Eigen::VectorXf::NullaryExpr(rows, [&] { return U(rng); });
  const int threads_before = omp_get_max_threads();
  omp_set_num_threads(1);
  BlockArrowNormalEquations one(2, P, K);
  one.add_rows(1, J, r);
  for (const int threads : {2, 3, 7}) {
    omp_set_num_threads(threads);
    BlockArrowNormalEquations many(2, P, K);
    many.add_rows(1, J, r);
    EXPECT_EQ(many.dense(), one.dense()) << threads << " threads";
    EXPECT_EQ(many.dense_rhs(), one.dense_rhs()) << threads << " threads";
    EXPECT_EQ(many.energy(), one.energy()) << threads << " threads";
  }
  omp_set_num_threads(threads_before);
  // Frame 0 got no rows: all of it is still zero.
  EXPECT_EQ(one.A(0).norm(), 0.0);
  EXPECT_GT(one.A(1).norm(), 0.0);
}

TEST(BlockArrow, ParallelFramesAndMergeMatchSerial) {
  std::mt19937 rng(4);
  const int F = 6, P = 10, K = 3, rows = 40;
  std::vector<Eigen::MatrixXd> Jp(F), Js(F);
  std::vector<Eigen::VectorXd> r(F);
  for (int f = 0; f < F; ++f) {
    Jp[f] = Eigen::MatrixXd::Random(rows, P);
    Js[f] = Eigen::MatrixXd::Random(rows, K);
    r[f] = Eigen::VectorXd::Random(rows);
  }
  BlockArrowNormalEquations serial(F, P, K), parallel(F, P, K), half1(F, P, K), half2(F, P, K);
  for (int f = 0; f < F; ++f) serial.add_rows(f, Jp[f], Js[f], r[f]);
  std::vector<std::thread> threads;
  for (int f = 0; f < F; ++f)
    threads.emplace_back([&, f] { parallel.add_rows(f, Jp[f], Js[f], r[f]); });
  for (auto& t : threads) t.join();
  for (int f = 0; f < F; ++f) (f % 2 ? half1 : half2).add_rows(f, Jp[f], Js[f], r[f]);
  half1.merge(half2);
  EXPECT_LE((parallel.dense() - serial.dense()).norm(), 1e-12 * serial.dense().norm());
  EXPECT_LE((half1.dense() - serial.dense()).norm(), 1e-12 * serial.dense().norm());
  EXPECT_NEAR(half1.energy(), serial.energy(), 1e-12 * serial.energy());
}

TEST(BlockArrow, HundredFrames) {
  std::mt19937 rng(5);
  RandomSystem s = make_system(100, 28, 5, 40, rng);
  Eigen::VectorXd delta;
  ASSERT_TRUE(s.neq.solve(1e-3, delta));
  // A dense factorization of the 2805² system is slow; its residual is a cheap check.
  const Eigen::VectorXd rhs = s.neq.dense_rhs();
  EXPECT_LE((damped(s.neq.dense(), 1e-3) * delta - rhs).norm(), 1e-10 * rhs.norm());
}

TEST(BlockArrow, FixedParametersAreRemoved) {
  std::mt19937 rng(9);
  const int F = 3, P = 6, K = 3;
  RandomSystem s = make_system(F, P, K, 12, rng);
  std::vector<bool> fixed(F * P + K, false);
  for (int i : {1, 8, 9, 17, F * P + 1}) fixed[i] = true;
  Eigen::VectorXd delta;
  ASSERT_TRUE(s.neq.solve(0.1, delta, {}, nullptr, &fixed));
  // Reference: the dense damped system restricted to the free parameters.
  std::vector<int> free;
  for (int i = 0; i < F * P + K; ++i)
    if (!fixed[i]) free.push_back(i);
  const Eigen::MatrixXd M = damped(s.neq.dense(), 0.1);
  const Eigen::VectorXd v = s.neq.dense_rhs();
  Eigen::MatrixXd Mf(free.size(), free.size());
  Eigen::VectorXd vf(free.size());
  for (size_t a = 0; a < free.size(); ++a) {
    vf(a) = v(free[a]);
    for (size_t b = 0; b < free.size(); ++b) Mf(a, b) = M(free[a], free[b]);
  }
  const Eigen::VectorXd ref = Mf.ldlt().solve(vf);
  for (size_t a = 0; a < free.size(); ++a) EXPECT_NEAR(delta(free[a]), ref(a), 1e-9 * ref.norm());
  for (int i = 0; i < F * P + K; ++i) {
    if (fixed[i]) {
      EXPECT_EQ(delta(i), 0.0);
    }
  }
}

TEST(BlockArrow, ZeroColumnStillSolvesFinitely) {
  // A parameter with no effect on any residual (an occluded finger): a zero row/column of JᵀJ.
  const int F = 3, P = 8, K = 2, dead = 5;
  BlockArrowNormalEquations neq(F, P, K);
  for (int f = 0; f < F; ++f) {
    Eigen::MatrixXd Jp = Eigen::MatrixXd::Random(20, P), Js = Eigen::MatrixXd::Random(20, K);
    if (f == 1) Jp.col(dead).setZero();
    neq.add_rows(f, Jp, Js, Eigen::VectorXd::Random(20));
  }
  ASSERT_EQ(neq.A(1)(dead, dead), 0.0);
  for (double gamma : {1e-12, 1e-3, 1.0}) {
    Eigen::VectorXd delta;
    ASSERT_TRUE(neq.solve(gamma, delta)) << gamma;
    EXPECT_TRUE(delta.allFinite());
    EXPECT_NEAR(delta(neq.layout().pose_offset(1) + dead), 0.0, 1e-12);  // no gradient, no step
    const Eigen::VectorXd ref = damped(neq.dense(), gamma).ldlt().solve(neq.dense_rhs());
    EXPECT_LE(rel_err(delta, ref), 1e-8);
  }
  // Pure Gauss-Newton (γ = 0) on the singular system must report failure, not return garbage.
  Eigen::VectorXd delta;
  LinearSolveStats st;
  EXPECT_FALSE(neq.solve(0.0, delta, {}, &st));
  EXPECT_EQ(st.failed_block, 1);
  EXPECT_FALSE(st.non_finite);  // finite, only singular: more damping would mend it
}

// NaN passes Eigen's LLT (its pivot test is x <= 0), so without a check of its own a NaN block
// showed only in δ and was blamed on the Schur complement (block F), even with K = 0.
TEST(BlockArrow, NonFiniteBlocksAreNamed) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const int K : {0, 5}) {
    std::mt19937 rng(11);
    RandomSystem s = make_system(3, 28, K, 40, rng);
    s.neq.A(1)(2, 2) = nan;
    Eigen::VectorXd delta;
    LinearSolveStats st;
    EXPECT_FALSE(s.neq.solve(1e-3, delta, {}, &st)) << K;
    EXPECT_EQ(st.failed_block, 1) << K;
    EXPECT_TRUE(st.non_finite) << K;
  }
  std::mt19937 rng(12);
  RandomSystem s = make_system(3, 28, 5, 40, rng);
  s.neq.g(2)(0) = std::numeric_limits<double>::infinity();
  Eigen::VectorXd delta;
  LinearSolveStats st;
  EXPECT_FALSE(s.neq.solve(1e-3, delta, {}, &st));
  EXPECT_EQ(st.failed_block, 2);
  EXPECT_TRUE(st.non_finite);
  s = make_system(3, 28, 5, 40, rng);
  s.neq.shared_C()(1, 1) = nan;
  EXPECT_FALSE(s.neq.solve(1e-3, delta, {}, &st));
  EXPECT_EQ(st.failed_block, 3);  // F: the shape block
  EXPECT_TRUE(st.non_finite);
}

TEST(BlockArrow, PoseOnlyProblem) {
  std::mt19937 rng(7);
  RandomSystem s = make_system(4, 28, 0, 30, rng);
  Eigen::VectorXd delta;
  ASSERT_TRUE(s.neq.solve(0.5, delta));
  EXPECT_EQ(delta.size(), 4 * 28);
  const Eigen::VectorXd ref = damped(s.neq.dense(), 0.5).ldlt().solve(s.neq.dense_rhs());
  EXPECT_LE(rel_err(delta, ref), 1e-8);
}

TEST(BlockArrow, SetZeroAndErrors) {
  std::mt19937 rng(8);
  RandomSystem s = make_system(2, 4, 2, 10, rng);
  s.neq.set_zero();
  EXPECT_EQ(s.neq.dense().norm(), 0.0);
  EXPECT_EQ(s.neq.energy(), 0.0);
  const auto expect_refused = [&](int f, int pose_cols, const std::string& what) {
    try {
      s.neq.add_rows(f, Eigen::MatrixXd::Zero(3, pose_cols), Eigen::MatrixXd::Zero(3, 2),
                     Eigen::VectorXd::Zero(3));
      ADD_FAILURE() << "no glove::Error: " << what;
    } catch (const Error& e) {
      EXPECT_EQ(e.subject(), "BlockArrowNormalEquations");
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_refused(2, 4, "frame index out of range");
  expect_refused(0, 5, "Jacobian column count != P or K");
  EXPECT_EQ(s.neq.energy(), 0.0);  // nothing was added
}

}  // namespace
}  // namespace glove
