#pragma once

namespace glove {

// Which hand: the model is built for the right hand; the left is its mirror image.
enum class Handedness { kRight, kLeft };

}  // namespace glove
