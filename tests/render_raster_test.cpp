// TileRenderer against a brute-force ray caster (Möller–Trumbore through every pixel centre), on
// synthetic closed meshes and on random poses and shapes of the hand model; plus the camera tile
// mapping and resampling.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "common/error.h"
#include "model/hand_model.h"
#include "model/pose.h"
#include "render/camera.h"
#include "render/depth_image.h"
#include "render/tile_renderer.h"

namespace glove {
namespace {

constexpr double kNear = 0.01;

// ---------------------------------------------------------------------------------------------
// Reference: for each pixel centre, the ray from the camera centre through it; nearest hit of a
// front-facing triangle (dot(n, v0) < 0) with no vertex nearer than kNear.
struct Reference {
  int width = 0, height = 0;
  std::vector<double> depth;  // kBackgroundDepth where nothing is hit
  std::vector<int> tri;       // -1 where nothing is hit
  bool hit(int u, int v) const { return tri[size_t(v) * width + u] >= 0; }
  double at(int u, int v) const { return depth[size_t(v) * width + u]; }
};

Reference ray_cast(const Eigen::Matrix3Xf& V, const Eigen::Matrix3Xi& T, const Intrinsics& K) {
  Reference r;
  r.width = K.width;
  r.height = K.height;
  r.depth.assign(size_t(K.width) * K.height, kBackgroundDepth);
  r.tri.assign(size_t(K.width) * K.height, -1);
  for (int t = 0; t < T.cols(); ++t) {
    const Eigen::Vector3d v0 = V.col(T(0, t)).cast<double>();
    const Eigen::Vector3d v1 = V.col(T(1, t)).cast<double>();
    const Eigen::Vector3d v2 = V.col(T(2, t)).cast<double>();
    if (v0.z() < kNear || v1.z() < kNear || v2.z() < kNear) continue;
    const Eigen::Vector3d e1 = v1 - v0, e2 = v2 - v0;
    if (e1.cross(e2).dot(v0) >= 0) continue;  // back face
    // Only pixels near the projected triangle can be hit (a speed-up, not a rule).
    double ulo = 1e30, uhi = -1e30, vlo = 1e30, vhi = -1e30;
    for (const Eigen::Vector3d* p : {&v0, &v1, &v2}) {
      const Eigen::Vector2d q = K.project(*p);
      ulo = std::min(ulo, q.x()), uhi = std::max(uhi, q.x());
      vlo = std::min(vlo, q.y()), vhi = std::max(vhi, q.y());
    }
    const int u0 = std::max(0, int(std::floor(ulo)) - 1);
    const int u1 = std::min(K.width - 1, int(std::ceil(uhi)) + 1);
    const int w0 = std::max(0, int(std::floor(vlo)) - 1);
    const int w1 = std::min(K.height - 1, int(std::ceil(vhi)) + 1);
    for (int v = w0; v <= w1; ++v)
      for (int u = u0; u <= u1; ++u) {
        const Eigen::Vector3d dir = K.unproject(u, v, 1.0);  // dir.z() = 1: t is the depth
        const Eigen::Vector3d p = dir.cross(e2);
        const double det = e1.dot(p);
        if (std::abs(det) < 1e-300) continue;
        const double inv = 1.0 / det;
        const Eigen::Vector3d s = -v0;  // ray origin 0 minus v0
        const double b1 = s.dot(p) * inv;
        if (b1 < 0 || b1 > 1) continue;
        const Eigen::Vector3d q = s.cross(e1);
        const double b2 = dir.dot(q) * inv;
        if (b2 < 0 || b1 + b2 > 1) continue;
        const double z = e2.dot(q) * inv;
        const size_t i = size_t(v) * K.width + u;
        if (z > 0 && z < r.depth[i]) {
          r.depth[i] = z;
          r.tri[i] = t;
        }
      }
  }
  return r;
}

struct Comparison {
  int pixels = 0, hits = 0, disagree = 0, disagree_off_edge = 0;
  int label_mismatch = 0, label_mismatch_off_boundary = 0;
  double agree_fraction() const { return 1.0 - double(disagree) / pixels; }
};

// A pixel is on an edge of the reference when a 4-neighbour differs in hit status or its depth
// jumps by more than `jump` metres.
bool on_edge(const Reference& r, int u, int v, double jump) {
  const int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
  for (int k = 0; k < 4; ++k) {
    const int a = u + du[k], b = v + dv[k];
    if (a < 0 || b < 0 || a >= r.width || b >= r.height) continue;
    if (r.hit(a, b) != r.hit(u, v)) return true;
    if (r.hit(u, v) && std::abs(r.at(a, b) - r.at(u, v)) > jump) return true;
  }
  return false;
}

// A pixel is on a part boundary when a 4-neighbour's reference label differs.
bool on_part_boundary(const Reference& r, const std::vector<std::uint8_t>& tri_labels, int u,
                      int v) {
  auto label = [&](int a, int b) {
    const int t = r.tri[size_t(b) * r.width + a];
    return t < 0 ? 0 : int(tri_labels[t]);
  };
  const int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
  for (int k = 0; k < 4; ++k) {
    const int a = u + du[k], b = v + dv[k];
    if (a >= 0 && b >= 0 && a < r.width && b < r.height && label(a, b) != label(u, v)) return true;
  }
  return false;
}

Comparison compare(const DepthImage& img, const Reference& r, const LabelImage* labels = nullptr,
                   const std::vector<std::uint8_t>* tri_labels = nullptr) {
  Comparison c;
  for (int v = 0; v < r.height; ++v)
    for (int u = 0; u < r.width; ++u) {
      ++c.pixels;
      const float d = img.at(u, v);
      const bool hit = d != kBackgroundDepth;
      const bool ref_hit = r.hit(u, v);
      c.hits += ref_hit;
      const bool agree = hit == ref_hit && (!hit || std::abs(d - r.at(u, v)) <= 1e-4 * r.at(u, v));
      if (!agree) {
        ++c.disagree;
        if (!on_edge(r, u, v, 0.003)) ++c.disagree_off_edge;
      } else if (labels && hit) {
        const int want = (*tri_labels)[r.tri[size_t(v) * r.width + u]];
        // Labels may differ only where two parts meet: there the two renders can pick the two
        // triangles on either side of a shared edge.
        if (labels->label[size_t(v) * r.width + u] != want) {
          ++c.label_mismatch;
          if (!on_part_boundary(r, *tri_labels, u, v)) ++c.label_mismatch_off_boundary;
        }
      } else if (labels && !hit && labels->label[size_t(v) * r.width + u] != 0) {
        ++c.label_mismatch;
      }
    }
  return c;
}

// ---------------------------------------------------------------------------------------------
// Synthetic closed meshes: icospheres (outward, counter-clockwise), radially bumped so they
// occlude themselves, placed at random.
struct Mesh {
  Eigen::Matrix3Xf V;
  Eigen::Matrix3Xi T;
};

Mesh icosphere(int subdivisions) {
  const double p = (1 + std::sqrt(5.0)) / 2;
  std::vector<Eigen::Vector3d> v = {{-1, p, 0}, {1, p, 0}, {-1, -p, 0}, {1, -p, 0},
                                    {0, -1, p}, {0, 1, p}, {0, -1, -p}, {0, 1, -p},
                                    {p, 0, -1}, {p, 0, 1}, {-p, 0, -1}, {-p, 0, 1}};
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& x : v) x.normalize();
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = int(v.size()) - 1;
    };
    std::vector<std::array<int, 3>> g;
    for (auto [a, b, c] : f) {
      const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      g.push_back({a, ab, ca});
      g.push_back({b, bc, ab});
      g.push_back({c, ca, bc});
      g.push_back({ab, bc, ca});
    }
    f = std::move(g);
  }
  Mesh m;
  m.V.resize(3, v.size());
  for (size_t i = 0; i < v.size(); ++i) m.V.col(i) = v[i].cast<float>();
  m.T.resize(3, f.size());
  for (size_t i = 0; i < f.size(); ++i) m.T.col(i) << f[i][0], f[i][1], f[i][2];
  // Make sure the winding is outward (the table above is for a y-up view): flip if not.
  const Eigen::Vector3f a = m.V.col(m.T(0, 0)), b = m.V.col(m.T(1, 0)), c = m.V.col(m.T(2, 0));
  if ((b - a).cross(c - a).dot(a) < 0) m.T.row(1).swap(m.T.row(2));
  return m;
}

