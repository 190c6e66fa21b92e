#include "io/pose_io.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <string>
#include <string_view>
#include <vector>

#include "common/error.h"
#include "io/file.h"
#include "io/frame_manifest.h"
#include "io/json_util.h"
#include "model/shape_basis.h"

namespace glove {
namespace {

using nlohmann::json;

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

bool is_angle(const PoseParamInfo& p) { return p.kind != ParamKind::kTranslation; }
double to_file_units(const PoseParamInfo& p, double x) { return is_angle(p) ? x * kRadToDeg : x; }
const char* unit_name(const PoseParamInfo& p) { return is_angle(p) ? "deg" : "m"; }

// For messages: 10 significant digits hides the rad <-> deg rounding of limits (-5, not
// -5.000000000000001).
std::string display(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}

std::string number_text(double x) {
  char buf[32];
  auto res = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, res.ptr);
}

// Stores a file-unit value in θ after checking it against the limits (compared in file units
// with a little slack, so that a limit written in degrees and read back still fits).
void set_param(Pose& theta, int i, double file_value, const std::string& what) {
  const PoseParamInfo& p = pose_params()[i];
  const double lo = to_file_units(p, p.min), hi = to_file_units(p, p.max);
  const double slack = 1e-9 * std::max(1.0, std::max(std::abs(lo), std::abs(hi)));
  if (file_value < lo - slack || file_value > hi + slack)
    throw Error(what, "parameter '" + std::string(p.name) + "' = " + display(file_value) + " " +
                          unit_name(p) + " is outside its limits [" + display(lo) + ", " +
                          display(hi) + "] " + unit_name(p));
  const double x = is_angle(p) ? file_value / kRadToDeg : file_value;
  theta[i] = std::clamp(x, p.min, p.max);
}

void check_units(const json& units, const std::string& what) {
  json_util::require_object(units, what, "units");
  const json expected = {{"translation", "m"}, {"angle", "deg"}};
  if (units != expected)
    throw Error(what, "field 'units' must be " + expected.dump() +
                          " (angles are in degrees in "
                          "pose files), got " +
                          units.dump());
}

}  // namespace

Pose parse_pose_json(const std::string& text, const std::string& what) {
  const json j = json_util::parse(text, what);
  json_util::require_object(j, what, "");
  for (const auto& [key, value] : j.items())
    if (key != "pose" && key != "theta" && key != "units")
      throw Error(what, "unknown field '" + key +
                            "' (expected \"pose\" or \"theta\", and "
                            "optionally \"units\")");
  if (j.contains("units")) check_units(j.at("units"), what);
  const bool named = j.contains("pose"), vector = j.contains("theta");
  if (named == vector)
    throw Error(what, named ? "give either \"pose\" or \"theta\", not both"
                            : "missing field \"pose\" (named parameters) or \"theta\" (array)");
  Pose theta = Pose::Zero();
  if (vector) {
    const json& a = j.at("theta");
    if (!a.is_array())
      throw Error(what, std::string("field 'theta' must be an array, got ") + a.type_name());
    if (a.size() != size_t(kPoseDims))
      throw Error(what, "field 'theta' has " + std::to_string(a.size()) + " entries, expected " +
                            std::to_string(kPoseDims));
    for (int i = 0; i < kPoseDims; ++i) {
      const std::string field =
          "theta[" + std::to_string(i) + "] (" + std::string(pose_params()[i].name) + ")";
      set_param(theta, i, json_util::finite_number(a[i], what, field), what);
    }
    return theta;
  }
  const json& p = j.at("pose");
  json_util::require_object(p, what, "pose");
  std::vector<bool> seen(kPoseDims, false);
  for (const auto& [key, value] : p.items()) {
    const auto i = pose_param_index(key);
    if (!i) throw Error(what, "unknown pose parameter '" + key + "'");
    seen[*i] = true;  // nlohmann keeps the last of duplicate keys, so each is seen once
    set_param(theta, *i, json_util::finite_number(value, what, "pose." + key), what);
  }
  std::string missing;
  for (int i = 0; i < kPoseDims; ++i)
    if (!seen[i]) missing += (missing.empty() ? "" : ", ") + std::string(pose_params()[i].name);
  if (!missing.empty()) throw Error(what, "missing pose parameters: " + missing);
  return theta;
}

