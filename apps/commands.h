#pragma once
// Subcommands of the glove CLI. Each registers itself on the app and runs when selected.
#include <CLI/CLI.hpp>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>

#include "common/error.h"

namespace glove::cli {

// CLI11's number checks (NonNegativeNumber, Range, ...) let "nan" through, since every comparison
// with NaN is false. Every floating-point option takes this check first.
inline const CLI::Validator kFiniteNumber(
    [](std::string& text) -> std::string {
      // strtod reads what CLI11 reads ("nan", "inf", 1e400 -> inf), without its detail namespace.
      char* end = nullptr;
      const double v = std::strtod(text.c_str(), &end);
      if (end == text.c_str() || *end != '\0') return "not a number: " + text;
      if (!std::isfinite(v)) return "must be a finite number, got " + text;
      return {};
    },
    "FINITE");

// Sign checks for floating-point options, after kFiniteNumber. CLI11's NonNegativeNumber and
// PositiveNumber print their range's upper end, DBL_MAX, in 300 digits.
inline CLI::Validator number_at_least(double lo, bool strict, const char* name) {
  return CLI::Validator(
      [lo, strict](std::string& text) -> std::string {
        const double v = std::strtod(text.c_str(), nullptr);
        if (strict ? v > lo : v >= lo) return {};
        char bound[32];
        std::snprintf(bound, sizeof bound, "%g", lo);
        return std::string("must be ") + (strict ? "more than " : "at least ") + bound + ", got " +
               text;
      },
      name);
}
// Seeds are unsigned 64-bit: CLI11 would read "-1" as 18446744073709551615.
inline const CLI::Validator kSeed(
    [](std::string& text) -> std::string {
      if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos)
        return "a seed is a whole number 0 or more, got " + text;
      // CLI11 would saturate a seed beyond 64 bits to the largest one.
      std::uint64_t v = 0;
      const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
      if (r.ec != std::errc()) return "a seed is at most 18446744073709551615, got " + text;
      return {};
    },
    "SEED");
// A path option whose value starts with '-' has taken the next option for its value, its own
// value missing: `--out --noise` wrote into a folder named "--noise" and ran without noise.
inline std::string option_as_path(const std::string& text) {
  if (text.size() < 2 || text[0] != '-') return {};
  return "a path, not the option \"" + text +
         "\" (was the value left out? a path that starts with - is given as ./" + text + ")";
}
inline const CLI::Validator kPathValue(
    [](std::string& text) -> std::string { return option_as_path(text); }, "");
// Path options: an empty one ("") would otherwise fail as a nameless file, or mean a default.
inline const CLI::Validator kNonEmptyPath(
    [](std::string& text) -> std::string {
      return text.empty() ? "a path, not \"\"" : option_as_path(text);
    },
    "");
// Seeds first .. first + n - 1 (a --first-seed and a count) must not wrap around 2^64.
inline void check_seed_range(std::uint64_t first, int n) {
  if (n > 0 &&
      first > std::numeric_limits<std::uint64_t>::max() - static_cast<std::uint64_t>(n - 1))
    throw Error("--first-seed", std::to_string(n) + " seeds from " + std::to_string(first) +
                                    " would pass 18446744073709551615");
}
inline const CLI::Validator kNonNegativeNumber = number_at_least(0, false, "NONNEGATIVE");
inline const CLI::Validator kPositiveNumber = number_at_least(0, true, "POSITIVE");

void add_render_command(CLI::App& app);
void add_export_command(CLI::App& app);  // glove export: a model as the rigged hand glb
void add_synth_command(CLI::App& app);
void add_sequence_command(CLI::App& app);  // glove synth-sequence
void add_demo_command(CLI::App& app);
void add_calibrate_command(CLI::App& app);
void add_prior_command(CLI::App& app);
void add_bench_command(CLI::App& app);
void add_init_command(CLI::App& app);
// `glove eval` with its subcommand `real` (apps/eval_command.cpp); `robustness`, `tracking` and
// `markers` are added by the add_eval_*_subcommand functions below (apps/eval_robustness.cpp,
// apps/eval_tracking.cpp, apps/eval_markers.cpp).
void add_eval_command(CLI::App& app);
void add_eval_robustness_subcommand(CLI::App& eval);
void add_eval_tracking_subcommand(CLI::App& eval);
void add_eval_markers_subcommand(CLI::App& eval);
void add_track_command(CLI::App& app);

}  // namespace glove::cli