// Several bumpy, rotated, stretched spheres in front of the camera, in one mesh.
Mesh random_scene(std::mt19937& rng, int spheres, double depth) {
  std::uniform_real_distribution<double> U(-1, 1);
  const Mesh unit = icosphere(4);
  Mesh m;
  m.V.resize(3, unit.V.cols() * spheres);
  m.T.resize(3, unit.T.cols() * spheres);
  for (int s = 0; s < spheres; ++s) {
    const double radius = 0.02 + 0.02 * (U(rng) + 1);
    const Eigen::Vector3d centre(0.06 * U(rng), 0.06 * U(rng), depth + 0.05 * U(rng));
    const Eigen::Matrix3d R =
        Eigen::Quaterniond(Eigen::Vector4d(U(rng), U(rng), U(rng), U(rng)).normalized())
            .toRotationMatrix();
    const Eigen::Vector3d stretch(1 + 0.5 * (U(rng) + 1), 1, 1 - 0.3 * (U(rng) + 1) / 2);
    const Eigen::Vector3d k(3 + 2 * U(rng), 3 + 2 * U(rng), 3 + 2 * U(rng));
    for (int i = 0; i < unit.V.cols(); ++i) {
      Eigen::Vector3d p = unit.V.col(i).cast<double>();
      // Radial bumps keep the surface star-shaped, hence closed and consistently oriented.
      p *= 1 + 0.25 * std::sin(k.x() * p.x() + 2 * p.y()) * std::cos(k.y() * p.y() + k.z() * p.z());
      p = R * stretch.asDiagonal() * p * radius + centre;
      m.V.col(s * unit.V.cols() + i) = p.cast<float>();
    }
    m.T.middleCols(s * unit.T.cols(), unit.T.cols()) = unit.T.array() + int(s * unit.V.cols());
  }
  return m;
}

Intrinsics full_camera() {
  Intrinsics K;
  K.width = 640;
  K.height = 480;
  K.fx = K.fy = 475.0;
  K.cx = 319.5;
  K.cy = 239.5;
  return K;
}

// A tile around a sphere of `radius` about `centre`, as the energy would crop it.
Intrinsics tile_around(const Eigen::Vector3d& centre, double radius, int size) {
  const Intrinsics full = full_camera();
  return tile_intrinsics(full, crop_window_around(full, centre, radius), size, size);
}

void expect_matches(const Comparison& c, const char* what) {
  EXPECT_GT(c.hits, 0) << what;
  EXPECT_GE(c.agree_fraction(), 0.999) << what << ": " << c.disagree << " of " << c.pixels;
  EXPECT_EQ(c.disagree_off_edge, 0) << what;
}

TEST(RenderRaster, MatchesRayCasterOnSyntheticMeshes) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 6; ++trial) {
    const Mesh m = random_scene(rng, 3, 0.35 + 0.1 * trial);
    const Intrinsics K = tile_around({0, 0, 0.35 + 0.1 * trial}, 0.12, trial % 2 ? 256 : 160);
    const TileRenderer r(m.T, {}, K.width, K.height);
    const DepthImage img = r.render(m.V, K);
    const Comparison c = compare(img, ray_cast(m.V, m.T, K));
    expect_matches(c, "synthetic");
    std::printf("synthetic %d: %d hits, %d disagreeing pixels\n", trial, c.hits, c.disagree);
  }
}

