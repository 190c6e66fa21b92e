#include "energy/pose_corpus.h"

#include <numbers>
#include <random>

namespace glove {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Finger shape by a few anatomical numbers (degrees). The DIP follows the PIP at about 2/3
// (the tendon coupling of the flexor digitorum profundus), unless a pose overrides it.
struct FingerShape {
  double mcp = 0, pip = 0, abd = 0;
  double dip = -1;  // < 0: coupled, 2/3 of PIP
};
struct ThumbShape {
  double cmc_flex = 0, cmc_abd = 0, mcp = 0, ip = 0;
};

Pose make_pose(const ThumbShape& t, const std::array<FingerShape, 4>& f, double wrist_flex = 0,
               double wrist_dev = 0) {
  Pose p = Pose::Zero();
  p[kWristFlexion] = wrist_flex * kDeg;
  p[kWristDeviation] = wrist_dev * kDeg;
  p[digit_param(kThumb, kSlotProximalFlexion)] = t.cmc_flex * kDeg;
  p[digit_param(kThumb, kSlotAbduction)] = t.cmc_abd * kDeg;
  p[digit_param(kThumb, kSlotMiddleFlexion)] = t.mcp * kDeg;
  p[digit_param(kThumb, kSlotDistalFlexion)] = t.ip * kDeg;
  for (int i = 0; i < 4; ++i) {
    const int d = kIndex + i;
    p[digit_param(d, kSlotProximalFlexion)] = f[i].mcp * kDeg;
    p[digit_param(d, kSlotAbduction)] = f[i].abd * kDeg;
    p[digit_param(d, kSlotMiddleFlexion)] = f[i].pip * kDeg;
    p[digit_param(d, kSlotDistalFlexion)] = (f[i].dip < 0 ? f[i].pip * 2.0 / 3.0 : f[i].dip) * kDeg;
  }
  return project_pose(p);
}

std::vector<KeyPose> build_key_poses() {
  const FingerShape straight{0, 0, 0}, curled{85, 100, 0}, relaxed{20, 30, 0};
  std::vector<KeyPose> k;
  k.push_back({"open", make_pose({}, {straight, straight, straight, straight})});
  k.push_back({"relaxed", make_pose({10, 10, 15, 15},
                                    {FingerShape{15, 25, 3}, FingerShape{20, 30, 0},
                                     FingerShape{25, 35, -3}, FingerShape{30, 40, -6}},
                                    10, 0)});
  k.push_back({"fist", make_pose({35, 10, 45, 40}, {curled, curled, curled, curled})});
  k.push_back({"point", make_pose({35, 10, 40, 30}, {straight, curled, curled, curled})});
  k.push_back(
      {"pinch", make_pose({30, 30, 25, 20}, {FingerShape{45, 40, 0}, relaxed, relaxed, relaxed})});
  k.push_back(
      {"tripod", make_pose({30, 30, 25, 20}, {FingerShape{45, 40, 0}, FingerShape{45, 45, 0},
                                              FingerShape{40, 60, 0}, FingerShape{45, 70, 0}})});
  k.push_back(
      {"lateral", make_pose({0, -10, 20, 10}, {FingerShape{60, 80, 0}, curled, curled, curled})});
  k.push_back(
      {"hook", make_pose({0, 0, 0, 0}, {FingerShape{0, 90, 0, 60}, FingerShape{0, 90, 0, 60},
                                        FingerShape{0, 90, 0, 60}, FingerShape{0, 90, 0, 60}})});
  k.push_back({"spread", make_pose({-20, -20, 0, 0},
                                   {FingerShape{0, 0, 15}, FingerShape{0, 0, 0},
                                    FingerShape{0, 0, -15}, FingerShape{0, 0, -20}},
                                   -10, 0)});
  k.push_back({"thumbs-up", make_pose({-15, -25, -5, -10}, {curled, curled, curled, curled})});
  k.push_back({"victory", make_pose({35, 10, 40, 30}, {FingerShape{0, 0, 10},
                                                       FingerShape{0, 0, -10}, curled, curled})});
  k.push_back(
      {"ok", make_pose({30, 25, 30, 30}, {FingerShape{50, 60, 0}, FingerShape{10, 10, 0},
                                          FingerShape{10, 10, -5}, FingerShape{15, 15, -10}})});
  k.push_back({"claw", make_pose({10, 10, 20, 30},
                                 {FingerShape{-10, 80, 5, 50}, FingerShape{-10, 80, 0, 50},
                                  FingerShape{-10, 80, -5, 50}, FingerShape{-10, 80, -10, 50}})});
  k.push_back({"flat-together", make_pose({0, 0, 0, 0},
                                          {FingerShape{0, 0, -5}, FingerShape{0, 0, 0},
                                           FingerShape{0, 0, 5}, FingerShape{0, 0, 8}},
                                          0, 0)});
  return k;
}

}  // namespace

const std::vector<KeyPose>& key_poses() {
  static const std::vector<KeyPose> k = build_key_poses();
  return k;
}

std::vector<Pose> generate_pose_corpus(const PoseCorpusOptions& options) {
  const auto& keys = key_poses();
  std::mt19937_64 rng(options.seed);
  std::uniform_int_distribution<size_t> pick(0, keys.size() - 1);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, options.noise_deg * kDeg);
  std::vector<Pose> out;
  out.reserve(options.num_poses);
  for (int i = 0; i < options.num_poses; ++i) {
    // A point on the segment between two key poses (a transition), plus per-joint noise.
    const Pose& a = keys[pick(rng)].theta;
    const Pose& b = keys[pick(rng)].theta;
    const double s = unit(rng);
    Pose p = (1 - s) * a + s * b;
    for (int j = kWristFlexion; j < kPoseDims; ++j) p[j] += noise(rng);
    // Keep the DIP-PIP coupling through the noise for the fingers.
    for (int d = kIndex; d <= kPinky; ++d) {
      const int pip = digit_param(d, kSlotMiddleFlexion), dip = digit_param(d, kSlotDistalFlexion);
      p[dip] = 0.5 * p[dip] + 0.5 * (2.0 / 3.0) * p[pip] + 0.5 * noise(rng);
    }
    p.head<kGlobalPoseDims>().setZero();
    out.push_back(project_pose(p));
  }
  return out;
}

}  // namespace glove
