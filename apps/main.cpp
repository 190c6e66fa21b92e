// glove: hand shape personalization from depth images (Tan et al., CVPR 2016).
#include <cstdio>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>

#include "apps/commands.h"
#include "common/error.h"
#include "io/file.h"

int main(int argc, char** argv) {
  CLI::App app{"glove: a hand model that fits its user (Tan et al., Fits Like a Glove, CVPR 2016)"};
  app.set_version_flag("--version", std::string("glove ") + GLOVE_VERSION +
                                        " (hand template: " GLOVE_TEMPLATE_PACKAGE ", right.glb)");
  app.require_subcommand(1);
  glove::cli::add_demo_command(app);
  glove::cli::add_render_command(app);
  glove::cli::add_synth_command(app);
  glove::cli::add_sequence_command(app);
  glove::cli::add_calibrate_command(app);
  glove::cli::add_prior_command(app);
  glove::cli::add_bench_command(app);
  glove::cli::add_init_command(app);
  glove::cli::add_track_command(app);
  glove::cli::add_eval_command(app);
  try {
    // Every file a command writes is staged and put in place when it succeeds, so a failed run
    // leaves the previous run's outputs as they were (io/file.h).
    glove::OutputBatch outputs;
    app.parse(argc, argv);
    outputs.commit();
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const glove::WriteError& e) {
    std::fprintf(stderr, "glove: error: %s\n", e.what());
    return 3;
  } catch (const glove::Error& e) {
    std::fprintf(stderr, "glove: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "glove: error: %s\n", e.what());
    return 3;
  }
  return 0;
}
