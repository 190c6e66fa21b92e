// Normal-equation accumulation of one frame's pixel Jacobian (65536 rows × (28 + 5) columns) and
// the damped Schur solve for F frames (P = 28, K = 5).
#include <random>

#include <benchmark/benchmark.h>

#include "solve/normal_equations.h"

namespace glove {
namespace {

constexpr int kP = 28, kK = 5, kRows = 65536;

void BM_AccumulateFloatColumnMajor(benchmark::State& state) {
  const int rows = static_cast<int>(state.range(0));
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> U(-1, 1);
  const Eigen::MatrixXf J = Eigen::MatrixXf::NullaryExpr(rows, kP + kK, [&] { return U(rng); });
  const Eigen::VectorXf r = Eigen::VectorXf::NullaryExpr(rows, [&] { return U(rng); });
  BlockArrowNormalEquations neq(1, kP, kK);
  for (auto _ : state) {
    neq.set_zero();
    neq.add_rows(0, J, r);
    benchmark::DoNotOptimize(neq.A(0).data());
  }
  state.SetItemsProcessed(state.iterations() * rows);
  state.SetBytesProcessed(state.iterations() * rows * (kP + kK + 1) * sizeof(float));
}
BENCHMARK(BM_AccumulateFloatColumnMajor)->Arg(kRows)->Unit(benchmark::kMillisecond);

void BM_AccumulateDoubleColMajor(benchmark::State& state) {
  const int rows = static_cast<int>(state.range(0));
  const Eigen::MatrixXd Jp = Eigen::MatrixXd::Random(rows, kP);
  const Eigen::MatrixXd Js = Eigen::MatrixXd::Random(rows, kK);
  const Eigen::VectorXd r = Eigen::VectorXd::Random(rows);
  BlockArrowNormalEquations neq(1, kP, kK);
  for (auto _ : state) {
    neq.set_zero();
    neq.add_rows(0, Jp, Js, r);
    benchmark::DoNotOptimize(neq.A(0).data());
  }
  state.SetItemsProcessed(state.iterations() * rows);
}
BENCHMARK(BM_AccumulateDoubleColMajor)->Arg(kRows)->Unit(benchmark::kMillisecond);

void BM_SchurSolve(benchmark::State& state) {
  const int F = static_cast<int>(state.range(0));
  BlockArrowNormalEquations neq(F, kP, kK);
  for (int f = 0; f < F; ++f) {
    const int rows = 64;
    neq.add_rows(f, Eigen::MatrixXd::Random(rows, kP), Eigen::MatrixXd::Random(rows, kK),
                 Eigen::VectorXd::Random(rows));
  }
  Eigen::VectorXd delta;
  for (auto _ : state) {
    const bool ok = neq.solve(1e-3, delta);
    benchmark::DoNotOptimize(ok);
    benchmark::DoNotOptimize(delta.data());
  }
  state.SetItemsProcessed(state.iterations() * F);
}
BENCHMARK(BM_SchurSolve)->Arg(5)->Arg(20)->Arg(40)->Arg(100)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace glove
