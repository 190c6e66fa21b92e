#include "render/tile_renderer.h"

#if defined(__AVX2__)
#include <immintrin.h>
#endif
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>

#include "common/error.h"
#include "common/limits.h"

namespace glove {
namespace {

// Vertex positions are snapped to 1/256 pixel so that edge functions are exact integers: the
// bottom-right rule then decides every sample on a shared edge for exactly one triangle.
constexpr int kSubBits = 8;
constexpr int kSub = 1 << kSubBits;
constexpr float kInvSub = 1.0f / kSub;
// Triangles with a vertex further than this from the tile (pixels) are dropped, which keeps
// snapped coordinates within ±2^22 and their products within int64.
constexpr float kGuardBand = 16384.0f;
// Triangles whose bounding box is under this many subpixels on both axes take the 8-wide int32
// path: every edge function value within the box plus one 8-pixel chunk stays below 2^31.
constexpr int kSmallExtent = 64 * kSub;
constexpr int kLanes = 8;
// Triangles whose pixel box fits one aligned 8-pixel chunk and this many rows (most of the hand
// mesh at tile scale) are drawn as a fixed stamp without loops: branch mispredictions on the
// row and chunk counts cost more than the extra rows. Buffers get this many spare rows below.
constexpr int kStampRows = 4;

struct alignas(16) Projected {
  std::int32_t x, y;  // snapped pixel coordinates, 1/256 pixel
  float iz;           // 1 / z; -1 marks a vertex that drops its triangles
  float pad;
};

template <typename T>
struct AlignedBuffer {
  std::vector<T> storage;
  T* data = nullptr;
  // offset (bytes, a multiple of 64) shifts the start so that two buffers indexed alike do not
  // sit a multiple of 4 KiB apart (4K aliasing stalls loads behind unrelated stores).
  void resize(size_t n, size_t offset = 0) {
    storage.assign(n + (64 + offset) / sizeof(T), T{});
    auto p = reinterpret_cast<std::uintptr_t>(storage.data());
    data = reinterpret_cast<T*>(((p + 63) & ~std::uintptr_t(63)) + offset);
  }
};

}  // namespace

// One thread's scratch. The 1/z buffer holds 0 where nothing has been drawn (so clearing is a
// memset and the depth test is a single compare); rows are padded so an 8-wide chunk that starts
// at an aligned column inside the tile never leaves its row.
struct TileRenderer::Workspace::Thread {
  int width = 0, height = 0, stride = 0;
  std::vector<Projected> projected;
  AlignedBuffer<float> inv_depth;     // stride x height, 0 outside the dirty rectangle
  AlignedBuffer<std::int32_t> label;  // stride x height, meaningful where inv_depth > 0
  bool has_label = false;
  // Pixels the last tile drew into (inclusive; empty when u1 < u0).
  int u0 = 0, u1 = -1, v0 = 0, v1 = -1;