TEST(RenderRaster, MatchesRayCasterAcrossTileBorders) {
  // Meshes cut by every tile border: clipping of boxes, the spare rows below the tile and the
  // row padding on the right must not show.
  std::mt19937 rng(9);
  for (int trial = 0; trial < 4; ++trial) {
    const Mesh m = random_scene(rng, 3, 0.5);
    const double sx = trial % 2 ? 0.07 : -0.07, sy = trial / 2 ? 0.07 : -0.07;
    const Intrinsics K = tile_around({sx, sy, 0.5}, 0.08, 100 + 27 * trial);
    const TileRenderer r(m.T, {}, K.width, K.height);
    expect_matches(compare(r.render(m.V, K), ray_cast(m.V, m.T, K)), "border");
  }
}

TEST(RenderRaster, LargeTrianglesTakeTheScalarPath) {
  // A close sphere with big triangles (> 64 pixels), so the 64-bit path is compared too.
  Mesh m = icosphere(1);
  m.V = (m.V * 0.1f).colwise() + Eigen::Vector3f(0.01f, -0.02f, 0.3f);
  Intrinsics K = tile_around({0, 0, 0.3}, 0.12, 256);
  const TileRenderer r(m.T, {}, 256, 256);
  expect_matches(compare(r.render(m.V, K), ray_cast(m.V, m.T, K)), "large");
}

TEST(RenderRaster, SharedEdgesAreWatertight) {
  // A fan of thin triangles around a vertex at a pixel centre, and edges through pixel centres:
  // every pixel inside the square is covered exactly once, none outside.
  Intrinsics K;
  K.width = K.height = 32;
  K.fx = K.fy = 32;
  K.cx = K.cy = 16;
  // Unit-depth plane z = 1 facing the camera: pixel (u, v) is at ((u - 16) / 32, (v - 16) / 32).
  const int n = 24;
  Eigen::Matrix3Xf V(3, n + 1);
  V.col(0) << 0, 0, 1;  // at pixel (16, 16)
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    V.col(i + 1) << float(0.4 * std::cos(a)), float(0.4 * std::sin(a)), 1.0f;
  }
  Eigen::Matrix3Xi T(3, n);
  for (int i = 0; i < n; ++i) T.col(i) << 0, 1 + (i + 1) % n, 1 + i;  // front-facing
  // Depth renders cannot show double coverage; a label per triangle and a count can: render
  // each triangle alone and count how often each pixel is drawn.
  std::vector<int> count(32 * 32, 0);
  for (int i = 0; i < n; ++i) {
    const TileRenderer one(T.middleCols(i, 1), {}, 32, 32);
    const DepthImage d = one.render(V, K);
    for (int p = 0; p < 32 * 32; ++p) count[p] += d.depth[p] != kBackgroundDepth;
  }
  const TileRenderer all(T, {}, 32, 32);
  const DepthImage d = all.render(V, K);
  for (int v = 0; v < 32; ++v)
    for (int u = 0; u < 32; ++u) {
      const int p = v * 32 + u;
      EXPECT_LE(count[p], 1) << u << "," << v;
      EXPECT_EQ(count[p] == 1, d.depth[p] != kBackgroundDepth) << u << "," << v;
      // Well inside the polygon (radius 0.4 * 32 = 12.8 px, inscribed 12.7), all covered.
      if (std::hypot(u - 16, v - 16) < 12) {
        EXPECT_EQ(count[p], 1) << u << "," << v;
      }
    }
}

// Slivers: a triangle a few subpixels tall whose long edge runs through pixel centres, its
// depth changing from 0.3 m to 2.5 m across that height. 1/z's plane, evaluated in float far
// from the origin with such a gradient (up to ~700 per pixel), misses the edge's exact value by
// up to 1 %; the renderer clamps it to the vertices' range. Without the clamp about half of these
// samples fall outside it (measured when the AVX2 clamp was removed: 5278 of 11088, 1 % worst).
TEST(RenderRaster, SliverDepthsStayWithinTheirVerticesRange) {
  constexpr int n = 256;
  Intrinsics K;
  K.width = K.height = n;
  K.fx = K.fy = 300;
  K.cx = K.cy = 0;
  // The point at depth z that projects to pixel coordinates (u, v).
  const auto at = [&](double u, double v, float z) {
    return Eigen::Vector3f(float(u * z / K.fx), float(v * z / K.fy), z);
  };
  int samples = 0;
  for (int u = 8; u < n - 8; u += 37)
    for (int v = 8; v < n - 8; v += 29)
      for (const int side : {-1, 1})
        for (const int subpixels : {1, 2, 5})
          for (const int half : {1, 3, 7})
            for (const bool near_edge : {false, true})
              for (const bool winding : {false, true}) {
                const float z_edge = near_edge ? 0.3f : 2.5f, z_apex = near_edge ? 2.5f : 0.3f;
                Eigen::Matrix3Xf V(3, 3);
                V.col(0) = at(u - half, v, z_edge);
                V.col(1) = at(u + half, v, z_edge);
                V.col(2) = at(u, v + side * subpixels / 256.0, z_apex);
                Eigen::Matrix3Xi T(3, 1);
                T.col(0) << 0, winding ? 1 : 2, winding ? 2 : 1;
                const DepthImage d = TileRenderer(T, {}, n, n).render(V, K);
                for (const float z : d.depth) {
                  if (z == kBackgroundDepth) continue;
                  ++samples;
                  ASSERT_GE(z, 0.3f * (1 - 1e-6f)) << u << "," << v << " side " << side;
                  ASSERT_LE(z, 2.5f * (1 + 1e-6f)) << u << "," << v << " side " << side;
                }
              }
  // The edge's samples are taken by one of the two sides: the test saw slivers.
  EXPECT_GT(samples, 5000);
}

