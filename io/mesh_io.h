#pragma once
// Triangle meshes to PLY (ASCII, optional per-vertex RGB) and Wavefront OBJ, for viewing the
// fitted hand in MeshLab/Blender. Vertices in metres, as in the model. Writes are atomic.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace glove {

// `rgb` is empty or 3 bytes per vertex. `corner_uv` is empty or one UV per triangle corner, as
// for write_obj; each face then carries them as a `texcoord` list of 6 floats (MeshLab's
// convention, v up as in OBJ), so the vertices stay the model's. Throws glove::Error(path, ...) on
// a triangle index out of range, a colour array of the wrong size, texture coordinates that are
// not 3 per triangle or not finite, or a failed write.
void write_ply(const std::string& path, const Eigen::Matrix3Xd& vertices,
               const Eigen::Matrix3Xi& triangles, std::span<const std::uint8_t> rgb = {},
               const Eigen::Matrix2Xd& corner_uv = {});
void write_ply(const std::string& path, const Eigen::Matrix3Xf& vertices,
               const Eigen::Matrix3Xi& triangles, std::span<const std::uint8_t> rgb = {},
               const Eigen::Matrix2Xd& corner_uv = {});
// With `corner_uv` (glTF's convention, v down from the image's top; column 3t + k is corner k
// of triangle t, as HandModel::corner_uv() holds them), each distinct UV is one `vt u 1-v` line
// (OBJ's v points up) and faces are `f v/vt ...`. Throws glove::Error(path, ...) also for a
// corner_uv that is not 3 columns per triangle or not finite.
void write_obj(const std::string& path, const Eigen::Matrix3Xd& vertices,
               const Eigen::Matrix3Xi& triangles, const Eigen::Matrix2Xd& corner_uv = {});
void write_obj(const std::string& path, const Eigen::Matrix3Xf& vertices,
               const Eigen::Matrix3Xi& triangles, const Eigen::Matrix2Xd& corner_uv = {});

// Reads back the ASCII PLY files write_ply makes (vertex x y z [red green blue], triangle faces
// [with texcoord]); not a general PLY reader.
struct PlyMesh {
  Eigen::Matrix3Xd vertices;
  Eigen::Matrix3Xi triangles;
  std::vector<std::uint8_t> rgb;  // empty or 3 per vertex
  Eigen::Matrix2Xd corner_uv;     // empty or 3 per triangle, glTF's convention (v down)
};
PlyMesh read_ply(const std::string& path);

}  // namespace glove
