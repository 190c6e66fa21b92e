#pragma once
// Helpers shared by the JSON readers in io/: parsing and checked field access that throw
// glove::Error naming the file and the field. Internal to io/.
#include <string>

#include <nlohmann/json.hpp>

namespace glove::json_util {

// Parses `text`; syntax errors, numbers out of double range (nlohmann rejects 1e400) and a key
// repeated within one object become glove::Error(what, ...).
nlohmann::json parse(const std::string& text, const std::string& what);

// A finite number (integer or floating point). `field` names it in messages.
double finite_number(const nlohmann::json& v, const std::string& what, const std::string& field);

// Throws unless `j` is an object.
void require_object(const nlohmann::json& j, const std::string& what, const std::string& field);

}  // namespace glove::json_util