// docs/render.md, "Visibility": the z-test is a strict >, so of two triangles at exactly the
// same depth the first in mesh order keeps the pixel (its label shows it).
TEST(RenderRaster, AnExactDepthTieKeepsTheFirstTriangle) {
  Intrinsics K;
  K.width = K.height = 32;
  K.fx = K.fy = 32;
  K.cx = K.cy = 16;
  Eigen::Matrix3Xf V(3, 3);
  V.col(0) << -0.3f, -0.3f, 0.5f;
  V.col(1) << -0.3f, 0.3f, 0.5f;
  V.col(2) << 0.3f, 0.0f, 0.5f;
  for (const bool swap : {false, true}) {
    Eigen::Matrix3Xi T(3, 2);
    T.col(0) << 0, 1, 2;
    T.col(1) << 0, 1, 2;  // the same triangle again
    const std::vector<std::uint8_t> labels =
        swap ? std::vector<std::uint8_t>{5, 3} : std::vector<std::uint8_t>{3, 5};
    const TileRenderer r(T, labels, 32, 32);
    const LabelImage l = r.render_labels(V, K);
    int first = 0, second = 0;
    for (const std::uint8_t x : l.label) first += x == labels[0], second += x == labels[1];
    EXPECT_GT(first, 50) << (swap ? "swapped" : "in order");
    EXPECT_EQ(second, 0) << (swap ? "swapped" : "in order");
  }
}

// The bottom-right rule (docs/render.md): a square whose corners sit on pixel centres (1, 1) and
// (5, 5) takes the samples on its bottom and right edges and leaves those on its top and left
// edges to the neighbours, so it covers exactly columns and rows 2..5; a triangle with two edges
// on pixel rows/columns takes the samples of its bottom-right edge only.
TEST(RenderRaster, BottomRightRuleTakesBottomAndRightEdges) {
  Intrinsics K;
  K.width = K.height = 8;
  K.fx = K.fy = 8;
  K.cx = K.cy = 0;
  // On the plane z = 1, pixel (u, v) is at (u / 8, v / 8).
  const auto at = [](float u, float v) { return Eigen::Vector3f(u / 8, v / 8, 1); };
  Eigen::Matrix3Xf V(3, 4);
  V << at(1, 1), at(5, 1), at(5, 5), at(1, 5);
  Eigen::Matrix3Xi T(3, 2);
  T.col(0) << 0, 2, 1;  // front-facing (the camera looks along +z)
  T.col(1) << 0, 3, 2;
  const DepthImage square = TileRenderer(T, {}, 8, 8).render(V, K);
  for (int v = 0; v < 8; ++v)
    for (int u = 0; u < 8; ++u) {
      const bool inside = u >= 2 && u <= 5 && v >= 2 && v <= 5;
      EXPECT_EQ(square.depth[v * 8 + u] != kBackgroundDepth, inside) << u << "," << v;
    }
  // The same for squares whose triangles take the chunked and the large-triangle paths.
  for (const int side : {40, 100}) {
    const int n = side + 3;
    Intrinsics Kn = K;
    Kn.width = Kn.height = n;
    Kn.fx = Kn.fy = n;
    const auto atn = [&](float u, float v) { return Eigen::Vector3f(u / n, v / n, 1); };
    Eigen::Matrix3Xf Vn(3, 4);
    Vn << atn(1, 1), atn(1 + side, 1), atn(1 + side, 1 + side), atn(1, 1 + side);
    const DepthImage big = TileRenderer(T, {}, n, n).render(Vn, Kn);
    int covered = 0, wrong = 0;
    for (int v = 0; v < n; ++v)
      for (int u = 0; u < n; ++u) {
        const bool hit = big.depth[v * n + u] != kBackgroundDepth;
        covered += hit;
        wrong += hit != (u >= 2 && u <= side + 1 && v >= 2 && v <= side + 1);
      }
    EXPECT_EQ(covered, side * side) << side;
    EXPECT_EQ(wrong, 0) << side;
  }
  // The triangle (1, 1), (1, 5), (5, 1): its top edge (v = 1) and left edge (u = 1) are left to
  // the neighbours, the diagonal's samples (u + v = 6) are taken: 1 + 2 + 3 = 6 samples.
  Eigen::Matrix3Xi one(3, 1);
  one.col(0) << 0, 3, 1;
  const DepthImage tri = TileRenderer(one, {}, 8, 8).render(V.leftCols(4), K);
  int n = 0;
  for (float z : tri.depth) n += z != kBackgroundDepth;
  EXPECT_EQ(n, 6);
  EXPECT_EQ(tri.depth[1 * 8 + 1], kBackgroundDepth);  // the top-left corner sample
  EXPECT_NE(tri.depth[3 * 8 + 3], kBackgroundDepth);  // on the diagonal
}

TEST(RenderRaster, CullsBackFacesAndNearTriangles) {
  Intrinsics K;
  K.width = K.height = 64;
  K.fx = K.fy = 64;
  K.cx = K.cy = 31.5;
  Eigen::Matrix3Xf V(3, 3);
  V << -0.2f, 0.2f, 0.0f,  //
      -0.2f, -0.2f, 0.3f,  //
      0.5f, 0.5f, 0.5f;
  // In the y-down image, (v1 - v0) x (v2 - v0) = +z here: pointing away from the camera.
  Eigen::Matrix3Xi back(3, 1), front(3, 1);
  back << 0, 1, 2;
  front << 0, 2, 1;
  const DepthImage b = TileRenderer(back, {}, 64, 64).render(V, K);
  EXPECT_TRUE(
      std::all_of(b.depth.begin(), b.depth.end(), [](float d) { return d == kBackgroundDepth; }));
  const DepthImage f = TileRenderer(front, {}, 64, 64).render(V, K);
  EXPECT_NEAR(f.at(32, 40), 0.5f, 1e-6);
  // One vertex behind the near plane drops the triangle.
  Eigen::Matrix3Xf W = V;
  W(2, 2) = 0.005f;
  const DepthImage n = TileRenderer(front, {}, 64, 64, 0.01f).render(W, K);
  EXPECT_TRUE(
      std::all_of(n.depth.begin(), n.depth.end(), [](float d) { return d == kBackgroundDepth; }));
}

