#include "model/hand_model.h"

#include <omp.h>

#include <bit>
#include <cstdint>
#include <string>

#include "common/error.h"

namespace glove {

HandModel::HandModel(HandTemplate t, int num_shape)
    : template_(std::move(t)),
      basis_(template_, num_shape),
      skinning_(template_),
      subdivision_(template_.triangles, static_cast<int>(template_.vertices.cols())) {
  if (template_.corner_uv.cols() > 0)
    corner_uv_ = subdivision_.face_varying_linear(template_.corner_uv);
  // A fine triangle shows the part most of its coarse parent's corners belong to.
  const auto& parent = subdivision_.fine_triangle_parent();
  triangle_parts_.resize(parent.size());
  for (size_t f = 0; f < parent.size(); ++f) {
    const auto c = template_.triangles.col(parent[f]);
    const auto a = template_.vertex_parts[c[0]], b = template_.vertex_parts[c[1]],
               d = template_.vertex_parts[c[2]];
    triangle_parts_[f] = (b == d) ? b : a;
  }
  const Eigen::Matrix3Xi& T = subdivision_.fine_triangles();
  for (int digit = 0; digit < kDigits; ++digit) {
    moved_by_digit_[digit] = find_triangles_moved_by_digit(digit);
    const std::vector<bool> coarse = find_coarse_moved_by_digit(digit);
    for (int v = 0; v < static_cast<int>(coarse.size()); ++v)
      if (coarse[v]) coarse_moved_by_digit_[digit].push_back(v);
    std::vector<bool> used(num_vertices(), false);
    for (const int t : moved_by_digit_[digit])
      for (int c = 0; c < 3; ++c) used[T(c, t)] = true;
    for (int v = 0; v < num_vertices(); ++v)
      if (used[v]) fine_of_digit_[digit].push_back(v);
  }
}

HandModel HandModel::load_default(int num_shape, Handedness hand) {
  HandTemplate t = default_hand_template();
  if (hand == Handedness::kLeft) t = mirror_hand(t);
  return HandModel(std::move(t), num_shape);
}

HandModel HandModel::load_glb(const std::string& path, int num_shape, Handedness hand) {
  HandTemplate t = load_hand_glb(path);  // read as a right hand
  if (hand == Handedness::kLeft) t = mirror_hand(t);
  return HandModel(std::move(t), num_shape);
}

Eigen::VectorXd HandModel::mean_shape() const {
  Eigen::VectorXd b = Eigen::VectorXd::Zero(num_shape_params());
  b[0] = 1.0;
  return b;
}

void HandModel::upsilon(const Pose& theta, const Eigen::VectorXd& beta, UpsilonWorkspace& ws,
                        float* out) const {
  basis_.shape(beta, ws.rest_vertices, ws.rest_joints);
  skinning_.joint_transforms(theta, ws.rest_joints, ws.transforms);
  skinning_.skin(ws.transforms, ws.rest_vertices, ws.rest_joints, ws.posed_coarse);
  subdivision_.apply(ws.posed_coarse, out);
}

Eigen::Matrix3Xf HandModel::upsilon(const Pose& theta, const Eigen::VectorXd& beta) const {
  UpsilonWorkspace ws;
  Eigen::Matrix3Xf out(3, num_vertices());
  upsilon(theta, beta, ws, out.data());
  return out;
}

void HandModel::check_batch(std::span<const Pose> thetas, std::span<const Eigen::VectorXd> betas,
                            std::span<float* const> out) const {
  if (betas.size() != thetas.size() && betas.size() != 1)
    throw Error("upsilon_batch", "need one beta per pose or a single shared beta");
  if (out.size() != thetas.size()) throw Error("upsilon_batch", "need one output per pose");
  // Checked here: an exception thrown inside the parallel loop would terminate the process.
  for (const Eigen::VectorXd& b : betas)
    if (b.size() != num_shape_params())
      throw Error("upsilon_batch", "a beta has " + std::to_string(b.size()) +
                                       " entries, K = " + std::to_string(num_shape_params()));
  for (float* const p : out)
    if (!p) throw Error("upsilon_batch", "an output pointer is null");
}

void HandModel::upsilon_batch(std::span<const Pose> thetas, std::span<const Eigen::VectorXd> betas,
                              std::span<float* const> out, Batch& batch) const {
  check_batch(thetas, betas, out);
  const int n = static_cast<int>(thetas.size());
  const int threads = omp_get_max_threads();
  if (static_cast<int>(batch.workspaces.size()) < threads) batch.workspaces.resize(threads);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    auto& ws = batch.workspaces[omp_get_thread_num()];
    upsilon(thetas[i], betas.size() == 1 ? betas[0] : betas[i], ws, out[i]);
  }
}

