// Tile rendering and Υ throughput for the golden energy's finite-difference Jacobian: with K = 5
// shape parameters one Jacobian needs 1 + 2 (28 + 5) = 67 renders of the subdivided hand
// (4630 vertices, 9256 triangles) into 256 x 256 tiles.
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "energy/golden_energy.h"
#include "model/hand_model.h"
#include "model/pose.h"
#include "render/camera.h"
#include "render/tile_renderer.h"

namespace glove {
namespace {

constexpr int kShape = 5;
constexpr int kJacobianRenders = 1 + 2 * (kPoseDims + kShape);  // 67
constexpr double kShapeStep = 0.05;

struct Setup {
  HandModel hand = HandModel::load_default(kShape);
  std::vector<Pose> thetas;
  std::vector<Eigen::VectorXd> betas;
  std::vector<Eigen::Matrix3Xf> meshes;
  Intrinsics tile;

  Setup() {
    // A slightly bent hand, rotated a little, at 0.5 m: the base point of the Jacobian.
    Pose theta = rest_pose(0.0, 0.0, 0.5);
    theta[kRotX] = 0.3;
    theta[kRotY] = -0.2;
    theta[kRotZ] = 0.1;
    for (int d = 0; d < kDigits; ++d) {
      theta[digit_param(d, kSlotProximalFlexion)] = 0.3;
      theta[digit_param(d, kSlotMiddleFlexion)] = 0.4;
    }
    Eigen::VectorXd beta = hand.mean_shape();
    thetas.push_back(theta);
    betas.push_back(beta);
    for (int k = 0; k < kPoseDims; ++k)
      for (double sign : {-0.5, 0.5}) {
        Pose t = theta;
        t[k] += sign * pose_params()[k].fd_step;
        thetas.push_back(t);
        betas.push_back(beta);
      }
    for (int k = 0; k < kShape; ++k)
      for (double sign : {-0.5, 0.5}) {
        Eigen::VectorXd b = beta;
        b[k] += sign * kShapeStep;
        thetas.push_back(theta);
        betas.push_back(b);
      }
    for (size_t i = 0; i < thetas.size(); ++i) meshes.push_back(hand.upsilon(thetas[i], betas[i]));
    // A 0.24 m square window around the hand's centre, as the energy crops it.
    Intrinsics full;
    full.width = 640;
    full.height = 480;
    full.fx = full.fy = 475.0;
    full.cx = 319.5;
    full.cy = 239.5;
    const Eigen::Vector3d centre = meshes[0].rowwise().mean().cast<double>();
    tile = tile_intrinsics(full, crop_window_around(full, centre, 0.12), 256, 256);
  }
};

const Setup& setup() {
  static const Setup s;
  return s;
}

void BM_RenderTile(benchmark::State& state) {
  const Setup& s = setup();
  const bool labels = state.range(0) != 0;
  const TileRenderer r(s.hand.triangles(), s.hand.triangle_parts());
  TileRenderer::Workspace ws;
  std::vector<float> depth(256 * 256);
  std::vector<std::uint8_t> lab(256 * 256);
  const float* v[1] = {s.meshes[0].data()};
  float* d[1] = {depth.data()};
  std::uint8_t* l[1] = {lab.data()};
  const auto lspan = labels ? std::span<std::uint8_t* const>(l) : std::span<std::uint8_t* const>();
  for (auto _ : state) {
    r.render(v, std::span<const Intrinsics>(&s.tile, 1), d, lspan, ws);
    benchmark::DoNotOptimize(depth.data());
  }
  int hits = 0;
  for (float x : depth) hits += x < kBackgroundDepth;
  // A tile without the hand would time the empty-tile path: report it rather than a figure.
  if (hits == 0) state.SkipWithError("the rendered tile shows no hand");
  state.counters["hit_fraction"] = double(hits) / depth.size();
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RenderTile)->Arg(0)->Arg(1)->ArgName("labels")->UseRealTime();

void BM_RenderJacobianBatch(benchmark::State& state) {
  const Setup& s = setup();
  const bool labels = state.range(0) != 0;
  const TileRenderer r(s.hand.triangles(), s.hand.triangle_parts());
  TileRenderer::Workspace ws;
  const int n = kJacobianRenders;
  std::vector<std::vector<float>> depth(n, std::vector<float>(256 * 256));
  std::vector<std::vector<std::uint8_t>> lab(n, std::vector<std::uint8_t>(256 * 256));
  std::vector<const float*> v(n);
  std::vector<float*> d(n);
  std::vector<std::uint8_t*> l(n);
  for (int i = 0; i < n; ++i) {
    v[i] = s.meshes[i].data();
    d[i] = depth[i].data();
    l[i] = lab[i].data();
  }
  const auto lspan = labels ? std::span<std::uint8_t* const>(l) : std::span<std::uint8_t* const>();
  for (auto _ : state) {
    r.render(v, std::span<const Intrinsics>(&s.tile, 1), d, lspan, ws);
    benchmark::DoNotOptimize(depth.data());
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_RenderJacobianBatch)->Arg(0)->Arg(1)->ArgName("labels")->UseRealTime();
// items_per_second per busy core (CPU time of all threads): the figure that does not depend on
// how loaded a shared machine is; the wall-clock rate is at most cores times this.
BENCHMARK(BM_RenderJacobianBatch)->Arg(0)->ArgName("labels")->MeasureProcessCPUTime();

void BM_Upsilon(benchmark::State& state) {
  const Setup& s = setup();
  UpsilonWorkspace ws;
  Eigen::Matrix3Xf out(3, s.hand.num_vertices());
  for (auto _ : state) {
    s.hand.upsilon(s.thetas[0], s.betas[0], ws, out.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Upsilon)->UseRealTime();

void BM_UpsilonJacobianBatch(benchmark::State& state) {
  const Setup& s = setup();
  HandModel::Batch batch;
  const int n = kJacobianRenders;
  std::vector<Eigen::Matrix3Xf> out(n, Eigen::Matrix3Xf(3, s.hand.num_vertices()));
  std::vector<float*> p(n);
  for (int i = 0; i < n; ++i) p[i] = out[i].data();
  for (auto _ : state) {
    s.hand.upsilon_batch(s.thetas, s.betas, p, batch);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_UpsilonJacobianBatch)->UseRealTime();
BENCHMARK(BM_UpsilonJacobianBatch)->MeasureProcessCPUTime();

// The golden energy of one 256² tile (eq. 4-5), the observed tile the base pose's render and the
// rendered one a finite-difference neighbour's: what the initializer computes for each of its
// ~35 000 hypotheses a frame (docs/energy.md, "Summation order").
void BM_GoldenEnergyTile(benchmark::State& state) {
  const Setup& s = setup();
  const TileRenderer r(s.hand.triangles());
  const DepthImage observed = r.render(s.meshes[0], s.tile);
  const DepthImage rendered = r.render(s.meshes[1], s.tile);
  const int n = int(observed.depth.size());
  double e = 0;
  for (auto _ : state) {
    e = golden_energy(observed.depth.data(), rendered.depth.data(), n);
    benchmark::DoNotOptimize(e);
  }
  if (!(e > 0)) state.SkipWithError("the two tiles do not differ: nothing is measured");
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_GoldenEnergyTile)->UseRealTime();

}  // namespace
}  // namespace glove