TEST(RenderRaster, PerspectiveCorrectDepthOnATiltedPlane) {
  Intrinsics K;
  K.width = K.height = 64;
  K.fx = K.fy = 80;
  K.cx = K.cy = 31.5;
  // Plane z = 0.5 + 0.8 y, steeply tilted; depth at pixel v is z = 0.5 / (1 - 0.8 (v - cy) / fy).
  Eigen::Matrix3Xf V(3, 4);
  auto on_plane = [](float x, float y) { return Eigen::Vector3f(x, y, 0.5f + 0.8f * y); };
  V.col(0) = on_plane(-0.3f, -0.2f);
  V.col(1) = on_plane(0.3f, -0.2f);
  V.col(2) = on_plane(0.3f, 0.2f);
  V.col(3) = on_plane(-0.3f, 0.2f);
  Eigen::Matrix3Xi T(3, 2);
  T << 0, 0, 2, 3, 1, 2;  // (0,2,1) and (0,3,2): front-facing
  const TileRenderer r(T, {}, 64, 64);
  const DepthImage d = r.render(V, K);
  for (int v = 20; v < 44; ++v) {
    const double z = 0.5 / (1 - 0.8 * (v - K.cy) / K.fy);
    EXPECT_NEAR(d.at(32, v), z, 1e-4 * z) << v;
  }
}

TEST(RenderRaster, BatchMatchesSingleRendersAndChecksArguments) {
  std::mt19937 rng(3);
  std::vector<Eigen::Matrix3Xf> meshes;
  Mesh first = random_scene(rng, 2, 0.5);
  for (int i = 0; i < 9; ++i) {
    Mesh m = random_scene(rng, 2, 0.5);
    meshes.push_back(m.V);
  }
  const Intrinsics K = tile_around({0, 0, 0.5}, 0.12, 128);
  const TileRenderer r(first.T, {}, 128, 128);
  const std::vector<DepthImage> batch = r.render(meshes, std::span<const Intrinsics>(&K, 1));
  for (size_t i = 0; i < meshes.size(); ++i)
    EXPECT_EQ(batch[i].depth, r.render(meshes[i], K).depth) << i;
  Intrinsics wrong = K;
  wrong.width = 64;
  EXPECT_THROW(r.render(meshes[0], wrong), Error);
  EXPECT_THROW(r.render_labels(meshes[0], K), Error);  // no triangle labels
  // A null buffer is named; a renderer without triangles draws nothing from an empty mesh.
  std::vector<float> d(128 * 128);
  const float* v[2] = {meshes[0].data(), nullptr};
  float* o[2] = {d.data(), d.data()};
  try {
    r.render(v, std::span<const Intrinsics>(&K, 1), o);
    ADD_FAILURE() << "a null vertex buffer was rendered";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("the vertex buffer of tile 1 of 2 is a null pointer"),
              std::string::npos)
        << e.what();
  }
  const TileRenderer none(Eigen::Matrix3Xi(3, 0), {}, 128, 128);
  const DepthImage empty = none.render(Eigen::Matrix3Xf(3, 0), K);
  EXPECT_TRUE(std::all_of(empty.depth.begin(), empty.depth.end(),
                          [](float z) { return z == kBackgroundDepth; }));
}

// after_tile sees each tile once, already drawn (its depth and bounds are final when the call
// comes), and an exception it throws for one tile leaves the others drawn and reaches the caller.
TEST(RenderRaster, AfterTileSeesEachDrawnTileOnceAndPassesOnItsException) {
  std::mt19937 rng(5);
  Mesh first = random_scene(rng, 2, 0.5);
  std::vector<Eigen::Matrix3Xf> meshes;
  for (int i = 0; i < 12; ++i) meshes.push_back(random_scene(rng, 2, 0.5).V);
  const Intrinsics K = tile_around({0, 0, 0.5}, 0.12, 64);
  const TileRenderer r(first.T, {}, 64, 64);
  const int n = int(meshes.size()), pixels = 64 * 64;
  std::vector<const float*> in(n);
  std::vector<float> depth(size_t(n) * pixels, -1.0f);
  std::vector<float*> out(n);
  for (int i = 0; i < n; ++i) in[i] = meshes[i].data(), out[i] = depth.data() + size_t(i) * pixels;
  std::vector<TileRenderer::Workspace::HitBounds> bounds(n);
  std::vector<int> calls(n, 0);
  std::vector<std::vector<float>> seen(n);
  std::vector<TileRenderer::Workspace::HitBounds> seen_bounds(n);
  TileRenderer::Workspace ws;
  r.render(in, std::span<const Intrinsics>(&K, 1), out, {}, ws, bounds, false, {}, [&](int i) {
    ++calls[i];  // each i comes from one thread only
    seen[i].assign(out[i], out[i] + pixels);
    seen_bounds[i] = bounds[i];
  });
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(calls[i], 1) << i;
    EXPECT_EQ(seen[i], r.render(meshes[i], K).depth) << i;
    EXPECT_EQ(seen_bounds[i].u0, bounds[i].u0) << i;
    EXPECT_EQ(seen_bounds[i].v1, bounds[i].v1) << i;
  }
  std::fill(depth.begin(), depth.end(), -1.0f);
  try {
    r.render(in, std::span<const Intrinsics>(&K, 1), out, {}, ws, {}, false, {}, [&](int i) {
      if (i == 3) throw Error("scorer", "tile 3 refused");
    });
    ADD_FAILURE() << "the callback's exception was swallowed";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("tile 3 refused"), std::string::npos) << e.what();
  }
  for (int i = 0; i < n; ++i)
    EXPECT_EQ(std::vector<float>(out[i], out[i] + pixels), r.render(meshes[i], K).depth) << i;
}

