#include "calibrate/pose_init.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "calibrate/calibrator.h"
#include "calibrate/lifted_energy.h"
#include "calibrate/segmentation.h"
#include "common/error.h"
#include "common/limits.h"
#include "common/option_checks.h"
#include "energy/golden_energy.h"
#include "energy/pose_corpus.h"

namespace glove {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
// Fewer hand points than this leave the principal axes of step 1 undetermined.
constexpr size_t kMinInitPixels = 20;

Eigen::Matrix3d random_rotation(std::mt19937_64& rng, double sd_rad) {
  std::normal_distribution<double> n01;
  Eigen::Vector3d axis(n01(rng), n01(rng), n01(rng));
  if (axis.norm() < 1e-12) axis = Eigen::Vector3d::UnitZ();
  return Eigen::AngleAxisd(sd_rad * n01(rng), axis.normalized()).toRotationMatrix();
}

// One hypothesis: where the model's coarse-vertex centroid sits, its global rotation and its
// articulation. Parametrizing by the centroid (not the wrist) lets rotations be perturbed
// without swinging the hand away from the cloud.
struct Hypothesis {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  ArticulationVector art = ArticulationVector::Zero();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  int group = 0;  // which sign combination of the PCA axes it descends from
  double score = 0;
  Pose pose = Pose::Zero();
};

Pose to_pose(Hypothesis& h, const HandModel& model, const Eigen::VectorXd& beta) {
  Pose p = Pose::Zero();
  p.segment<3>(kRotX) = global_rotation_angles(h.R);
  p.tail<kArticulationDims>() = h.art;
  p = project_pose(p);
  h.art = p.tail<kArticulationDims>();
  const Eigen::Vector3d m = model.posed_coarse(p, beta).rowwise().mean();
  p.head<3>() = h.centre - m;
  return project_pose(p);
}

// Renders poses in one tile and scores them by golden + λ·prior, reusing its scratch.
class TileScorer {
 public:
  TileScorer(const CalibrationFrame& tile, const HandModel& model, const Eigen::VectorXd& beta,
             const PosePrior& prior, double prior_weight, const GoldenEnergyOptions& golden)
      : tile_(tile),
        model_(model),
        beta_(beta),
        prior_(prior),
        lambda_(prior_weight),
        golden_(golden),
        renderer_(model.triangles(), {}, tile.observed.width, tile.observed.height) {}

  const TileRenderer& renderer() const { return renderer_; }
  int rendered() const { return rendered_; }

  void score(std::span<const Pose> thetas, std::vector<double>& out) {
    const size_t n = thetas.size();
    const int n_pix = tile_.observed.width * tile_.observed.height;
    std::vector<Eigen::VectorXd> betas(n, beta_);
    meshes_.resize(n);
    std::vector<float*> mesh_out(n);
    std::vector<const float*> mesh_in(n);
    for (size_t i = 0; i < n; ++i) {
      meshes_[i].resize(3, model_.num_vertices());
      mesh_out[i] = meshes_[i].data();
      mesh_in[i] = meshes_[i].data();
    }
    model_.upsilon_batch(thetas, betas, mesh_out, upsilon_ws_);
    depth_.resize(n * n_pix);
    std::vector<float*> depth_out(n);
    for (size_t i = 0; i < n; ++i) depth_out[i] = depth_.data() + i * n_pix;
    const Intrinsics cam = tile_.camera;
    out.resize(n);
    // Each tile is scored by the thread that drew it, while it is in cache (each energy is its
    // own sum, so the results are the serial ones to the last bit). Scored after the batch, the
    // energies were a fifth of the initializer's time, one core reading the tiles back.
    const GoldenEnergy golden(golden_);
    const auto score_tile = [&](int i) {
      out[i] = golden(tile_.observed.depth.data(), depth_out[i], n_pix) +
               lambda_ * prior_.energy(thetas[i]);
    };
    renderer_.render(mesh_in, std::span<const Intrinsics>(&cam, 1), depth_out, {}, render_ws_, {},
                     false, {}, score_tile);
    rendered_ += int(n);
  }

