#include "track/part_classification.h"

#include <string>

#include "common/error.h"

namespace glove {

void PartAccuracy::add(const PartAccuracy& o) {
  correct += o.correct;
  total += o.total;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j) confusion[i][j] += o.confusion[i][j];
}

PartAccuracy part_accuracy(const LabelImage& predicted, const LabelImage& truth) {
  if (predicted.width != truth.width || predicted.height != truth.height)
    throw Error("part accuracy", "predicted labels are " + std::to_string(predicted.width) + "x" +
                                     std::to_string(predicted.height) + ", ground truth " +
                                     std::to_string(truth.width) + "x" +
                                     std::to_string(truth.height));
  PartAccuracy a;
  for (size_t i = 0; i < truth.label.size(); ++i) {
    const int t = truth.label[i], p = predicted.label[i];
    if (t > 7 || p > 7)
      throw Error("part accuracy",
                  "label " + std::to_string(std::max(t, p)) + " is not a hand part (0..7)");
    if (t == 0) continue;
    ++a.total;
    a.correct += p == t;
    ++a.confusion[t][p];
  }
  return a;
}

}  // namespace glove
