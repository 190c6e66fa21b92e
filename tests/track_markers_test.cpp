// Marker localization (picking matrix + barycentric weights, paper Sec. 8) and part classification.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "tests/test_support.h"
#include "track/markers.h"
#include "track/part_classification.h"

namespace glove {
namespace {

TEST(Markers, EquallySpacedSubset) {
  EXPECT_EQ(equally_spaced_subset(300, 0.05).size(), 15u);
  EXPECT_EQ(equally_spaced_subset(300, 0.05).front(), 10);
  EXPECT_EQ(equally_spaced_subset(10, 0.05), std::vector<int>{5});  // at least one
  EXPECT_EQ(equally_spaced_subset(4, 2.0), (std::vector<int>{0, 1, 2, 3}));
  EXPECT_TRUE(equally_spaced_subset(0, 0.05).empty());
}

// Ground-truth markers that are exact barycentric combinations of four vertices (one on an edge
// of their hull) of a moving point
// set: the fit on 5 % of the frames picks them and recovers the weights, and predicts every
// frame to round-off.
TEST(Markers, FitRecoversBarycentricCombinations) {
  std::mt19937 rng(2);
  std::normal_distribution<double> N(0, 1);
  const int M = 60, frames = 100;
  // Vertices on a 2 cm grid; each marker's four sit in a tight cluster (3 mm) of their own.
  Eigen::Matrix3Xd rest(3, M);
  for (int i = 0; i < M; ++i) rest.col(i) = 0.02 * Eigen::Vector3d(i % 4, (i / 4) % 5, i / 20);
  const std::vector<std::array<int, 4>> Y = {{3, 10, 11, 40}, {7, 8, 20, 21}};
  const Eigen::Vector3d centre[2] = {{0.2, 0.2, 0.2}, {-0.2, 0.1, 0.0}};
  for (int t = 0; t < 2; ++t)
    for (int k = 0; k < 4; ++k)
      rest.col(Y[t][k]) = centre[t] + 0.003 * Eigen::Vector3d(k & 1, (k >> 1) & 1, k == 3);
  const std::vector<Eigen::Vector4d> w = {{0.4, 0.3, 0.2, 0.1}, {0.6, 0.4, 0.0, 0.0}};
  std::vector<Eigen::Matrix3Xd> posed(frames);
  MarkerFrames truth(frames);
  for (int f = 0; f < frames; ++f) {
    // Each vertex moves on its own (not rigidly), so only the true four explain the marker.
    posed[f] = rest + 0.001 * Eigen::Matrix3Xd::NullaryExpr(3, M, [&] { return N(rng); });
    truth[f].resize(3, 2);
    for (int t = 0; t < 2; ++t) {
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      for (int k = 0; k < 4; ++k) p += w[t][k] * posed[f].col(Y[t][k]);
      truth[f].col(t) = p;
    }
  }
  const std::vector<int> H = equally_spaced_subset(frames, 0.2);
  const MarkerModel m = fit_marker_model(posed, truth, H);
  ASSERT_EQ(m.num_markers(), 2);
  for (int t = 0; t < 2; ++t) EXPECT_NEAR(m.weights[t].sum(), 1.0, 1e-12);
  MarkerFrames pred(frames);
  for (int f = 0; f < frames; ++f) pred[f] = predict_markers(m, posed[f]);
  const MarkerErrors e = marker_errors(pred, truth);
  for (int t = 0; t < 2; ++t) {
    std::array<int, 4> picked = m.vertices[t], truth_y = Y[t];
    std::sort(picked.begin(), picked.end());
    std::sort(truth_y.begin(), truth_y.end());
    EXPECT_EQ(picked, truth_y) << "marker " << t;
    for (int k = 0; k < 4; ++k) {
      const int j = int(std::find(Y[t].begin(), Y[t].end(), m.vertices[t][k]) - Y[t].begin());
      EXPECT_NEAR(m.weights[t][k], w[t][j], 1e-6) << "marker " << t;
    }
  }
  // Exact on all frames, including the 80 % not fitted.
  EXPECT_LT(e.mean_m, 1e-9);
  EXPECT_EQ(e.d_mm.size(), 81u);
  EXPECT_DOUBLE_EQ(e.fraction.back(), 1.0);
}

// Fitted on one frame, four nearly coplanar vertices and a marker 5 mm off their plane: affine
// weights would explain it exactly with |w| in the hundreds; the barycentric ones stay in
// [0, 1], so when the vertices then move by 1 mm the prediction moves by at most that.
TEST(Markers, OneFrameFitDoesNotExtrapolate) {
  Eigen::Matrix3Xd f0(3, 4);
  f0 << 0, 0.01, 0, 0.01,  //
      0, 0, 0.01, 0.01,    //
      0, 0, 0, 1e-5;       // the fourth vertex 0.01 mm off the plane of the others
  MarkerFrames truth0(1, Eigen::Matrix3Xd(3, 1));
  truth0[0].col(0) = Eigen::Vector3d(0.005, 0.005, 0.005);
  const std::vector<Eigen::Matrix3Xd> posed0 = {f0};
  const std::vector<int> H = {0};
  const MarkerModel m = fit_marker_model(posed0, truth0, H);
  ASSERT_EQ(m.num_markers(), 1);
  EXPECT_NEAR(m.weights[0].sum(), 1.0, 1e-12);
  EXPECT_GE(m.weights[0].minCoeff(), 0.0);
  EXPECT_LE(m.weights[0].maxCoeff(), 1.0);
  Eigen::Matrix3Xd f1 = f0;
  f1(2, 3) += 0.001;  // the off-plane vertex lifts by 1 mm
  const Eigen::Matrix3Xd p0 = predict_markers(m, f0), p1 = predict_markers(m, f1);
  EXPECT_LE((p1 - p0).norm(), 0.001 + 1e-12);
  // The nearest point of the (flat) hull: close to the marker's foot, (5, 5) mm.
  EXPECT_NEAR(p0(0, 0), 0.005, 1e-4) << p0.transpose();
  EXPECT_NEAR(p0(1, 0), 0.005, 1e-4) << p0.transpose();
}

TEST(Markers, ErrorsAndCurveOnAHandMadeCase) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  MarkerFrames truth(3, Eigen::Matrix3Xd::Zero(3, 2)), pred(3, Eigen::Matrix3Xd::Zero(3, 2));
  pred[0](0, 0) = 0.010;             // 10 mm
  pred[1](1, 1) = 0.030;             // 30 mm
  truth[2].col(1).setConstant(nan);  // marker 1 not available in frame 2
  pred[2](2, 0) = 0.005;
  const MarkerErrors e = marker_errors(pred, truth, 40, 10);
  EXPECT_NEAR(e.mean_m, (0.010 + 0 + 0 + 0.030 + 0.005) / 5, 1e-12);
  EXPECT_TRUE(std::isnan(e.error_m(2, 1)));
  ASSERT_EQ(e.d_mm, (std::vector<double>{0, 10, 20, 30, 40}));
  // Worst per frame: 10, 30, 5 mm. Below D (strictly): D=0: 0, 10: 1, 20: 2, 30: 2, 40: 3.
  EXPECT_EQ(e.fraction, (std::vector<double>{0, 1 / 3.0, 2 / 3.0, 2 / 3.0, 1}));
}

TEST(Markers, HeldOutMeanLeavesTheFittedFramesOut) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  MarkerFrames truth(3, Eigen::Matrix3Xd::Zero(3, 2)), pred(3, Eigen::Matrix3Xd::Zero(3, 2));
  pred[0](0, 0) = 0.010;
  pred[1](1, 1) = 0.030;  // frame 1 is fitted: its 30 mm is left out
  truth[2].col(1).setConstant(nan);
  pred[2](2, 0) = 0.005;
  const std::vector<int> fitted{1};
  const MarkerErrors e = marker_errors(pred, truth, 40, 10, fitted);
  EXPECT_NEAR(e.mean_m, (0.010 + 0 + 0 + 0.030 + 0.005) / 5, 1e-12);
  EXPECT_NEAR(e.held_out_mean_m, (0.010 + 0 + 0.005) / 3, 1e-12);
  EXPECT_EQ(e.fitted, (std::vector<bool>{false, true, false}));
  const std::vector<int> all{0, 1, 2};
  EXPECT_TRUE(std::isnan(marker_errors(pred, truth, 40, 10, all).held_out_mean_m));
  const std::vector<int> bad{3};
  EXPECT_THROW(marker_errors(pred, truth, 40, 10, bad), Error);
}

