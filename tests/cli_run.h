#pragma once
// Running the glove binary from CLI tests: exit code, stdout and stderr of one invocation.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace glove::testing_cli {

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
  return r;
}

}  // namespace glove::testing_cli
