#pragma once
// Projected Levenberg-Marquardt (paper Sec. 6, eq. 10; Kanzow, Yamashita & Fukushima 2004):
//   x_prop = Π(x − (JᵀJ + γ·diag(JᵀJ))⁻¹ Jᵀr),  Π = clamp to the box [lower, upper].
// Accept if E(x_prop) < E(x) (γ ← 0.1γ, relinearize), else γ ← 10γ and re-solve the SAME
// linearization. The problem (LeastSquaresProblem) is described separately from the solver and
// only fills a BlockArrowNormalEquations; the solver knows nothing about the energy terms.
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "solve/normal_equations.h"

namespace glove {

// x = [θ_1; …; θ_F; β]: F frames of P pose parameters, K shared shape parameters.
class LeastSquaresProblem {
 public:
  virtual ~LeastSquaresProblem() = default;

  virtual int num_frames() const = 0;
  virtual int pose_dims() const = 0;
  virtual int shape_dims() const = 0;
  BlockArrowLayout layout() const { return {num_frames(), pose_dims(), shape_dims()}; }
  int num_parameters() const { return layout().size(); }

  // Box constraints on the full x; ±infinity where unbounded. Defaults: unbounded.
  virtual Eigen::VectorXd lower_bounds() const;
  virtual Eigen::VectorXd upper_bounds() const;

  // E(x) = Σ r(x)², no derivatives. May evaluate frames in parallel internally.
  virtual double evaluate(const Eigen::VectorXd& x) = 0;
  // Adds JᵀJ, Jᵀr and rᵀr at x into neq (which the solver has zeroed and sized to layout()) and
  // returns E(x). Must agree with evaluate(x): the solver compares evaluate() values against it.
  virtual double linearize(const Eigen::VectorXd& x, BlockArrowNormalEquations& neq) = 0;
  // x moved by a step in the coordinates linearize()'s Jacobian is taken in (Ceres calls this a
  // manifold's Plus). Default x + step; a problem whose Jacobian treats some parameters as local
  // increments (a rotation about its current value) composes them here. The solver projects
  // the result onto the box.
  virtual Eigen::VectorXd retract(const Eigen::VectorXd& x, const Eigen::VectorXd& step) const {
    return x + step;
  }
};

enum class TerminationReason {
  kFunctionTolerance,    // converged: relative decrease of an accepted step < tolerance
  kParameterTolerance,   // converged: the projected step is (numerically) zero
  kGradientTolerance,    // converged: the projected gradient vanishes (first-order optimal)
  kMaxIterations,        // iteration limit reached
  kTimeBudget,           // time_budget_seconds exceeded
  kDampingTooLarge,      // no progress: γ rose above max_damping
  kTooManyRejections,    // no progress: max_consecutive_rejections rejected steps in a row
  kUserAbort,            // the callback returned false
  kLinearSolverFailure,  // the damped system held NaN/Inf, or could not be factored at any γ tried
  kNonFiniteEnergy,      // E(x0) is NaN/inf: nothing sensible can be done
};
const char* to_string(TerminationReason reason);

struct IterationRecord {
  int iteration = 0;           // 0 is the initial point; each later one is one solve + evaluate
  double energy = 0;           // E at the current x after the accept/reject decision
  double proposed_energy = 0;  // E(x_prop) (NaN when no proposal was evaluated)
  bool accepted = false;
  double damping = 0;     // γ used for this step's solve
  double step_norm = 0;   // ‖x_prop − x‖ after projection
  Eigen::VectorXd shape;  // β part of the current x, for convergence plots (Fig. 6)
  double seconds = 0;     // since the start of the solve
};

struct LevenbergMarquardtOptions {
  double initial_damping = 1e-3;  // γ0 (the paper does not state one)
  double damping_decrease = 0.1;  // γ ← 0.1γ on acceptance (paper Sec. 6)
  double damping_increase = 10;   // γ ← 10γ on rejection (paper Sec. 6)
  double min_damping = 1e-12;     // γ never drops below this: keeps D_f definite
  double max_damping = 1e10;      // stop (kDampingTooLarge) when γ exceeds this
  int max_iterations = 50;        // solve+evaluate attempts, accepted or rejected
  int max_consecutive_rejections = 20;
  // Stop after an accepted step with (E − E_prop) / E < function_tolerance.
  double function_tolerance = 1e-4;
  // Stop when ‖Π(x − δ) − x‖ ≤ parameter_tolerance·(‖x‖ + parameter_tolerance): nothing moves,
  // e.g. every free direction points out of the box.
  double parameter_tolerance = 1e-10;
  // Stop at a linearization with max_i |x_i − Π(x − Jᵀr)_i| ≤ gradient_tolerance (the projected
  // gradient of E/2; zero at a KKT point of the box-constrained problem).
  double gradient_tolerance = 1e-10;
  double time_budget_seconds = 0;  // 0 = none; checked before each iteration
  // Hold still the parameters that sit on a bound with the gradient pushing outward (Bertsekas'
  // projected Newton active set) and solve for the others. Without it (false: the literal
  // eq. 10) the unconstrained step of the free parameters assumes the blocked ones move, which
  // zig-zags and converges only linearly once a bound is active. Identical to eq. 10 while no
  // bound is active.
  bool fix_active_bounds = true;
  DampingOptions damping;  // how diag(JᵀJ) becomes the damping matrix
  // After an accepted step δ, also try x − 2δ, x − 4δ, … (up to this many, projected) and keep
  // the best while the energy falls: one evaluation each, no linearization. 0 = plain LM.
  int max_step_expansions = 0;
  bool record_history = true;  // fill Summary::history
  // Called after every iteration (and once for iteration 0); return false to stop (kUserAbort).
  std::function<bool(const IterationRecord&)> callback;
};

struct LevenbergMarquardtSummary {
  TerminationReason termination = TerminationReason::kMaxIterations;
  std::string message;  // human-readable detail for the termination
  int iterations = 0;   // solve + evaluate attempts
  int accepted_steps = 0;
  int rejected_steps = 0;
  int linearizations = 0;
  int evaluations = 0;
  int linear_solver_failures = 0;
  int step_expansions = 0;  // accepted steps lengthened by max_step_expansions
  int active_bounds = 0;    // parameters held at a bound at the last linearization
  double initial_energy = 0;
  double final_energy = 0;
  double final_damping = 0;
  double seconds_total = 0;
  double seconds_linearize = 0;
  double seconds_evaluate = 0;
  double seconds_solve = 0;  // linear solves (Schur)
  std::vector<IterationRecord> history;

