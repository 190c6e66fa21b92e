#pragma once
// Silhouette agreement maps: where a rendered model and a hand mask agree and where they do not,
// at the mask's own resolution (the picture behind `glove eval real`'s IoU).
#include <cstdint>
#include <string>
#include <vector>

#include "render/camera.h"
#include "render/depth_image.h"

namespace glove {

struct SilhouettePanel {
  std::string label;    // e.g. "template"
  DepthImage rendered;  // the model rendered with the mask's camera (kBackgroundDepth = miss)
  double iou = 0;       // shown under the panel
  // Mask-image pixels (inclusive) to outline in black, a pixel outside them: the frame's largest
  // error patch. None when x1 < x0.
  int outline_x0 = 0, outline_y0 = 0, outline_x1 = -1, outline_y1 = -1;
};

// Per-pixel classes of one panel: 0 neither, 1 both (hit and mask), 2 mask only (the model
// misses hand pixels), 3 model only over known free space, 4 model only over unknown pixels
// (`observed` == 0 outside the mask: wrist, forearm). Throws glove::Error on size mismatches.
std::vector<std::uint8_t> silhouette_classes(const LabelImage& mask, const DepthImage& observed,
                                             const DepthImage& rendered);

// One panel per model, cropped to `window` (pixel-edge coordinates of the mask image), with a
// key below. `observed` is classified as by classify_observation (calibrate/frame_preparation.h).
// Written atomically; throws glove::Error.
void write_silhouette_png(const std::string& path, const std::string& title, const LabelImage& mask,
                          const DepthImage& observed, const std::vector<SilhouettePanel>& panels,
                          const CropWindow& window);

}  // namespace glove
