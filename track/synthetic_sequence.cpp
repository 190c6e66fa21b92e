#include "track/synthetic_sequence.h"

#include <cmath>
#include <numbers>
#include <random>

#include <Eigen/Geometry>

#include "common/error.h"
#include "io/depth_io.h"
#include "model/shape_basis.h"
#include "render/tile_renderer.h"

namespace glove {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

int nearest_vertex(const Eigen::Matrix3Xd& V, const Eigen::Vector3d& p) {
  Eigen::Index i = 0;
  (V.colwise() - p).colwise().squaredNorm().minCoeff(&i);
  return static_cast<int>(i);
}

// Slow sinusoid with a random phase and a period of 120-270 frames (4-9 s at 30 fps).
struct Wave {
  double phase = 0, period = 1;
  double at(int f) const { return std::sin(2 * std::numbers::pi * f / period + phase); }
};

}  // namespace

MarkerDefinition default_marker_definition(const HandModel& model) {
  const HandTemplate& t = model.hand_template();
  static const char* digit_names[kDigits] = {"thumb", "index", "middle", "ring", "pinky"};
  MarkerDefinition m;
  for (int d = 0; d < kDigits; ++d) {
    const int tip = digit_joint(d, d == kThumb ? 3 : 4);
    const int distal = digit_joint(d, d == kThumb ? 2 : 3);
    const Eigen::Vector3d dir = (t.joints.col(tip) - t.joints.col(distal)).normalized();
    // The tip joint sits inside the fingertip pad; 1 cm further along the bone is the skin.
    m.names.push_back(std::string(digit_names[d]) + "_tip");
    m.vertices.push_back(nearest_vertex(t.vertices, t.joints.col(tip) + 0.01 * dir));
    // The back of the middle joint (PIP; the thumb's IP), 1.5 cm out along the joint's dorsal
    // direction: where a motion-capture marker would sit.
    const int middle = digit_joint(d, 2);
    m.names.push_back(std::string(digit_names[d]) + (d == kThumb ? "_ip" : "_pip"));
    m.vertices.push_back(
        nearest_vertex(t.vertices, t.joints.col(middle) + 0.015 * t.dorsal.col(middle)));
  }
  return m;
}

SyntheticSequence make_synthetic_sequence(const HandModel& model, const PosePrior& prior,
                                          const SyntheticSequenceOptions& o) {
  if (o.frames < 1) throw Error("synthetic sequence", "need at least one frame");
  if (o.key_frames < 1) throw Error("synthetic sequence", "key_frames must be at least 1");
  for (const double v : {o.background_m, o.rotation_amplitude_deg, o.translation_amplitude_m})
    if (!(std::isfinite(v) && v >= 0))
      throw Error("synthetic sequence",
                  "background_m and the motion amplitudes must be finite "
                  "numbers >= 0, got " +
                      std::to_string(v));
  check_intrinsics(o.sensor, "synthetic sequence: the sensor");
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> u01(0, 1);
  SyntheticSequence s;
  s.beta_gt = model.mean_shape();
  for (int k = 0; k < model.num_shape_params(); ++k)
    s.beta_gt[k] += shape_components()[k].population_sd * n01(rng);
  std::array<Wave, 6> waves;  // rz, rx, ry, tx, ty, tz
  for (Wave& w : waves) w = {2 * std::numbers::pi * u01(rng), 120 + 150 * u01(rng)};
  const int keys = o.frames / o.key_frames + 2;
  std::vector<Pose> key(keys);
  for (Pose& k : key) k = prior.sample(Pose::Zero(), rng);

  const MarkerDefinition markers = default_marker_definition(model);
  s.marker_names = markers.names;
  const Eigen::Matrix3d base = camera_facing_rotation(model);
  const TileRenderer renderer(model.triangles(), model.triangle_parts(), o.sensor.width,
                              o.sensor.height);
  const double A = o.rotation_amplitude_deg * kDeg, Tm = o.translation_amplitude_m;
  for (int f = 0; f < o.frames; ++f) {
    const double phase = double(f) / o.key_frames;
    const int i = static_cast<int>(phase);
    const double e = phase - i, a = e * e * (3 - 2 * e);  // smoothstep: no velocity jumps
    Pose gt = (1 - a) * key[i] + a * key[i + 1];
    const Eigen::Matrix3d R =
        (Eigen::AngleAxisd(A * waves[0].at(f), Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(0.6 * A * waves[1].at(f), Eigen::Vector3d::UnitX()) *
         Eigen::AngleAxisd(0.6 * A * waves[2].at(f), Eigen::Vector3d::UnitY()))
            .toRotationMatrix() *
        base;
    gt.head<3>() = Eigen::Vector3d(Tm * waves[3].at(f), Tm * waves[4].at(f) + 0.05,
                                   0.525 + 0.075 * waves[5].at(f));
    gt.segment<3>(kRotX) = global_rotation_angles(R);
    gt = project_pose(gt);
    s.poses_gt.push_back(gt);

    LoadedFrame fr;
    fr.name = "synthetic frame " + std::to_string(f);
    fr.camera = o.sensor;
    LabelImage labels = renderer.render_labels(model.upsilon(gt, s.beta_gt), o.sensor, &fr.depth);
    LabelImage mask(o.sensor.width, o.sensor.height);
    for (size_t p = 0; p < labels.label.size(); ++p)
      mask.label[p] = labels.label[p] ? kMaskHand : 0;
    // The noise model on the hand, then behind it a wall at background_m (a real sensor sees a
    // scene, not infinity), so the frame tells free space from missing depth.
    if (o.noise.enabled) apply_sensor_noise(fr.depth, o.noise, rng);
    for (float& z : fr.depth.depth)
      if (z >= kBackgroundDepth) z = static_cast<float>(o.background_m);
    fr.mask = std::move(mask);
    s.frames.push_back(std::move(fr));
    s.labels_gt.push_back(std::move(labels));

    const Eigen::Matrix3Xd posed = model.posed_coarse(gt, s.beta_gt);
    Eigen::Matrix3Xd G(3, markers.vertices.size());
    for (size_t t = 0; t < markers.vertices.size(); ++t) G.col(t) = posed.col(markers.vertices[t]);
    s.markers_gt.push_back(G);
  }
  return s;
}

}  // namespace glove
