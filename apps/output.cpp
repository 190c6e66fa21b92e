#include "apps/output.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>

#include "io/file.h"

namespace glove::cli {
namespace {
bool g_bar_open = false;
}

std::function<bool(const IterationRecord&)> progress_printer(const std::string& label,
                                                             int max_iterations) {
  const bool tty = isatty(fileno(stderr));
  return [label, tty, max_iterations](const IterationRecord& r) {
    if (tty) {
      const int width = 30;
      const int filled = max_iterations > 0 ? std::min(width, r.iteration * width / max_iterations)
                                            : r.iteration % (width + 1);
      std::fprintf(stderr, "\r%s [%-*s] it %3d  E' %.6e  gamma %.1e %s   ", label.c_str(), width,
                   std::string(filled, '#').c_str(), r.iteration, r.energy, r.damping,
                   r.iteration == 0 ? "" : (r.accepted ? "accepted" : "rejected"));
      g_bar_open = true;
    } else {
      std::fprintf(stderr, "%s: iteration %d  E' %.6e  proposed %.6e  gamma %.1e  %s  %.3f s\n",
                   label.c_str(), r.iteration, r.energy, r.proposed_energy, r.damping,
                   r.iteration == 0 ? "start" : (r.accepted ? "accepted" : "rejected"), r.seconds);
    }
    return true;
  };
}

void finish_progress() {
  if (g_bar_open) std::fprintf(stderr, "\n");
  g_bar_open = false;
}

std::string format_vector(const Eigen::VectorXd& v) {
  std::string s = "[";
  char buf[32];
  for (int i = 0; i < v.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s%.4f", i ? ", " : "", v[i]);
    s += buf;
  }
  return s + "]";
}

void write_json(const std::string& path, const nlohmann::json& j) {
  write_file_atomic(path, j.dump(2) + "\n");
}

}  // namespace glove::cli
