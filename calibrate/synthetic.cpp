#include "calibrate/synthetic.h"

#include <chrono>
#include <cmath>
#include <numbers>
#include <random>

#include <Eigen/Geometry>

#include "common/error.h"
#include "model/shape_basis.h"
#include "render/tile_renderer.h"

namespace glove {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Eigen::Matrix3d random_rotation(std::mt19937_64& rng, double sd_rad) {
  std::normal_distribution<double> n01;
  Eigen::Vector3d axis(n01(rng), n01(rng), n01(rng));
  return Eigen::AngleAxisd(sd_rad * n01(rng), axis.normalized()).toRotationMatrix();
}

}  // namespace

Eigen::Vector3d hand_length_axis(const HandModel& model) {
  return model.hand_template().joints.col(digit_joint(kMiddle, 1)).normalized();
}

Eigen::Matrix3d camera_facing_rotation(const HandModel& model) {
  // The hand's own axes: fingers along `length`, palm facing `volar`.
  const Eigen::Vector3d length = hand_length_axis(model);
  Eigen::Vector3d volar = -model.hand_template().dorsal.col(kWristJoint);
  volar = (volar - volar.dot(length) * length).normalized();
  Eigen::Matrix3d hand_axes, cam_axes;
  hand_axes << length, volar, length.cross(volar);
  cam_axes << Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(0, 0, -1),
      Eigen::Vector3d(0, -1, 0).cross(Eigen::Vector3d(0, 0, -1));
  return cam_axes * hand_axes.transpose();
}

void apply_sensor_noise(DepthImage& depth, const SensorNoiseOptions& noise, std::mt19937_64& rng) {
  if (!(std::isfinite(noise.depth_sd_at_1m) && noise.depth_sd_at_1m >= 0))
    throw Error("sensor noise", "depth_sd_at_1m must be a finite number >= 0, got " +
                                    std::to_string(noise.depth_sd_at_1m));
  if (!(noise.silhouette_dropout >= 0 && noise.silhouette_dropout <= 1))
    throw Error("sensor noise", "silhouette_dropout must be a probability in [0, 1], got " +
                                    std::to_string(noise.silhouette_dropout));
  check_image_buffer(depth, "sensor noise: the depth image");
  const DepthImage clean = depth;
  std::uniform_real_distribution<double> u01(0, 1);
  std::normal_distribution<double> n01;
  const int W = depth.width, H = depth.height;
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const float z = clean.at(u, v);
      if (z <= 0 || z >= kBackgroundDepth) continue;
      bool edge = false;
      for (auto [du, dv] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
        const int uu = u + du, vv = v + dv;
        if (uu >= 0 && uu < W && vv >= 0 && vv < H && clean.at(uu, vv) >= kBackgroundDepth)
          edge = true;
      }
      if (edge && u01(rng) < noise.silhouette_dropout) {
        depth.at(u, v) = 0;  // missing
        continue;
      }
      depth.at(u, v) = z + static_cast<float>(noise.depth_sd_at_1m * z * z * n01(rng));
    }
}

SyntheticSubject make_synthetic_subject(const HandModel& model, const PosePrior& prior,
                                        const SyntheticOptions& o) {
  if (o.frames < 1) throw Error("synthetic experiment", "need at least one frame");
  if (o.shape_dims != model.num_shape_params())
    throw Error("synthetic experiment", "model K differs from the requested K");
  const PosePerturbation& p = o.perturbation;
  for (const double v : {p.translation_m, p.global_rotation_deg, p.joint_deg})
    if (!(std::isfinite(v) && v >= 0))
      throw Error(
          "synthetic experiment",
          "the pose perturbation's SDs must be finite numbers >= 0, got " + std::to_string(v));
  if (!(std::isfinite(o.window_radius_m) && o.window_radius_m > 0))
    throw Error("synthetic experiment", "window_radius_m must be a positive number");
  check_intrinsics(o.sensor, "synthetic experiment: the sensor");
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  SyntheticSubject s;
  s.beta_gt = model.mean_shape();
  for (int k = 0; k < o.shape_dims; ++k)
    s.beta_gt[k] += shape_components()[k].population_sd * n01(rng);

  const Eigen::Matrix3d base = camera_facing_rotation(model);
  const Eigen::Vector3d length = hand_length_axis(model);

  const TileRenderer renderer(model.triangles(), model.triangle_parts(), o.tile_size, o.tile_size);
  for (int f = 0; f < o.frames; ++f) {
    // Placement: up to ±40° about the view axis, ±30° out of plane, a third of frames show the
    // back of the hand; 0.45-0.6 m from the camera.
    Eigen::Matrix3d R = Eigen::AngleAxisd(40 * kDeg * uni(rng), Eigen::Vector3d::UnitZ()) *
                        Eigen::AngleAxisd(30 * kDeg * uni(rng), Eigen::Vector3d::UnitX()) *
                        Eigen::AngleAxisd(30 * kDeg * uni(rng), Eigen::Vector3d::UnitY()) * base;
    if (std::uniform_real_distribution<double>(0, 1)(rng) < 1.0 / 3.0)
      R = R * Eigen::AngleAxisd(std::numbers::pi, length).toRotationMatrix();
    Pose global = Pose::Zero();
    global.head<3>() =
        Eigen::Vector3d(0.03 * uni(rng), 0.03 * uni(rng) + 0.05, 0.525 + 0.075 * uni(rng));
    global.segment<3>(kRotX) = global_rotation_angles(R);
    const Pose gt = prior.sample(global, rng);
    s.poses_gt.push_back(gt);

    // Crop around the hand's joint centroid, as a segmentation would.
    const Eigen::Matrix3Xd J = model.posed_joints(gt, s.beta_gt);
    const Eigen::Vector3d centre = J.rowwise().mean();
    const CropWindow win = crop_window_around(o.sensor, centre, o.window_radius_m);
    CalibrationFrame fr;
    fr.name = "synthetic frame " + std::to_string(f);
    fr.camera = tile_intrinsics(o.sensor, win, o.tile_size, o.tile_size);
    fr.observed = renderer.render(model.upsilon(gt, s.beta_gt), fr.camera);
    if (o.noise.enabled) apply_sensor_noise(fr.observed, o.noise, rng);
    // The initial pose: ground truth plus the documented perturbation.
    Pose init = gt;
    init.head<3>() += o.perturbation.translation_m * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
    const Eigen::Matrix3d Rg =
        random_rotation(rng, o.perturbation.global_rotation_deg * kDeg) * global_rotation(gt);
    init.segment<3>(kRotX) = global_rotation_angles(Rg);
    for (int i = kWristFlexion; i < kPoseDims; ++i)
      init[i] += o.perturbation.joint_deg * kDeg * n01(rng);
    fr.initial_pose = project_pose(init);
    s.frames.push_back(std::move(fr));
  }
  return s;
}

