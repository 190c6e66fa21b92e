#include "io/mesh_io.h"

#include <charconv>
#include <map>
#include <sstream>
#include <utility>
#include <vector>

#include "common/error.h"
#include "io/file.h"

namespace glove {
namespace {

template <typename T>
void append_number(std::string& s, T x) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, x);  // shortest round-trip text
  s.append(buf, res.ptr);
}

void check_mesh(const std::string& path, Eigen::Index num_vertices,
                const Eigen::Matrix3Xi& triangles, size_t rgb_size) {
  if (rgb_size != 0 && rgb_size != size_t(3 * num_vertices))
    throw Error(path, "colour array has " + std::to_string(rgb_size) + " bytes, expected 3 x " +
                          std::to_string(num_vertices) + " vertices");
  for (Eigen::Index t = 0; t < triangles.cols(); ++t)
    for (int k = 0; k < 3; ++k)
      if (triangles(k, t) < 0 || triangles(k, t) >= num_vertices)
        throw Error(path, "triangle " + std::to_string(t) + " refers to vertex " +
                              std::to_string(triangles(k, t)) + " but the mesh has " +
                              std::to_string(num_vertices) + " vertices");
}

void check_corner_uv(const std::string& path, const Eigen::Matrix2Xd& corner_uv,
                     const Eigen::Matrix3Xi& triangles) {
  if (corner_uv.cols() > 0 && corner_uv.cols() != 3 * triangles.cols())
    throw Error(path, "the texture coordinates have " + std::to_string(corner_uv.cols()) +
                          " corners for " + std::to_string(triangles.cols()) + " triangles");
  if (!corner_uv.allFinite()) throw Error(path, "the texture coordinates are not finite");
}

// Floats are written as floats so their shortest text stays short.
template <typename Scalar>
void write_ply_impl(const std::string& path,
                    const Eigen::Matrix<Scalar, 3, Eigen::Dynamic>& vertices,
                    const Eigen::Matrix3Xi& triangles, std::span<const std::uint8_t> rgb,
                    const Eigen::Matrix2Xd& corner_uv) {
  check_mesh(path, vertices.cols(), triangles, rgb.size());
  if (!vertices.allFinite()) throw Error(path, "the mesh has non-finite vertex coordinates");
  check_corner_uv(path, corner_uv, triangles);
  const bool uv = corner_uv.cols() > 0;
  std::string s = "ply\nformat ascii 1.0\ncomment glove hand mesh, metres\nelement vertex " +
                  std::to_string(vertices.cols()) +
                  "\nproperty float x\nproperty float y\n"
                  "property float z\n";
  if (!rgb.empty()) s += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  s += "element face " + std::to_string(triangles.cols()) +
       "\nproperty list uchar int vertex_indices\n";
  if (uv) s += "property list uchar float texcoord\n";
  s += "end_header\n";
  for (Eigen::Index i = 0; i < vertices.cols(); ++i) {
    for (int k = 0; k < 3; ++k) {
      if (k) s += ' ';
      append_number(s, vertices(k, i));
    }
    for (size_t k = 0; !rgb.empty() && k < 3; ++k) s += ' ' + std::to_string(rgb[3 * i + k]);
    s += '\n';
  }
  for (Eigen::Index t = 0; t < triangles.cols(); ++t) {
    s += "3 " + std::to_string(triangles(0, t)) + ' ' + std::to_string(triangles(1, t)) + ' ' +
         std::to_string(triangles(2, t));
    if (uv) {
      s += " 6";
      for (int k = 0; k < 3; ++k) {
        s += ' ';
        append_number(s, static_cast<float>(corner_uv(0, 3 * t + k)));
        s += ' ';
        append_number(s, static_cast<float>(1.0 - corner_uv(1, 3 * t + k)));
      }
    }
    s += '\n';
  }
  write_file_atomic(path, s);
}

template <typename Scalar>
void write_obj_impl(const std::string& path,
                    const Eigen::Matrix<Scalar, 3, Eigen::Dynamic>& vertices,
                    const Eigen::Matrix3Xi& triangles, const Eigen::Matrix2Xd& corner_uv) {
  check_mesh(path, vertices.cols(), triangles, 0);
  if (!vertices.allFinite()) throw Error(path, "the mesh has non-finite vertex coordinates");
  check_corner_uv(path, corner_uv, triangles);
  const bool uv = corner_uv.cols() > 0;
  std::string s = "# glove hand mesh, metres\n";
  for (Eigen::Index i = 0; i < vertices.cols(); ++i) {
    s += 'v';
    for (int k = 0; k < 3; ++k) {
      s += ' ';
      append_number(s, vertices(k, i));
    }
    s += '\n';
  }
  // One vt per distinct UV, numbered in order of first use.
  std::vector<int> vt(corner_uv.cols());
  std::map<std::pair<double, double>, int> number;
  for (Eigen::Index c = 0; c < corner_uv.cols(); ++c) {
    const auto [it, fresh] =
        number.try_emplace({corner_uv(0, c), corner_uv(1, c)}, static_cast<int>(number.size()) + 1);
    vt[c] = it->second;
    if (fresh) {
      s += "vt ";
      append_number(s, corner_uv(0, c));
      s += ' ';
      append_number(s, 1.0 - corner_uv(1, c));
      s += '\n';
    }
  }
  for (Eigen::Index t = 0; t < triangles.cols(); ++t) {  // OBJ indices are 1-based
    s += 'f';
    for (int k = 0; k < 3; ++k) {
      s += ' ' + std::to_string(triangles(k, t) + 1);
      if (uv) s += '/' + std::to_string(vt[3 * t + k]);
    }
    s += '\n';
  }
  write_file_atomic(path, s);
}

}  // namespace