// The header's promise: one renderer serves concurrent callers of the overloads without a
// workspace (one takes the shared workspace, the others a temporary one), and each gets what a
// serial render gives. Four threads, 40 renders each, meshes interleaved so that callers meet.
// Under a thread sanitizer build this is the test that shows the mutex guards the workspace.
TEST(RenderRaster, ConcurrentCallersGetTheSerialRenders) {
  std::mt19937 rng(11);
  Mesh first = random_scene(rng, 2, 0.5);
  std::vector<Eigen::Matrix3Xf> meshes;
  for (int i = 0; i < 8; ++i) meshes.push_back(random_scene(rng, 2, 0.5).V);
  const Intrinsics K = tile_around({0, 0, 0.5}, 0.12, 96);
  const TileRenderer r(first.T, {}, 96, 96);
  std::vector<std::vector<float>> serial;
  for (const auto& m : meshes) serial.push_back(r.render(m, K).depth);
  constexpr int kThreads = 4, kRounds = 40;
  std::vector<int> mismatches(kThreads, 0);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] {
      for (int i = 0; i < kRounds; ++i) {
        const size_t m = (t + i) % meshes.size();
        if (r.render(meshes[m], K).depth != serial[m]) ++mismatches[t];
      }
    });
  for (auto& th : threads) th.join();
  for (int t = 0; t < kThreads; ++t) EXPECT_EQ(mismatches[t], 0) << "thread " << t;
  // The renders differ from one another, so a caller handed another's result would be seen.
  EXPECT_NE(serial[0], serial[1]);
}

// ---------------------------------------------------------------------------------------------
// The hand model.

Pose random_pose(std::mt19937& rng) {
  const Pose lo = pose_lower_bounds(), hi = pose_upper_bounds();
  std::uniform_real_distribution<double> U(0, 1);
  std::normal_distribution<double> N(0, 1);
  Pose p = rest_pose(0.02 * N(rng), 0.02 * N(rng), 0.5 + 0.05 * N(rng));
  p[kRotX] = 0.6 * N(rng);
  p[kRotY] = 0.6 * N(rng);
  p[kRotZ] = 0.6 * N(rng);
  for (int i = kGlobalPoseDims; i < kPoseDims; ++i) p[i] = lo[i] + (hi[i] - lo[i]) * U(rng);
  return p;
}

Eigen::VectorXd random_shape(std::mt19937& rng, int k) {
  std::normal_distribution<double> N(0, 1);
  Eigen::VectorXd b(k);
  b[0] = 1 + 0.087 * N(rng);
  for (int i = 1; i < k; ++i) b[i] = N(rng);
  return b;
}

TEST(RenderRaster, MatchesRayCasterOnRandomHands) {
  const HandModel hand = HandModel::load_default(5);
  const TileRenderer r(hand.triangles(), hand.triangle_parts(), 256, 256);
  ASSERT_EQ(r.num_vertices(), hand.num_vertices());
  std::mt19937 rng(11);
  int total = 0, disagree = 0;
  for (int trial = 0; trial < 8; ++trial) {
    const Pose theta = random_pose(rng);
    const Eigen::Matrix3Xf V = hand.upsilon(theta, random_shape(rng, 5));
    const Eigen::Vector3d centre = V.rowwise().mean().cast<double>();
    const Intrinsics K = tile_around(centre, 0.12, 256);
    DepthImage d;
    const LabelImage labels = r.render_labels(V, K, &d);
    const Comparison c =
        compare(d, ray_cast(V, hand.triangles(), K), &labels, &hand.triangle_parts());
    expect_matches(c, "hand");
    EXPECT_GT(c.hits, 256 * 256 / 20) << "hand should fill a good part of the tile";
    EXPECT_EQ(c.label_mismatch_off_boundary, 0);
    EXPECT_LE(c.label_mismatch, 10);
    std::printf("hand %d: %d hits, %d disagreeing pixels, %d label mismatches\n", trial, c.hits,
                c.disagree, c.label_mismatch);
    total += c.pixels;
    disagree += c.disagree;
  }
  RecordProperty("disagreeing_pixels", disagree);
  RecordProperty("pixels", total);
}