  void ensure(int w, int h, int num_vertices, bool labels) {
    if (int(projected.size()) < num_vertices) projected.resize(num_vertices);
    if (w != width || h != height) {
      width = w;
      height = h;
      stride = (w + kLanes - 1) / kLanes * kLanes + kLanes;
      inv_depth.resize(size_t(stride) * (h + kStampRows));
      label.storage.clear();
      has_label = false;
      u0 = 0, u1 = -1, v0 = 0, v1 = -1;
    }
    if (labels && !has_label) {
      label.resize(size_t(stride) * (h + kStampRows), 2048 + 64);
      has_label = true;
    }
  }
};

TileRenderer::Workspace::Workspace() = default;
TileRenderer::Workspace::HitBounds TileRenderer::Workspace::last_hit_bounds() const {
  if (threads_.empty() || !threads_[0]) return {};
  const Thread& t = *threads_[0];
  return {t.u0, t.u1, t.v0, t.v1};
}
TileRenderer::Workspace::~Workspace() = default;
TileRenderer::Workspace::Workspace(Workspace&&) noexcept = default;
TileRenderer::Workspace& TileRenderer::Workspace::operator=(Workspace&&) noexcept = default;

namespace {

using Thread = TileRenderer::Workspace::Thread;

inline void project_vertex(const float* p, float fx, float fy, float cx, float cy, float near,
                           float guard, Projected& out) {
  const float x = p[0], y = p[1], z = p[2];
  const float iz = 1.0f / z;
  const float sx = fx * x * iz + cx;
  const float sy = fy * y * iz + cy;
  // Written branch-free (NaN-safe comparisons) so the loop vectorizes.
  const bool ok = z >= near && std::fabs(sx) < guard && std::fabs(sy) < guard;
  out.x = ok ? int(std::nearbyint(sx)) : 0;
  out.y = ok ? int(std::nearbyint(sy)) : 0;
  out.iz = ok ? iz : -1.0f;
}

// Projects vertices 0..n-1, or only those listed in `only` when it is not null.
void project(const float* xyz, int n, const std::vector<std::int32_t>* only, const Intrinsics& cam,
             float near, Projected* out) {
  const float fx = float(cam.fx * kSub), fy = float(cam.fy * kSub);
  const float cx = float(cam.cx * kSub), cy = float(cam.cy * kSub);
  const float guard = kGuardBand * kSub;
  if (only) {
    for (const std::int32_t i : *only)
      project_vertex(xyz + 3 * size_t(i), fx, fy, cx, cy, near, guard, out[i]);
    return;
  }
  for (int i = 0; i < n; ++i)
    project_vertex(xyz + 3 * size_t(i), fx, fy, cx, cy, near, guard, out[i]);
}

inline int min3(int a, int b, int c) { return std::min(a, std::min(b, c)); }
inline int max3(int a, int b, int c) { return std::max(a, std::max(b, c)); }
// Floor division by kSub for possibly negative values (arithmetic shift).
inline int floor_sub(int a) { return a >> kSubBits; }
inline int ceil_sub(int a) { return -((-a) >> kSubBits); }

// Bottom-right rule as a tie-break: a sample exactly on edge a -> b (positive area in the y-down
// image) counts when the sample nudged by (-e, -e^2), up and to the left, would be inside:
// E(p - (e, e^2)) = dy e - dx e^2 > 0, i.e. dy > 0, or dy == 0 and dx < 0. The triangle then lies
// above or left of the edge, so the edge is a bottom or right one (in a y-up frame: the top-left
// rule). The two triangles sharing an edge see it with opposite directions, so exactly one of
// them takes the sample. Kept rather than switched to the y-down top-left rule: the calibration's
// figures (docs/benchmarks.md) were measured with it, and switching moves each of them by noise.
inline int edge_bias(int dx, int dy) { return (dy > 0 || (dy == 0 && dx < 0)) ? 0 : -1; }

template <bool kLabels>
void render_tile(const std::int32_t* tris, const std::int32_t* tri_labels, int num_tris,
                 int num_vertices, const std::vector<std::int32_t>* used_vertices, float near,
                 const float* xyz, const Intrinsics& cam, Thread& s, float* depth_out,
                 std::uint8_t* label_out, bool hit_bounds_only) {
  const int W = s.width, H = s.height, stride = s.stride;
  Projected* pv = s.projected.data();
  project(xyz, num_vertices, used_vertices, cam, near, pv);

  float* zbuf = s.inv_depth.data;
  std::int32_t* lbuf = kLabels ? s.label.data : nullptr;
  int du0 = W, du1 = -1, dv0 = H, dv1 = -1;

#if defined(__AVX2__)
  const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256 iota_f = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7);
#endif

