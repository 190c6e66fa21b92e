#pragma once
// Running the glove binary from CLI tests: exit code, stdout and stderr of one invocation.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace glove::testing_cli {

// Exit codes of CLI11 that glove passes on (apps/main.cpp; its own are 2 for an input it refuses
// and 3 for an output it cannot write): an option value its validators refuse, and a word that
// is no command or option.
inline constexpr int kExitOptionValue = 105;  // CLI::ExitCodes::ValidationError
inline constexpr int kExitExtras = 109;       // CLI::ExitCodes::ExtrasError

struct RunResult {
  int exit_code = -1;
  std::string out, err;
};

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs `glove ARGS` (GLOVE_CLI), capturing its output in the two given files; in folder `cwd`
// when one is given; after the shell commands `shell_prefix` (e.g. a ulimit) when given.
// A run that dies from a signal, or that a sanitizer reports on, fails the calling test whatever
// the test then checks: under ASan a memory error or a leak on a refusal path happens after the
// error message, and its exit code (1, 23) is as non-zero as a refusal's.
inline RunResult run_glove(const std::string& args, const std::string& stdout_path,
                           const std::string& stderr_path, const std::string& cwd = "",
                           const std::string& shell_prefix = "") {
  const std::string cmd = (cwd.empty() ? std::string() : "cd '" + cwd + "' && ") + shell_prefix +
                          "'" + GLOVE_CLI + "' " + args + " >'" + stdout_path + "' 2>'" +
                          stderr_path + "'";
  const int status = std::system(cmd.c_str());
  RunResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(stdout_path);
  r.err = slurp(stderr_path);
  // Through the shell a signal's death is exit 128 + N; glove's own codes stay below 128.
  if (!WIFEXITED(status) || WEXITSTATUS(status) > 128)
    ADD_FAILURE() << "glove died (wait status " << status << "): " << args << "\n" << r.err;
  if (r.err.find("Sanitizer") != std::string::npos ||
      r.err.find("runtime error:") != std::string::npos)
    ADD_FAILURE() << "a sanitizer reported on glove " << args << "\n" << r.err;
  return r;
}

}  // namespace glove::testing_cli
