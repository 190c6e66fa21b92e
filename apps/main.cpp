// glove: hand shape personalization from depth images (Tan et al., CVPR 2016).
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <new>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "apps/commands.h"
#include "common/error.h"
#include "io/file.h"
#include "model/build_info.h"

namespace {

// CLI11 answers a misspelt command ("glove calibrat", "glove prior bogus") with "A subcommand is
// required". The leading words of the command line are commands: the first one that names none
// at its level is reported with the commands there. Options, and words after a command without
// subcommands, are left to CLI11.
std::string unknown_command(CLI::App& app, int argc, char** argv) {
  CLI::App* level = &app;
  std::string path = "glove";
  for (int i = 1; i < argc; ++i) {
    const std::string word = argv[i];
    if (word.empty() || word == "--") return "";
    const std::vector<CLI::App*> commands = level->get_subcommands([](CLI::App*) { return true; });
    if (commands.empty()) return "";
    CLI::App* next = nullptr;
    std::string names;
    for (CLI::App* c : commands) {
      if (c->get_name() == word) next = c;
      if (!names.empty()) names += ", ";
      names += c->get_name();
    }
    // An option where a command is due ("glove --bogus"): CLI11 says only that a command is
    // required. The level's own options (--help, --version) are CLI11's to answer.
    if (word[0] == '-') {
      const std::string name = word.substr(0, word.find('='));
      if (level->get_option_no_throw(name) != nullptr) return "";
      return "'" + name + "' is not an option of " + path + "; give a command first (" + names +
             ")";
    }
    if (!next) return "'" + word + "' is not a command of " + path + " (" + names + ")";
    level = next;
    path += " " + word;
  }
  return "";
}

// CLI11 checks required options before unknown ones, so "glove render --bogus" is answered
// "--pose is required". Called on such an error: the first word after the commands that looks
// like an option (not a negative number) and that the command does not know, named with its
// command; empty if there is none.
std::string unknown_option(CLI::App& app, int argc, char** argv) {
  CLI::App* level = &app;
  std::string path = "glove";
  int i = 1;
  for (; i < argc; ++i) {
    CLI::App* next = nullptr;
    for (CLI::App* c : level->get_subcommands([](CLI::App*) { return true; }))
      if (c->get_name() == argv[i]) next = c;
    if (!next) break;
    level = next;
    path += std::string(" ") + argv[i];
  }
  for (; i < argc; ++i) {
    const std::string word = argv[i];
    if (word == "--") break;
    if (word.size() < 2 || word[0] != '-' || std::isdigit(static_cast<unsigned char>(word[1])) ||
        word[1] == '.')
      continue;
    const std::string name = word.substr(0, word.find('='));
    if (level->get_option_no_throw(name) == nullptr)
      return "'" + name + "' is not an option of " + path + " (see " + path + " --help)";
  }
  return "";
}

int run(int argc, char** argv) {
  CLI::App app{"glove: a hand model that fits its user (Tan et al., Fits Like a Glove, CVPR 2016)"};
  app.set_version_flag("--version", std::string("glove ") + GLOVE_VERSION +
                                        " (hand template: " GLOVE_TEMPLATE_PACKAGE
                                        ", right.glb; instruction set: " +
                                        glove::library_instruction_set() + ")");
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
  glove::cli::add_export_command(app);
  if (const std::string unknown = unknown_command(app, argc, argv); !unknown.empty()) {
    std::fprintf(stderr, "glove: error: %s; see glove --help\n", unknown.c_str());
    return static_cast<int>(CLI::ExitCodes::ExtrasError);
  }
  try {
    // Every file a command writes is staged and put in place when it succeeds, so a failed run
    // leaves the previous run's outputs as they were (io/file.h).
    glove::OutputBatch outputs;
    app.parse(argc, argv);
    outputs.commit();
    // Results printed to a full disk (> /dev/full) are lost without a word unless checked: the
    // files are in place by now, but a script must not take the run's figures as printed.
    if (std::fflush(stdout) != 0 || std::ferror(stdout)) {
      std::fprintf(stderr,
                   "glove: error: standard output: cannot write the results (%s); the output "
                   "files were written\n",
                   std::strerror(errno));
      return 3;
    }
  } catch (const CLI::RequiredError& e) {
    if (const std::string unknown = unknown_option(app, argc, argv); !unknown.empty()) {
      std::fprintf(stderr, "glove: error: %s\n", unknown.c_str());
      return static_cast<int>(CLI::ExitCodes::ExtrasError);
    }
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const glove::WriteError& e) {
    std::fprintf(stderr, "glove: error: %s\n", e.what());
    return 3;
  } catch (const glove::Error& e) {
    std::fprintf(stderr, "glove: error: %s\n", e.what());
    return 2;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr,
                 "glove: error: out of memory: the inputs need more than this machine holds "
                 "(frames too large or too many, a --tile too large for them, or a large joints, "
                 "pose or corpus file)\n");
    return 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "glove: error: %s\n", e.what());
    return 3;
  }
  return 0;
}

}  // namespace

// What run() lets out (the commands' set-up, an error handler's own failure) still ends with a
// message and an exit status, not std::terminate.
int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "glove: error: %s\n", e.what());
  } catch (...) {
    std::fprintf(stderr, "glove: error: an unknown failure\n");
  }
  return 3;
}