// A tile drawing a triangle subset, composed with the complementary subset by a per-pixel depth
// minimum, is the full render bit for bit (what the calibration's Jacobian uses); hit bounds
// cover every drawn pixel; bad subsets are refused.
TEST(RenderRaster, ComplementarySubsetsComposeToTheFullRender) {
  const HandModel hand = HandModel::load_default(5);
  const TileRenderer r(hand.triangles(), hand.triangle_parts(), 128, 128);
  std::mt19937 rng(3);
  for (int trial = 0; trial < 4; ++trial) {
    const Eigen::Matrix3Xf V = hand.upsilon(random_pose(rng), random_shape(rng, 5));
    const Intrinsics K = tile_around(V.rowwise().mean().cast<double>(), 0.12, 128);
    const std::vector<int>& a = hand.triangles_moved_by_digit(trial % kDigits);
    std::vector<int> b;
    for (int t = 0, j = 0; t < r.num_triangles(); ++t)
      if (j < int(a.size()) && a[j] == t)
        ++j;
      else
        b.push_back(t);
    const TileRenderer::TriangleSubset sa = r.subset(a), sb = r.subset(b);
    EXPECT_EQ(sa.num_triangles() + sb.num_triangles(), r.num_triangles());
    std::vector<float> full(128 * 128), da(128 * 128, -1.0f), db(128 * 128, -1.0f);
    const float* meshes[3] = {V.data(), V.data(), V.data()};
    float* outs[3] = {full.data(), da.data(), db.data()};
    const TileRenderer::TriangleSubset* subs[3] = {nullptr, &sa, &sb};
    std::array<TileRenderer::Workspace::HitBounds, 3> hb;
    TileRenderer::Workspace ws;
    r.render(meshes, std::span(&K, 1), outs, {}, ws, hb, /*hit_bounds_only=*/true, subs);
    ASSERT_FALSE(hb[1].empty());
    int hits = 0;
    for (int v = 0; v < 128; ++v)
      for (int u = 0; u < 128; ++u) {
        auto at = [&](int i) {
          const auto& h = hb[i];
          const bool inside = !h.empty() && u >= h.u0 && u <= h.u1 && v >= h.v0 && v <= h.v1;
          return inside ? outs[i][v * 128 + u] : kBackgroundDepth;
        };
        ASSERT_EQ(at(0), std::min(at(1), at(2))) << "pixel " << u << "," << v;
        hits += at(0) < kBackgroundDepth;
      }
    EXPECT_GT(hits, 128 * 128 / 20);
  }
  // hit_bounds_only leaves depth and labels outside the hit rectangle as they were.
  {
    const Eigen::Matrix3Xf V = hand.upsilon(rest_pose(0, 0, 0.4), hand.mean_shape());
    const Intrinsics K = tile_around(V.rowwise().mean().cast<double>(), 0.3, 128);
    std::vector<float> d(128 * 128, -2.0f);
    std::vector<std::uint8_t> l(128 * 128, 77);
    const float* meshes[1] = {V.data()};
    float* outs[1] = {d.data()};
    std::uint8_t* labs[1] = {l.data()};
    std::array<TileRenderer::Workspace::HitBounds, 1> hb;
    TileRenderer::Workspace ws;
    r.render(meshes, std::span(&K, 1), outs, labs, ws, hb, /*hit_bounds_only=*/true);
    ASSERT_FALSE(hb[0].empty());
    int outside = 0, kept = 0;
    for (int v = 0; v < 128; ++v)
      for (int u = 0; u < 128; ++u) {
        const auto& h = hb[0];
        if (u >= h.u0 && u <= h.u1 && v >= h.v0 && v <= h.v1) continue;
        ++outside;
        kept += d[v * 128 + u] == -2.0f && l[v * 128 + u] == 77;
      }
    EXPECT_GT(outside, 0);
    EXPECT_EQ(kept, outside);
  }
  const std::vector<int> bad = {0, r.num_triangles()};
  EXPECT_THROW(r.subset(bad), Error);
  const TileRenderer::TriangleSubset s = r.subset(std::vector<int>{0, 1});
  const Eigen::Matrix3Xf V = hand.upsilon(rest_pose(0, 0, 0.4), hand.mean_shape());
  const Intrinsics K = tile_around(V.rowwise().mean().cast<double>(), 0.12, 128);
  std::vector<float> d(128 * 128);
  const float* meshes[1] = {V.data()};
  float* outs[1] = {d.data()};
  const TileRenderer::TriangleSubset* two[2] = {&s, &s};
  TileRenderer::Workspace ws;
  EXPECT_THROW(r.render(meshes, std::span(&K, 1), outs, {}, ws, {}, false, two), Error);
  // Another renderer's subset: of a mesh with fewer vertices, or without labels in a label
  // render. Either would read or write past this renderer's buffers; both are refused.
  Eigen::Matrix3Xi one(3, 1);
  one << 0, 1, 2;
  const TileRenderer small(one, {}, 128, 128);
  const TileRenderer::TriangleSubset foreign = small.subset(std::vector<int>{0});
  const TileRenderer::TriangleSubset* mine[1] = {&foreign};
  EXPECT_THROW(r.render(meshes, std::span(&K, 1), outs, {}, ws, {}, false, mine), Error);
  const TileRenderer unlabelled(hand.triangles(), {}, 128, 128);
  const TileRenderer::TriangleSubset bare = unlabelled.subset(std::vector<int>{0, 1});
  const TileRenderer::TriangleSubset* bare1[1] = {&bare};
  std::vector<std::uint8_t> l(128 * 128);
  std::uint8_t* labs[1] = {l.data()};
  try {
    r.render(meshes, std::span(&K, 1), outs, labs, ws, {}, false, bare1);
    ADD_FAILURE() << "a subset without labels was drawn in a label render";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("without labels"), std::string::npos) << e.what();
  }
  const TileRenderer::TriangleSubset* own[1] = {&s};
  EXPECT_NO_THROW(r.render(meshes, std::span(&K, 1), outs, labs, ws, {}, false, own));
}

// ---------------------------------------------------------------------------------------------
// Camera tiles and resampling.

TEST(RenderCamera, TileIntrinsicsRoundTrip) {
  const Intrinsics full = full_camera();
  const CropWindow w{200.25, 100.5, 180.0, 150.0};
  const Intrinsics t = tile_intrinsics(full, w, 256, 128);
  EXPECT_EQ(t.width, 256);
  EXPECT_EQ(t.height, 128);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> U(-0.2, 0.2);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d p(U(rng), U(rng), 0.6 + U(rng));
    const Eigen::Vector2d a = full.project(p), b = t.project(p);
    // Edge coordinates map affinely: (a + 0.5 - u0) * tile_w / w = b + 0.5.
    EXPECT_NEAR((a.x() + 0.5 - w.u0) * 256 / w.w, b.x() + 0.5, 1e-9);
    EXPECT_NEAR((a.y() + 0.5 - w.v0) * 128 / w.h, b.y() + 0.5, 1e-9);
  }
  // The whole image as a window at its own size is the identity.
  const Intrinsics same = tile_intrinsics(full, {0, 0, 640, 480}, 640, 480);
  EXPECT_DOUBLE_EQ(same.cx, full.cx);
  EXPECT_DOUBLE_EQ(same.fy, full.fy);
  EXPECT_THROW(tile_intrinsics(full, {0, 0, 0, 10}, 8, 8), Error);
}