Pose read_pose_json(const std::string& path) { return parse_pose_json(read_file(path), path); }

std::string pose_to_json(const Pose& theta) {
  nlohmann::ordered_json pose = nlohmann::ordered_json::object();  // θ order, not alphabetical
  for (int i = 0; i < kPoseDims; ++i) {
    const PoseParamInfo& p = pose_params()[i];
    pose[std::string(p.name)] = to_file_units(p, theta[i]);
  }
  nlohmann::ordered_json j;
  j["units"] = {{"translation", "m"}, {"angle", "deg"}};
  j["pose"] = pose;
  return j.dump(2) + "\n";
}

void write_pose_json(const std::string& path, const Pose& theta) {
  const std::string text = pose_to_json(theta);
  parse_pose_json(text, path);  // never write a file we would refuse to read (NaN, limits)
  write_file_atomic(path, text);
}

PoseSequence read_pose_sequence(const std::string& path) {
  nlohmann::json j = json_util::parse(read_file(path), path);
  const nlohmann::json* entries = &j;
  PoseSequence s;
  // The fields of the files this reads: a frame manifest's (io/frame_manifest.h), and those
  // glove track's poses.json and synth-sequence's truth add. Any other is a typo ("modle") whose
  // meaning would be lost: a misspelt "model" would score the poses with the template's joints.
  std::vector<std::string_view> known_top(kManifestFields.begin(), kManifestFields.end());
  known_top.insert(known_top.end(), {"model", "model_file"});
  std::vector<std::string_view> known_frame(kManifestFrameFields.begin(),
                                            kManifestFrameFields.end());
  // glove track's per-frame figures: not used here, but held to what track writes, so that a
  // file edited by hand is not half read.
  constexpr std::array<std::string_view, 5> kTrackNumbers = {"golden", "prior", "iterations",
                                                             "reference_golden", "seconds"};
  constexpr std::array<std::string_view, 4> kTrackFlags = {"from_manifest_pose", "initialized",
                                                           "refined", "lost"};
  known_frame.insert(known_frame.end(), kTrackNumbers.begin(), kTrackNumbers.end());
  known_frame.insert(known_frame.end(), kTrackFlags.begin(), kTrackFlags.end());
  const auto known = [](const std::vector<std::string_view>& fields, const std::string& key) {
    return std::find(fields.begin(), fields.end(), key) != fields.end();
  };
  if (j.is_object()) {
    for (const auto& [key, value] : j.items())
      if (!known(known_top, key))
        throw Error(path, "unknown field '" + json_util::printable(key) +
                              "' (known: " + json_util::field_list(known_top) + ")");
    if (!j.contains("frames"))
      throw Error(path, "expected an array of frames, or an object with a \"frames\" array");
    entries = &j["frames"];
    if (j.contains("model"))
      s.model = parse_personalized_model(j["model"].dump(), path + ", \"model\"");
  }
  if (!entries->is_array())
    throw Error(path, "expected an array of frames, or an object with a \"frames\" array");
  if (entries->empty()) throw Error(path, "no frames");
  for (size_t i = 0; i < entries->size(); ++i) {
    const nlohmann::json& e = (*entries)[i];
    const std::string where = path + ", frame " + std::to_string(i + 1);
    if (!e.is_object() || !e.contains("pose"))
      throw Error(where, "has no \"pose\" (a pose object, or a pose file's path)");
    for (const auto& [key, value] : e.items())
      if (!known(known_frame, key))
        throw Error(where, "unknown field '" + json_util::printable(key) +
                               "' (known: " + json_util::field_list(known_frame) + ")");
    for (std::string_view field : kTrackNumbers) {
      const std::string key(field);
      if (!e.contains(key)) continue;
      const double v = json_util::finite_number(e[key], where, key);
      if (v < 0 || (key == "iterations" && v != std::floor(v)))
        throw Error(where, "field '" + key + "' must be a non-negative " +
                               (key == "iterations" ? "whole number" : "number") + ", not " +
                               e[key].dump());
    }
    for (std::string_view field : kTrackFlags) {
      const std::string key(field);
      if (e.contains(key) && !e[key].is_boolean())
        throw Error(where, "field '" + key + "' must be true or false, not " + e[key].dump());
    }
    if (e.contains("name")) {
      if (!e["name"].is_string()) throw Error(where, "field 'name' must be a string");
      s.names.push_back(e["name"].get<std::string>());
    } else {
      s.names.emplace_back();
    }
    if (e["pose"].is_string()) {
      const std::string given = e["pose"].get<std::string>();
      // A C path stops at a NUL: "p1.json\0junk" would read p1.json.
      if (given.find('\0') != std::string::npos)
        throw Error(where, "field 'pose' contains a NUL character");
      // A manifest's pose file, relative to the manifest's folder as the manifest reader takes it.
      const std::filesystem::path f(given);
      const std::string file =
          (f.is_absolute() ? f : std::filesystem::path(path).parent_path() / f).string();
      try {
        s.poses.push_back(read_pose_json(file));
      } catch (const Error& err) {
        throw Error(err.subject(),
                    err.problem() + " (frame " + std::to_string(i + 1) + " of " + path + ")");
      }
      continue;
    }
    if (!e["pose"].is_object())
      throw Error(where, "has no \"pose\" (a pose object, or a pose file's path)");
    s.poses.push_back(parse_pose_json(e["pose"].dump(), where));
  }
  return s;
}

