#include "io/json_util.h"

#include <cmath>

#include "common/error.h"

namespace glove::json_util {

nlohmann::json parse(const std::string& text, const std::string& what) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    // Drop nlohmann's "[json.exception.parse_error.101] " tag; keep the position and reason.
    std::string msg = e.what();
    if (msg.rfind("[json.exception.", 0) == 0 && msg.find("] ") != std::string::npos)
      msg = msg.substr(msg.find("] ") + 2);
    throw Error(what, "invalid JSON: " + msg);
  }
}

double finite_number(const nlohmann::json& v, const std::string& what, const std::string& field) {
  if (!v.is_number())
    throw Error(what, "field '" + field + "' must be a number, got " +
                          (v.is_string() ? "the string " + v.dump() : std::string(v.type_name())));
  const double x = v.get<double>();
  if (!std::isfinite(x)) throw Error(what, "field '" + field + "' is not finite");
  return x;
}

void require_object(const nlohmann::json& j, const std::string& what, const std::string& field) {
  if (!j.is_object())
    throw Error(what, (field.empty() ? std::string("top level") : "field '" + field + "'") +
                          " must be a JSON object, got " + j.type_name());
}

}  // namespace glove::json_util