namespace {

// Bitwise: V(β) is reused only for the very same numbers (0.0 and -0.0 are not the same here).
bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

bool same_bits(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  if (a.size() != b.size()) return false;
  for (Eigen::Index i = 0; i < a.size(); ++i)
    if (!same_bits(a[i], b[i])) return false;
  return true;
}

}  // namespace

void HandModel::upsilon_stencil(const Pose& theta, const Eigen::VectorXd& beta,
                                std::span<const Pose> thetas,
                                std::span<const Eigen::VectorXd> betas, std::span<const int> digits,
                                std::span<float* const> out, Batch& batch) const {
  check_batch(thetas, betas, out);
  if (beta.size() != num_shape_params())
    throw Error("upsilon_stencil", "the centre's beta has " + std::to_string(beta.size()) +
                                       " entries, K = " + std::to_string(num_shape_params()));
  const int n = static_cast<int>(thetas.size());
  if (static_cast<int>(digits.size()) != n)
    throw Error("upsilon_stencil", "need one digit entry (or -1) per pose");
  const auto beta_of = [&](int i) -> const Eigen::VectorXd& {
    return betas.size() == 1 ? betas[0] : betas[i];
  };
  std::vector<std::uint8_t>& same_shape = batch.same_shape;
  same_shape.assign(n, 0);  // no allocation once sized
  for (int i = 0; i < n; ++i) {
    same_shape[i] = same_bits(beta_of(i), beta);
    const int d = digits[i];
    if (d == -1) continue;
    if (d < 0 || d >= kDigits)
      throw Error("upsilon_stencil", "pose " + std::to_string(i) + " names digit " +
                                         std::to_string(d) + ", not in -1..4");
    if (!same_shape[i])
      throw Error("upsilon_stencil",
                  "pose " + std::to_string(i) + " names a digit but its beta is not the centre's");
    for (int k = 0; k < kPoseDims; ++k) {
      const bool in_digit = k >= digit_param(d, 0) && k < digit_param(d, 0) + 4;
      if (!in_digit && !same_bits(thetas[i][k], theta[k]))
        throw Error("upsilon_stencil",
                    "pose " + std::to_string(i) + " differs from the centre in " + "parameter " +
                        std::to_string(k) + ", outside digit " + std::to_string(d));
    }
  }
  // The centre's V(β), L(β) and posed coarse mesh, shared read-only by the loop below.
  UpsilonWorkspace& c = batch.centre;
  basis_.shape(beta, c.rest_vertices, c.rest_joints);
  skinning_.joint_transforms(theta, c.rest_joints, c.transforms);
  skinning_.skin(c.transforms, c.rest_vertices, c.rest_joints, c.posed_coarse);
  const int threads = omp_get_max_threads();
  if (static_cast<int>(batch.workspaces.size()) < threads) batch.workspaces.resize(threads);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    auto& ws = batch.workspaces[omp_get_thread_num()];
    const int d = digits[i];
    if (d >= 0) {
      skinning_.joint_transforms(thetas[i], c.rest_joints, ws.transforms);
      ws.posed_coarse = c.posed_coarse;  // no allocation once sized
      skinning_.skin_vertices(ws.transforms, c.rest_vertices, c.rest_joints,
                              coarse_moved_by_digit_[d], ws.posed_coarse);
      subdivision_.apply_rows(ws.posed_coarse, fine_of_digit_[d], out[i]);
    } else if (same_shape[i]) {
      skinning_.joint_transforms(thetas[i], c.rest_joints, ws.transforms);
      skinning_.skin(ws.transforms, c.rest_vertices, c.rest_joints, ws.posed_coarse);
      subdivision_.apply(ws.posed_coarse, out[i]);
    } else {
      upsilon(thetas[i], beta_of(i), ws, out[i]);
    }
  }
}

