#pragma once

namespace glove {

// The largest image or tile side any reader or renderer accepts, in pixels. Depth cameras are far
// below it; a header claiming more is corrupt, and a tile this large is 256 MiB of depth.
inline constexpr int kMaxImageSide = 8192;

}  // namespace glove