void write_ply(const std::string& path, const Eigen::Matrix3Xd& vertices,
               const Eigen::Matrix3Xi& triangles, std::span<const std::uint8_t> rgb,
               const Eigen::Matrix2Xd& corner_uv) {
  write_ply_impl(path, vertices, triangles, rgb, corner_uv);
}
void write_ply(const std::string& path, const Eigen::Matrix3Xf& vertices,
               const Eigen::Matrix3Xi& triangles, std::span<const std::uint8_t> rgb,
               const Eigen::Matrix2Xd& corner_uv) {
  write_ply_impl(path, vertices, triangles, rgb, corner_uv);
}
void write_obj(const std::string& path, const Eigen::Matrix3Xd& vertices,
               const Eigen::Matrix3Xi& triangles, const Eigen::Matrix2Xd& corner_uv) {
  write_obj_impl(path, vertices, triangles, corner_uv);
}
void write_obj(const std::string& path, const Eigen::Matrix3Xf& vertices,
               const Eigen::Matrix3Xi& triangles, const Eigen::Matrix2Xd& corner_uv) {
  write_obj_impl(path, vertices, triangles, corner_uv);
}

PlyMesh read_ply(const std::string& path) {
  const std::string text = read_file(path);
  std::istringstream in(text);
  std::string line, word;
  if (!std::getline(in, line) || line != "ply") throw Error(path, "not a PLY file");
  long num_vertices = -1, num_faces = -1;
  int vertex_props = 0;
  std::vector<std::string> face_props;  // the last word of each face property line
  bool in_vertex = false, ascii = false;
  while (std::getline(in, line) && line != "end_header") {
    std::istringstream h(line);
    h >> word;
    if (word == "format") {
      h >> word;
      if (word != "ascii") throw Error(path, "only ASCII PLY is supported, got " + word);
      ascii = true;
    } else if (word == "element") {
      std::string name;
      long count = -1;
      h >> name >> count;
      if (name != "vertex" && name != "face")
        throw Error(path, "element '" + name + "' is not one write_ply makes (vertex, face)");
      in_vertex = name == "vertex";
      (in_vertex ? num_vertices : num_faces) = count;
    } else if (word == "property" && in_vertex) {
      ++vertex_props;
    } else if (word == "property") {
      std::string name;
      while (h >> word) name = word;
      face_props.push_back(name);
    }
  }
  if (!ascii) throw Error(path, "no 'format ascii 1.0' line in the header");
  if (line != "end_header" || num_vertices < 0 || num_faces < 0)
    throw Error(path, "malformed PLY header");
  if (vertex_props != 3 && vertex_props != 6)
    throw Error(path, "expected 3 or 6 vertex properties, got " + std::to_string(vertex_props));
  const bool uv = face_props.size() == 2 && face_props[1] == "texcoord";
  // (No face property line at all reads as vertex_indices alone, as before texcoord.)
  if ((!face_props.empty() && face_props[0] != "vertex_indices") || (face_props.size() > 1 && !uv))
    throw Error(path,
                "the face properties are not those write_ply makes (vertex_indices, then "
                "optionally texcoord)");
  // Every number takes at least two bytes ("0 "): a count the body cannot hold is refused
  // before anything is allocated for it.
  const std::streamoff at = in.tellg();  // -1 when the header ends the file
  const long body = at < 0 ? 0 : static_cast<long>(text.size() - static_cast<size_t>(at));
  if (num_vertices > body / (2 * vertex_props) || num_faces > body / 8)
    throw Error(path, "the header declares " + std::to_string(num_vertices) + " vertices and " +
                          std::to_string(num_faces) + " faces, more than the " +
                          std::to_string(body) + " bytes after it can hold");
  PlyMesh mesh;
  mesh.vertices.resize(3, num_vertices);
  mesh.triangles.resize(3, num_faces);
  if (vertex_props == 6) mesh.rgb.resize(3 * num_vertices);
  if (uv) mesh.corner_uv.resize(2, 3 * num_faces);
  for (long i = 0; i < num_vertices && in; ++i) {
    in >> mesh.vertices(0, i) >> mesh.vertices(1, i) >> mesh.vertices(2, i);
    for (int k = 0; k < 3 && vertex_props == 6; ++k) {
      int c = 0;
      in >> c;
      if (in && (c < 0 || c > 255))
        throw Error(path, "vertex " + std::to_string(i) + " has colour " + std::to_string(c) +
                              ", outside 0..255");
      mesh.rgb[3 * i + k] = static_cast<std::uint8_t>(c);
    }
  }
  for (long t = 0; t < num_faces && in; ++t) {
    int n = 0;
    in >> n;
    if (in && n != 3) throw Error(path, "face " + std::to_string(t) + " is not a triangle");
    for (int k = 0; k < 3 && in; ++k) {
      in >> mesh.triangles(k, t);
      if (in && (mesh.triangles(k, t) < 0 || mesh.triangles(k, t) >= num_vertices))
        throw Error(path, "face " + std::to_string(t) + " refers to vertex " +
                              std::to_string(mesh.triangles(k, t)) + " of " +
                              std::to_string(num_vertices));
    }
    if (!uv || !in) continue;
    in >> n;
    if (in && n != 6)
      throw Error(path, "face " + std::to_string(t) + " has " + std::to_string(n) +
                            " texture coordinates, expected 6 (u v per corner)");
    for (int k = 0; k < 3 && in; ++k) {
      double u = 0, v = 0;
      in >> u >> v;  // "nan" and "inf" do not parse: the stream fails
      mesh.corner_uv(0, 3 * t + k) = u;
      mesh.corner_uv(1, 3 * t + k) = 1.0 - v;  // back to glTF's v down
    }
  }
  if (!in) throw Error(path, "PLY body is truncated or malformed");
  return mesh;
}

}  // namespace glove
