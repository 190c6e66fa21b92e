#pragma once
// CPU z-buffer rasterizer for the golden energy: renders many posed meshes into small depth tiles
// (256 x 256 by default) in one call, in parallel over tiles. See docs/render.md for the rules:
// samples at integer pixel centres, bottom-right fill rule on 1/256-pixel fixed point, perspective-
// correct depth (1/z interpolated in screen space), back faces and triangles with a vertex nearer
// than `near_m` dropped, kBackgroundDepth where nothing is hit.
#include <cstdint>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "render/camera.h"
#include "render/depth_image.h"

namespace glove {

class TileRenderer {
 public:
  // Per-thread buffers (projected vertices, a padded 1/z buffer, a label buffer). A workspace
  // serves one render call at a time; give each concurrent caller its own.
  class Workspace {
   public:
    Workspace();
    ~Workspace();
    Workspace(Workspace&&) noexcept;
    Workspace& operator=(Workspace&&) noexcept;
    struct Thread;  // defined in tile_renderer.cpp

    // Pixel rectangle (inclusive) that the last tile drawn with this workspace may have hit;
    // every pixel outside it is kBackgroundDepth. Meaningful after a single-tile render call.
    // Empty (u1 < u0) when nothing was drawn.
    struct HitBounds {
      int u0 = 0, u1 = -1, v0 = 0, v1 = -1;
      bool empty() const { return u1 < u0 || v1 < v0; }
    };
    HitBounds last_hit_bounds() const;

   private:
    friend class TileRenderer;
    std::vector<std::unique_ptr<Thread>> threads_;
  };

  // Some of the renderer's triangles, which a tile may draw instead of all of them: for example the
  // part of the mesh one pose parameter moves, drawn over a render of the rest (a depth render of
  // A ∪ B is the per-pixel minimum of the renders of A and B, bit for bit). Made by subset().
  class TriangleSubset {
   public:
    int num_triangles() const { return int(tris_.size() / 3); }

   private:
    friend class TileRenderer;
    std::vector<std::int32_t> tris_;      // 3 per triangle
    std::vector<std::int32_t> labels_;    // per triangle, when the renderer has labels
    std::vector<std::int32_t> vertices_;  // the vertices these triangles use (projected alone)
    int num_vertices_ = 0;  // of the renderer that made it: render() refuses a subset of another
                            // mesh size, or one without labels in a label render
  };

  // triangles: 3 x T vertex indices, counter-clockwise seen from outside. triangle_labels: empty
  // or one HandPart value per triangle, written by label renders. Throws glove::Error.
  explicit TileRenderer(const Eigen::Matrix3Xi& triangles,
                        std::vector<std::uint8_t> triangle_labels = {}, int tile_width = 256,
                        int tile_height = 256, float near_m = 0.01f);

  int tile_width() const { return width_; }
  int tile_height() const { return height_; }
  int num_triangles() const { return int(tris_.size() / 3); }
  // Vertices each mesh must have: 1 + the largest index in the triangles.
  int num_vertices() const { return num_vertices_; }
  float near_plane() const { return near_; }
  bool has_labels() const { return !labels_.empty(); }
  // The subset of triangles with these indices (into the constructor's triangles, each in
  // 0..num_triangles()-1; order kept). Throws glove::Error for an index out of range.
  TriangleSubset subset(std::span<const int> triangle_indices) const;

  // Renders N meshes into N tiles. vertices[i]: 3 x num_vertices() floats, column-major xyz in
  // camera coordinates (metres). cams: one shared camera or one per mesh, each tile-sized.
  // depth_out[i]: width x height floats, row-major, metres along the optical axis or
  // kBackgroundDepth. labels_out: empty, or N row-major uint8 buffers of triangle labels (0 where
  // nothing is hit; needs triangle labels). Allocates only on a workspace's first use.
  // Thread-safe: the overload without a workspace uses an internal one behind a mutex (a
  // concurrent caller that finds it busy uses a temporary one).
  void render(std::span<const float* const> vertices, std::span<const Intrinsics> cams,
              std::span<float* const> depth_out,
              std::span<std::uint8_t* const> labels_out = {}) const;
  // bounds_out: empty, or N rectangles receiving each tile's hit bounds (see HitBounds).
  // hit_bounds_only (needs bounds_out): write depth and labels only inside each tile's hit
  // rectangle; outside it the buffers keep whatever they held and mean kBackgroundDepth.
  // subsets: empty, or one entry per tile: the triangles that tile draws (nullptr: all). Meshes
  // still have num_vertices() vertices; only those a subset uses are read.
  // after_tile: empty, or called with i on the thread that drew tile i, right after it (and its
  // bounds) are written: work on the tile there finds it in cache, where after the whole batch
  // it would be read back from memory. Calls for different tiles run concurrently. An exception
  // it throws stops no other tile; once all tiles are drawn one of them (the first caught, which
  // depends on the threads' timing when several throw) is rethrown.
  void render(std::span<const float* const> vertices, std::span<const Intrinsics> cams,
              std::span<float* const> depth_out, std::span<std::uint8_t* const> labels_out,
              Workspace& ws, std::span<Workspace::HitBounds> bounds_out = {},
              bool hit_bounds_only = false, std::span<const TriangleSubset* const> subsets = {},
              const std::function<void(int)>& after_tile = {}) const;

  // Convenience: one mesh, freshly allocated results.
  DepthImage render(const Eigen::Matrix3Xf& vertices, const Intrinsics& cam) const;
  DepthImage render(const float* vertices, const Intrinsics& cam) const;
  LabelImage render_labels(const Eigen::Matrix3Xf& vertices, const Intrinsics& cam,
                           DepthImage* depth = nullptr) const;
  // Convenience: N meshes with one camera each (or one shared camera).
  std::vector<DepthImage> render(std::span<const Eigen::Matrix3Xf> vertices,
                                 std::span<const Intrinsics> cams) const;

 private:
  void check(std::span<const float* const> vertices, std::span<const Intrinsics> cams,
             std::span<float* const> depth_out, std::span<std::uint8_t* const> labels_out) const;

  std::vector<std::int32_t> tris_;    // 3 T indices
  std::vector<std::int32_t> labels_;  // T labels (int32: written straight into the label buffer)
  int num_vertices_ = 0;
  int width_ = 0, height_ = 0;
  float near_ = 0.01f;
  mutable std::mutex mutex_;  // guards workspace_
  mutable Workspace workspace_;
};

// 1 where a rendered tile hits the model (depth < kBackgroundDepth), else 0.
LabelImage coverage_mask(const DepthImage& rendered);

}  // namespace glove
