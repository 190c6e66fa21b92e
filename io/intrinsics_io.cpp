#include "io/intrinsics_io.h"

#include <cmath>
#include <cstdio>
#include <set>

#include "common/error.h"
#include "common/limits.h"
#include "io/file.h"
#include "io/json_util.h"

namespace glove {
namespace {

using nlohmann::json;

const json& required(const json& j, const char* key, const std::string& what) {
  auto it = j.find(key);
  if (it == j.end()) throw Error(what, std::string("missing required field '") + key + "'");
  return *it;
}

int positive_int(const json& j, const char* key, const std::string& what) {
  const double x = json_util::finite_number(required(j, key, what), what, key);
  if (x != std::floor(x))
    throw Error(what, std::string("field '") + key + "' must be a whole number of pixels, got " +
                          required(j, key, what).dump());
  if (x <= 0)
    throw Error(what, std::string("field '") + key + "' must be positive, got " +
                          required(j, key, what).dump());
  if (x > kMaxImageSide)
    throw Error(what, std::string("field '") + key + "' = " + required(j, key, what).dump() +
                          " pixels is larger than the " + std::to_string(kMaxImageSide) +
                          " Glove reads and renders");
  return static_cast<int>(x);
}

// A number within [lo, hi]: values a real camera cannot have (fx = 1e-300 px, a depth unit that
// rounds to 0 as a float) are refused here rather than failing later without the file's name.
double within(const json& v, const char* key, const std::string& what, double lo, double hi,
              const char* unit) {
  const double x = json_util::finite_number(v, what, key);
  if (x < lo || x > hi) {
    char range[96];
    std::snprintf(range, sizeof range, "between %g and %g %s", lo, hi, unit);
    throw Error(what, std::string("field '") + key + "' must be " + range + ", got " + v.dump());
  }
  return x;
}

}  // namespace

Intrinsics parse_intrinsics_json(const std::string& text, const std::string& what) {
  const json j = json_util::parse(text, what);
  json_util::require_object(j, what, "");
  static const std::set<std::string> known = {
      "width", "height",     "fx",           "fy",         "cx",
      "cy",    "depth_unit", "depth_unit_m", "handedness", "pixel_origin"};
  for (const auto& [key, value] : j.items())
    if (!known.count(key))
      throw Error(what, "unknown field '" + key +
                            "' (known: width, height, fx, fy, cx, cy, depth_unit or "
                            "depth_unit_m, handedness, pixel_origin)");
  Intrinsics K;
  K.width = positive_int(j, "width", what);
  K.height = positive_int(j, "height", what);
  // Focal lengths from 1 px (a 180° view) to 1e5 px; the principal point within an image's
  // width (height) of the image.
  K.fx = within(required(j, "fx", what), "fx", what, 1, 1e5, "pixels");
  K.fy = within(required(j, "fy", what), "fy", what, 1, 1e5, "pixels");
  K.cx = within(required(j, "cx", what), "cx", what, -K.width, 2.0 * K.width, "pixels");
  K.cy = within(required(j, "cy", what), "cy", what, -K.height, 2.0 * K.height, "pixels");
  if (j.contains("depth_unit") && j.contains("depth_unit_m"))
    throw Error(what, "give either 'depth_unit' or 'depth_unit_m', not both");
  for (const char* key : {"depth_unit", "depth_unit_m"})
    if (j.contains(key)) K.depth_unit = within(j.at(key), key, what, 1e-6, 10, "metres");
  if (j.contains("handedness")) {
    const json& h = j.at("handedness");
    const std::optional<Handedness> hand =
        h.is_string() ? parse_handedness(h.get<std::string>()) : std::nullopt;
    if (!hand)
      throw Error(what, "field 'handedness' must be \"right\" or \"left\", got " + h.dump());
    K.handedness = *hand;
  }
  if (j.contains("pixel_origin")) {
    const json& o = j.at("pixel_origin");
    // A note that also says "1-based" ("1-based (not 0-based)") is not one to trust either way.
    if (!o.is_string() || o.get<std::string>().find("0-based") == std::string::npos ||
        o.get<std::string>().find("1-based") != std::string::npos)
      throw Error(what,
                  "field 'pixel_origin' must describe 0-based pixel centres (\"0-based\"), "
                  "got " +
                      o.dump() + "; convert 1-based principal points by subtracting 1");
  }
  return K;
}

Intrinsics read_intrinsics_json(const std::string& path) {
  return parse_intrinsics_json(read_file(path), path);
}

std::string intrinsics_to_json(const Intrinsics& K) {
  nlohmann::ordered_json j;  // in the documented order, for people reading the file
  j["width"] = K.width;
  j["height"] = K.height;
  j["fx"] = K.fx;
  j["fy"] = K.fy;
  j["cx"] = K.cx;
  j["cy"] = K.cy;
  j["depth_unit"] = K.depth_unit;
  j["handedness"] = handedness_name(K.handedness);
  j["pixel_origin"] = "0-based index of the pixel centre";
  return j.dump(2) + "\n";
}

void write_intrinsics_json(const std::string& path, const Intrinsics& K) {
  const std::string text = intrinsics_to_json(K);
  parse_intrinsics_json(text, path);  // never write a file we would refuse to read
  write_file_atomic(path, text);
}

}  // namespace glove
