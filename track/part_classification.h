#pragma once
// Per-pixel part classification (FingerPaint-style, paper Fig. 11): the part label the fitted
// model shows at a pixel (5 digits, palm, forearm; HandPart) against the ground-truth label.
#include <array>

#include "render/depth_image.h"

namespace glove {

struct PartAccuracy {
  long correct = 0;  // labelled pixels where the model shows the same part
  long total = 0;    // pixels with a ground-truth part (not background)
  double accuracy() const { return total > 0 ? double(correct) / total : 0; }
  // confusion[truth][predicted], HandPart values (0 = the model shows nothing there).
  std::array<std::array<long, 8>, 8> confusion{};
  void add(const PartAccuracy& other);
};

// Over the pixels whose truth label is a hand part; both images the same size (glove::Error
// otherwise, and for labels outside 0..7).
PartAccuracy part_accuracy(const LabelImage& predicted, const LabelImage& truth);

}  // namespace glove
