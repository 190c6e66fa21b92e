// Projected Levenberg-Marquardt on a small block-structured least-squares problem: F frames each
// fit y = a_f·exp(−b t) + c_f + s·t with per-frame (a_f, c_f) and shared (b, s).
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "solve/levenberg_marquardt.h"

namespace glove {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

class ExpProblem : public LeastSquaresProblem {
 public:
  static constexpr int kSamples = 25;
  ExpProblem(int F, bool shared = true) : F_(F), K_(shared ? 2 : 0) {
    truth_.resize(F * 2 + K_);
    for (int f = 0; f < F; ++f) truth_.segment(2 * f, 2) << 1.0 + 0.5 * f, 0.3 - 0.2 * f;
    if (K_) truth_.tail(2) << 1.3, 0.25;
    lo_ = Eigen::VectorXd::Constant(truth_.size(), -kInf);
    hi_ = Eigen::VectorXd::Constant(truth_.size(), kInf);
    data_.resize(F);
    for (int f = 0; f < F; ++f) data_[f] = model(truth_, f);
  }

  int num_frames() const override { return F_; }
  int pose_dims() const override { return 2; }
  int shape_dims() const override { return K_; }
  Eigen::VectorXd lower_bounds() const override { return lo_; }
  Eigen::VectorXd upper_bounds() const override { return hi_; }

  double evaluate(const Eigen::VectorXd& x) override {
    ++evaluate_calls;
    check_bounds(x);
    if (sleep_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(sleep_ms));
    if (evaluate_calls <= fail_first_evaluations) return kInf;  // simulate a bad proposal
    if (flat_energy) return *flat_energy;  // a plateau its linearization does not see
    double e = 0;
    for (int f = 0; f < F_; ++f) e += (model(x, f) - data_[f]).squaredNorm();
    return e;
  }

  double linearize(const Eigen::VectorXd& x, BlockArrowNormalEquations& neq) override {
    ++linearize_calls;
    check_bounds(x);
    const double b = K_ ? x(2 * F_) : truth_b_fixed;
    for (int f = 0; f < F_; ++f) {
      const double a = x(2 * f);
      Eigen::MatrixXd Jp(kSamples, 2), Js(kSamples, K_);
      for (int i = 0; i < kSamples; ++i) {
        const double t = 0.1 * i, ex = std::exp(-b * t);
        Jp.row(i) << ex, 1.0;
        if (K_) Js.row(i) << -a * t * ex, t;
      }
      neq.add_rows(f, Jp, Js, model(x, f) - data_[f]);
    }
    if (poison_linearization) neq.A(0)(0, 0) = poison;
    return neq.energy();
  }

  Eigen::VectorXd model(const Eigen::VectorXd& x, int f) const {
    const double a = x(2 * f), c = x(2 * f + 1);
    const double b = K_ ? x(2 * F_) : truth_b_fixed, s = K_ ? x(2 * F_ + 1) : 0.0;
    Eigen::VectorXd y(kSamples);
    for (int i = 0; i < kSamples; ++i) {
      const double t = 0.1 * i;
      y(i) = a * std::exp(-b * t) + c + s * t;
    }
    return y;
  }

  void check_bounds(const Eigen::VectorXd& x) {
    if ((x.array() < lo_.array()).any() || (x.array() > hi_.array()).any()) ++out_of_bounds_calls;
  }