 private:
  const CalibrationFrame& tile_;
  const HandModel& model_;
  Eigen::VectorXd beta_;
  const PosePrior& prior_;
  double lambda_;
  GoldenEnergyOptions golden_;
  TileRenderer renderer_;
  HandModel::Batch upsilon_ws_;
  TileRenderer::Workspace render_ws_;
  std::vector<Eigen::Matrix3Xf> meshes_;
  std::vector<float> depth_;
  int rendered_ = 0;
};

using DigitValues = Eigen::Matrix<double, 4, 1>;  // one digit's parameters, DigitSlot order

// Candidate values of one digit's four parameters: the current ones first (so a pass never
// raises the score), every key pose's, a grid over the box (proximal flexion × curl of the two
// distal joints × abduction), ±12° steps from the current values, prior samples.
std::vector<DigitValues> digit_candidates(int d, const DigitValues& cur, const PosePrior& prior,
                                          int prior_samples, std::mt19937_64& rng) {
  const Pose lo = pose_lower_bounds(), hi = pose_upper_bounds();
  const int i0 = digit_param(d, 0);
  const DigitValues l = lo.segment<4>(i0), h = hi.segment<4>(i0);
  auto at = [&](int slot, double f) { return l[slot] + f * (h[slot] - l[slot]); };
  std::vector<DigitValues> c = {cur};
  for (const KeyPose& k : key_poses()) c.push_back(k.theta.segment<4>(i0));
  for (double fp : {0.1, 0.25, 0.4, 0.55, 0.7, 0.9})
    for (double fc : {0.05, 0.35, 0.65, 0.95})
      for (int a = 0; a < 3; ++a) {
        DigitValues v;
        v[kSlotProximalFlexion] = at(kSlotProximalFlexion, fp);
        v[kSlotAbduction] = a == 0 ? cur[kSlotAbduction] : at(kSlotAbduction, a == 1 ? 0.25 : 0.75);
        v[kSlotMiddleFlexion] = at(kSlotMiddleFlexion, fc);
        v[kSlotDistalFlexion] = at(kSlotDistalFlexion, fc);
        c.push_back(v);
      }
  for (int slot = 0; slot < 4; ++slot)
    for (double s : {-1.0, 1.0}) {
      DigitValues v = cur;
      v[slot] += s * 12 * kDeg;
      c.push_back(v);
    }
  for (int k = 0; k < prior_samples; ++k)
    c.push_back(prior.sample(Pose::Zero(), rng).segment<4>(i0));
  return c;
}

Pose digit_search(TileScorer& scorer, const Pose& start, const PoseInitOptions& o,
                  const PosePrior& prior, double* score_out) {
  // Its own stream, derived from the seed: the same result for the same pose and seed.
  std::mt19937_64 rng(o.seed * 0x9E3779B97F4A7C15ull + 7);
  Pose best = project_pose(start);
  std::vector<double> scores;
  std::vector<Pose> poses;
  double best_score = 0;
  {
    const Pose b = best;
    scorer.score(std::span<const Pose>(&b, 1), scores);
    best_score = scores[0];
  }
  for (int round = 0; round < o.digit_rounds; ++round)
    for (int d = 0; d < kDigits; ++d) {
      const int i0 = digit_param(d, 0);
      const std::vector<DigitValues> cands =
          digit_candidates(d, best.segment<4>(i0), prior, o.digit_prior_samples, rng);
      poses.assign(cands.size(), best);
      for (size_t i = 0; i < cands.size(); ++i) {
        poses[i].segment<4>(i0) = cands[i];
        poses[i] = project_pose(poses[i]);
      }
      scorer.score(poses, scores);
      // Strictly lower only: ties keep the current values (candidate 0), so passes are stable.
      for (size_t i = 0; i < cands.size(); ++i)
        if (scores[i] < best_score) best_score = scores[i], best = poses[i];
    }
  if (score_out) *score_out = best_score;
  return best;
}

// Pattern search over the global pose and the wrist around `start`, the fingers fixed: turns
// about the camera axes through the model's coarse centroid (single axes at ±{3, 7, 15, 30}°,
// axis pairs at ±8°), the wrist's two angles at ±{5, 12, 25}°, shifts of the centroid
// (±{3, 8, 15} mm across, ±{5, 13.3, 25} mm in depth) and o.global_samples random moves of all of
// them, in one render call a round. The best strictly improving candidate is taken; a round
// without one halves every step, twice at most. Never raises the score.
// Candidates around `cur` (see global_pattern_search), steps × scale.
std::vector<Pose> global_candidates(const Pose& cur, const HandModel& model,
                                    const Eigen::VectorXd& beta, double scale,
                                    const PoseInitOptions& o, std::mt19937_64& rng) {
  std::normal_distribution<double> n01;
  const int wrist[2] = {kWristFlexion - kGlobalPoseDims, kWristDeviation - kGlobalPoseDims};
  Hypothesis base;
  base.R = global_rotation(cur);
  base.art = cur.tail<kArticulationDims>();
  base.centre = model.posed_coarse(cur, beta).rowwise().mean();
  std::vector<Hypothesis> hs;
  auto turn = [&](const Eigen::Matrix3d& dR) {
    Hypothesis h = base;
    h.R = dR * base.R;
    hs.push_back(h);
  };
  for (int a = 0; a < 3; ++a)
    for (double deg : {3.0, 7.0, 15.0, 30.0})
      for (double s : {-1.0, 1.0})
        turn(
            Eigen::AngleAxisd(s * scale * deg * kDeg, Eigen::Vector3d::Unit(a)).toRotationMatrix());
  for (int a = 0; a < 3; ++a)
    for (int b = a + 1; b < 3; ++b)
      for (double sa : {-1.0, 1.0})
        for (double sb : {-1.0, 1.0})
          turn((Eigen::AngleAxisd(sa * scale * 8 * kDeg, Eigen::Vector3d::Unit(a)) *
                Eigen::AngleAxisd(sb * scale * 8 * kDeg, Eigen::Vector3d::Unit(b)))
                   .toRotationMatrix());
  for (int w : wrist)
    for (double deg : {5.0, 12.0, 25.0})
      for (double s : {-1.0, 1.0}) {
        Hypothesis h = base;
        h.art[w] += s * scale * deg * kDeg;
        hs.push_back(h);
      }
  for (int a = 0; a < 3; ++a)
    for (double mm : {3.0, 8.0, 15.0})
      for (double s : {-1.0, 1.0}) {
        Hypothesis h = base;
        h.centre[a] += s * scale * (a == 2 ? 5.0 / 3.0 : 1.0) * mm * 1e-3;
        hs.push_back(h);
      }
  for (int k = 0; k < o.global_samples; ++k) {
    Hypothesis h = base;
    h.R = random_rotation(rng, scale * 10 * kDeg) * base.R;
    h.centre += scale * 5e-3 * Eigen::Vector3d(n01(rng), n01(rng), 2 * n01(rng));
    for (int w : wrist) h.art[w] += scale * 10 * kDeg * n01(rng);
    hs.push_back(h);
  }
  std::vector<Pose> poses(hs.size());
  for (size_t i = 0; i < hs.size(); ++i) poses[i] = to_pose(hs[i], model, beta);
  return poses;
}

// Pattern search over the global pose and the wrist around `start`, the fingers fixed: turns
// about the camera axes through the model's coarse centroid (single axes at ±{3, 7, 15, 30}°,
// axis pairs at ±8°), the wrist's two angles at ±{5, 12, 25}°, shifts of the centroid
// (±{3, 8, 15} mm across, ±{5, 13.3, 25} mm in depth) and o.global_samples random moves of all of
// them, in one render call a round. The best strictly improving candidate is taken; a round
// without one halves every step, twice at most. Never raises the score.
Pose global_pattern_search(TileScorer& scorer, const HandModel& model, const Eigen::VectorXd& beta,
                           const Pose& start, const PoseInitOptions& o, double* score_out,
                           std::mt19937_64& rng) {
  Pose cur = project_pose(start);
  std::vector<double> scores;
  {
    const Pose c = cur;
    scorer.score(std::span<const Pose>(&c, 1), scores);
  }
  double cur_score = scores[0];
  double scale = 1;
  for (int round = 0; round < o.global_rounds && scale > 0.2; ++round) {
    const std::vector<Pose> poses = global_candidates(cur, model, beta, scale, o, rng);
    scorer.score(poses, scores);
    int best = -1;
    for (size_t i = 0; i < poses.size(); ++i)
      if (scores[i] < cur_score && (best < 0 || scores[i] < scores[best])) best = int(i);
    if (best < 0) {
      scale *= 0.5;
      continue;
    }
    cur = poses[best], cur_score = scores[best];
  }
  if (score_out) *score_out = cur_score;
  return cur;
}

// Global moves and fingers together: the pattern search from `start` and from each of the
// o.global_branches best first-round candidates (improving or not), each followed by the digit
// search and the pattern search again; the lowest score wins. A palm tilted wrongly may only
// score better once the fingers follow it. Never raises the score.
Pose global_search(TileScorer& scorer, const HandModel& model, const Eigen::VectorXd& beta,
                   const Pose& start, const PoseInitOptions& o, const PosePrior& prior,
                   double* score_out) {
  std::mt19937_64 rng(o.seed * 0xD1B54A32D192ED03ull + 11);
  std::vector<double> scores;
  std::vector<Pose> starts = {project_pose(start)};
  if (o.global_branches > 0) {
    const std::vector<Pose> poses = global_candidates(starts[0], model, beta, 1.0, o, rng);
    scorer.score(poses, scores);
    std::vector<int> idx(poses.size());
    for (size_t i = 0; i < idx.size(); ++i) idx[i] = int(i);
    std::stable_sort(idx.begin(), idx.end(), [&](int a, int b) { return scores[a] < scores[b]; });
    for (int i = 0; i < std::min<int>(o.global_branches, int(idx.size())); ++i)
      starts.push_back(poses[idx[i]]);
  }
  Pose best = starts[0];
  double best_score = 0;
  {
    const Pose b = best;
    scorer.score(std::span<const Pose>(&b, 1), scores);
    best_score = scores[0];
  }
  for (const Pose& s : starts) {
    double e = 0;
    Pose p = global_pattern_search(scorer, model, beta, s, o, &e, rng);
    if (o.digit_rounds > 0) {
      p = digit_search(scorer, p, o, prior, &e);
      p = global_pattern_search(scorer, model, beta, p, o, &e, rng);
    }
    if (e < best_score) best = p, best_score = e;
  }
  if (score_out) *score_out = best_score;
  return best;
}

// Derivative-free polish after the LM, which stops where silhouette steps make its finite
// differences disagree with the energy: every parameter stepped by ±{1, 3, 8} units (mm for
// translations, degrees for angles) in one render call; the best single move, or all improving
// moves together when that is better, is taken; until nothing improves.
Pose pattern_polish(TileScorer& scorer, const Pose& start, int iterations, double* score_out) {
  Pose cur = project_pose(start);
  std::vector<double> scores;
  std::vector<Pose> poses;
  {
    const Pose c = cur;
    scorer.score(std::span<const Pose>(&c, 1), scores);
  }
  double cur_score = scores[0];
  const auto& info = pose_params();
  constexpr double kSteps[] = {-8, -3, -1, 1, 3, 8};
  for (int it = 0; it < iterations; ++it) {
    poses.clear();
    for (int k = 0; k < kPoseDims; ++k)
      for (double s : kSteps) {
        Pose p = cur;
        p[k] += s * (info[k].kind == ParamKind::kTranslation ? 1e-3 : kDeg);
        poses.push_back(project_pose(p));
      }
    scorer.score(poses, scores);
    // Per parameter its best improving move; together they form one more candidate.
    Pose combined = cur;
    int best = -1, improving = 0;
    for (int k = 0; k < kPoseDims; ++k) {
      int bk = -1;
      for (int j = 0; j < 6; ++j) {
        const int i = k * 6 + j;
        if (scores[i] < cur_score && (bk < 0 || scores[i] < scores[bk])) bk = i;
        if (scores[i] < cur_score && (best < 0 || scores[i] < scores[best])) best = i;
      }
      if (bk >= 0) combined[k] = poses[bk][k], ++improving;
    }
    if (best < 0) break;
    Pose next = poses[best];
    double next_score = scores[best];
    if (improving > 1) {
      const Pose c = project_pose(combined);
      scorer.score(std::span<const Pose>(&c, 1), scores);
      if (scores[0] < next_score) next = c, next_score = scores[0];
    }
    cur = next, cur_score = next_score;
  }
  if (score_out) *score_out = cur_score;
  return cur;
}

// Pose-only LM with the prior in `tile`; the refined pose and its energy parts.
Pose lm_refine(const CalibrationFrame& tile, const TileRenderer& renderer, const HandModel& model,
               const Eigen::VectorXd& beta, const Pose& start, const PosePrior& prior,
               const PoseInitOptions& o, double* golden, double* prior_part) {
  std::vector<CalibrationFrame> frames(1, tile);
  frames[0].initial_pose = start;
  LiftedEnergyOptions eo;
  eo.prior_weight = o.prior_weight;
  eo.golden = o.golden;
  eo.optimize_shape = false;
  LevenbergMarquardtOptions so = CalibrationOptions::default_solver_options();
  so.max_iterations = o.lm_iterations;
  so.record_history = false;
  LiftedEnergy energy(model, renderer, frames, prior, eo);
  energy.set_fixed_shape(beta);
  Eigen::VectorXd x = energy.pack(std::span<const Pose>(&start, 1), beta);
  if (o.lm_iterations > 0) solve_projected_lm(energy, x, so);
  const auto fe = energy.frame_energies(x);
  *golden = fe[0].golden;
  *prior_part = fe[0].prior;
  return energy.pose(x, 0);
}

// What every search takes: a β of the model's K, finite, a finite start pose (when there is
// one) and options it can run with.
void check_search_inputs(const std::string& what, const HandModel& model,
                         const Eigen::VectorXd& beta, const Pose* pose, const PoseInitOptions& o) {
  if (beta.size() != model.num_shape_params())
    throw Error(what, "beta has " + std::to_string(beta.size()) + " entries, the model's K is " +
                          std::to_string(model.num_shape_params()));
  if (!beta.allFinite()) throw Error(what, "beta has a NaN or infinite entry");
  if (pose) check_pose_finite(*pose, what + " (start pose)");
  check_options(o, what);
}

}  // namespace