std::vector<Pose> read_pose_sequence_json(const std::string& path) {
  return read_pose_sequence(path).poses;
}

std::vector<double> parse_number_list(const std::string& csv, const std::string& what) {
  std::vector<double> values;
  size_t start = 0;
  const auto is_space = [](char c) { return c == ' ' || c == '\t'; };
  if (csv.find_first_not_of(" \t") == std::string::npos) throw Error(what, "empty list");
  while (true) {
    const size_t end = std::min(csv.find(',', start), csv.size());
    size_t a = start, b = end;
    while (a < b && is_space(csv[a])) ++a;
    while (b > a && is_space(csv[b - 1])) --b;
    const int index = static_cast<int>(values.size()) + 1;
    if (a == b)
      throw Error(what, "entry " + std::to_string(index) + " is empty in \"" +
                            json_util::printable(csv) + "\"");
    const std::string entry = csv.substr(a, b - a);
    std::string quoted = "\"";  // appended piecewise: GCC 12 -Wrestrict misfires on "\"" + s
    quoted += json_util::printable(entry);
    quoted += '"';
    double x = 0;
    const char* first = entry.data();
    if (*first == '+') ++first;  // from_chars rejects a leading '+'
    const auto res = std::from_chars(first, entry.data() + entry.size(), x);
    if (res.ec == std::errc::result_out_of_range)
      throw Error(what, "entry " + std::to_string(index) + " " + quoted + " is out of range");
    if (res.ec != std::errc() || res.ptr != entry.data() + entry.size())
      throw Error(what, "entry " + std::to_string(index) + " " + quoted + " is not a number");
    if (!std::isfinite(x))
      throw Error(what, "entry " + std::to_string(index) + " " + quoted + " is not finite");
    values.push_back(x);
    if (end == csv.size()) break;
    start = end + 1;
  }
  return values;
}

Eigen::VectorXd parse_beta(const std::string& csv, int K, const std::string& what) {
  if (K < 1) throw Error(what, "the model has no shape parameters (K = " + std::to_string(K) + ")");
  if (csv.find_first_not_of(" \t") == std::string::npos)
    throw Error(what, "empty shape vector; give K = " + std::to_string(K) +
                          " comma-separated numbers such as \"1,0,0\"");
  const std::vector<double> values = parse_number_list(csv, what);
  if (static_cast<int>(values.size()) > K)
    throw Error(what, "has " + std::to_string(values.size()) + " entries but the model has K = " +
                          std::to_string(K) + " shape parameters");
  Eigen::VectorXd beta = Eigen::VectorXd::Zero(K);
  beta[0] = 1.0;  // β_mean
  for (size_t i = 0; i < values.size(); ++i) beta[i] = values[i];
  if (const std::string problem = shape_vector_problem(beta); !problem.empty())
    throw Error(what, problem);
  return beta;
}

std::string format_number_list(std::span<const double> values) {
  std::string s;
  for (size_t i = 0; i < values.size(); ++i) {
    if (i) s += ',';
    s += number_text(values[i]);
  }
  return s;
}

std::string format_beta(const Eigen::VectorXd& beta) {
  return format_number_list(std::span<const double>(beta.data(), static_cast<size_t>(beta.size())));
}

}  // namespace glove
