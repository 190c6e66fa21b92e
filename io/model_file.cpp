#include "io/model_file.h"

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "io/file.h"
#include "io/json_util.h"
#include "model/shape_basis.h"

namespace glove {

PersonalizedModel parse_personalized_model(const std::string& text, const std::string& what) {
  nlohmann::json j = json_util::parse(text, what);
  if (!j.is_object()) throw Error(what, "expected a JSON object with \"K\" and \"beta\"");
  // What glove calibrate and eval real write besides the model (the fit's record, not read) is
  // allowed; anything else is a typo that would otherwise pass silently ("handednes": "left"
  // would track a right hand).
  static const std::set<std::string> known = {"K",     "beta",     "handedness", "frames",
                                              "poses", "energies", "summary"};
  for (const auto& [key, value] : j.items())
    if (!known.count(key))
      throw Error(what, "unknown field \"" + key +
                            "\" (a model file has K, beta, handedness, and the fit's frames, "
                            "poses, energies, summary)");
  PersonalizedModel m;
  if (!j.contains("K") || !j["K"].is_number_integer())
    throw Error(what, "\"K\" (the number of shape parameters) is missing or not an integer");
  // Read wide, then range-checked: get<int>() would wrap 4294967298 to 2.
  const long long K = j["K"].get<long long>();
  if (K < 1 || K > kMaxShapeDims)
    throw Error(what,
                "\"K\" is " + std::to_string(K) + ", not in 1.." + std::to_string(kMaxShapeDims));
  m.K = static_cast<int>(K);
  if (!j.contains("beta") || !j["beta"].is_array())
    throw Error(what, "\"beta\" is missing or not an array");
  const auto& b = j["beta"];
  if (static_cast<int>(b.size()) != m.K)
    throw Error(
        what, "\"beta\" has " + std::to_string(b.size()) + " entries, K = " + std::to_string(m.K));
  m.beta.resize(m.K);
  for (int k = 0; k < m.K; ++k) {
    if (!b[k].is_number() || !std::isfinite(b[k].get<double>()))
      throw Error(what, "\"beta\"[" + std::to_string(k) + "] is not a finite number");
    m.beta[k] = b[k].get<double>();
  }
  if (!(m.beta[0] > 0)) throw Error(what, "\"beta\"[0] (the scale) must be positive");
  if (const std::string problem = shape_vector_problem(m.beta); !problem.empty())
    throw Error(what, "\"beta\": " + problem);
  if (j.contains("handedness")) {
    const auto& h = j["handedness"];
    const std::optional<Handedness> hand =
        h.is_string() ? parse_handedness(h.get<std::string>()) : std::nullopt;
    if (!hand) throw Error(what, "\"handedness\" must be \"right\" or \"left\"");
    m.handedness = *hand;
  }
  return m;
}

PersonalizedModel read_personalized_model(const std::string& path) {
  return parse_personalized_model(read_file(path), path);
}

std::string personalized_model_to_json(const PersonalizedModel& m) {
  nlohmann::ordered_json j = {
      {"K", m.beta.size()},
      {"beta", std::vector<double>(m.beta.data(), m.beta.data() + m.beta.size())},
      {"handedness", handedness_name(m.handedness)}};
  return j.dump(2) + "\n";
}

void write_personalized_model(const std::string& path, const PersonalizedModel& m) {
  if (m.K != m.beta.size())
    throw Error(path, "the model has K = " + std::to_string(m.K) + " but " +
                          std::to_string(m.beta.size()) + " beta entries");
  // NaN would be written as null: refused here rather than by the reader later.
  if (!m.beta.allFinite()) throw Error(path, "beta has a NaN or infinite entry");
  const std::string text = personalized_model_to_json(m);
  parse_personalized_model(text, path);  // what the reader would refuse is not written
  write_file_atomic(path, text);
}

}  // namespace glove
