#include "apps/fit_args.h"

#include <cmath>
#include <cstdio>

#include "apps/commands.h"
#include "apps/output.h"
#include "common/error.h"
#include "io/pose_io.h"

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
  o.calibration.step_scales = step_scales();
  o.reinit = !no_reinit;
  o.polish_rounds = polish_rounds;
  o.shape_start_sd = shape_start_sd;
  o.search = init();
  return o;
}

void print_pipeline_progress(PersonalizationOptions& po) {
  po.calibration.solver.callback =
      progress_printer("calibrate", po.calibration.solver.max_iterations *
                                        static_cast<int>(po.calibration.step_scales.size()));
  po.log = [](const std::string& s) {
    finish_progress();
    std::fprintf(stderr, "calibrate: %s\n", s.c_str());
  };
}

namespace {
// Finite-difference widths from 1/100 to 100 times Table 1's: beyond them a step is below float
// resolution of the mesh or wider than the hand.
constexpr double kMinStepScale = 0.01, kMaxStepScale = 100;
}  // namespace

HandednessCheckOptions FitArgs::handedness_check() const {
  HandednessCheckOptions o;
  o.max_frames = handedness_frames;
  return o;
}

std::vector<double> FitArgs::step_scales() const {
  return parse_number_list(step_scales_text, "--step-scales");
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
  c->add_option("--step-scales", a.step_scales_text,
                "finite-difference width scales the LM runs in turn, comma separated (1 = the "
                "paper's Table 1 steps; each in [0.01, 100])")
      ->type_name("LIST")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            try {
              for (const double s : parse_number_list(text, "--step-scales"))
                if (!(s >= kMinStepScale && s <= kMaxStepScale)) {
                  char m[96];
                  std::snprintf(m, sizeof m, "a step scale is in [%g, %g], got %.10g",
                                kMinStepScale, kMaxStepScale, s);
                  return m;
                }
            } catch (const Error& e) {
              return e.problem();
            }
            return {};
          },
          ""))
      ->capture_default_str();
  c->add_option("--shape-starts", a.shape_start_sd, kShapeStartsHelp)
      ->check(CLI::Range(0.0, 4.0))
      ->capture_default_str();
  c->add_option("--polish-rounds", a.polish_rounds,
                "rounds of the derivative-free pose polish after the fit (0: off)")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  c->add_flag("--no-reinit", a.no_reinit,
              "skip re-searching every pose with the fitted beta and fitting again");
  add_handedness_check_option(c, a.handedness_frames);
}

void add_handedness_check_option(CLI::App* c, int& frames) {
  c->add_option("--handedness-check", frames,
                "frames the initializer runs on again with the other hand's model, to warn "
                "when it fits better than the hand the intrinsics name (0: off)")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
}

nlohmann::ordered_json handedness_check_json(const HandednessCheck& c) {
  nlohmann::ordered_json j = {{"ran", c.ran}};
  if (!c.ran) return j;
  j["given"] = handedness_name(c.given);
  j["other"] = handedness_name(c.other);
  j["frames"] = c.frames;
  j["given_energy"] = c.given_energy;
  j["other_energy"] = c.other_energy;
  // null when only the given hand's energy is 0 (JSON has no infinity).
  j["energy_ratio"] = std::isfinite(c.energy_ratio) ? nlohmann::ordered_json(c.energy_ratio)
                                                    : nlohmann::ordered_json(nullptr);
  j["warn_below_ratio"] = c.ratio;
  j["other_fits_better"] = c.other_fits_better;
  j["seconds"] = c.seconds;
  return j;
}

nlohmann::ordered_json reinit_json(const PersonalizationResult& p) {
  return {{"run", p.reinit_run},
          {"kept", p.reinit_kept},
          {"first_energy", p.first_energy},
          {"reinit_energy", p.reinit_energy},
          {"first_iterations", p.first_iterations},
          {"reinit_iterations", p.reinit_iterations}};
}

nlohmann::ordered_json shape_starts_json(const PersonalizationResult& p) {
  nlohmann::ordered_json starts = nlohmann::ordered_json::array();
  for (size_t s = 0; s < p.shape_starts.size(); ++s) {
    const Eigen::VectorXd& b = p.shape_starts[s];
    nlohmann::ordered_json one = {{"beta", std::vector<double>(b.data(), b.data() + b.size())}};
    // A start the time budget left out has no energy.
    if (s < p.shape_start_energies.size()) one["energy"] = p.shape_start_energies[s];
    starts.push_back(std::move(one));
  }
  return {{"kept", p.shape_start_kept}, {"starts", std::move(starts)}};
}

}  // namespace glove::cli