void check_options(const PoseInitOptions& o, const std::string& what) {
  const OptionChecks c(what, "PoseInitOptions");
  constexpr int kMany = 1 << 16;  // beyond this a count is a mistake, not a search
  c.count(o.tile, 8, kMaxImageSide, "tile");
  c.count(o.hypotheses, 1, kMany, "hypotheses");
  c.count(o.rounds, 0, kMany, "rounds");
  c.count(o.elites, 1, kMany, "elites");
  c.count(o.refine, 0, kMany, "refine");
  c.count(o.digit_rounds, 0, kMany, "digit_rounds");
  c.count(o.digit_prior_samples, 0, kMany, "digit_prior_samples");
  c.count(o.global_rounds, 0, kMany, "global_rounds");
  c.count(o.global_samples, 1, kMany, "global_samples");
  c.count(o.global_branches, 0, kMany, "global_branches");
  c.count(o.polish_iterations, 0, kMany, "polish_iterations");
  c.count(o.lm_iterations, 0, kMany, "lm_iterations");
  c.count(o.restarts, 1, kMany, "restarts");
  c.number(o.rotation_sd_deg, 0, 360, "rotation_sd_deg");
  c.number(o.translation_sd_m, 0, 1, "translation_sd_m");
  c.number(o.joint_sd_deg, 0, 360, "joint_sd_deg");
  c.number(o.depth_offset_m, -1, 1, "depth_offset_m");
  c.number(o.min_forearm_area_m2, 0, 1, "min_forearm_area_m2");
  c.number(o.prior_weight, 0, 1e30, "prior_weight");
  c.number(o.golden.truncation, 1e-6, 1e3, "golden.truncation");
  check_options(o.preparation.segmentation, what);
}

