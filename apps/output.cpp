#include "apps/output.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <system_error>
#include <utility>

#include "calibrate/fit_checks.h"
#include "common/error.h"
#include "io/file.h"
#include "io/json_util.h"
#include "io/model_file.h"
#include "io/pose_io.h"
#include "report/html_report.h"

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
      char proposed[32] = "-";  // iteration 0 proposes nothing
      if (r.iteration > 0) std::snprintf(proposed, sizeof proposed, "%.6e", r.proposed_energy);
      std::fprintf(stderr, "%s: iteration %d  E' %.6e  proposed %s  gamma %.1e  %s  %.3f s\n",
                   label.c_str(), r.iteration, r.energy, proposed, r.damping,
                   r.iteration == 0 ? "start" : (r.accepted ? "accepted" : "rejected"), r.seconds);
    }
    return true;
  };
}

void finish_progress() {
  if (g_bar_open) std::fprintf(stderr, "\n");
  g_bar_open = false;
}

std::string count_of(long long n, const std::string& noun) {
  return std::to_string(n) + " " + noun + (n == 1 ? "" : "s");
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

namespace {

// The longest name a command writes into --out (e.g. "silhouette_<frame>.png.tmp"), with room.
constexpr size_t kLongestOutputName = 64;

// Every output JSON names its inputs (metrics.json's source, personalized.json's depth files,
// init's manifest), and JSON holds only UTF-8: a path that is not would fail at the first write,
// after the work.
void require_utf8_path(const std::string& path, const char* what) {
  if (!json_util::valid_utf8(path))
    throw Error(path, std::string(what) +
                          " is not valid UTF-8, which the JSON outputs that name it cannot "
                          "hold; rename it");
}

void require_utf8_inputs(const std::vector<std::string>& inputs) {
  for (const std::string& in : inputs)
    if (!in.empty()) require_utf8_path(in, "an input's path");
}

// An output file may be absent, a regular file or (in an --out folder) a symbolic link (the
// rename replaces the link); the temporary it is written through ("<name>.tmp", io/file.h)
// absent or a regular file (the writer creates it exclusively and never follows a link there).
// Anything else would only fail the write after the work, so it is refused now.
void require_regular_or_absent(const std::string& path, const std::string& advice) {
  namespace fs = std::filesystem;
  for (const std::string& p : {path, path + ".tmp"}) {
    std::error_code ec;
    const fs::file_status st = fs::symlink_status(p, ec);
    const bool temporary = p != path;
    if (!ec && fs::exists(st) && !fs::is_regular_file(st) && (temporary || !fs::is_symlink(st)))
      throw Error(p, std::string(temporary ? "is in the way of an output's temporary file"
                                           : "is in the way of an output file") +
                         (fs::is_symlink(st) ? " (a symbolic link)" : " (not a regular file)") +
                         "; " + advice);
  }
}

// Why a file cannot be created in `folder`, or "" when it can. access() answers by the permission
// bits, which root passes everywhere, /proc and /sys included, where every write then fails
// after the work: so try it, with a file created and removed at once.
std::string creation_problem(const std::filesystem::path& folder) {
  if (::access(folder.c_str(), W_OK | X_OK) != 0) return "is not writable";
  std::string probe = (folder / ".glove-probe-XXXXXX").string();
  const int fd = ::mkstemp(probe.data());
  if (fd < 0) return std::string("is not writable (") + std::strerror(errno) + ")";
  ::close(fd);
  ::unlink(probe.c_str());
  return "";
}

}  // namespace

void check_output_dir(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  // Each of these would fail only at the first write, after the work; say so now.
  if (dir.empty()) throw Error("--out", "is empty; give a folder (\".\" for this one)");
  require_utf8_path(dir, "--out");
  const fs::path p(dir);
  // Room for the longest file name a command writes into it, and its ".tmp".
  if (dir.size() + kLongestOutputName >= PATH_MAX)
    throw Error(dir.substr(0, 80) + "...", "--out is too long a path");
  if (fs::is_symlink(fs::symlink_status(p, ec)) && !fs::exists(p, ec))
    throw Error(dir, "--out is a symbolic link to nothing");
  for (const fs::path& part : p)
    if (part.native().size() > NAME_MAX)
      throw Error(dir, "--out has a name longer than " + std::to_string(NAME_MAX) + " bytes");
  if (fs::exists(p, ec)) {
    if (!fs::is_directory(p, ec)) throw Error(dir, "--out exists and is not a directory");
    if (const std::string why = creation_problem(p); !why.empty()) throw Error(dir, "--out " + why);
    return;
  }
  // The nearest ancestor that exists, as a name (a link counts): one that cannot be looked up
  // (a loop of links) or a link to nothing would fail create_directories after the work.
  fs::path q = p.parent_path();
  for (; !q.empty(); q = q.parent_path()) {
    const fs::file_status st = fs::symlink_status(q, ec);
    if (ec && ec != std::errc::no_such_file_or_directory && ec != std::errc::not_a_directory)
      throw Error(dir, "cannot create --out: " + q.string() + ": " + ec.message());
    if (!fs::exists(st)) continue;
    if (fs::is_symlink(st)) {
      (void)fs::status(q, ec);
      if (ec)
        throw Error(dir, "cannot create --out: " + q.string() +
                             " is a symbolic link that does "
                             "not resolve (" +
                             ec.message() + ")");
    }
    break;
  }
  if (q.empty()) q = ".";
  if (!fs::is_directory(q, ec))
    throw Error(dir, "cannot create --out: " + q.string() + " is not a directory");
  if (const std::string why = creation_problem(q); !why.empty())
    throw Error(dir, "cannot create --out: " + q.string() + " " + why);
}

namespace {

// A file's identity (device, inode), or nothing when it does not exist: two names of one file
// (a link, "a/../b") compare equal.
std::optional<std::pair<dev_t, ino_t>> file_id(const std::string& path) {
  struct stat st {};
  if (path.empty() || ::stat(path.c_str(), &st) != 0) return std::nullopt;
  return std::make_pair(st.st_dev, st.st_ino);
}

}  // namespace

std::vector<std::string> frame_set_files(const FrameSet& set) {
  std::vector<std::string> files;
  std::error_code ec;
  if (!std::filesystem::is_directory(set.source, ec)) files.push_back(set.source);
  for (const LoadedFrame& f : set.frames)
    for (const std::string* p : {&f.depth_path, &f.mask_path, &f.pose_path, &f.intrinsics_path})
      if (!p->empty()) files.push_back(*p);
  return files;
}

FrameSet load_frames_with_warnings(const std::string& path, const char* command) {
  FrameSet set = load_frames(path);
  for (const std::string& n : set.notices)
    std::fprintf(stderr, "%s: warning: %s\n", command, n.c_str());
  return set;
}

std::vector<std::string> warn_about_frames(const FrameSet& set, const char* command) {
  std::vector<std::string> warnings = set.notices;
  for (std::string& w : check_frames(set.frames)) {
    std::fprintf(stderr, "%s: warning: %s\n", command, w.c_str());
    warnings.push_back(std::move(w));
  }
  return warnings;
}

std::vector<std::string> report_overlay_names(int frames) {
  std::vector<std::string> names;
  for (const int f : evenly_spaced_frames(frames, CalibrationReportInputs{}.max_overlays))
    names.push_back("overlay_" + std::to_string(f) + ".png");
  return names;
}

std::vector<std::string> numbered_names(const std::string& stem, int count,
                                        const std::string& ext) {
  std::vector<std::string> names;
  names.reserve(static_cast<size_t>(std::max(count, 0)));
  for (int i = 0; i < count; ++i) names.push_back(stem + std::to_string(i) + ext);
  return names;
}

void check_output_dir(const std::string& dir, const std::vector<std::string>& inputs,
                      const std::vector<std::string>& outputs) {
  check_output_dir(dir);
  require_utf8_inputs(inputs);
  // One stat per input and two per output (a sequence has thousands of each).
  std::map<std::pair<dev_t, ino_t>, const std::string*> input_ids;
  for (const std::string& in : inputs)
    if (const auto id = file_id(in)) input_ids.emplace(*id, &in);
  const std::filesystem::path d(dir.empty() ? "." : dir);
  std::set<std::string> folders_checked;
  for (const std::string& name : outputs) {
    // An output in a subfolder ("truth/poses.json", "3/depth.png"): a file where that folder
    // goes would fail its creation only after the work.
    if (const std::string sub = std::filesystem::path(name).parent_path().string();
        !sub.empty() && folders_checked.insert(sub).second) {
      std::error_code ec;
      const std::filesystem::path folder = d / sub;
      if (std::filesystem::exists(std::filesystem::symlink_status(folder, ec)) &&
          !std::filesystem::is_directory(folder, ec))
        throw Error(folder.string(),
                    "is in the way of an output folder (not a folder); remove it or choose "
                    "another --out");
    }
    // A folder (or a device, a pipe) where an output goes would fail its rename only after the
    // work. A symbolic link is fine: the rename replaces the link itself.
    require_regular_or_absent((d / name).string(), "remove it or choose another --out");
    if (input_ids.empty()) continue;
    const auto id = file_id((d / name).string());
    if (!id) continue;
    const auto it = input_ids.find(*id);
    if (it != input_ids.end())
      throw Error(*it->second, "is an input, and --out " + dir + " would overwrite it with " +
                                   name + "; choose another --out");
  }
}

void check_output_file(const std::string& file, const std::vector<std::string>& inputs,
                       const std::string& option) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (file.empty()) throw Error(option, "is empty; give a file name");
  require_utf8_path(file, option.c_str());
  require_utf8_inputs(inputs);
  if (fs::is_directory(file, ec)) throw Error(file, option + " is a directory; give a file name");
  // A file named on the command line that is a link: the rename would replace the link, not
  // write where it points (as root, --out /dev/stdout would replace that link for every later
  // process), and writing through it could reach a device. Inside an --out folder a link is
  // only replaced (check_output_dir).
  if (fs::is_symlink(fs::symlink_status(file, ec))) {
    const fs::path target = fs::read_symlink(file, ec);
    throw Error(file, option + " is a symbolic link" +
                          (ec ? std::string() : " (to " + target.string() + ")") +
                          ", which the output would replace rather than write through; give the "
                          "file itself or another " +
                          option);
  }
  require_regular_or_absent(file, "give another " + option);
  // The file is written into an existing folder (nothing creates it).
  const fs::path parent =
      fs::path(file).parent_path().empty() ? fs::path(".") : fs::path(file).parent_path();
  if (!fs::is_directory(parent, ec))
    throw Error(file,
                "cannot write " + option + ": " + parent.string() + " is not an existing folder");
  if (const std::string why = creation_problem(parent); !why.empty())
    throw Error(file, "cannot write " + option + ": " + parent.string() + " " + why);
  // The atomic write goes through "<name>.tmp".
  if (fs::path(file).filename().native().size() + 4 > NAME_MAX)
    throw Error(file, option + " has a name longer than " + std::to_string(NAME_MAX - 4) +
                          " bytes (it is written through <name>.tmp)");
  const auto out_id = file_id(file);
  for (const std::string& in : inputs)
    if (out_id && file_id(in) == out_id)
      throw Error(in,
                  "is an input, and " + option + " would overwrite it; choose another " + option);
}