  for (int t = 0; t < num_tris; ++t) {
    const Projected& p0 = pv[tris[3 * t]];
    Projected p1 = pv[tris[3 * t + 1]];
    Projected p2 = pv[tris[3 * t + 2]];
    if (!(p0.iz > 0 && p1.iz > 0 && p2.iz > 0)) continue;  // near plane or guard band
    // Screen-space signed area: for z > 0 and fx, fy > 0 its sign is that of dot(n, v0), so
    // front faces (dot < 0) have negative area here.
    const std::int64_t area_neg =
        std::int64_t(p1.x - p0.x) * (p2.y - p0.y) - std::int64_t(p2.x - p0.x) * (p1.y - p0.y);
    if (area_neg >= 0) continue;  // back face or degenerate
    const int minx = min3(p0.x, p1.x, p2.x), maxx = max3(p0.x, p1.x, p2.x);
    const int miny = min3(p0.y, p1.y, p2.y), maxy = max3(p0.y, p1.y, p2.y);
    const int u_lo = std::max(ceil_sub(minx), 0), u_hi = std::min(floor_sub(maxx), W - 1);
    const int v_lo = std::max(ceil_sub(miny), 0), v_hi = std::min(floor_sub(maxy), H - 1);
    if (u_lo > u_hi || v_lo > v_hi) continue;  // covers no pixel centre of the tile
    std::swap(p1, p2);                         // positive area from here on
    const std::int64_t area = -area_neg;

    // 1/z = base + a u + b v over the (snapped) triangle: affine in screen space.
    const float dx1 = (p1.x - p0.x) * kInvSub, dy1 = (p1.y - p0.y) * kInvSub;
    const float dx2 = (p2.x - p0.x) * kInvSub, dy2 = (p2.y - p0.y) * kInvSub;
    const float inv_area = float(double(kSub) * kSub / double(area));
    const float d1 = p1.iz - p0.iz, d2 = p2.iz - p0.iz;
    const float a = (d1 * dy2 - d2 * dy1) * inv_area;
    const float b = (d2 * dx1 - d1 * dx2) * inv_area;
    const float base = p0.iz - a * (p0.x * kInvSub) - b * (p0.y * kInvSub);
    // Clamping to the vertex range keeps slivers (huge gradients) from producing wild depths.
    const float iz_lo = std::min(p0.iz, std::min(p1.iz, p2.iz));
    const float iz_hi = std::max(p0.iz, std::max(p1.iz, p2.iz));

    du0 = std::min(du0, u_lo), du1 = std::max(du1, u_hi);
    dv0 = std::min(dv0, v_lo), dv1 = std::max(dv1, v_hi);
    const std::int32_t label = kLabels ? tri_labels[t] : 0;

    // Edge k is opposite vertex k: 1 -> 2, 2 -> 0, 0 -> 1.
    const int ex[3] = {p1.x, p2.x, p0.x}, ey[3] = {p1.y, p2.y, p0.y};
    const int fx[3] = {p2.x, p0.x, p1.x}, fy[3] = {p2.y, p0.y, p1.y};

#if defined(__AVX2__)
    // Small triangles (nearly all of them): 8 pixels at a time with AVX2.
    if (maxx - minx < kSmallExtent && maxy - miny < kSmallExtent) {
      const int ua = u_lo & ~(kLanes - 1);
      std::int32_t row_e[3], step_v[3];
      __m256i lane_e[3], step_chunk[3];
      for (int k = 0; k < 3; ++k) {
        const int dx = fx[k] - ex[k], dy = fy[k] - ey[k];
        // E(p) = dx (py - ay) - dy (px - ax), at the first chunk's first sample.
        row_e[k] = dx * (v_lo * kSub - ey[k]) - dy * (ua * kSub - ex[k]) + edge_bias(dx, dy);
        step_v[k] = dx * kSub;
        const __m256i step_u = _mm256_set1_epi32(-dy * kSub);
        lane_e[k] = _mm256_mullo_epi32(step_u, iota);
        step_chunk[k] = _mm256_slli_epi32(step_u, 3);
      }
      const __m256 lane_z = _mm256_mul_ps(_mm256_set1_ps(a), iota_f);
      const __m256 chunk_z = _mm256_set1_ps(a * kLanes);
      const __m256 lo = _mm256_set1_ps(iz_lo), hi = _mm256_set1_ps(iz_hi);
      const __m256i lab = _mm256_set1_epi32(label);
      // One chunk: test the edges, the depth against the buffer, write the winners.
      auto chunk = [&](float* zp, std::int32_t* lp, __m256i e0, __m256i e1, __m256i e2, __m256 z) {
        // Sign bit set where any edge function is negative: outside.
        const __m256i out = _mm256_or_si256(e0, _mm256_or_si256(e1, e2));
        const __m256 zc = _mm256_min_ps(_mm256_max_ps(z, lo), hi);
        const __m256 old = _mm256_load_ps(zp);
        const __m256 win =
            _mm256_andnot_ps(_mm256_castsi256_ps(out), _mm256_cmp_ps(zc, old, _CMP_GT_OQ));
        _mm256_store_ps(zp, _mm256_blendv_ps(old, zc, win));
        if constexpr (kLabels) {
          const __m256 old_l = _mm256_load_ps(reinterpret_cast<const float*>(lp));
          _mm256_store_ps(reinterpret_cast<float*>(lp),
                          _mm256_blendv_ps(old_l, _mm256_castsi256_ps(lab), win));
        }
      };
      float zrow = base + a * ua + b * v_lo;
      __m256i e0 = _mm256_add_epi32(_mm256_set1_epi32(row_e[0]), lane_e[0]);
      __m256i e1 = _mm256_add_epi32(_mm256_set1_epi32(row_e[1]), lane_e[1]);
      __m256i e2 = _mm256_add_epi32(_mm256_set1_epi32(row_e[2]), lane_e[2]);
      __m256 z = _mm256_add_ps(_mm256_set1_ps(zrow), lane_z);
      float* zp = zbuf + size_t(v_lo) * stride + ua;
      std::int32_t* lp = kLabels ? lbuf + size_t(v_lo) * stride + ua : nullptr;
      if (v_hi - v_lo < kStampRows && u_hi - ua < kLanes) {
        // Rows past v_hi hold no sample inside the triangle: they are rewritten unchanged (or,
        // below the tile, land in the spare rows).
        const __m256i sv0 = _mm256_set1_epi32(step_v[0]), sv1 = _mm256_set1_epi32(step_v[1]);
        const __m256i sv2 = _mm256_set1_epi32(step_v[2]);
        const __m256 sz = _mm256_set1_ps(b);
#pragma GCC unroll 4
        for (int r = 0; r < kStampRows; ++r) {
          chunk(zp, lp, e0, e1, e2, z);
          e0 = _mm256_add_epi32(e0, sv0);
          e1 = _mm256_add_epi32(e1, sv1);
          e2 = _mm256_add_epi32(e2, sv2);
          z = _mm256_add_ps(z, sz);
          zp += stride;
          if constexpr (kLabels) lp += stride;
        }
        continue;
      }
      const int chunks = ((u_hi - ua) >> 3) + 1;
      for (int v = v_lo; v <= v_hi; ++v) {
        __m256i c0 = e0, c1 = e1, c2 = e2;
        __m256 cz = z;
        for (int c = 0; c < chunks; ++c) {
          chunk(zp + c * kLanes, kLabels ? lp + c * kLanes : nullptr, c0, c1, c2, cz);
          c0 = _mm256_add_epi32(c0, step_chunk[0]);
          c1 = _mm256_add_epi32(c1, step_chunk[1]);
          c2 = _mm256_add_epi32(c2, step_chunk[2]);
          cz = _mm256_add_ps(cz, chunk_z);
        }
        e0 = _mm256_add_epi32(e0, _mm256_set1_epi32(step_v[0]));
        e1 = _mm256_add_epi32(e1, _mm256_set1_epi32(step_v[1]));
        e2 = _mm256_add_epi32(e2, _mm256_set1_epi32(step_v[2]));
        z = _mm256_add_ps(z, _mm256_set1_ps(b));
        zp += stride;
        if constexpr (kLabels) lp += stride;
      }
    } else
#endif
    {
      // Large triangles, and every triangle on CPUs without AVX2: scalar, 64-bit edge functions.
      std::int64_t row_e[3], step_u[3], step_v[3];
      for (int k = 0; k < 3; ++k) {
        const std::int64_t dx = fx[k] - ex[k], dy = fy[k] - ey[k];
        row_e[k] = dx * (std::int64_t(v_lo) * kSub - ey[k]) -
                   dy * (std::int64_t(u_lo) * kSub - ex[k]) + edge_bias(int(dx), int(dy));
        step_u[k] = -dy * kSub;
        step_v[k] = dx * kSub;
      }
      for (int v = v_lo; v <= v_hi; ++v) {
        float* zp = zbuf + size_t(v) * stride;
        std::int64_t e0 = row_e[0], e1 = row_e[1], e2 = row_e[2];
        for (int u = u_lo; u <= u_hi; ++u) {
          if ((e0 | e1 | e2) >= 0) {
            const float z = std::min(std::max(base + a * u + b * v, iz_lo), iz_hi);
            if (z > zp[u]) {
              zp[u] = z;
              if constexpr (kLabels) lbuf[size_t(v) * stride + u] = label;
            }
          }
          e0 += step_u[0], e1 += step_u[1], e2 += step_u[2];
        }
        for (int k = 0; k < 3; ++k) row_e[k] += step_v[k];
      }
    }
  }