std::vector<bool> HandModel::find_coarse_moved_by_digit(int digit) const {
  const int m = static_cast<int>(template_.vertices.cols());
  std::vector<bool> coarse(m, false);
  for (int v = 0; v < m; ++v)
    for (int i = 0; i < kMaxInfluences; ++i)
      if (template_.skin_weights(i, v) != 0 &&
          joint_moved_by_digit(template_.skin_joints(i, v), digit))
        coarse[v] = true;
  return coarse;
}

std::vector<int> HandModel::find_triangles_moved_by_digit(int digit) const {
  const std::vector<bool> coarse = find_coarse_moved_by_digit(digit);
  const auto& S = subdivision_.stencil();
  std::vector<bool> fine(S.rows(), false);
  for (int r = 0; r < S.outerSize(); ++r)
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(S, r); it; ++it)
      if (it.value() != 0 && coarse[it.col()]) fine[r] = true;
  const Eigen::Matrix3Xi& T = subdivision_.fine_triangles();
  std::vector<int> out;
  for (int t = 0; t < T.cols(); ++t)
    if (fine[T(0, t)] || fine[T(1, t)] || fine[T(2, t)]) out.push_back(t);
  return out;
}

namespace {

void check_digit(int digit, const char* what) {
  if (digit < 0 || digit >= kDigits)
    throw Error(what, "digit " + std::to_string(digit) + " is not in 0..4");
}

}  // namespace

const std::vector<int>& HandModel::triangles_moved_by_digit(int digit) const {
  check_digit(digit, "triangles_moved_by_digit");
  return moved_by_digit_[digit];
}

const std::vector<int>& HandModel::fine_vertices_of_digit(int digit) const {
  check_digit(digit, "fine_vertices_of_digit");
  return fine_of_digit_[digit];
}

const std::vector<int>& HandModel::coarse_vertices_moved_by_digit(int digit) const {
  check_digit(digit, "coarse_vertices_moved_by_digit");
  return coarse_moved_by_digit_[digit];
}

Eigen::Matrix3Xd HandModel::posed_coarse(const Pose& theta, const Eigen::VectorXd& beta) const {
  UpsilonWorkspace ws;
  basis_.shape(beta, ws.rest_vertices, ws.rest_joints);
  skinning_.joint_transforms(theta, ws.rest_joints, ws.transforms);
  skinning_.skin(ws.transforms, ws.rest_vertices, ws.rest_joints, ws.posed_coarse);
  return ws.posed_coarse.cast<double>();
}

Eigen::Matrix3Xd HandModel::posed_joints(const Pose& theta, const Eigen::VectorXd& beta) const {
  UpsilonWorkspace ws;
  basis_.shape(beta, ws.rest_vertices, ws.rest_joints);
  skinning_.joint_transforms(theta, ws.rest_joints, ws.transforms);
  Eigen::Matrix3Xd J(3, kNumJoints);
  for (int j = 0; j < kNumJoints; ++j) J.col(j) = ws.transforms.position[j];
  return J;
}

void check_model_hand(const HandModel& model, Handedness frames, const std::string& what) {
  if (model.handedness() == frames) return;
  throw Error(what, std::string("the frame shows the ") + handedness_name(frames) +
                        " hand (its intrinsics' handedness), the model is the " +
                        handedness_name(model.handedness()) + " hand's: load the model with " +
                        "HandModel::load_default(K, Handedness::" +
                        (frames == Handedness::kLeft ? "kLeft" : "kRight") + ")");
}

}  // namespace glove