TEST(Markers, BadInputsAreClearErrors) {
  std::vector<Eigen::Matrix3Xd> posed(2, Eigen::Matrix3Xd::Zero(3, 5));
  MarkerFrames truth(1, Eigen::Matrix3Xd::Zero(3, 1));
  EXPECT_THROW(fit_marker_model(posed, truth, std::vector<int>{0}), Error);  // frame counts
  truth.resize(2, Eigen::Matrix3Xd::Zero(3, 1));
  EXPECT_THROW(fit_marker_model(posed, truth, std::vector<int>{}), Error);   // empty H
  EXPECT_THROW(fit_marker_model(posed, truth, std::vector<int>{2}), Error);  // out of range
  truth[0].setConstant(std::numeric_limits<double>::quiet_NaN());
  EXPECT_THROW(fit_marker_model(posed, truth, std::vector<int>{0}), Error);  // never seen
  // Fewer than the four vertices a marker is fitted to (read past the mesh before).
  const std::vector<Eigen::Matrix3Xd> three(2, Eigen::Matrix3Xd::Zero(3, 3));
  truth[0].setZero();
  testing_support::expect_error([&] { fit_marker_model(three, truth, std::vector<int>{0}); },
                                "marker fit", {"has 3 posed vertices", "its 4 nearest"});
  MarkerFrames a(2, Eigen::Matrix3Xd::Zero(3, 2)), b(3, Eigen::Matrix3Xd::Zero(3, 2));
  EXPECT_THROW(marker_errors(a, b), Error);
}

TEST(PartClassification, AccuracyAndConfusion) {
  LabelImage truth(4, 1), pred(4, 1);
  truth.label = {0, 2, 2, 6};
  pred.label = {3, 2, 0, 6};  // background pixel ignored; one miss (model absent)
  const PartAccuracy a = part_accuracy(pred, truth);
  EXPECT_EQ(a.total, 3);
  EXPECT_EQ(a.correct, 2);
  EXPECT_NEAR(a.accuracy(), 2 / 3.0, 1e-12);
  EXPECT_EQ(a.confusion[2][0], 1);
  EXPECT_EQ(a.confusion[6][6], 1);
  PartAccuracy sum;
  sum.add(a);
  sum.add(a);
  EXPECT_EQ(sum.total, 6);
  EXPECT_THROW(part_accuracy(LabelImage(3, 1), truth), Error);
  pred.label[0] = 9;
  truth.label[0] = 1;
  EXPECT_THROW(part_accuracy(pred, truth), Error);
}

}  // namespace
}  // namespace glove
