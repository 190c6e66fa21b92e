#pragma once
// The options of the fitting pipeline (initializer + calibrate/personalize.h) that
// `glove calibrate` and `glove eval real` share, with the same defaults and help texts.
#include <cstdint>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "calibrate/handedness_check.h"
#include "calibrate/personalize.h"
#include "calibrate/real_eval.h"
#include "io/pose_io.h"

namespace glove::cli {

struct FitArgs {
  int tile = RealEvalOptions{}.tile;
  int max_iterations = CalibrationOptions::default_solver_options().max_iterations;
  std::uint64_t seed = PoseInitOptions{}.seed;
  int init_restarts = RealEvalOptions{}.init.restarts;
  bool no_reinit = false;
  // --step-scales as given ("1,0.5,0.25"); step_scales() parses it (checked by add_fit_options).
  std::string step_scales_text =
      format_number_list(PersonalizationOptions{}.calibration.step_scales);
  int polish_rounds = PersonalizationOptions{}.polish_rounds;
  double shape_start_sd = PersonalizationOptions{}.shape_start_sd;  // --shape-starts
  int handedness_frames = HandednessCheckOptions{}.max_frames;      // --handedness-check

  // The initializer's settings: RealEvalOptions' (three restarts), scoring at the fit's tile.
  PoseInitOptions init() const;
  // The pipeline's settings, its searches seeded as the initializer.
  PersonalizationOptions fit() const;
  std::vector<double> step_scales() const;
  HandednessCheckOptions handedness_check() const;
};

// The help of --shape-starts, which `glove synth --pipeline` has too.
inline constexpr const char* kShapeStartsHelp =
    "the first fit also from beta_2..beta_5 moved by -/+ this many SDs, one at a time, the lowest "
    "energy kept (0: from the mean shape alone)";

// Adds --tile, --max-iterations, --seed, --init-restarts, --step-scales, --shape-starts,
// --polish-rounds, --no-reinit and --handedness-check to `c`.
void add_fit_options(CLI::App* c, FitArgs& a);

// Adds --handedness-check (frames the initializer runs on again with the other hand) to `c`;
// `glove init` has it too.
void add_handedness_check_option(CLI::App* c, int& frames);

// The handedness check as metrics.json records it (ran false: no frame was initialized, or the
// check is off).
nlohmann::ordered_json handedness_check_json(const HandednessCheck& c);

// Progress of a personalize() run on stderr, as `glove calibrate` prints it: the LM's iteration
// lines (the bar spans one calibrate() call, a run per step scale) and the re-search and polish
// lines, prefixed "calibrate: ".
void print_pipeline_progress(PersonalizationOptions& po);

// The re-initialization of a personalize() run as metrics.json records it: run, kept, the
// lifted energy and LM iterations of each calibration.
nlohmann::ordered_json reinit_json(const PersonalizationResult& p);

// Step 1's shape starts as metrics.json records them: each start's β and the lifted energy its
// LM run ended at, and which one was kept.
nlohmann::ordered_json shape_starts_json(const PersonalizationResult& p);

}  // namespace glove::cli
