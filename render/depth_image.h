#pragma once
// Depth images and tiles as float metres along the optical axis.
// Conventions shared by renderer, energy and io:
//   observed depth: > 0 a measurement; 0 missing (ignored by the golden energy);
//                   kBackgroundDepth free space known to be empty (outside the hand).
//   rendered depth: > 0 the model surface; kBackgroundDepth where no triangle is hit.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace glove {

// Far value standing for "nothing here": every depth of a real hand is within the truncation
// distance of nothing, so model-vs-background always costs the full truncated residual.
inline constexpr float kBackgroundDepth = 100.0f;  // metres

struct DepthImage {
  int width = 0;
  int height = 0;
  std::vector<float> depth;  // row-major, width * height
  DepthImage() = default;
  DepthImage(int w, int h, float fill = 0.0f) : width(w), height(h), depth(size_t(w) * h, fill) {}
  float& at(int u, int v) { return depth[size_t(v) * width + u]; }
  float at(int u, int v) const { return depth[size_t(v) * width + u]; }
};

struct LabelImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> label;  // row-major; HandPart values, 0 = background
  LabelImage() = default;
  LabelImage(int w, int h) : width(w), height(h), label(size_t(w) * h, 0) {}
};

// Throw glove::Error naming `what` unless the image is width x height and holds that many
// values; for depth, also unless every value is finite and >= 0 (the conventions above).
void check_depth_image(const DepthImage& d, int width, int height, const std::string& what);
void check_label_image(const LabelImage& m, int width, int height, const std::string& what);
// Only that the buffer holds width x height values (what indexing the image needs).
void check_image_buffer(const DepthImage& d, const std::string& what);
void check_image_buffer(const LabelImage& m, const std::string& what);

}  // namespace glove