LabelImage initialization_mask(const LoadedFrame& frame, const PoseInitOptions& o) {
  check_loaded_frame(frame);
  check_options(o, frame.name);
  const DepthImage& D = frame.depth;
  if (frame.mask) {
    LabelImage m = *frame.mask;
    long n = 0;
    for (size_t i = 0; i < m.label.size(); ++i) {
      m.label[i] = (m.label[i] && D.depth[i] > 0) ? 1 : 0;
      n += m.label[i];
    }
    if (n == 0) throw Error(frame.mask_path, frame.name + ": no mask pixel has a depth");
    return m;
  }
  // No mask: the segmentation's hand (nearest depth blob, forearm cut at the wrist), the same
  // that prepare_calibration_frame uses.
  LabelImage m;
  try {
    m = segment_hand(D, frame.camera, o.preparation.segmentation, nullptr, frame.name);
  } catch (const Error& e) {
    throw Error(frame.depth_path, e.what());  // the file the user can look at
  }
  for (size_t i = 0; i < m.label.size(); ++i) m.label[i] = (m.label[i] && D.depth[i] > 0) ? 1 : 0;
  return m;
}

namespace {

// One run of the search with o.seed (initialize_pose keeps the best of o.restarts of these).
Pose initialize_once(const LoadedFrame& frame, const HandModel& model, const Eigen::VectorXd& beta,
                     const PoseInitOptions& o, PoseInitReport* report) {
  const auto t0 = std::chrono::steady_clock::now();
  if (beta.size() != model.num_shape_params())
    throw Error(frame.name, "beta size differs from the model's K");
  const Intrinsics& K = frame.camera;
  const LabelImage mask = initialization_mask(frame, o);

  // 1. The cloud, with points far from the median depth (mask bleeding onto the background)
  // dropped.
  std::vector<Eigen::Vector3d> pts;
  std::vector<float> zs;
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u)
      if (mask.label[size_t(v) * K.width + u]) zs.push_back(frame.depth.at(u, v));
  std::nth_element(zs.begin(), zs.begin() + zs.size() / 2, zs.end());
  const double zmed = zs[zs.size() / 2];
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      if (!mask.label[size_t(v) * K.width + u]) continue;
      const double z = frame.depth.at(u, v);
      if (std::abs(z - zmed) < 0.1) pts.push_back(K.unproject(u, v, z));
    }
  if (pts.size() < kMinInitPixels) {
    // A given mask decides which pixels are the hand, so a tiny one is the mask's fault.
    if (frame.mask && !frame.mask_path.empty())
      throw Error(frame.mask_path, frame.name + ": the mask marks " + std::to_string(pts.size()) +
                                       (pts.size() == 1 ? " hand pixel" : " hand pixels") +
                                       " with depth, too few to initialize a pose "
                                       "(at least " +
                                       std::to_string(kMinInitPixels) + ")");
    throw Error(frame.depth_path, frame.name + ": too few hand pixels to initialize a pose (" +
                                      std::to_string(pts.size()) + ", at least " +
                                      std::to_string(kMinInitPixels) + ")");
  }
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : pts) c += p;
  c /= double(pts.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) C += (p - c) * (p - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(C);  // ascending eigenvalues
  const Eigen::Vector3d e_len = eig.eigenvectors().col(2);
  Eigen::Vector3d e_nrm = eig.eigenvectors().col(0);
  if (e_nrm.z() > 0) e_nrm = -e_nrm;  // towards the camera, so group 0 is "palm to camera"

  // Which end is the wrist: where the mask is cut while the depth goes on smoothly (the forearm
  // is not in the mask). Mask-border pixels whose outside neighbour has a depth within 3 cm vote
  // by the side of the centroid they lie on along the length axis.
  constexpr float kSmoothStepM = 0.03f;  // depth steps within one surface, here the forearm
  int wrist_votes[2] = {0, 0};
  std::vector<int> beyond_seeds[2];  // the outside neighbours of each side's voting pixels
  for (int v = 1; v + 1 < K.height; ++v)
    for (int u = 1; u + 1 < K.width; ++u) {
      const size_t i = size_t(v) * K.width + u;
      if (!mask.label[i]) continue;
      const float z = frame.depth.depth[i];
      for (auto [du, dv] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
        const size_t j = size_t(v + dv) * K.width + (u + du);
        const float zj = frame.depth.depth[j];
        if (mask.label[j] || zj <= 0 || std::abs(zj - z) > kSmoothStepM) continue;
        const double s = (K.unproject(u, v, z) - c).dot(e_len);
        ++wrist_votes[s > 0 ? 1 : 0];
        beyond_seeds[s > 0 ? 1 : 0].push_back(static_cast<int>(j));
        break;
      }
    }
  // What lies beyond each side's cut: the non-mask depth reached from it in smooth steps. A
  // forearm is tens of cm² of it; a sliver cut off a finger is not a wrist.
  for (int side = 0; side < 2; ++side) {
    std::vector<char> seen(mask.label.size(), 0);
    std::vector<int> stack;  // each pixel once: one may neighbour several voting pixels
    for (int j : beyond_seeds[side])
      if (!seen[j]) {
        seen[j] = 1;
        stack.push_back(j);
      }
    double area = 0;
    while (!stack.empty() && area < o.min_forearm_area_m2) {
      const int i = stack.back();
      stack.pop_back();
      const float z = frame.depth.depth[i];
      area += double(z) * z / (K.fx * K.fy);
      const int u = i % K.width, v = i / K.width;
      for (auto [du, dv] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
        const int uu = u + du, vv = v + dv;
        if (uu < 0 || vv < 0 || uu >= K.width || vv >= K.height) continue;
        const int j = vv * K.width + uu;
        const float zj = frame.depth.depth[j];
        if (seen[j] || mask.label[j] || zj <= 0 || std::abs(zj - z) > kSmoothStepM) continue;
        seen[j] = 1;
        stack.push_back(j);
      }
    }
    if (area < o.min_forearm_area_m2) wrist_votes[side] = 0;
  }
  // Group bit 0 flips the length axis; with a clear cue only the side pointing away from the
  // wrist is searched.
  Eigen::Vector3d e_len_oriented = e_len;
  bool length_known = false;
  const int votes = wrist_votes[0] + wrist_votes[1];
  if (o.use_forearm_cue && votes >= 8 &&
      std::max(wrist_votes[0], wrist_votes[1]) >= 3 * std::min(wrist_votes[0], wrist_votes[1])) {
    length_known = true;
    if (wrist_votes[1] > wrist_votes[0]) e_len_oriented = -e_len;  // fingers away from the wrist
  }

  // The tile the hypotheses are scored in: cropped from the mask's bounding box, so it does not
  // depend on any pose. It is classified from the mask as given (its pixels without depth stay
  // missing hand, as in calibration), not from the cloud's reduced mask, whose dropped pixels
  // could otherwise become free space the model is pushed out of.
  LoadedFrame masked = frame;
  masked.mask = frame.mask ? *frame.mask : mask;
  masked.initial_pose = rest_pose(c.x(), c.y(), c.z());
  const CalibrationFrame tile = prepare_calibration_frame(masked, o.tile, o.preparation);
  const PosePrior& prior = o.prior ? *o.prior : PosePrior::default_prior();

  // The hand's own axes (as in calibrate/synthetic.cpp): fingers along `length`, palm `volar`.
  const HandTemplate& t = model.hand_template();
  const Eigen::Vector3d length = t.joints.col(digit_joint(kMiddle, 1)).normalized();
  Eigen::Vector3d volar = -t.dorsal.col(kWristJoint);
  volar = (volar - volar.dot(length) * length).normalized();
  Eigen::Matrix3d hand_axes;
  hand_axes << length, volar, length.cross(volar);

  std::vector<ArticulationVector> configs = {prior.mean()};
  ArticulationVector open = ArticulationVector::Zero(), fist = ArticulationVector::Zero();
  for (const KeyPose& k : key_poses()) {
    if (k.name == "open" || k.name == "relaxed" || k.name == "spread")
      configs.push_back(articulation(k.theta));
    if (k.name == "open") open = articulation(k.theta);
    if (k.name == "fist") fist = articulation(k.theta);
  }
  // One digit's curl set anywhere between open and fist: a finger bent the other way cannot be
  // found by the LM (no overlap, no gradient), so the search must propose it.
  auto recurl = [&](ArticulationVector& art, int digit, double c) {
    for (int slot : {kSlotProximalFlexion, kSlotMiddleFlexion, kSlotDistalFlexion}) {
      const int j = digit_param(digit, slot) - kGlobalPoseDims;
      art[j] = open[j] + c * (fist[j] - open[j]);
    }
  };

  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> n01;
  const Eigen::Vector3d centre0 = c + o.depth_offset_m * c.normalized();
  const int groups = 4;
  const int per_group = std::max(1, o.hypotheses / groups);

  std::vector<Hypothesis> batch;
  for (int g = 0; g < groups; ++g) {
    const double s_len = (g & 1) ? -1.0 : 1.0, s_nrm = (g & 2) ? -1.0 : 1.0;
    const Eigen::Vector3d a = s_len * e_len_oriented, b = s_nrm * e_nrm;
    Eigen::Matrix3d cam_axes;
    cam_axes << a, b, a.cross(b);
    const Eigen::Matrix3d base = cam_axes * hand_axes.transpose();
    for (int k = 0; k < per_group; ++k) {
      Hypothesis h;
      h.group = g;
      h.centre = centre0;
      h.art = configs[k % configs.size()];
      const int variant = (k / int(configs.size())) % 4;
      // PCA's length axis is off the middle finger when the thumb or fingers spread: try
      // in-plane turns, and random tilts.
      if (variant == 1)
        h.R = Eigen::AngleAxisd(20 * kDeg, b).toRotationMatrix() * base;
      else if (variant == 2)
        h.R = Eigen::AngleAxisd(-20 * kDeg, b).toRotationMatrix() * base;
      else if (variant == 3)
        h.R = random_rotation(rng, o.rotation_sd_deg * kDeg) * base;
      else
        h.R = base;
      batch.push_back(h);
    }
  }

  TileScorer scorer(tile, model, beta, prior, o.prior_weight, o.golden);
  std::vector<Pose> thetas;
  std::vector<double> scores;
  auto score = [&](std::vector<Hypothesis>& hs) {
    thetas.resize(hs.size());
    for (size_t i = 0; i < hs.size(); ++i) thetas[i] = hs[i].pose = to_pose(hs[i], model, beta);
    scorer.score(thetas, scores);
    for (size_t i = 0; i < hs.size(); ++i) hs[i].score = scores[i];
  };
  auto by_score = [](const Hypothesis& a, const Hypothesis& b) { return a.score < b.score; };

  // 2. The search: each group keeps its own elites, so palm-front and palm-back (and both ends
  // of the length axis) all survive to the refinement.
  score(batch);
  std::vector<std::vector<Hypothesis>> elites(groups);
  const int keep = std::max(1, o.elites / groups);
  for (const Hypothesis& h : batch) elites[h.group].push_back(h);
  for (auto& e : elites) {
    std::sort(e.begin(), e.end(), by_score);
    if (int(e.size()) > keep) e.resize(keep);
  }
  for (int round = 0; round < o.rounds; ++round) {
    const double shrink = std::pow(0.5, round / 2);
    batch.clear();
    // After two rounds, sign combinations far behind the best stop drawing hypotheses, and the
    // round's budget goes to the rest.
    std::vector<int> active;
    const auto allowed = [&](int g) { return !length_known || (g & 1) == 0; };
    // The best of the groups that may still draw: a better group the forearm cue ruled out must
    // not leave none active.
    double best_score = std::numeric_limits<double>::infinity();
    for (int g = 0; g < groups; ++g)
      if (allowed(g)) best_score = std::min(best_score, elites[g].front().score);
    for (int g = 0; g < groups; ++g)
      if (allowed(g) && (round < 2 || elites[g].front().score <= 1.5 * best_score))
        active.push_back(g);
    const int per_active = std::max(1, o.hypotheses / int(active.size()));
    for (int g : active)
      for (int k = 0; k < per_active; ++k) {
        Hypothesis h = elites[g][(k / 2) % elites[g].size()];
        h.R = random_rotation(rng, shrink * o.rotation_sd_deg * kDeg) * h.R;
        h.centre +=
            shrink * o.translation_sd_m * Eigen::Vector3d(n01(rng), n01(rng), 0.5 * n01(rng));
        for (int j = 0; j < kArticulationDims; ++j)
          h.art[j] += shrink * o.joint_sd_deg * kDeg * n01(rng);
        if (k % 2 == 1)
          recurl(h.art, std::uniform_int_distribution<int>(0, kDigits - 1)(rng),
                 std::uniform_real_distribution<double>(0.0, 1.0)(rng));
        batch.push_back(h);
      }
    score(batch);
    for (const Hypothesis& h : batch) elites[h.group].push_back(h);
    for (auto& e : elites) {
      std::sort(e.begin(), e.end(), by_score);
      if (int(e.size()) > keep) e.resize(keep);
    }
  }
  std::vector<Hypothesis> best;
  for (int g = 0; g < groups; ++g)
    if (!length_known || (g & 1) == 0) best.push_back(elites[g].front());
  std::sort(best.begin(), best.end(), by_score);

  // 3-4. Digit search, then the pose-only LM with the prior, from the best few.
  Pose winner = best.front().pose;
  double winner_e = best.front().score, winner_digit = best.front().score;
  double winner_gold = winner_e - o.prior_weight * prior.energy(winner);  // kept if refine = 0
  bool refined = false;
  for (int i = 0; i < std::min<int>(o.refine, int(best.size())); ++i) {
    double digit_score = best[i].score;
    const Pose start = o.digit_rounds > 0
                           ? digit_search(scorer, best[i].pose, o, prior, &digit_score)
                           : best[i].pose;
    double gold = 0, pri = 0;
    const Pose p = lm_refine(tile, scorer.renderer(), model, beta, start, prior, o, &gold, &pri);
    if (!refined || gold + pri < winner_e) {
      winner = p, winner_e = gold + pri, winner_gold = gold, winner_digit = digit_score;
      refined = true;
    }
  }
  // 5. Global search around the winner (rotation, wrist, translation), then digit search and
  // LM again; kept only if lower.
  if (o.global_rounds > 0) {
    double gs = 0;
    const Pose g = global_search(scorer, model, beta, winner, o, prior, &gs);
    if (gs < winner_e) {
      double gold = 0, pri = 0;
      const Pose p = lm_refine(tile, scorer.renderer(), model, beta, g, prior, o, &gold, &pri);
      if (gold + pri < winner_e)
        winner = p, winner_e = gold + pri, winner_gold = gold;  // digit_energy stays step 5's
    }
  }
  if (o.polish_iterations > 0) {
    winner = pattern_polish(scorer, winner, o.polish_iterations, &winner_e);
    winner_gold = winner_e - o.prior_weight * prior.energy(winner);
  }
  const int rendered = scorer.rendered();
  if (report) {
    report->centroid = c;
    report->length_axis = e_len;
    report->normal_axis = e_nrm;
    report->cloud_points = int(pts.size());
    report->length_from_forearm = length_known;
    report->search_energy = best.front().score;
    report->digit_energy = winner_digit;
    report->energy = winner_e;
    report->golden = winner_gold;
    report->hypotheses_rendered = rendered;
    report->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return winner;
}

}  // namespace

