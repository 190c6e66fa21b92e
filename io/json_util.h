#pragma once
// Helpers shared by the JSON readers in io/: parsing and checked field access that throw
// glove::Error naming the file and the field; and the UTF-8 test the CLI applies to what its
// JSON outputs will name.
#include <span>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace glove::json_util {

// Parses `text`; syntax errors, numbers out of double range (nlohmann rejects 1e400) and a key
// repeated within one object become glove::Error(what, ...).
nlohmann::json parse(const std::string& text, const std::string& what);

// `s` as a message may quote it: control bytes (a NUL would end the printed message) and bytes
// from 0x80 up (a piece of a character, or binary data) as \xNN.
std::string printable(std::string_view s);

// A finite number (integer or floating point). `field` names it in messages.
double finite_number(const nlohmann::json& v, const std::string& what, const std::string& field);

// True when `s` is valid UTF-8, the only text a JSON file can hold (nlohmann's serializer is the
// judge: it refuses anything else). A Linux path or a text file's token need not be.
bool valid_utf8(const std::string& s);

// "a, b, c": the known fields an unknown-field message lists.
std::string field_list(std::span<const std::string_view> fields);

// Throws unless `j` is an object.
void require_object(const nlohmann::json& j, const std::string& what, const std::string& field);

}  // namespace glove::json_util
