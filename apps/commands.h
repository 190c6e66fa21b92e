#pragma once
// Subcommands of the glove CLI. Each registers itself on the app and runs when selected.
#include <CLI/CLI.hpp>

namespace glove::cli {

void add_render_command(CLI::App& app);
void add_synth_command(CLI::App& app);
void add_demo_command(CLI::App& app);
void add_calibrate_command(CLI::App& app);
void add_prior_command(CLI::App& app);
void add_bench_command(CLI::App& app);

}  // namespace glove::cli