  int F_, K_;
  double truth_b_fixed = 1.3;
  Eigen::VectorXd truth_, lo_, hi_;
  std::vector<Eigen::VectorXd> data_;
  int evaluate_calls = 0, linearize_calls = 0, out_of_bounds_calls = 0;
  int fail_first_evaluations = 0;
  std::optional<double> flat_energy;
  int sleep_ms = 0;
  bool poison_linearization = false;
  double poison = std::numeric_limits<double>::quiet_NaN();  // what A_0(0, 0) becomes
};

Eigen::VectorXd start_point(const ExpProblem& p) {
  Eigen::VectorXd x = p.truth_;
  for (int f = 0; f < p.F_; ++f) x.segment(2 * f, 2) << 0.5, 0.0;
  if (p.K_) x.tail(2) << 0.4, 0.0;
  return x;
}

LevenbergMarquardtOptions tight() {
  LevenbergMarquardtOptions o;
  o.function_tolerance = 1e-14;
  o.max_iterations = 200;
  return o;
}

void expect_monotone_history(const LevenbergMarquardtSummary& s) {
  ASSERT_FALSE(s.history.empty());
  for (size_t i = 1; i < s.history.size(); ++i) {
    const IterationRecord& h = s.history[i];
    EXPECT_LE(h.energy, s.history[i - 1].energy) << "iteration " << h.iteration;
    if (h.accepted) {
      EXPECT_LT(h.energy, s.history[i - 1].energy);
    } else {
      EXPECT_EQ(h.energy, s.history[i - 1].energy);
    }
    EXPECT_EQ(h.iteration, static_cast<int>(i));
    EXPECT_GE(h.seconds, s.history[i - 1].seconds);
  }
}

TEST(ProjectedLM, ConvergesToKnownMinimizer) {
  ExpProblem p(5);
  Eigen::VectorXd x = start_point(p);
  const LevenbergMarquardtSummary s = solve_projected_lm(p, x, tight());
  EXPECT_TRUE(s.converged()) << s.full_report();
  EXPECT_LE((x - p.truth_).norm(), 1e-6) << s.full_report();
  EXPECT_LT(s.final_energy, 1e-12);
  EXPECT_GT(s.initial_energy, 1.0);
  EXPECT_EQ(s.accepted_steps + s.rejected_steps, s.iterations);
  EXPECT_EQ(s.history.size(), static_cast<size_t>(s.iterations + 1));
  EXPECT_EQ(s.history.back().shape.size(), 2);
  EXPECT_NEAR(s.history.back().shape(0), 1.3, 1e-6);
  expect_monotone_history(s);
  EXPECT_NE(s.brief_report().find("accepted"), std::string::npos);
  EXPECT_NE(s.full_report().find("Termination"), std::string::npos);
}

TEST(ProjectedLM, PoseOnlyProblem) {
  ExpProblem p(3, /*shared=*/false);
  Eigen::VectorXd x = start_point(p);
  const LevenbergMarquardtSummary s = solve_projected_lm(p, x, tight());
  EXPECT_TRUE(s.converged()) << s.full_report();
  EXPECT_LE((x - p.truth_).norm(), 1e-6);
  EXPECT_EQ(s.history.back().shape.size(), 0);
}

// (fix_active_bounds, the bound that is active: true = b's lower bound, false = its upper).
class BoxTest : public ::testing::TestWithParam<std::tuple<bool, bool>> {};

TEST_P(BoxTest, ConstraintActiveAtOptimum) {
  const auto [fix_active, lower] = GetParam();
  ExpProblem p(4);
  const int ib = 2 * p.F_;  // b, true value 1.3
  const double bound = lower ? 1.6 : 1.0;
  (lower ? p.lo_ : p.hi_)(ib) = bound;
  p.lo_.head(2 * p.F_).setConstant(-5.0);
  p.hi_.head(2 * p.F_).setConstant(5.0);
  Eigen::VectorXd x = start_point(p);
  x(ib) = lower ? 0.4 : 3.0;  // infeasible start: projected first
  LevenbergMarquardtOptions o = tight();
  o.fix_active_bounds = fix_active;
  o.max_iterations = 500;
  const LevenbergMarquardtSummary s = solve_projected_lm(p, x, o);
  EXPECT_EQ(p.out_of_bounds_calls, 0);
  EXPECT_EQ(s.accepted_steps + s.rejected_steps, s.iterations);
  // The literal eq. 10 step may zig-zag on the bound until the iteration cap (docs/solve.md,
  // "Active bounds"; measured: the lower-bound case does); with the active set it converges.
  if (fix_active) {
    EXPECT_TRUE(s.converged()) << s.full_report();
  }
  EXPECT_EQ(x(ib), bound);  // exactly on the bound: Π clamps
  for (const IterationRecord& h : s.history) {
    if (lower) {
      EXPECT_GE(h.shape(0), bound);
    } else {
      EXPECT_LE(h.shape(0), bound);
    }
  }
  // KKT: free parameters have zero gradient, b's gradient pushes against the bound.
  BlockArrowNormalEquations neq(p.layout());
  p.linearize(x, neq);
  const Eigen::VectorXd g = neq.dense_rhs();  // Jᵀr = ½∇E
  for (int i = 0; i < g.size(); ++i) {
    if (i == ib) {
      // E decreases as b moves past the bound: down past a lower one, up past an upper one.
      if (lower) {
        EXPECT_GT(g(i), 1e-3);
      } else {
        EXPECT_LT(g(i), -1e-3);
      }
    } else if (fix_active) {
      // Only with the active set: the literal eq. 10 step zig-zags and can stall where
      // Π(x − δ) = x although the free gradient is not zero (docs/solve.md).
      EXPECT_NEAR(g(i), 0.0, 1e-7) << i << s.full_report();
    }
  }
  if (fix_active) {
    EXPECT_EQ(s.active_bounds, 1);
    EXPECT_LT(s.iterations, 40) << s.full_report();
  }
  expect_monotone_history(s);
}
INSTANTIATE_TEST_SUITE_P(ProjectedLM, BoxTest,
                         ::testing::Combine(::testing::Bool(), ::testing::Bool()));

// A parameter that starts on its bound with the descent pointing into the box is not held
// there: only a gradient that pushes outwards makes a bound active.
TEST(ProjectedLM, ABoundIsActiveOnlyWhenTheDescentPushesOutwards) {
  for (const bool lower : {true, false}) {
    ExpProblem p(3);
    const int ib = 2 * p.F_;  // b, true value 1.3
    Eigen::VectorXd x = start_point(p);
    x(ib) = lower ? 0.4 : 2.5;
    (lower ? p.lo_ : p.hi_)(ib) = x(ib);  // the start is on the bound, the optimum inside
    const LevenbergMarquardtSummary s = solve_projected_lm(p, x, tight());
    EXPECT_TRUE(s.converged()) << s.full_report();
    EXPECT_NEAR(x(ib), 1.3, 1e-6) << (lower ? "lower" : "upper");
    EXPECT_EQ(s.active_bounds, 0);
  }
}

// γ never drops below min_damping, however many steps are accepted (the factors themselves:
// DampingFollowsItsFactors).
TEST(ProjectedLM, DampingNeverDropsBelowItsFloor) {
  ExpProblem p(3);
  Eigen::VectorXd x = start_point(p);
  LevenbergMarquardtOptions o = tight();
  o.initial_damping = 1e-2;
  o.min_damping = 1e-4;
  const LevenbergMarquardtSummary s = solve_projected_lm(p, x, o);
  ASSERT_GT(s.accepted_steps, 3) << s.full_report();
  int at_floor = 0;
  for (const IterationRecord& h : s.history) {
    if (h.iteration == 0) continue;
    EXPECT_GE(h.damping, o.min_damping) << "iteration " << h.iteration;
    at_floor += h.damping == o.min_damping;
  }
  EXPECT_GT(at_floor, 0);  // the floor was reached, so it held
  EXPECT_GE(s.final_damping, o.min_damping);
}

// A proposal whose energy only equals the current one is rejected: on a plateau (where the
// finite differences see a slope the energy does not have) the iterate does not wander.
TEST(ProjectedLM, AProposalThatDoesNotLowerTheEnergyIsRejected) {
  ExpProblem p(2);
  const Eigen::VectorXd x0 = start_point(p);
  p.flat_energy = p.evaluate(x0);  // the linearization's E(x0) too
  Eigen::VectorXd x = x0;
  LevenbergMarquardtOptions o = tight();
  o.max_consecutive_rejections = 5;
  const LevenbergMarquardtSummary s = solve_projected_lm(p, x, o);
  EXPECT_EQ(s.accepted_steps, 0) << s.full_report();
  EXPECT_EQ(s.rejected_steps, 5);
  EXPECT_EQ(s.termination, TerminationReason::kTooManyRejections);
  EXPECT_EQ(x, x0);
  EXPECT_EQ(s.final_energy, *p.flat_energy);
}

TEST(ProjectedLM, RejectedStepsDoNotRelinearize) {
  ExpProblem p(3);
  p.fail_first_evaluations = 3;
  Eigen::VectorXd x = start_point(p);
  LevenbergMarquardtOptions o = tight();
  std::vector<int> linearizations_at;
  o.callback = [&](const IterationRecord&) {
    linearizations_at.push_back(p.linearize_calls);
    return true;
  };
  const LevenbergMarquardtSummary s = solve_projected_lm(p, x, o);
  ASSERT_GE(s.history.size(), 5u);
  for (int i = 1; i <= 3; ++i) {
    EXPECT_FALSE(s.history[i].accepted);
    EXPECT_NEAR(s.history[i].damping, o.initial_damping * std::pow(10.0, i - 1), 1e-15);
    EXPECT_EQ(linearizations_at[i], 1);  // still the initial linearization
  }
  EXPECT_TRUE(s.history[4].accepted);
  for (size_t i = 1; i < s.history.size(); ++i) {
    const int expected_new = s.history[i - 1].accepted && i > 1 ? 1 : 0;
    EXPECT_EQ(linearizations_at[i] - linearizations_at[i - 1], expected_new) << i;
  }
  EXPECT_EQ(s.linearizations, p.linearize_calls);
  EXPECT_EQ(s.evaluations, p.evaluate_calls);
  EXPECT_GE(s.rejected_steps, 3);
  EXPECT_TRUE(s.converged());
}

TEST(ProjectedLM, MaxIterations) {
  ExpProblem p(3);
  Eigen::VectorXd x = start_point(p);
  LevenbergMarquardtOptions o = tight();
  o.max_iterations = 2;
  const LevenbergMarquardtSummary s = solve_projected_lm(p, x, o);
  EXPECT_EQ(s.termination, TerminationReason::kMaxIterations);
  EXPECT_EQ(s.iterations, 2);
  EXPECT_FALSE(s.converged());
  EXPECT_LT(s.final_energy, s.initial_energy);
}

TEST(ProjectedLM, FunctionTolerance) {
  ExpProblem p(3);
  Eigen::VectorXd x = start_point(p);
  LevenbergMarquardtOptions o;
  o.function_tolerance = 0.5;  // loose: the first step that gains < 50 % stops it
  const LevenbergMarquardtSummary s = solve_projected_lm(p, x, o);
  EXPECT_EQ(s.termination, TerminationReason::kFunctionTolerance) << s.full_report();
  const IterationRecord& last = s.history.back();
  ASSERT_TRUE(last.accepted);
  const IterationRecord& prev = s.history[s.history.size() - 2];
  EXPECT_LT((prev.energy - last.energy) / prev.energy, 0.5);
}

TEST(ProjectedLM, TimeBudget) {
  ExpProblem p(2);
  p.sleep_ms = 20;
  Eigen::VectorXd x = start_point(p);
  LevenbergMarquardtOptions o = tight();
  o.time_budget_seconds = 0.05;
  const LevenbergMarquardtSummary s = solve_projected_lm(p, x, o);
  EXPECT_EQ(s.termination, TerminationReason::kTimeBudget) << s.full_report();
  EXPECT_LE(s.iterations, 4);
  EXPECT_GE(s.seconds_total, 0.05);
  EXPECT_GE(s.seconds_evaluate, 0.02 * s.evaluations * 0.9);
}

TEST(ProjectedLM, UserAbort) {
  ExpProblem p(2);
  Eigen::VectorXd x = start_point(p);
  LevenbergMarquardtOptions o = tight();
  o.callback = [](const IterationRecord& h) { return h.iteration < 2; };
  const LevenbergMarquardtSummary s = solve_projected_lm(p, x, o);
  EXPECT_EQ(s.termination, TerminationReason::kUserAbort);
  EXPECT_EQ(s.iterations, 2);
}

// Runs the LM on a problem whose A_0(0, 0) is `poison` after every linearization, from the
// start point, which the failed run must leave untouched.
LevenbergMarquardtSummary run_poisoned(double poison, int max_consecutive_rejections,
                                       LevenbergMarquardtOptions& o) {
  ExpProblem p(2);
  p.poison_linearization = true;
  p.poison = poison;
  Eigen::VectorXd x = start_point(p);
  const Eigen::VectorXd x0 = x;
  o = tight();
  o.max_consecutive_rejections = max_consecutive_rejections;
  LevenbergMarquardtSummary s = solve_projected_lm(p, x, o);
  EXPECT_EQ(x, x0);
  EXPECT_EQ(s.termination, TerminationReason::kLinearSolverFailure) << s.full_report();
  EXPECT_EQ(s.linearizations, 1);
  EXPECT_EQ(s.evaluations, 0);
  EXPECT_EQ(s.accepted_steps + s.rejected_steps, s.iterations);
  return s;
}

// Finite but indefinite at every γ up to max_damping: a solver failure once γ passes it.
TEST(ProjectedLM, LinearSolverFailureAtMaxDamping) {
  LevenbergMarquardtOptions o;
  const LevenbergMarquardtSummary s = run_poisoned(-1e12, 1000, o);
  EXPECT_GT(s.final_damping, o.max_damping);
}

// A NaN in JᵀJ stops the run at the first solve, naming the block, instead of six damped
// retries that ended as "no progress: too many rejected steps".
TEST(ProjectedLM, NonFiniteSystemStopsAtOnce) {
  LevenbergMarquardtOptions o;
  const LevenbergMarquardtSummary s = run_poisoned(std::nan(""), 6, o);
  EXPECT_EQ(s.linear_solver_failures, 1);
  EXPECT_EQ(s.iterations, 1);
  EXPECT_NE(s.message.find("frame 0's pose block holds NaN or Inf"), std::string::npos)
      << s.message;
}

// A finite system that no damping in reach makes positive definite: each rejection is a failed
// factorization, and the run says so rather than "no progress".
TEST(ProjectedLM, RejectionsThatAreAllFailedSolvesAreASolverFailure) {
  LevenbergMarquardtOptions o;
  const LevenbergMarquardtSummary s = run_poisoned(-1e12, 6, o);
  EXPECT_EQ(s.linear_solver_failures, 6);
  EXPECT_NE(s.message.find("frame 0's pose block is not positive definite"), std::string::npos)
      << s.message;
}

TEST(ProjectedLM, TooManyRejections) {
  ExpProblem p(2);
  p.fail_first_evaluations = 1000;
  Eigen::VectorXd x = start_point(p);
  LevenbergMarquardtOptions o = tight();
  o.max_consecutive_rejections = 4;
  const LevenbergMarquardtSummary s = solve_projected_lm(p, x, o);
  EXPECT_EQ(s.termination, TerminationReason::kTooManyRejections);
  EXPECT_EQ(s.rejected_steps, 4);
  o.max_consecutive_rejections = 1000;
  const LevenbergMarquardtSummary s2 = solve_projected_lm(p, x, o);
  EXPECT_EQ(s2.termination, TerminationReason::kDampingTooLarge);
  EXPECT_GT(s2.final_damping, o.max_damping);
}

// With step expansion the record's step length is that of the step taken (x − 2^e δ), so it is
// the distance the iterate moved.
TEST(ProjectedLM, StepNormIsThatOfTheExpandedStep) {
  ExpProblem p(2);
  const Eigen::VectorXd x0 = start_point(p);
  Eigen::VectorXd x = x0;
  LevenbergMarquardtOptions o = tight();
  o.initial_damping = 1e3;  // a short first step, so lengthening it pays
  o.max_step_expansions = 3;
  o.max_iterations = 1;
  const LevenbergMarquardtSummary s = solve_projected_lm(p, x, o);
  ASSERT_EQ(s.accepted_steps, 1);
  ASSERT_GT(s.step_expansions, 0);
  ASSERT_EQ(s.history.size(), 2u);
  EXPECT_NEAR(s.history[1].step_norm, (x - x0).norm(), 1e-12 * (x - x0).norm());
}

TEST(ProjectedLM, StartAtMinimumStopsImmediately) {
  ExpProblem p(2);
  Eigen::VectorXd x = p.truth_;
  const LevenbergMarquardtSummary s = solve_projected_lm(p, x);
  EXPECT_TRUE(s.converged());
  EXPECT_EQ(s.iterations, 0);
  EXPECT_EQ(x, p.truth_);
}

// Data no parameters fit exactly (E* > 0), so neither E = 0 nor a zero step ends the run.
ExpProblem inconsistent_problem() {
  ExpProblem p(3);
  p.data_[1](7) += 0.05;
  return p;
}

// With the other stops off, the run ends at a linearization whose projected gradient is under
// gradient_tolerance; started again from there, it stops before any iteration.
TEST(ProjectedLM, GradientToleranceStopsAtAFirstOrderPoint) {
  ExpProblem p = inconsistent_problem();
  Eigen::VectorXd x = start_point(p);
  LevenbergMarquardtOptions o = tight();
  o.function_tolerance = 0;  // an accepted step always lowers E: never
  o.parameter_tolerance = 0;
  o.gradient_tolerance = 1e-6;
  const LevenbergMarquardtSummary s = solve_projected_lm(p, x, o);
  EXPECT_EQ(s.termination, TerminationReason::kGradientTolerance) << s.full_report();
  EXPECT_GT(s.accepted_steps, 0);
  EXPECT_GT(s.final_energy, 0);
  EXPECT_TRUE(s.history.back().accepted);  // the test follows a step's linearization
  Eigen::VectorXd again = x;
  const LevenbergMarquardtSummary s2 = solve_projected_lm(p, again, o);
  EXPECT_EQ(s2.termination, TerminationReason::kGradientTolerance) << s2.full_report();
  EXPECT_EQ(s2.iterations, 0);
  EXPECT_EQ(again, x);
  // A tolerance below what the start point has does not stop it there.
  Eigen::VectorXd far = start_point(p);
  o.gradient_tolerance = 1e-12;
  o.max_iterations = 3;
  EXPECT_EQ(solve_projected_lm(p, far, o).termination, TerminationReason::kMaxIterations);
}

// With the other stops off, the run ends on the first proposal that moves x by no more than
// parameter_tolerance·(‖x‖ + parameter_tolerance); that proposal is not taken.
TEST(ProjectedLM, ParameterToleranceStopsWhenTheStepVanishes) {
  ExpProblem p = inconsistent_problem();
  Eigen::VectorXd x = start_point(p);
  LevenbergMarquardtOptions o = tight();
  o.function_tolerance = 0;
  o.gradient_tolerance = 0;
  o.parameter_tolerance = 1e-7;
  const LevenbergMarquardtSummary s = solve_projected_lm(p, x, o);
  EXPECT_EQ(s.termination, TerminationReason::kParameterTolerance) << s.full_report();
  EXPECT_GT(s.accepted_steps, 0);
  const IterationRecord& last = s.history.back();
  EXPECT_FALSE(last.accepted);
  EXPECT_LE(last.step_norm, o.parameter_tolerance * (x.norm() + o.parameter_tolerance));
  EXPECT_EQ(last.energy, s.history[s.history.size() - 2].energy);
  EXPECT_EQ(s.accepted_steps + s.rejected_steps, s.iterations);
}

// γ is multiplied by damping_decrease after an accepted step (floored at min_damping) and by
// damping_increase after a rejected one, whatever the factors are set to.
TEST(ProjectedLM, DampingFollowsItsFactors) {
  for (const double decrease : {0.1, 0.5}) {
    ExpProblem p(3);
    p.fail_first_evaluations = 2;  // two rejections first
    Eigen::VectorXd x = start_point(p);
    LevenbergMarquardtOptions o = tight();
    o.initial_damping = 1e-2;
    o.damping_decrease = decrease;
    o.damping_increase = 4;
    const LevenbergMarquardtSummary s = solve_projected_lm(p, x, o);
    ASSERT_GT(s.accepted_steps, 3) << s.full_report();
    ASSERT_GE(s.rejected_steps, 2);
    for (size_t i = 1; i + 1 < s.history.size(); ++i) {
      const IterationRecord& h = s.history[i];
      const double want = h.accepted ? std::max(h.damping * decrease, o.min_damping)
                                     : h.damping * o.damping_increase;
      EXPECT_EQ(s.history[i + 1].damping, want) << "iteration " << h.iteration;
    }
  }
}

// Options the solver cannot run as documented are refused by name before any work; each of
// these ran before (a NaN γ0 "converged" at the start, an increase factor of 1 retried one step).
TEST(ProjectedLM, RefusesOptionsItCannotRunAsDocumented) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto refused = [](auto set, const std::string& words) {
    SCOPED_TRACE(words);
    ExpProblem p(2);
    Eigen::VectorXd x = p.truth_ * 0.9;
    LevenbergMarquardtOptions o;
    set(o);
    try {
      solve_projected_lm(p, x, o);
      ADD_FAILURE() << "no glove::Error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
    EXPECT_EQ(p.linearize_calls, 0) << "refused only after it had started";
  };
  refused([&](auto& o) { o.initial_damping = nan; }, "initial_damping is nan");
  refused([](auto& o) { o.initial_damping = 0; }, "initial_damping is 0, not a number in (0,");
  refused([](auto& o) { o.damping_decrease = 0; }, "damping_decrease is 0");
  refused([](auto& o) { o.damping_decrease = 2; }, "damping_decrease is 2");
  refused([](auto& o) { o.damping_increase = 1; }, "damping_increase is 1");
  refused([](auto& o) { o.min_damping = 1e11; }, "min_damping is 1e+11: above max_damping");
  refused([](auto& o) { o.max_iterations = -1; }, "max_iterations is -1");
  refused([](auto& o) { o.max_consecutive_rejections = 0; }, "max_consecutive_rejections is 0");
  refused([&](auto& o) { o.function_tolerance = nan; }, "function_tolerance is nan");
  refused([](auto& o) { o.gradient_tolerance = -1; }, "gradient_tolerance is -1");
  refused([](auto& o) { o.time_budget_seconds = -1; }, "time_budget_seconds is -1");
  refused([](auto& o) { o.max_step_expansions = 5000; }, "max_step_expansions is 5000");
  refused([](auto& o) { o.damping.min_diagonal = -1; }, "damping.min_diagonal is -1");
  refused([&](auto& o) { o.damping.max_diagonal = nan; }, "damping.max_diagonal is nan");
  // The defaults pass (the calibration's: tests/calibrate_synthetic_test.cpp, InputChecks); a
  // max_damping of +inf is allowed.
  EXPECT_NO_THROW(check_options(LevenbergMarquardtOptions{}));
  LevenbergMarquardtOptions unbounded;
  unbounded.max_damping = std::numeric_limits<double>::infinity();
  EXPECT_NO_THROW(check_options(unbounded));
}

TEST(LevenbergMarquardtSummary, AppendContinuesCountsAndHistory) {
  LevenbergMarquardtSummary a, b;
  a.iterations = 3, a.accepted_steps = 2, a.rejected_steps = 1, a.seconds_total = 1.5;
  a.initial_energy = 10, a.final_energy = 4;
  auto record = [](int it, double e, double sec) {
    IterationRecord r;
    r.iteration = it, r.energy = e, r.seconds = sec;
    return r;
  };
  for (int k = 0; k <= 3; ++k) a.history.push_back(record(k, 10.0 - 2 * k, 0.5 * k));
  b.iterations = 2, b.accepted_steps = 1, b.rejected_steps = 1, b.seconds_total = 0.5;
  b.initial_energy = 4, b.final_energy = 3, b.termination = TerminationReason::kUserAbort;
  for (int k = 0; k <= 2; ++k) b.history.push_back(record(k, 4.0 - 0.5 * k, 0.25 * k));
  a.append(b);
  EXPECT_EQ(a.iterations, 5);
  EXPECT_EQ(a.accepted_steps, 3);
  EXPECT_EQ(a.rejected_steps, 2);
  EXPECT_DOUBLE_EQ(a.seconds_total, 2.0);
  EXPECT_EQ(a.initial_energy, 10);
  EXPECT_EQ(a.final_energy, 3);
  EXPECT_EQ(a.termination, TerminationReason::kUserAbort);
  ASSERT_EQ(a.history.size(), 6u);  // b's iteration 0 repeats a's last point
  for (int k = 0; k < 6; ++k) EXPECT_EQ(a.history[k].iteration, k);
  EXPECT_DOUBLE_EQ(a.history[5].seconds, 2.0);
  EXPECT_EQ(a.history[5].energy, 3.0);
}

// A second run from a point the caller moved (eval real's re-initialization): its iteration 0
// is a new point, kept in the history at the first run's last iteration number.
TEST(LevenbergMarquardtSummary, AppendKeepsTheStartOfARunFromAMovedPoint) {
  LevenbergMarquardtSummary a, b;
  auto record = [](int it, double e) {
    IterationRecord r;
    r.iteration = it, r.energy = e, r.accepted = true;
    return r;
  };
  a.iterations = 2;
  for (int k = 0; k <= 2; ++k) a.history.push_back(record(k, 10.0 - k));  // ends at 8
  b.iterations = 1;
  b.history = {record(0, 6.0), record(1, 5.0)};  // restarted at 6
  a.append(b);
  ASSERT_EQ(a.history.size(), 5u);
  EXPECT_EQ(a.history[3].iteration, 2);
  EXPECT_EQ(a.history[3].energy, 6.0);
  EXPECT_TRUE(a.history[3].accepted);
  EXPECT_EQ(a.history[4].iteration, 3);
}

// The next run's start is the same point summed in another order (linearize against evaluate):
// equal to rounding is not moved, so no repeated record appears.
TEST(LevenbergMarquardtSummary, AppendTakesAStartEqualToRoundingAsTheSamePoint) {
  LevenbergMarquardtSummary a, b;
  auto record = [](int it, double e) {
    IterationRecord r;
    r.iteration = it, r.energy = e;
    return r;
  };
  a.iterations = 1;
  a.history = {record(0, 2.0), record(1, 1e-3)};
  b.iterations = 1;
  b.history = {record(0, std::nextafter(1e-3, 1.0) * (1 + 1e-13)), record(1, 9e-4)};
  a.append(b);
  ASSERT_EQ(a.history.size(), 3u);
  EXPECT_EQ(a.history[2].iteration, 2);
  EXPECT_EQ(a.history[2].energy, 9e-4);
}

}  // namespace
}  // namespace glove