TEST(RenderCamera, CropWindowCoversTheSphere) {
  const Intrinsics full = full_camera();
  const Eigen::Vector3d c(0.1, -0.05, 0.5);
  const CropWindow w = crop_window_around(full, c, 0.12);
  EXPECT_NEAR(w.w, w.h, 1e-9);
  std::mt19937 rng(2);
  std::normal_distribution<double> N(0, 1);
  double max_u = -1e9;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d d = Eigen::Vector3d(N(rng), N(rng), N(rng)).normalized();
    const Eigen::Vector2d q = full.project(c + 0.12 * d);
    EXPECT_GE(q.x() + 0.5, w.u0 - 1e-9);
    EXPECT_LE(q.x() + 0.5, w.u0 + w.w + 1e-9);
    EXPECT_GE(q.y() + 0.5, w.v0 - 1e-9);
    EXPECT_LE(q.y() + 0.5, w.v0 + w.h + 1e-9);
    max_u = std::max(max_u, q.x() + 0.5);
  }
  EXPECT_NEAR(max_u, w.u0 + w.w, 1.0);  // tight along u (the wider extent here)
  EXPECT_THROW(crop_window_around(full, {0, 0, 0.1}, 0.2), Error);

  LabelImage mask(40, 30);
  mask.label[5 * 40 + 10] = 1;
  mask.label[14 * 40 + 29] = 3;  // bbox pixels u 10..29, v 5..14: 20 x 10
  const CropWindow m = crop_window_from_mask_bbox(mask, 0.1);
  EXPECT_NEAR(m.w, 24.0, 1e-9);
  EXPECT_NEAR(m.h, 24.0, 1e-9);
  EXPECT_NEAR(m.u0 + m.w / 2, 20.0, 1e-9);
  EXPECT_NEAR(m.v0 + m.h / 2, 10.0, 1e-9);
  EXPECT_THROW(crop_window_from_mask_bbox(LabelImage(4, 4)), Error);
}

TEST(RenderCamera, ResampleIsNearestAndKeepsSpecialValues) {
  Intrinsics full = full_camera();
  full.width = 8;
  full.height = 6;
  DepthImage img(8, 6);
  for (int v = 0; v < 6; ++v)
    for (int u = 0; u < 8; ++u) img.at(u, v) = 1.0f + u + 10 * v;
  img.at(2, 1) = 0.0f;              // missing
  img.at(3, 1) = kBackgroundDepth;  // known free space
  // 2x magnification of [-1, 4) x [0, 3), one column hanging off the left of the image.
  const CropWindow w{-1, 0, 5, 3};
  const DepthImage t = resample_to_tile(img, full, w, 10, 6);
  for (int j = 0; j < 6; ++j)
    for (int i = 0; i < 10; ++i) {
      const int su = int(std::floor((i + 0.5) * 0.5 - 1)), sv = int(std::floor((j + 0.5) * 0.5));
      const float want = su < 0 ? 0.0f : img.at(su, sv);
      EXPECT_EQ(t.at(i, j), want) << i << "," << j;
    }
  EXPECT_EQ(t.at(6, 2), 0.0f);              // source (2, 1): missing stays missing
  EXPECT_EQ(t.at(8, 2), kBackgroundDepth);  // source (3, 1)
  EXPECT_EQ(t.at(0, 0), 0.0f);              // outside the image: missing
  // Nearest neighbour never invents values.
  for (float d : t.depth)
    EXPECT_TRUE(d == 0 || d == kBackgroundDepth ||
                std::find(img.depth.begin(), img.depth.end(), d) != img.depth.end());
  LabelImage lab(8, 6);
  lab.label[1 * 8 + 3] = 5;
  const LabelImage lt = resample_to_tile(lab, full, w, 10, 6);
  EXPECT_EQ(lt.label[2 * 10 + 8], 5);
  EXPECT_EQ(lt.label[0], 0);
  EXPECT_THROW(resample_to_tile(img, full_camera(), {0, 0, 4, 3}, 8, 6), Error);
}

TEST(RenderCamera, TileRenderMatchesFullRenderThroughTheWindow) {
  // Rendering the tile directly equals rendering the full image and looking up the pixel whose
  // centre the tile pixel centre maps to, wherever the pixel centres coincide (integer scale).
  std::mt19937 rng(5);
  const Mesh m = random_scene(rng, 2, 0.5);
  const Intrinsics full = full_camera();
  const CropWindow w{256, 176, 128, 128};
  const Intrinsics tk = tile_intrinsics(full, w, 128, 128);  // scale 1: centres coincide
  const TileRenderer rf(m.T, {}, 640, 480), rt(m.T, {}, 128, 128);
  const DepthImage f = rf.render(m.V, full), t = rt.render(m.V, tk);
  const DepthImage via = resample_to_tile(f, full, w, 128, 128);
  int hit = 0, differ = 0;
  for (float z : t.depth) hit += z < kBackgroundDepth;
  ASSERT_GT(hit, int(t.depth.size()) / 10) << "the window must see the scene";
  for (size_t i = 0; i < t.depth.size(); ++i) differ += std::abs(t.depth[i] - via.depth[i]) > 1e-5;
  // Float rounding of the shifted principal point may move a snapped vertex by 1/256 pixel and
  // flip a sample that lies that close to a silhouette.
  EXPECT_LE(differ, int(t.depth.size()) / 1000);
}

}  // namespace
}  // namespace glove
