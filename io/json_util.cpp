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

namespace {

// A first, linear pass over the text that builds nothing: nesting depth, repeated keys and the
// number of values. nlohmann's own parser callback would do the first two, but its callback
// parser rescans the enclosing container each time an object closes, which makes an array of
// 400 000 small objects take 30 s; and a DOM of a file of 100 million numbers takes 17 times the
// file's size in memory, while running out of it there aborts (the DOM's destructor allocates).
class StructureCheck : public nlohmann::json_sax<nlohmann::json> {
 public:
  explicit StructureCheck(const std::string& what) : what_(what) {}

  bool null() override { return value(); }
  bool boolean(bool) override { return value(); }
  bool number_integer(number_integer_t) override { return value(); }
  bool number_unsigned(number_unsigned_t) override { return value(); }
  bool number_float(number_float_t, const string_t&) override { return value(); }
  bool string(string_t&) override { return value(); }
  bool binary(binary_t&) override { return value(); }
  bool start_object(std::size_t) override {
    open();
    keys_.emplace_back();
    return true;
  }
  bool key(string_t& k) override {
    if (!keys_.back().insert(k).second && !repeated_) repeated_ = k;
    return true;
  }
  bool end_object() override {
    keys_.pop_back();
    return true;
  }
  bool start_array(std::size_t) override {
    open();
    ++arrays_;
    return true;
  }
  bool end_array() override {
    --arrays_;
    return true;
  }
  // The DOM parse that follows reports the error, with nlohmann's position and reason.
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override {
    syntax_error_ = true;
    return false;
  }

  bool syntax_error() const { return syntax_error_; }
  const std::optional<std::string>& repeated() const { return repeated_; }

 private:
  bool value() {
    if (++values_ > kMaxJsonValues)
      throw Error(what_, "holds more than " + std::to_string(kMaxJsonValues) +
                             " JSON values; no Glove format needs that many");
    return true;
  }
  void open() {
    value();
    // nlohmann parses iteratively but serializes recursively: a file nested 100 000 deep would
    // overflow the stack when a message quotes it. No Glove format nests more than a few levels.
    if (static_cast<long long>(keys_.size()) + arrays_ >= kMaxJsonDepth)
      throw Error(what_, "invalid JSON: nested more than " + std::to_string(kMaxJsonDepth) +
                             " levels deep");
  }

  const std::string& what_;
  std::vector<std::set<std::string>> keys_;  // one key set per open object
  long long arrays_ = 0;                     // open arrays
  long long values_ = 0;
  std::optional<std::string> repeated_;  // the first key repeated within one object ("" is a key)
  bool syntax_error_ = false;
};

}  // namespace

nlohmann::json parse(const std::string& text, const std::string& what) {
  StructureCheck check(what);
  (void)nlohmann::json::sax_parse(text, &check);
  // nlohmann keeps the last of repeated keys; a file that names a field twice is ambiguous. A
  // syntax error is reported first, as the parse below finds it.
  if (check.repeated() && !check.syntax_error())
    throw Error(what, "invalid JSON: the key '" + printable(*check.repeated()) +
                          "' appears twice in one object");
  try {
    return nlohmann::json::parse(text);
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
}

double finite_number(const nlohmann::json& v, const std::string& what, const std::string& field) {
  if (!v.is_number())
    throw Error(what, "field '" + field + "' must be a number, got " +
                          (v.is_string() ? "the string " + v.dump() : std::string(v.type_name())));
  const double x = v.get<double>();
  if (!std::isfinite(x)) throw Error(what, "field '" + field + "' is not finite");
  return x;
}

std::string field_list(std::span<const std::string_view> fields) {
  std::string list;
  for (const std::string_view f : fields) {
    if (!list.empty()) list += ", ";
    list += f;
  }
  return list;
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