Pose initialize_pose(const LoadedFrame& frame, const HandModel& model, const Eigen::VectorXd& beta,
                     const PoseInitOptions& o, PoseInitReport* report) {
  if (o.restarts < 1) throw Error(frame.name, "the initializer needs at least one restart");
  check_loaded_frame(frame);
  check_search_inputs(frame.name, model, beta, nullptr, o);
  const auto t0 = std::chrono::steady_clock::now();
  Pose best = Pose::Zero();
  PoseInitReport best_report;
  int rendered = 0;
  for (int r = 0; r < o.restarts; ++r) {
    PoseInitOptions ro = o;
    ro.seed = o.seed + 1000003ULL * static_cast<std::uint64_t>(r);  // restart 0: o.seed itself
    PoseInitReport rep;
    const Pose p = initialize_once(frame, model, beta, ro, &rep);
    rendered += rep.hypotheses_rendered;
    if (r == 0 || rep.energy < best_report.energy) best = p, best_report = rep;
  }
  best_report.hypotheses_rendered = rendered;
  best_report.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (report) *report = best_report;
  return best;
}

Pose search_digits(const CalibrationFrame& tile, const HandModel& model,
                   const Eigen::VectorXd& beta, const Pose& pose, const PoseInitOptions& o,
                   double* score, int* rendered) {
  check_search_inputs(tile.name, model, beta, &pose, o);
  const PosePrior& prior = o.prior ? *o.prior : PosePrior::default_prior();
  TileScorer scorer(tile, model, beta, prior, o.prior_weight, o.golden);
  Pose p = digit_search(scorer, pose, o, prior, score);
  if (rendered) *rendered = scorer.rendered();
  return p;
}

