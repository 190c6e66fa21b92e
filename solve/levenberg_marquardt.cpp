#include "solve/levenberg_marquardt.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "common/error.h"
#include "common/option_checks.h"

namespace glove {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string solve_failure_message(const LinearSolveStats& s, int num_frames) {
  const std::string block = s.failed_block == num_frames
                                ? "the shape block (Schur complement)"
                                : "frame " + std::to_string(s.failed_block) + "'s pose block";
  return s.non_finite ? block + " holds NaN or Inf (a non-finite Jacobian or residual)"
                      : block + " is not positive definite";
}

}  // namespace

Eigen::VectorXd LeastSquaresProblem::lower_bounds() const {
  return Eigen::VectorXd::Constant(num_parameters(), -std::numeric_limits<double>::infinity());
}

Eigen::VectorXd LeastSquaresProblem::upper_bounds() const {
  return Eigen::VectorXd::Constant(num_parameters(), std::numeric_limits<double>::infinity());
}

const char* to_string(TerminationReason reason) {
  switch (reason) {
    case TerminationReason::kFunctionTolerance:
      return "function tolerance reached";
    case TerminationReason::kParameterTolerance:
      return "parameter tolerance reached";
    case TerminationReason::kGradientTolerance:
      return "gradient tolerance reached";
    case TerminationReason::kMaxIterations:
      return "maximum iterations reached";
    case TerminationReason::kTimeBudget:
      return "time budget exceeded";
    case TerminationReason::kDampingTooLarge:
      return "no progress: damping too large";
    case TerminationReason::kTooManyRejections:
      return "no progress: too many rejected steps";
    case TerminationReason::kUserAbort:
      return "aborted by callback";
    case TerminationReason::kLinearSolverFailure:
      return "linear solver failure";
    case TerminationReason::kNonFiniteEnergy:
      return "non-finite initial energy";
  }
  return "unknown";
}

bool LevenbergMarquardtSummary::converged() const {
  return termination == TerminationReason::kFunctionTolerance ||
         termination == TerminationReason::kParameterTolerance ||
         termination == TerminationReason::kGradientTolerance;
}

void LevenbergMarquardtSummary::append(const LevenbergMarquardtSummary& s) {
  const int it0 = iterations;
  const double sec0 = seconds_total;
  termination = s.termination;
  message = s.message;
  iterations += s.iterations;
  accepted_steps += s.accepted_steps;
  rejected_steps += s.rejected_steps;
  linearizations += s.linearizations;
  evaluations += s.evaluations;
  linear_solver_failures += s.linear_solver_failures;
  step_expansions += s.step_expansions;
  active_bounds = s.active_bounds;
  final_energy = s.final_energy;
  final_damping = s.final_damping;
  seconds_total += s.seconds_total;
  seconds_linearize += s.seconds_linearize;
  seconds_evaluate += s.seconds_evaluate;
  seconds_solve += s.seconds_solve;
  // The next run's iteration 0 repeats our last point unless the caller moved it in between (a
  // re-initialization): then it is kept, as an accepted point, so the plot shows the jump.
  // Compared to rounding: linearize() and evaluate() sum the same energy in another order.
  const auto differ = [](double a, double b) {
    return std::abs(a - b) > 1e-9 * std::max(std::abs(a), std::abs(b));
  };
  const bool moved = !s.history.empty() && !history.empty() &&
                     differ(s.history.front().energy, history.back().energy);
  for (size_t k = moved ? 0 : 1; k < s.history.size(); ++k) {
    IterationRecord rec = s.history[k];
    rec.iteration += it0;
    rec.seconds += sec0;
    history.push_back(std::move(rec));
  }
}

std::string LevenbergMarquardtSummary::brief_report() const {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "Projected LM: %s. E %.6e -> %.6e, %d iterations (%d accepted, %d rejected), "
                "%.3f s",
                to_string(termination), initial_energy, final_energy, iterations, accepted_steps,
                rejected_steps, seconds_total);
  return buf;
}

