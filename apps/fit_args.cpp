#include "apps/fit_args.h"

#include "apps/commands.h"

namespace glove::cli {

PoseInitOptions FitArgs::init() const {
  PoseInitOptions o = RealEvalOptions{}.init;
  o.tile = tile;
  o.seed = seed;
  o.restarts = init_restarts;
  return o;
}

PersonalizationOptions FitArgs::fit() const {
  PersonalizationOptions o;
  o.calibration.solver.max_iterations = max_iterations;
  o.calibration.step_scales = step_scales;
  o.reinit = !no_reinit;
  o.polish_rounds = polish_rounds;
  o.search = init();
  return o;
}

void add_fit_options(CLI::App* c, FitArgs& a) {
  c->add_option("--tile", a.tile, "tile size W = H of the fit and the initializer's scoring")
      ->check(CLI::Range(16, 1024))
      ->capture_default_str();
  c->add_option("--max-iterations", a.max_iterations,
                "LM iteration cap of each LM run (one per step scale, and again after the "
                "re-initialization); 0 takes no LM step, the pose searches still run")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  c->add_option("--seed", a.seed, "seed of the pose initializer and the pose searches")
      ->check(kSeed)
      ->capture_default_str();
  c->add_option("--init-restarts", a.init_restarts,
                "independent runs of the pose initializer per frame, the best kept")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  c->add_option("--step-scales", a.step_scales,
                "finite-difference width scales the LM runs in turn, comma separated (1 = the "
                "paper's Table 1 steps)")
      ->delimiter(',')
      ->check(kFiniteNumber)
      ->check(kPositiveNumber)
      ->capture_default_str();
  c->add_option("--polish-rounds", a.polish_rounds,
                "rounds of the derivative-free pose polish after the fit (0: off)")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  c->add_flag("--no-reinit", a.no_reinit,
              "skip re-searching every pose with the fitted beta and fitting again");
}

nlohmann::ordered_json reinit_json(const PersonalizationResult& p) {
  return {{"run", p.reinit_run},
          {"kept", p.reinit_kept},
          {"first_energy", p.first_energy},
          {"reinit_energy", p.reinit_energy},
          {"first_iterations", p.first_iterations},
          {"reinit_iterations", p.reinit_iterations}};
}

}  // namespace glove::cli