Pose search_global(const CalibrationFrame& tile, const HandModel& model,
                   const Eigen::VectorXd& beta, const Pose& pose, const PoseInitOptions& o,
                   double* score, int* rendered) {
  check_search_inputs(tile.name, model, beta, &pose, o);
  const PosePrior& prior = o.prior ? *o.prior : PosePrior::default_prior();
  TileScorer scorer(tile, model, beta, prior, o.prior_weight, o.golden);
  Pose p = global_search(scorer, model, beta, pose, o, prior, score);
  if (rendered) *rendered = scorer.rendered();
  return p;
}

Pose polish_pose(const CalibrationFrame& tile, const HandModel& model, const Eigen::VectorXd& beta,
                 const Pose& pose, int rounds, const PoseInitOptions& o, double* score) {
  check_search_inputs(tile.name, model, beta, &pose, o);
  const PosePrior& prior = o.prior ? *o.prior : PosePrior::default_prior();
  TileScorer scorer(tile, model, beta, prior, o.prior_weight, o.golden);
  return pattern_polish(scorer, pose, rounds, score);
}

Pose refine_pose(const CalibrationFrame& tile, const HandModel& model, const Eigen::VectorXd& beta,
                 const Pose& pose, const PoseInitOptions& o, PoseInitReport* report) {
  const auto t0 = std::chrono::steady_clock::now();
  check_search_inputs(tile.name, model, beta, &pose, o);
  const PosePrior& prior = o.prior ? *o.prior : PosePrior::default_prior();
  TileScorer scorer(tile, model, beta, prior, o.prior_weight, o.golden);
  double digit_score = 0;
  const Pose g =
      o.global_rounds > 0 ? global_search(scorer, model, beta, pose, o, prior, nullptr) : pose;
  const Pose start = digit_search(scorer, g, o, prior, &digit_score);
  double gold = 0, pri = 0;
  Pose p = lm_refine(tile, scorer.renderer(), model, beta, start, prior, o, &gold, &pri);
  if (o.polish_iterations > 0) {
    double e = 0;
    p = pattern_polish(scorer, p, o.polish_iterations, &e);
    pri = o.prior_weight * prior.energy(p);
    gold = e - pri;
  }
  if (report) {
    report->digit_energy = digit_score;
    report->energy = gold + pri;
    report->golden = gold;
    report->hypotheses_rendered = scorer.rendered();
    report->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return p;
}

}  // namespace glove