  // Converged by a tolerance (as opposed to running out of iterations, time or progress).
  bool converged() const;
  std::string brief_report() const;  // one line
  // Appends a run that started where this one stopped: counts and times are summed; the
  // termination, message, final energy, damping and active bounds become `next`'s; its history
  // follows ours with the iteration numbers and clock continued, less its iteration 0 where that
  // repeats our last point (kept where the caller moved the point in between, e.g. restarted
  // from other poses).
  void append(const LevenbergMarquardtSummary& next);
  std::string full_report() const;  // multi-line table
};

// Throws glove::Error naming `what` and the field for options the solver cannot run as
// documented: γ0 not a positive number, a decrease factor outside (0, 1], an increase factor
// not above 1, min_damping negative or above max_damping, a tolerance or time budget negative
// or NaN, max_iterations below 0, max_consecutive_rejections below 1, max_step_expansions
// outside 0..1000, damping diagonal bounds negative or out of order. solve_projected_lm calls it.
void check_options(const LevenbergMarquardtOptions& o,
                   const std::string& what = "solve_projected_lm");

// Minimizes E over the box starting from x (projected onto the box first; ±inf entries clamp to
// the bounds); x is overwritten with the best point found (the last accepted one). Throws
// glove::Error for an x of the wrong size, a NaN in x, bounds that cross, or options
// check_options refuses.
LevenbergMarquardtSummary solve_projected_lm(LeastSquaresProblem& problem, Eigen::VectorXd& x,
                                             const LevenbergMarquardtOptions& options = {});

}  // namespace glove
