#pragma once
#include <optional>
#include <string_view>

namespace glove {

// Which hand: the model is built for the right hand; the left is its mirror image.
enum class Handedness { kRight, kLeft };

// "right" or "left": how intrinsics, model files and messages spell the hand.
constexpr const char* handedness_name(Handedness hand) {
  return hand == Handedness::kRight ? "right" : "left";
}

// The hand spelt `name` ("right" or "left", nothing else); nullopt otherwise.
constexpr std::optional<Handedness> parse_handedness(std::string_view name) {
  if (name == "right") return Handedness::kRight;
  if (name == "left") return Handedness::kLeft;
  return std::nullopt;
}

// The mirror image's hand.
constexpr Handedness other_hand(Handedness hand) {
  return hand == Handedness::kRight ? Handedness::kLeft : Handedness::kRight;
}

}  // namespace glove