std::string LevenbergMarquardtSummary::full_report() const {
  std::ostringstream os;
  char buf[256];
  os << "Projected Levenberg-Marquardt report\n";
  if (!history.empty()) {
    os << " iter      energy    proposed  acc      damping   step_norm     time\n";
    for (const IterationRecord& h : history) {
      std::snprintf(buf, sizeof buf, "%5d %11.5e %11.5e  %s %11.3e %11.3e %8.3f\n", h.iteration,
                    h.energy, h.proposed_energy, h.accepted ? "yes" : " no", h.damping, h.step_norm,
                    h.seconds);
      os << buf;
    }
  }
  std::snprintf(buf, sizeof buf,
                "Initial energy     %.10e\nFinal energy       %.10e\nChange             %.10e\n",
                initial_energy, final_energy, initial_energy - final_energy);
  os << buf;
  std::snprintf(buf, sizeof buf,
                "Iterations         %d (accepted %d, rejected %d)\n"
                "Linearizations     %d\nEvaluations        %d\nLinear failures    %d\n"
                "Final damping      %.3e\n",
                iterations, accepted_steps, rejected_steps, linearizations, evaluations,
                linear_solver_failures, final_damping);
  os << buf;
  std::snprintf(buf, sizeof buf,
                "Time linearize     %.4f s\nTime evaluate      %.4f s\nTime linear solve  %.4f s\n"
                "Time total         %.4f s\n",
                seconds_linearize, seconds_evaluate, seconds_solve, seconds_total);
  os << buf;
  os << "Termination        " << to_string(termination);
  if (!message.empty()) os << " (" << message << ")";
  os << "\n";
  return os.str();
}

void check_options(const LevenbergMarquardtOptions& o, const std::string& what) {
  // Without these the solver runs and says something wrong: a NaN γ0 or tolerance ends
  // "converged" at the start, an increase factor of 1 retries one rejected step until the
  // iterations run out, a decrease factor above 1 raises γ on every accepted step.
  const OptionChecks c(what, "LevenbergMarquardtOptions");
  const double inf = std::numeric_limits<double>::infinity();
  c.above(o.initial_damping, 0, 1e30, "initial_damping");
  c.above(o.damping_decrease, 0, 1, "damping_decrease");
  c.above(o.damping_increase, 1, 1e30, "damping_increase");
  c.above(o.max_damping, 0, inf, "max_damping");
  c.number(o.min_damping, 0, inf, "min_damping");
  if (o.min_damping > o.max_damping) c.fail(o.min_damping, "min_damping", "above max_damping");
  c.count(o.max_iterations, 0, 1 << 30, "max_iterations");
  c.count(o.max_consecutive_rejections, 1, 1 << 30, "max_consecutive_rejections");
  c.number(o.function_tolerance, 0, inf, "function_tolerance");
  c.number(o.parameter_tolerance, 0, inf, "parameter_tolerance");
  c.number(o.gradient_tolerance, 0, inf, "gradient_tolerance");
  c.number(o.time_budget_seconds, 0, inf, "time_budget_seconds");
  c.count(o.max_step_expansions, 0, 1000, "max_step_expansions");
  c.above(o.damping.max_diagonal, 0, inf, "damping.max_diagonal");
  c.number(o.damping.min_diagonal, 0, inf, "damping.min_diagonal");
  if (o.damping.min_diagonal > o.damping.max_diagonal)
    c.fail(o.damping.min_diagonal, "damping.min_diagonal", "above damping.max_diagonal");
}

