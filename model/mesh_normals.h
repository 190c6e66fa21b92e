#pragma once
// Per-vertex normals of a triangle mesh, for drawing it (report/heatmap) and for exporting it
// (io/hand_glb).
#include <Eigen/Core>

namespace glove {

// Unit area-weighted vertex normals: each vertex sums the (b − a) × (c − a) of its triangles, so
// with counter-clockwise triangles seen from outside (the template's) they point outward.
Eigen::Matrix3Xd vertex_normals(const Eigen::Matrix3Xd& vertices,
                                const Eigen::Matrix3Xi& triangles);

}  // namespace glove