  // Resolve 1/z to depth and clear what was drawn, so the buffer is all 0 for the next tile.
  // hit_bounds_only: the caller reads only inside the hit rectangle, so the background outside
  // it is not written (a full 256 x 256 fill is a large share of a small hand's render cost).
  for (int v = hit_bounds_only ? dv0 : 0; v < (hit_bounds_only ? dv1 + 1 : H); ++v) {
    float* out = depth_out + size_t(v) * W;
    std::uint8_t* lout = kLabels ? label_out + size_t(v) * W : nullptr;
    if (v < dv0 || v > dv1) {
      std::fill(out, out + W, kBackgroundDepth);
      if constexpr (kLabels) std::memset(lout, 0, W);
      continue;
    }
    if (!hit_bounds_only) {
      std::fill(out, out + du0, kBackgroundDepth);
      std::fill(out + du1 + 1, out + W, kBackgroundDepth);
    }
    float* zp = zbuf + size_t(v) * stride;
    int u = du0;
#if defined(__AVX2__)
    // Eight pixels a divide: the scalar loop, a divide and a branch per pixel, was a seventh of
    // the render (GCC does not vectorize a conditional division). Pixels nothing was drawn into
    // are divided by 1 and then replaced; a drawn one's 1/iz is the same correctly rounded
    // quotient as the scalar one's.
    const __m256 one = _mm256_set1_ps(1.0f), none = _mm256_setzero_ps();
    const __m256 background = _mm256_set1_ps(kBackgroundDepth);
    for (; u + kLanes <= du1 + 1; u += kLanes) {
      const __m256 iz = _mm256_loadu_ps(zp + u);
      const __m256 hit = _mm256_cmp_ps(iz, none, _CMP_GT_OQ);
      const __m256 depth = _mm256_div_ps(one, _mm256_blendv_ps(one, iz, hit));
      _mm256_storeu_ps(out + u, _mm256_blendv_ps(background, depth, hit));
    }
#endif
    for (; u <= du1; ++u) {
      const float iz = zp[u];
      out[u] = iz > 0 ? 1.0f / iz : kBackgroundDepth;
    }
    if constexpr (kLabels) {
      if (!hit_bounds_only) {
        std::memset(lout, 0, du0);
        std::memset(lout + du1 + 1, 0, W - du1 - 1);
      }
      const std::int32_t* lp = lbuf + size_t(v) * stride;
      for (int u = du0; u <= du1; ++u) lout[u] = zp[u] > 0 ? std::uint8_t(lp[u]) : 0;
    }
    std::fill(zp + du0, zp + du1 + 1, 0.0f);
  }
  // Chunks may also have written the row padding; it is never read as a pixel, so it may stay.
  s.u0 = du0, s.u1 = du1, s.v0 = dv0, s.v1 = dv1;
}

}  // namespace