LevenbergMarquardtSummary solve_projected_lm(LeastSquaresProblem& problem, Eigen::VectorXd& x,
                                             const LevenbergMarquardtOptions& options) {
  const Clock::time_point t0 = Clock::now();
  check_options(options);
  const BlockArrowLayout layout = problem.layout();
  const int n = layout.size();
  if (x.size() != n) {
    throw Error("solve_projected_lm", "x has " + std::to_string(x.size()) +
                                          " entries, the problem has " + std::to_string(n));
  }
  const Eigen::VectorXd lo = problem.lower_bounds(), hi = problem.upper_bounds();
  if (lo.size() != n || hi.size() != n) throw Error("solve_projected_lm", "bounds size != x size");
  if ((lo.array() > hi.array()).any()) throw Error("solve_projected_lm", "lower bound > upper");
  // Π clamps ±inf to the bounds but leaves a NaN entry NaN (and the energy of a NaN start can be
  // finite: a frame that draws nothing), so the solver would "converge" without moving it.
  if (x.array().isNaN().any()) throw Error("solve_projected_lm", "the start point has a NaN entry");
  auto project = [&](const Eigen::VectorXd& v) -> Eigen::VectorXd {
    return v.cwiseMax(lo).cwiseMin(hi);
  };

  LevenbergMarquardtSummary sum;
  BlockArrowNormalEquations neq(layout);
  auto linearize = [&](const Eigen::VectorXd& at) {
    const Clock::time_point t = Clock::now();
    neq.set_zero();
    const double e = problem.linearize(at, neq);
    ++sum.linearizations;
    sum.seconds_linearize += seconds_since(t);
    return e;
  };
  // After each linearization: gradient direction g = Jᵀr (½∇E), the active bound set, and the
  // projected-gradient convergence test.
  Eigen::VectorXd g;
  std::vector<bool> fixed(n, false);
  auto after_linearize = [&] {
    g = neq.dense_rhs();
    sum.active_bounds = 0;
    for (int i = 0; i < n; ++i) {
      fixed[i] =
          options.fix_active_bounds && ((x(i) <= lo(i) && g(i) > 0) || (x(i) >= hi(i) && g(i) < 0));
      sum.active_bounds += fixed[i];
    }
    return (x - project(x - g)).lpNorm<Eigen::Infinity>() <= options.gradient_tolerance;
  };
  auto evaluate = [&](const Eigen::VectorXd& at) {
    const Clock::time_point t = Clock::now();
    const double e = problem.evaluate(at);
    ++sum.evaluations;
    sum.seconds_evaluate += seconds_since(t);
    return e;
  };

  double gamma = std::max(options.initial_damping, options.min_damping);
  // Returns false when the callback asks to stop.
  auto record = [&](IterationRecord rec) {
    rec.shape = x.tail(layout.shape_dims);
    rec.seconds = seconds_since(t0);
    const bool go_on = !options.callback || options.callback(rec);
    if (options.record_history) sum.history.push_back(std::move(rec));
    return go_on;
  };
  auto finish = [&](TerminationReason why, double energy, std::string message = {}) {
    sum.termination = why;
    sum.message = std::move(message);
    sum.final_energy = energy;
    sum.final_damping = gamma;
    sum.seconds_total = seconds_since(t0);
    return sum;
  };

  x = project(x);
  double energy = linearize(x);
  sum.initial_energy = energy;
  if (!std::isfinite(energy)) return finish(TerminationReason::kNonFiniteEnergy, energy);
  {
    IterationRecord rec;
    rec.energy = energy;
    rec.proposed_energy = std::numeric_limits<double>::quiet_NaN();
    rec.accepted = true;
    rec.damping = gamma;
    if (!record(rec)) return finish(TerminationReason::kUserAbort, energy);
  }
  if (energy == 0) return finish(TerminationReason::kFunctionTolerance, energy, "E(x0) = 0");
  if (after_linearize()) return finish(TerminationReason::kGradientTolerance, energy);

  Eigen::VectorXd delta, x_prop;
  int consecutive_rejections = 0;
  int consecutive_solve_failures = 0;  // of those rejections, failed factorizations
  while (true) {
    if (sum.iterations >= options.max_iterations) {
      return finish(TerminationReason::kMaxIterations, energy);
    }
    if (options.time_budget_seconds > 0 && seconds_since(t0) >= options.time_budget_seconds) {
      return finish(TerminationReason::kTimeBudget, energy);
    }
    ++sum.iterations;
    IterationRecord rec;
    rec.iteration = sum.iterations;
    rec.damping = gamma;
    rec.proposed_energy = std::numeric_limits<double>::quiet_NaN();

    const Clock::time_point ts = Clock::now();
    LinearSolveStats stats;
    const bool solved =
        neq.solve(gamma, delta, options.damping, &stats, sum.active_bounds > 0 ? &fixed : nullptr);
    sum.seconds_solve += seconds_since(ts);

    bool accepted = false;
    double rel_decrease = 0;
    if (solved) {
      x_prop = project(problem.retract(x, -delta));
      rec.step_norm = (x_prop - x).norm();
      if (rec.step_norm <= options.parameter_tolerance * (x.norm() + options.parameter_tolerance)) {
        rec.energy = energy;
        ++sum.rejected_steps;  // a proposal not taken, so accepted + rejected = iterations
        record(rec);
        return finish(TerminationReason::kParameterTolerance, energy);
      }
      const double e_prop = evaluate(x_prop);
      rec.proposed_energy = e_prop;
      if (e_prop < energy) {  // false for NaN too
        accepted = true;
        // Step expansion: evaluations are far cheaper than linearizations for render-and-compare
        // energies, so try the same direction 2x, 4x, ... further while the energy keeps falling.
        double best = e_prop;
        for (int e = 0; e < options.max_step_expansions; ++e) {
          const double scale = std::ldexp(1.0, e + 1);
          Eigen::VectorXd x_far = project(problem.retract(x, -scale * delta));
          const double e_far = evaluate(x_far);
          if (!(e_far < best)) break;
          best = e_far;
          x_prop = std::move(x_far);
          ++sum.step_expansions;
        }
        rec.proposed_energy = best;
        rec.step_norm = (x_prop - x).norm();  // of the step taken, expanded or not
        rel_decrease = (energy - best) / energy;
        x = x_prop;
        energy = best;
      }
    } else {
      ++sum.linear_solver_failures;
      // NaN or Inf in the system: damping cannot mend it, so do not retry with more.
      if (stats.non_finite) {
        rec.energy = energy;
        ++sum.rejected_steps;
        record(rec);
        return finish(TerminationReason::kLinearSolverFailure, energy,
                      solve_failure_message(stats, neq.num_frames()));
      }
      ++consecutive_solve_failures;
    }
    rec.accepted = accepted;
    rec.energy = energy;

    if (accepted) {
      ++sum.accepted_steps;
      consecutive_rejections = 0;
      consecutive_solve_failures = 0;
      gamma = std::max(gamma * options.damping_decrease, options.min_damping);
      if (!record(rec)) return finish(TerminationReason::kUserAbort, energy);
      if (rel_decrease < options.function_tolerance || energy == 0) {
        return finish(TerminationReason::kFunctionTolerance, energy);
      }
      linearize(x);  // its energy equals `energy` by contract; keep evaluate()'s for consistency
      if (after_linearize()) return finish(TerminationReason::kGradientTolerance, energy);
    } else {
      // Rejection reuses the current linearization: only γ changes (cheap, no relinearize).
      ++sum.rejected_steps;
      ++consecutive_rejections;
      gamma *= options.damping_increase;
      if (!record(rec)) return finish(TerminationReason::kUserAbort, energy);
      if (gamma > options.max_damping) {
        if (!solved) {
          return finish(TerminationReason::kLinearSolverFailure, energy,
                        solve_failure_message(stats, neq.num_frames()));
        }
        return finish(TerminationReason::kDampingTooLarge, energy);
      }
      if (consecutive_rejections >= options.max_consecutive_rejections) {
        // Every one of them a failed factorization: say so, not "no progress".
        if (consecutive_solve_failures == consecutive_rejections)
          return finish(TerminationReason::kLinearSolverFailure, energy,
                        solve_failure_message(stats, neq.num_frames()));
        return finish(TerminationReason::kTooManyRejections, energy);
      }
    }
  }
}

}  // namespace glove
