#include "render/depth_image.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace glove {
namespace {

void check_buffer(int w, int h, size_t values, const std::string& what) {
  if (w < 0 || h < 0 || values != size_t(w) * size_t(h))
    throw Error(what, "holds " + std::to_string(values) + " values, not the " +
                          std::to_string(size_t(std::max(w, 0)) * size_t(std::max(h, 0))) + " of " +
                          std::to_string(w) + "x" + std::to_string(h));
}

void check_size(int w, int h, size_t values, int width, int height, const std::string& what) {
  if (w != width || h != height)
    throw Error(what, "is " + std::to_string(w) + "x" + std::to_string(h) + ", expected " +
                          std::to_string(width) + "x" + std::to_string(height));
  check_buffer(w, h, values, what);
}

}  // namespace

void check_depth_image(const DepthImage& d, int width, int height, const std::string& what) {
  check_size(d.width, d.height, d.depth.size(), width, height, what);
  for (size_t i = 0; i < d.depth.size(); ++i)
    if (!(std::isfinite(d.depth[i]) && d.depth[i] >= 0))
      throw Error(what, "depth at pixel (" + std::to_string(i % size_t(d.width)) + ", " +
                            std::to_string(i / size_t(d.width)) + ") is " +
                            std::to_string(d.depth[i]) +
                            ": depths are finite and >= 0 (0: no measurement)");
}

void check_label_image(const LabelImage& m, int width, int height, const std::string& what) {
  check_size(m.width, m.height, m.label.size(), width, height, what);
}

void check_image_buffer(const DepthImage& d, const std::string& what) {
  check_buffer(d.width, d.height, d.depth.size(), what);
}

void check_image_buffer(const LabelImage& m, const std::string& what) {
  check_buffer(m.width, m.height, m.label.size(), what);
}

}  // namespace glove
