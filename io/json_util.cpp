#include "io/json_util.h"

#include <cmath>
#include <cstdio>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/limits.h"

namespace glove::json_util {

std::string printable(std::string_view s) {
  std::string out;
  for (const unsigned char c : s) {
    if (c >= 0x20 && c < 0x7F) {
      out += static_cast<char>(c);
    } else {
      char hex[5];
      std::snprintf(hex, sizeof hex, "\\x%02X", c);
      out += hex;
    }
  }
  return out;
}

nlohmann::json parse(const std::string& text, const std::string& what) {
  // nlohmann keeps the last of repeated keys; a file that names a field twice is ambiguous, so
  // the parser callback records the first repeat (one key set per open object).
  std::vector<std::set<std::string>> keys;
  std::optional<std::string> repeated;  // "" is a key like any other
  const auto note_keys = [&](int depth, nlohmann::json::parse_event_t event,
                             nlohmann::json& parsed) {
    using E = nlohmann::json::parse_event_t;
    // nlohmann parses iteratively but serializes recursively: a file nested 100 000 deep would
    // overflow the stack when a message quotes it. No Glove format nests more than a few levels.
    if ((event == E::object_start || event == E::array_start) && depth >= kMaxJsonDepth)
      throw Error(
          what, "invalid JSON: nested more than " + std::to_string(kMaxJsonDepth) + " levels deep");
    if (event == E::object_start) {
      keys.emplace_back();
    } else if (event == E::object_end) {
      keys.pop_back();
    } else if (event == E::key && !keys.empty() &&
               !keys.back().insert(parsed.get<std::string>()).second && !repeated) {
      repeated = parsed.get<std::string>();
    }
    return true;
  };
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text, note_keys);
  } catch (const nlohmann::json::exception& e) {
    // Drop nlohmann's "[json.exception.parse_error.101] " tag; keep the position and reason.
    std::string msg = e.what();
    if (msg.rfind("[json.exception.", 0) == 0 && msg.find("] ") != std::string::npos)
      msg = msg.substr(msg.find("] ") + 2);
    // nlohmann quotes the bytes it stopped at: from a binary file they are not text, and a
    // byte of a character cut in two (a typed “ or é) is not UTF-8 either.
    if (text.starts_with("\x89PNG\r\n\x1a\n")) throw Error(what, "is a PNG image, not a JSON file");
    if (text.find('\0') != std::string::npos)
      throw Error(what, "is not a JSON file (it holds binary data, not text)");
    throw Error(what, "invalid JSON: " + printable(msg));
  }
  if (repeated)
    throw Error(what, "invalid JSON: the key '" + *repeated + "' appears twice in one object");
  return j;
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

bool valid_utf8(const std::string& s) {
  try {
    (void)nlohmann::json(s).dump();
    return true;
  } catch (const nlohmann::json::type_error&) {
    return false;
  }
}

}  // namespace glove::json_util
