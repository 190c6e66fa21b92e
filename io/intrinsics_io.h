#pragma once
// Camera intrinsics as JSON:
//   {"width": 320, "height": 240, "fx": 287.26, "fy": 287.26, "cx": 159.0, "cy": 119.0,
//    "depth_unit": 0.001, "handedness": "right"}
// width, height, fx, fy, cx, cy are required; depth_unit (metres per stored depth unit; alias
// "depth_unit_m") defaults to 0.001, handedness ("right" or "left") to "right". An optional
// "pixel_origin" string must say "0-based" (pixel centres at integer 0-based coordinates).
// Unknown fields are errors, so a misspelt key is never silently replaced by a default.
#include <string>

#include "render/camera.h"

namespace glove {

Intrinsics read_intrinsics_json(const std::string& path);
// `what` names the source in errors.
Intrinsics parse_intrinsics_json(const std::string& text, const std::string& what);
std::string intrinsics_to_json(const Intrinsics& K);
void write_intrinsics_json(const std::string& path, const Intrinsics& K);

}  // namespace glove
