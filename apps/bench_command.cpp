#include "apps/commands.h"
namespace glove::cli {
void add_calibrate_command(CLI::App&) {}
void add_bench_command(CLI::App&) {}
}  // namespace glove::cli