TileRenderer::TileRenderer(const Eigen::Matrix3Xi& triangles,
                           std::vector<std::uint8_t> triangle_labels, int tile_width,
                           int tile_height, float near_m)
    : width_(tile_width), height_(tile_height), near_(near_m) {
  if (tile_width <= 0 || tile_height <= 0 || tile_width > kMaxImageSide ||
      tile_height > kMaxImageSide)
    throw Error("TileRenderer", "tile size " + std::to_string(tile_width) + "x" +
                                    std::to_string(tile_height) + " is not in 1.." +
                                    std::to_string(kMaxImageSide));
  if (!(near_m > 0)) throw Error("TileRenderer", "near plane must be positive");
  if (!triangle_labels.empty() && triangle_labels.size() != size_t(triangles.cols()))
    throw Error("TileRenderer", std::to_string(triangle_labels.size()) + " labels for " +
                                    std::to_string(triangles.cols()) + " triangles");
  tris_.resize(size_t(triangles.cols()) * 3);
  for (Eigen::Index t = 0; t < triangles.cols(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int i = triangles(k, t);
      if (i < 0)
        throw Error("TileRenderer", "negative vertex index in triangle " + std::to_string(t));
      tris_[3 * t + k] = i;
      num_vertices_ = std::max(num_vertices_, i + 1);
    }
  labels_.assign(triangle_labels.begin(), triangle_labels.end());
}

TileRenderer::TriangleSubset TileRenderer::subset(std::span<const int> triangle_indices) const {
  TriangleSubset sub;
  std::vector<bool> used(num_vertices_, false);
  for (const int t : triangle_indices) {
    if (t < 0 || t >= num_triangles())
      throw Error("TileRenderer", "subset names triangle " + std::to_string(t) + " of " +
                                      std::to_string(num_triangles()));
    for (int k = 0; k < 3; ++k) {
      const std::int32_t v = tris_[3 * size_t(t) + k];
      sub.tris_.push_back(v);
      used[v] = true;
    }
    if (!labels_.empty()) sub.labels_.push_back(labels_[t]);
  }
  for (int v = 0; v < num_vertices_; ++v)
    if (used[v]) sub.vertices_.push_back(v);
  sub.num_vertices_ = num_vertices_;
  return sub;
}

void TileRenderer::check(std::span<const float* const> vertices, std::span<const Intrinsics> cams,
                         std::span<float* const> depth_out,
                         std::span<std::uint8_t* const> labels_out) const {
  const size_t n = vertices.size();
  if (depth_out.size() != n)
    throw Error("TileRenderer", std::to_string(n) + " meshes but " +
                                    std::to_string(depth_out.size()) + " depth outputs");
  if (!labels_out.empty() && labels_out.size() != n)
    throw Error("TileRenderer", std::to_string(n) + " meshes but " +
                                    std::to_string(labels_out.size()) + " label outputs");
  if (!labels_out.empty() && labels_.empty())
    throw Error("TileRenderer", "label render asked of a renderer without triangle labels");
  if (n > 0 && cams.size() != 1 && cams.size() != n)
    throw Error("TileRenderer", std::to_string(cams.size()) + " cameras for " + std::to_string(n) +
                                    " meshes (need 1 or one each)");
  for (const Intrinsics& c : cams) {
    if (c.width != width_ || c.height != height_)
      throw Error("TileRenderer", "camera is " + std::to_string(c.width) + "x" +
                                      std::to_string(c.height) + " but tiles are " +
                                      std::to_string(width_) + "x" + std::to_string(height_));
    if (!(c.fx > 0 && c.fy > 0 && std::isfinite(c.cx) && std::isfinite(c.cy)))
      throw Error("TileRenderer", "camera needs positive focal lengths");
  }
  // A renderer without triangles reads no vertex: its meshes may be empty (null data()).
  for (size_t i = 0; i < n; ++i) {
    const char* null = !vertices[i] && num_vertices_ > 0       ? "vertex buffer"
                       : !depth_out[i]                         ? "depth output"
                       : !labels_out.empty() && !labels_out[i] ? "label output"
                                                               : nullptr;
    if (null)
      throw Error("TileRenderer", "the " + std::string(null) + " of tile " + std::to_string(i) +
                                      " of " + std::to_string(n) + " is a null pointer");
  }
}

void TileRenderer::render(std::span<const float* const> vertices, std::span<const Intrinsics> cams,
                          std::span<float* const> depth_out,
                          std::span<std::uint8_t* const> labels_out, Workspace& ws,
                          std::span<Workspace::HitBounds> bounds_out, bool hit_bounds_only,
                          std::span<const TriangleSubset* const> subsets,
                          const std::function<void(int)>& after_tile) const {
  check(vertices, cams, depth_out, labels_out);
  if (!bounds_out.empty() && bounds_out.size() != vertices.size())
    throw Error("TileRenderer", "need one bounds entry per tile");
  if (!subsets.empty() && subsets.size() != vertices.size())
    throw Error("TileRenderer", "need one subset entry (or nullptr) per tile");
  // A subset indexes its renderer's vertices and labels: another renderer's would read or write
  // past this one's buffers.
  for (const TriangleSubset* sub : subsets)
    if (sub && (sub->num_vertices_ != num_vertices_ ||
                (!labels_out.empty() && sub->labels_.size() != size_t(sub->num_triangles()))))
      throw Error("TileRenderer", "a triangle subset made by a renderer of another mesh" +
                                      std::string(labels_out.empty() ? "" : " or without labels"));
  if (hit_bounds_only && bounds_out.empty())
    throw Error("TileRenderer", "hit_bounds_only needs bounds_out to tell the caller where");
  const int n = int(vertices.size());
  if (n == 0) return;
  const bool labels = !labels_out.empty();
  const int threads = std::max(1, std::min(omp_get_max_threads(), n));
  if (int(ws.threads_.size()) < threads) ws.threads_.resize(threads);
  std::exception_ptr failure;  // the first exception caught: none may leave the parallel loop
#pragma omp parallel for schedule(dynamic) num_threads(threads)
  for (int i = 0; i < n; ++i) {
    try {
      auto& slot = ws.threads_[omp_get_thread_num()];
      if (!slot) slot = std::make_unique<Workspace::Thread>();  // first use only
      slot->ensure(width_, height_, num_vertices_, labels);
      const Intrinsics& cam = cams.size() == 1 ? cams[0] : cams[i];
      const TriangleSubset* sub = subsets.empty() ? nullptr : subsets[i];
      const std::int32_t* tris = sub ? sub->tris_.data() : tris_.data();
      const std::int32_t* tri_labels = sub ? sub->labels_.data() : labels_.data();
      const int num_tris = sub ? sub->num_triangles() : num_triangles();
      const std::vector<std::int32_t>* used = sub ? &sub->vertices_ : nullptr;
      if (labels)
        render_tile<true>(tris, tri_labels, num_tris, num_vertices_, used, near_, vertices[i], cam,
                          *slot, depth_out[i], labels_out[i], hit_bounds_only);
      else
        render_tile<false>(tris, nullptr, num_tris, num_vertices_, used, near_, vertices[i], cam,
                           *slot, depth_out[i], nullptr, hit_bounds_only);
      if (!bounds_out.empty()) bounds_out[i] = {slot->u0, slot->u1, slot->v0, slot->v1};
      if (after_tile) after_tile(i);
    } catch (...) {  // after_tile's, or a workspace allocation's
#pragma omp critical(glove_tile_renderer_failure)
      if (!failure) failure = std::current_exception();
    }
  }
  if (failure) std::rethrow_exception(failure);
}

void TileRenderer::render(std::span<const float* const> vertices, std::span<const Intrinsics> cams,
                          std::span<float* const> depth_out,
                          std::span<std::uint8_t* const> labels_out) const {
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (lock.owns_lock()) {
    render(vertices, cams, depth_out, labels_out, workspace_);
  } else {
    Workspace local;  // another thread holds the shared one
    render(vertices, cams, depth_out, labels_out, local);
  }
}

DepthImage TileRenderer::render(const float* vertices, const Intrinsics& cam) const {
  DepthImage out(width_, height_);
  const float* v[1] = {vertices};
  float* d[1] = {out.depth.data()};
  render(v, std::span<const Intrinsics>(&cam, 1), d);
  return out;
}

DepthImage TileRenderer::render(const Eigen::Matrix3Xf& vertices, const Intrinsics& cam) const {
  if (vertices.cols() < num_vertices_)
    throw Error("TileRenderer", std::to_string(vertices.cols()) + " vertices, need " +
                                    std::to_string(num_vertices_));
  return render(vertices.data(), cam);
}

LabelImage TileRenderer::render_labels(const Eigen::Matrix3Xf& vertices, const Intrinsics& cam,
                                       DepthImage* depth) const {
  if (vertices.cols() < num_vertices_)
    throw Error("TileRenderer", std::to_string(vertices.cols()) + " vertices, need " +
                                    std::to_string(num_vertices_));
  LabelImage labels(width_, height_);
  DepthImage local;
  DepthImage& d = depth ? *depth : local;
  d = DepthImage(width_, height_);
  const float* v[1] = {vertices.data()};
  float* dp[1] = {d.depth.data()};
  std::uint8_t* lp[1] = {labels.label.data()};
  render(v, std::span<const Intrinsics>(&cam, 1), dp, lp);
  return labels;
}

std::vector<DepthImage> TileRenderer::render(std::span<const Eigen::Matrix3Xf> vertices,
                                             std::span<const Intrinsics> cams) const {
  std::vector<DepthImage> out(vertices.size(), DepthImage(width_, height_));
  std::vector<const float*> v(vertices.size());
  std::vector<float*> d(vertices.size());
  for (size_t i = 0; i < vertices.size(); ++i) {
    if (vertices[i].cols() < num_vertices_)
      throw Error("TileRenderer", std::to_string(vertices[i].cols()) + " vertices, need " +
                                      std::to_string(num_vertices_));
    v[i] = vertices[i].data();
    d[i] = out[i].depth.data();
  }
  render(v, cams, d);
  return out;
}

LabelImage coverage_mask(const DepthImage& rendered) {
  LabelImage m(rendered.width, rendered.height);
  for (size_t i = 0; i < rendered.depth.size(); ++i)
    m.label[i] = rendered.depth[i] < kBackgroundDepth ? 1 : 0;
  return m;
}

}  // namespace glove