void begin_output_dir(const std::string& dir, const std::string& marker) {
  namespace fs = std::filesystem;
  check_output_dir(dir);
  create_output_directories(dir);  // removed again if the run fails (io/file.h)
  if (!marker.empty()) remove_output((fs::path(dir) / marker).string());
}

void remove_stale_frame_outputs(const std::string& dir,
                                const std::vector<std::pair<std::string, std::string>>& families,
                                const std::vector<std::string>& outputs,
                                const std::vector<std::string>& inputs,
                                const std::vector<std::string>& retired) {
  namespace fs = std::filesystem;
  const std::set<std::string> keep(outputs.begin(), outputs.end());
  const std::set<std::string> old_names(retired.begin(), retired.end());
  std::set<std::pair<dev_t, ino_t>> input_ids;
  for (const std::string& in : inputs)
    if (const auto id = file_id(in)) input_ids.insert(*id);
  auto is_family = [&](const std::string& name) {
    if (old_names.count(name)) return true;
    for (const auto& [stem, ext] : families) {
      if (name.size() <= stem.size() + ext.size() || name.compare(0, stem.size(), stem) != 0 ||
          name.compare(name.size() - ext.size(), ext.size(), ext) != 0)
        continue;
      const std::string digits = name.substr(stem.size(), name.size() - stem.size() - ext.size());
      if (std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
        return true;
    }
    return false;
  };
  std::error_code ec;
  std::vector<fs::path> stale;
  for (const fs::directory_entry& e : fs::directory_iterator(dir.empty() ? "." : dir, ec)) {
    const std::string name = e.path().filename().string();
    // Its own error code: a dangling link in the folder is no output of ours, not a listing error.
    std::error_code entry_ec;
    if (!e.is_regular_file(entry_ec) || keep.count(name) || !is_family(name)) continue;
    if (const auto id = file_id(e.path().string()); id && input_ids.count(*id)) continue;
    stale.push_back(e.path());
  }
  if (ec) throw Error(dir, "cannot list the output directory: " + ec.message());
  for (const fs::path& p : stale) remove_output(p.string());
}

void write_json(const std::string& path, const nlohmann::json& j) {
  write_file_atomic(path, j.dump(2) + "\n");
}

void write_ordered_json(const std::string& path, const nlohmann::ordered_json& j) {
  write_file_atomic(path, j.dump(2) + "\n");
}

nlohmann::ordered_json model_file_json(const Eigen::VectorXd& beta, Handedness hand) {
  PersonalizedModel m;
  m.K = static_cast<int>(beta.size());
  m.beta = beta;
  m.handedness = hand;
  return nlohmann::ordered_json::parse(personalized_model_to_json(m));
}

nlohmann::ordered_json personalized_model_json(const CalibrationResult& r, int K, Handedness hand,
                                               const std::vector<std::string>& names,
                                               const std::vector<std::string>& depth_paths,
                                               const std::string& mesh_stem, double seconds) {
  namespace fs = std::filesystem;
  nlohmann::ordered_json energies = nlohmann::ordered_json::array();
  nlohmann::ordered_json poses = nlohmann::ordered_json::array();
  nlohmann::ordered_json frame_info = nlohmann::ordered_json::array();
  for (size_t f = 0; f < r.poses.size(); ++f) {
    energies.push_back({{"golden_initial", r.energies_initial[f].golden},
                        {"golden_final", r.energies_final[f].golden},
                        {"prior_initial", r.energies_initial[f].prior},
                        {"prior_final", r.energies_final[f].prior}});
    poses.push_back(nlohmann::ordered_json::parse(pose_to_json(r.poses[f])));
    nlohmann::ordered_json info = {
        {"name", names[f]},
        // Absolute, as `glove init` writes them: valid from any folder.
        {"depth", fs::absolute(depth_paths[f]).lexically_normal().string()}};
    if (!mesh_stem.empty()) info["mesh"] = mesh_stem + std::to_string(f) + ".ply";
    frame_info.push_back(info);
  }
  nlohmann::ordered_json summary = {{"termination", to_string(r.summary.termination)},
                                    {"message", r.summary.message},
                                    {"iterations", r.summary.iterations},
                                    {"accepted", r.summary.accepted_steps},
                                    {"rejected", r.summary.rejected_steps},
                                    {"energy_initial", r.summary.initial_energy},
                                    {"energy_final", r.summary.final_energy},
                                    {"seconds", seconds}};
  nlohmann::ordered_json p = model_file_json(r.beta, hand);
  p["K"] = K;  // the basis the fit used (r.beta has K entries)
  p["frames"] = frame_info;
  p["poses"] = poses;
  p["energies"] = energies;
  p["summary"] = summary;
  return p;
}

}  // namespace glove::cli
