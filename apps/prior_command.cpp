// glove prior fit: fit the pose prior's μ and Σ (eq. 7) to a set of poses.
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/output.h"
#include "apps/prior_json.h"
#include "common/error.h"
#include "energy/pose_prior.h"
#include "io/file.h"
#include "io/json_util.h"
#include "io/pose_io.h"

namespace glove::cli {
namespace {

// For messages: %g, not std::to_string's %f (1e308 as 309 digits, 1e-300 as 0.000000).
std::string number_text(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

struct PriorArgs {
  std::string poses, out = "prior.json";
  double regularization = PosePriorFitOptions{}.diagonal_regularization;
};

// poses.csv: one pose per line, 28 numbers in θ order (metres, degrees), comma separated; an
// optional header line of parameter names; '#' starts a comment line.
std::vector<Pose> read_pose_csv(const std::string& path) {
  const std::string text = read_file(path);  // refuses folders, devices and FIFOs by name
  // A spreadsheet or an image given by mistake: said as such, not as a first cell's bytes.
  if (text.starts_with("\x89PNG\r\n\x1a\n")) throw Error(path, "is a PNG image, not a pose CSV");
  if (text.find('\0') != std::string::npos)
    throw Error(path, "is not a pose CSV (it holds binary data, not text)");
  std::istringstream in(text);
  std::vector<Pose> poses;
  std::string line;
  int lineno = 0;
  bool first = true;
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();  // CRLF files
    // Spreadsheets write "CSV UTF-8" with a byte-order mark before the first cell.
    if (lineno == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
    const size_t first_char = line.find_first_not_of(" \t");
    if (first_char == std::string::npos || line[first_char] == '#') continue;
    // getline(',') drops an empty last cell: "…,0," would pass as 28 values.
    if (line[line.find_last_not_of(" \t")] == ',')  // the line has a non-blank (first_char)
      throw Error(path, "line " + std::to_string(lineno) + " ends with a comma (an empty value)");
    // An optional header of parameter names on the first line that is not a comment.
    const bool header = first && line.find("global_tx") != std::string::npos;
    first = false;
    if (header) {
      // Columns are read in θ order, so a header must name exactly that order: a file whose
      // columns are in another order would otherwise be fitted with them swapped.
      std::stringstream hs(line);
      std::string name;
      int col = 0;
      while (std::getline(hs, name, ',')) {
        const size_t b = name.find_first_not_of(" \t"), e = name.find_last_not_of(" \t");
        name = b == std::string::npos ? "" : name.substr(b, e - b + 1);
        if (col >= kPoseDims || name != pose_params()[col].name)
          throw Error(path, "line " + std::to_string(lineno) + ": header column " +
                                std::to_string(col + 1) + " is '" + name + "', expected " +
                                (col < kPoseDims ? "'" + std::string(pose_params()[col].name) + "'"
                                                 : std::string("no more than 28 columns")) +
                                " (the columns are read in theta order)");
        ++col;
      }
      if (col != kPoseDims)
        throw Error(path, "line " + std::to_string(lineno) + ": the header names " +
                              std::to_string(col) + " columns, a pose has 28");
      continue;
    }
    // Decimal numbers only (from_chars: no hex, and 1e-400 is out of range, not a zero).
    std::vector<double> v;
    try {
      v = parse_number_list(line, path);
    } catch (const Error& e) {
      throw Error(path, "line " + std::to_string(lineno) + ": " + e.problem());
    }
    if (v.size() != kPoseDims)
      throw Error(path, "line " + std::to_string(lineno) + " has " + std::to_string(v.size()) +
                            " values, a pose has " + std::to_string(kPoseDims));
    Pose p;
    for (int i = 0; i < kPoseDims; ++i) {
      const PoseParamInfo& info = pose_params()[i];
      if (!std::isfinite(v[i]))
        throw Error(path, "line " + std::to_string(lineno) + ": " + std::string(info.name) +
                              " is not finite");
      const bool angle = info.kind != ParamKind::kTranslation;
      p[i] = angle ? v[i] * kDeg : v[i];
      // The same limits a pose file is held to: a prior fitted to impossible poses would pull
      // every fit towards them.
      if (p[i] < info.min || p[i] > info.max) {
        const double s = angle ? 1 / kDeg : 1;
        char text[160];
        std::snprintf(text, sizeof text, "%s = %g %s is outside its limits [%g, %g] %s",
                      std::string(info.name).c_str(), v[i], angle ? "deg" : "m", info.min * s,
                      info.max * s, angle ? "deg" : "m");
        throw Error(path, "line " + std::to_string(lineno) + ": " + text);
      }
    }
    poses.push_back(p);
  }
  if (poses.size() < 2)
    throw Error(path, "need at least two poses, found " + std::to_string(poses.size()));
  return poses;
}

}  // namespace

PosePrior read_prior_json(const std::string& path) {
  return prior_from_json(json_util::parse(read_file(path), path), path);
}

PosePrior prior_from_json(const nlohmann::json& j, const std::string& path) {
  const auto fail = [&](const std::string& what) { throw Error(path, what); };
  if (!j.is_object() || !j.contains("mean") || !j.contains("covariance") ||
      !j.contains("parameters"))
    fail("a prior file needs 'parameters', 'mean' and 'covariance'");
  for (const auto& [key, value] : j.items())
    if (key != "parameters" && key != "units" && key != "mean" && key != "covariance")
      fail("unknown field '" + key + "' (a prior file has parameters, units, mean, covariance)");
  // The mean and covariance are read as radians; a file that says otherwise would be misread.
  if (j.contains("units") && j["units"] != "radians")
    fail("'units' is " + j["units"].dump() +
         "; a prior file is in radians (mean in rad, covariance in rad^2)");
  const auto& names = j["parameters"];
  if (!names.is_array() || names.size() != kArticulationDims)
    fail("'parameters' must list the " + std::to_string(kArticulationDims) +
         " articulation parameters");
  for (int i = 0; i < kArticulationDims; ++i)
    if (!names[i].is_string() ||
        names[i].get<std::string>() != pose_params()[i + kGlobalPoseDims].name)
      fail("parameter " + std::to_string(i) + " must be '" +
           std::string(pose_params()[i + kGlobalPoseDims].name) + "'");
  ArticulationVector mean;
  ArticulationMatrix cov;
  const auto number = [&](const nlohmann::json& v, const std::string& where) {
    if (!v.is_number()) fail(where + " is not a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) fail(where + " is not finite");
    return d;
  };
  if (!j["mean"].is_array() || j["mean"].size() != kArticulationDims)
    fail("'mean' must have 22 entries");
  if (!j["covariance"].is_array() || j["covariance"].size() != kArticulationDims)
    fail("'covariance' must be 22 x 22");
  for (int r = 0; r < kArticulationDims; ++r) {
    mean[r] = number(j["mean"][r], "mean[" + std::to_string(r) + "]");
    const auto& row = j["covariance"][r];
    if (!row.is_array() || row.size() != kArticulationDims) fail("'covariance' must be 22 x 22");
    for (int c = 0; c < kArticulationDims; ++c)
      cov(r, c) =
          number(row[c], "covariance[" + std::to_string(r) + "][" + std::to_string(c) + "]");
  }
  if (!cov.isApprox(cov.transpose(), 1e-9)) fail("covariance is not symmetric");
  // A mean outside the joint limits, or a spread wider than any angle can take, is not a prior
  // of hands: it would only make the energy overflow.
  for (int r = 0; r < kArticulationDims; ++r) {
    const PoseParamInfo& info = pose_params()[r + kGlobalPoseDims];
    if (mean[r] < info.min || mean[r] > info.max)
      fail("mean[" + std::to_string(r) + "] (" + std::string(info.name) +
           ") = " + number_text(mean[r]) + " rad is outside the joint's limits [" +
           number_text(info.min) + ", " + number_text(info.max) + "] rad");
    constexpr double kMaxVariance = 16 * 3.14159265358979323846 * 3.14159265358979323846;
    if (!(cov(r, r) > 0) || cov(r, r) > kMaxVariance)
      fail("covariance[" + std::to_string(r) + "][" + std::to_string(r) + "] (" +
           std::string(info.name) + ") = " + number_text(cov(r, r)) +
           " rad^2 must be positive and at most (4 pi)^2");
  }
  try {
    return PosePrior(mean, cov);
  } catch (const Error& e) {
    throw Error(path, e.problem());
  }
}

nlohmann::json prior_to_json(const PosePrior& p) {
  nlohmann::json j;
  std::vector<std::string> names;
  for (int i = kGlobalPoseDims; i < kPoseDims; ++i) names.emplace_back(pose_params()[i].name);
  j["parameters"] = names;
  j["units"] = "radians";
  j["mean"] = std::vector<double>(p.mean().data(), p.mean().data() + kArticulationDims);
  std::vector<std::vector<double>> cov(kArticulationDims);
  for (int r = 0; r < kArticulationDims; ++r)
    for (int c = 0; c < kArticulationDims; ++c) cov[r].push_back(p.covariance()(r, c));
  j["covariance"] = cov;
  return j;
}

void add_prior_command(CLI::App& app) {
  auto a = std::make_shared<PriorArgs>();
  auto* prior = app.add_subcommand("prior", "Pose prior tools");
  prior->require_subcommand(1);
  auto* fit = prior->add_subcommand("fit", "Fit the Gaussian pose prior (eq. 7) to poses");
  fit->add_option("--poses", a->poses, "CSV of poses: 28 values per line (metres, degrees)")
      ->required()
      ->check(kNonEmptyPath);
  fit->add_option("--out", a->out, "output prior JSON")->check(kPathValue)->capture_default_str();
  fit->add_option("--regularization", a->regularization, "added to diag(Sigma), rad^2")
      ->check(kFiniteNumber)
      ->check(kPositiveNumber)
      ->capture_default_str();
  fit->callback([a] {
    check_output_file(a->out, {a->poses});
    const std::vector<Pose> poses = read_pose_csv(a->poses);
    PosePrior p;
    try {
      p = PosePrior::fit(poses, {.diagonal_regularization = a->regularization});
    } catch (const Error& e) {
      throw Error(a->poses, e.problem() + " (raise --regularization, now " +
                                number_text(a->regularization) + " rad^2)");
    }
    // What is written must be a prior `calibrate --prior` accepts (the reader's bounds).
    const nlohmann::json j = prior_to_json(p);
    try {
      prior_from_json(j, a->out);
    } catch (const Error& e) {
      throw Error(a->poses, "the fitted prior would be refused: " + e.problem() +
                                " (lower --regularization, now " + number_text(a->regularization) +
                                " rad^2)");
    }
    write_json(a->out, j);
    std::printf("fitted the pose prior to %zu poses; wrote %s\n", poses.size(), a->out.c_str());
  });
  auto* show = prior->add_subcommand(
      "default", "Write Glove's default prior (fitted to the generated corpus)");
  show->add_option("--out", a->out, "output prior JSON")->check(kPathValue)->capture_default_str();
  show->callback([a] {
    check_output_file(a->out, {});
    write_json(a->out, prior_to_json(PosePrior::default_prior()));
    std::printf("wrote %s\n", a->out.c_str());
  });
}

}  // namespace glove::cli
