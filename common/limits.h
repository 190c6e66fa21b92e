#pragma once

namespace glove {

// The largest image or tile side any reader or renderer accepts, in pixels. Depth cameras are far
// below it; a header claiming more is corrupt, and a tile this large is 256 MiB of depth.
inline constexpr int kMaxImageSide = 8192;

// The largest input file read_file accepts. The biggest real inputs (a joints file or a pose
// sequence of 100 000 frames) are tens of MB; beyond this a file is not one of Glove's.
inline constexpr long long kMaxInputFileBytes = 1LL << 30;

// The most values (numbers, strings, objects, arrays...) a JSON input may hold. The largest real
// one, a pose sequence of 100 000 frames, holds about 3 million; this many cost about 1 GB parsed.
inline constexpr long long kMaxJsonValues = 1LL << 24;

// The deepest nesting of arrays and objects a JSON input may have; Glove's formats need 4.
inline constexpr int kMaxJsonDepth = 64;

}  // namespace glove
