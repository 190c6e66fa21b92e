#include "model/mesh_normals.h"

#include <Eigen/Geometry>

namespace glove {

Eigen::Matrix3Xd vertex_normals(const Eigen::Matrix3Xd& vertices,
                                const Eigen::Matrix3Xi& triangles) {
  Eigen::Matrix3Xd n = Eigen::Matrix3Xd::Zero(3, vertices.cols());
  for (int t = 0; t < triangles.cols(); ++t) {
    const Eigen::Vector3d a = vertices.col(triangles(0, t)), b = vertices.col(triangles(1, t)),
                          c = vertices.col(triangles(2, t));
    const Eigen::Vector3d area2 = (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) n.col(triangles(k, t)) += area2;
  }
  n.colwise().normalize();
  return n;
}

}  // namespace glove