namespace {

// run's fit against its subject's β_gt and poses.
void measure_fit(const HandModel& model, SyntheticRun& run) {
  const Eigen::VectorXd& gt = run.subject.beta_gt;
  run.beta1_abs_err = std::abs(run.result.beta[0] - gt[0]);
  const Eigen::VectorXd e0 = rest_vertex_errors(model, run.result.beta_initial, gt);
  const Eigen::VectorXd e1 = rest_vertex_errors(model, run.result.beta, gt);
  run.vertex_err_initial_mean = e0.mean();
  run.vertex_err_final_mean = e1.mean();
  run.vertex_err_final_max = e1.maxCoeff();
  const auto posed_error = [&](const Pose& pose, const Eigen::VectorXd& beta, size_t f) {
    const Eigen::Matrix3Xd truth = model.posed_coarse(run.subject.poses_gt[f], gt);
    return (model.posed_coarse(pose, beta) - truth).colwise().norm().mean();
  };
  run.posed_err_initial.clear();
  run.posed_err_final.clear();
  for (size_t f = 0; f < run.subject.frames.size(); ++f) {
    run.posed_err_initial.push_back(
        posed_error(run.subject.frames[f].initial_pose, run.result.beta_initial, f));
    run.posed_err_final.push_back(posed_error(run.result.poses[f], run.result.beta, f));
  }
}

// A subject, its frames, `fit(run)` timed, and the fit measured against the truth.
template <class Fit>
SyntheticRun run_experiment(const HandModel& model, const PosePrior& prior,
                            const SyntheticOptions& synthetic, const Fit& fit) {
  SyntheticRun run;
  run.subject = make_synthetic_subject(model, prior, synthetic);
  const auto start = std::chrono::steady_clock::now();
  fit(run);
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  measure_fit(model, run);
  return run;
}

}  // namespace

SyntheticRun run_synthetic_experiment(const HandModel& model, const PosePrior& prior,
                                      const SyntheticOptions& synthetic,
                                      const CalibrationOptions& calibration) {
  return run_experiment(model, prior, synthetic, [&](SyntheticRun& run) {
    run.result = calibrate(model, run.subject.frames, prior, calibration);
  });
}

SyntheticRun run_synthetic_experiment(const HandModel& model, const PosePrior& prior,
                                      const SyntheticOptions& synthetic,
                                      const PersonalizationOptions& pipeline) {
  return run_experiment(model, prior, synthetic, [&](SyntheticRun& run) {
    run.pipeline = personalize(model, run.subject.frames, prior, pipeline);
    run.pipeline_run = true;
    run.result = run.pipeline.fit;
  });
}

Eigen::VectorXd rest_vertex_errors(const HandModel& model, const Eigen::VectorXd& beta,
                                   const Eigen::VectorXd& beta_gt) {
  const Eigen::Matrix3Xd a = model.shape_basis().vertices(beta);
  const Eigen::Matrix3Xd b = model.shape_basis().vertices(beta_gt);
  return (a - b).colwise().norm().transpose();
}

Eigen::VectorXd rest_normal_displacements(const HandModel& model, const Eigen::VectorXd& beta,
                                          const Eigen::VectorXd& beta_ref) {
  const Eigen::Matrix3Xd a = model.shape_basis().vertices(beta);
  const Eigen::Matrix3Xd ref = model.shape_basis().vertices(beta_ref);
  const Eigen::Matrix3Xi& tris = model.hand_template().triangles;
  Eigen::Matrix3Xd n = Eigen::Matrix3Xd::Zero(3, ref.cols());
  for (int t = 0; t < tris.cols(); ++t) {
    const Eigen::Vector3d p = ref.col(tris(0, t)), q = ref.col(tris(1, t)), r = ref.col(tris(2, t));
    const Eigen::Vector3d area_normal = (q - p).cross(r - p);  // counter-clockwise from outside
    for (int k = 0; k < 3; ++k) n.col(tris(k, t)) += area_normal;
  }
  Eigen::VectorXd d(ref.cols());
  for (Eigen::Index i = 0; i < ref.cols(); ++i) {
    const double len = n.col(i).norm();
    d[i] = len > 0 ? (a.col(i) - ref.col(i)).dot(n.col(i) / len) : 0.0;
  }
  return d;
}

}  // namespace glove
