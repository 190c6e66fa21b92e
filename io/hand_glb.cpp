#include "io/hand_glb.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <sstream>
#include <vector>

#include <tiny_gltf.h>
#include <Eigen/Geometry>

#include "common/error.h"
#include "io/file.h"
#include "model/mesh_normals.h"

namespace glove {
namespace {

// The direction the bone of joint j points along: to its child; a tip continues its last bone;
// the wrist points along the hand, to the middle finger's MCP.
Eigen::Vector3d bone_direction(const Eigen::Matrix3Xd& joints, int j) {
  const int child = joint_child(j);
  if (j == kWristJoint) return joints.col(digit_joint(kMiddle, 1)) - joints.col(j);
  if (child >= 0) return joints.col(child) - joints.col(j);
  return joints.col(j) - joints.col(joint_parents()[j]);
}

// Appends `bytes` to the buffer as a new buffer view (4-byte aligned, as every accessor here
// needs) and returns the view's index.
int add_view(tinygltf::Model& m, const void* bytes, size_t size, int target) {
  std::vector<unsigned char>& data = m.buffers[0].data;
  data.resize((data.size() + 3) / 4 * 4, 0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = data.size();
  view.byteLength = size;
  view.target = target;
  const auto* p = static_cast<const unsigned char*>(bytes);
  data.insert(data.end(), p, p + size);
  m.bufferViews.push_back(view);
  return static_cast<int>(m.bufferViews.size()) - 1;
}

int add_accessor(tinygltf::Model& m, int view, int component, int type, size_t count,
                 std::vector<double> min = {}, std::vector<double> max = {}) {
  tinygltf::Accessor a;
  a.bufferView = view;
  a.componentType = component;
  a.type = type;
  a.count = count;
  a.minValues = std::move(min);
  a.maxValues = std::move(max);
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size()) - 1;
}

tinygltf::Value number_array(const Eigen::VectorXd& x) {
  tinygltf::Value::Array a;
  for (double v : x) a.emplace_back(v);
  return tinygltf::Value(std::move(a));
}

}  // namespace

std::string hand_glb(const HandModel& model, const Eigen::VectorXd& beta) {
  const std::string what = "hand glb export";
  if (beta.size() != model.num_shape_params())
    throw Error(what, "beta has " + std::to_string(beta.size()) + " entries, the model has K = " +
                          std::to_string(model.num_shape_params()));
  if (!beta.allFinite()) throw Error(what, "beta has a non-finite entry");
  const HandTemplate& t = model.hand_template();
  const ShapeBasis& basis = model.shape_basis();
  const LoopSubdivision& sub = model.subdivision();

  // The bind pose: the subdivided rest surface and the shaped rest joints, placed where the
  // template's glb has its hand (the shape basis keeps the wrist put).
  const Eigen::Matrix3Xd rest = sub.apply(basis.vertices(beta)).colwise() + t.glb_wrist;
  const Eigen::Matrix3Xd joints = basis.joints(beta).colwise() + t.glb_wrist;
  const Eigen::Matrix3Xi& tris = model.triangles();
  const int n = static_cast<int>(rest.cols());

  // Skin weights of the fine vertices: the stencil applied to the dense coarse weights, then the
  // four largest kept (glTF's one JOINTS_0 / WEIGHTS_0 set).
  Eigen::MatrixXd coarse = Eigen::MatrixXd::Zero(t.vertices.cols(), kNumJoints);
  for (int v = 0; v < t.vertices.cols(); ++v)
    for (int c = 0; c < kMaxInfluences; ++c) coarse(v, t.skin_joints(c, v)) += t.skin_weights(c, v);
  const Eigen::MatrixXd fine = sub.stencil() * coarse;
  std::vector<std::uint8_t> joint_ids(size_t(4) * n);
  std::vector<float> weights(size_t(4) * n);
  for (int v = 0; v < n; ++v) {
    std::array<int, kNumJoints> order{};
    std::iota(order.begin(), order.end(), 0);
    // Ties broken by the joint's index, so the export does not depend on the sort's internals.
    std::partial_sort(order.begin(), order.begin() + 4, order.end(), [&](int a, int b) {
      return fine(v, a) != fine(v, b) ? fine(v, a) > fine(v, b) : a < b;
    });
    double sum = 0;
    for (int c = 0; c < 4; ++c) sum += fine(v, order[c]);
    for (int c = 0; c < 4; ++c) {
      const double w = fine(v, order[c]);
      joint_ids[size_t(4) * v + c] = w > 0 ? static_cast<std::uint8_t>(order[c]) : 0;
      weights[size_t(4) * v + c] = static_cast<float>(w > 0 ? w / sum : 0);
    }
  }

  // Joint frames: the template's, turned with the bone.
  const Eigen::Matrix3Xd template_joints = basis.joints(model.mean_shape());
  std::array<Eigen::Matrix3d, kNumJoints> frame;
  for (int j = 0; j < kNumJoints; ++j) {
    const Eigen::Quaterniond turn = Eigen::Quaterniond::FromTwoVectors(
        bone_direction(template_joints, j), bone_direction(joints, j));
    frame[j] = turn.toRotationMatrix() * t.rest_frame[j];
  }

  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "Glove (Fits Like a Glove, Tan et al. 2016)";
  tinygltf::Value::Object glove;
  glove["K"] = tinygltf::Value(model.num_shape_params());
  glove["beta"] = number_array(beta);
  glove["handedness"] = tinygltf::Value(std::string(handedness_name(model.handedness())));
  glove["template"] =
      tinygltf::Value(t.source + (model.handedness() == Handedness::kLeft ? ", mirrored" : ""));
  tinygltf::Value::Object extras;
  extras["glove"] = tinygltf::Value(std::move(glove));
  m.asset.extras = tinygltf::Value(std::move(extras));
  m.buffers.resize(1);

  // glTF keeps one texture coordinate per vertex, the template one per triangle corner
  // (HandTemplate::corner_uv). So the fine corners' UVs (subdivided linearly, face-varying) are
  // gathered per vertex, and a vertex whose corners disagree, on a UV seam, is written once per
  // distinct UV. The first n vertices are the fine ones in order, each with its first corner's
  // UV, and the seam copies follow: parse_hand_glb (under HandModel::load_glb), which merges
  // vertices by position, reads back the same surface, vertex for vertex.
  std::vector<int> fine_vertex(n);  // the fine vertex each written vertex copies
  std::iota(fine_vertex.begin(), fine_vertex.end(), 0);
  std::vector<std::uint32_t> indices(tris.data(), tris.data() + tris.size());
  std::vector<float> uv;
  if (model.corner_uv().cols() > 0) {
    const Eigen::Matrix2Xd& corner_uv = model.corner_uv();
    std::vector<std::vector<std::pair<Eigen::Vector2f, std::uint32_t>>> written(n);
    for (Eigen::Index c = 0; c < tris.size(); ++c) {
      const int v = tris.data()[c];
      const Eigen::Vector2f u = corner_uv.col(c).cast<float>();
      const auto same = std::find_if(written[v].begin(), written[v].end(),
                                     [&](const auto& w) { return w.first == u; });
      if (same != written[v].end()) {
        indices[c] = same->second;
        continue;
      }
      const auto index = static_cast<std::uint32_t>(written[v].empty() ? v : fine_vertex.size());
      if (!written[v].empty()) fine_vertex.push_back(v);
      written[v].emplace_back(u, index);
      indices[c] = index;
    }
    uv.resize(2 * fine_vertex.size());
    for (int v = 0; v < n; ++v)
      for (const auto& [u, index] : written[v]) uv[2 * index] = u.x(), uv[2 * index + 1] = u.y();
  }
  const int count = static_cast<int>(fine_vertex.size());
  const Eigen::Matrix3Xf fine_positions = rest.cast<float>();
  const Eigen::Matrix3Xf fine_normals = vertex_normals(rest, tris).cast<float>();
  Eigen::Matrix3Xf positions(3, count), normals(3, count);
  std::vector<std::uint8_t> out_joint_ids(size_t(4) * count);
  std::vector<float> out_weights(size_t(4) * count);
  for (int i = 0; i < count; ++i) {
    const int v = fine_vertex[i];
    positions.col(i) = fine_positions.col(v);
    normals.col(i) = fine_normals.col(v);
    std::copy_n(joint_ids.begin() + 4 * v, 4, out_joint_ids.begin() + 4 * i);
    std::copy_n(weights.begin() + 4 * v, 4, out_weights.begin() + 4 * i);
  }
  std::vector<double> lo(3), hi(3);
  for (int k = 0; k < 3; ++k)
    lo[k] = positions.row(k).minCoeff(), hi[k] = positions.row(k).maxCoeff();
  std::vector<float> inverse_bind;
  inverse_bind.reserve(size_t(16) * kNumJoints);
  for (int j = 0; j < kNumJoints; ++j) {
    Eigen::Matrix4d ib = Eigen::Matrix4d::Identity();
    ib.topLeftCorner<3, 3>() = frame[j].transpose();
    ib.topRightCorner<3, 1>() = -frame[j].transpose() * joints.col(j);
    for (int c = 0; c < 16; ++c) inverse_bind.push_back(static_cast<float>(ib.data()[c]));
  }
  const size_t f4 = sizeof(float);
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.attributes["POSITION"] =
      add_accessor(m, add_view(m, positions.data(), 3 * f4 * count, TINYGLTF_TARGET_ARRAY_BUFFER),
                   TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, count, lo, hi);
  prim.attributes["NORMAL"] =
      add_accessor(m, add_view(m, normals.data(), 3 * f4 * count, TINYGLTF_TARGET_ARRAY_BUFFER),
                   TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, count);
  if (!uv.empty())
    prim.attributes["TEXCOORD_0"] =
        add_accessor(m, add_view(m, uv.data(), uv.size() * f4, TINYGLTF_TARGET_ARRAY_BUFFER),
                     TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, count);
  prim.attributes["JOINTS_0"] = add_accessor(
      m, add_view(m, out_joint_ids.data(), out_joint_ids.size(), TINYGLTF_TARGET_ARRAY_BUFFER),
      TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, count);
  prim.attributes["WEIGHTS_0"] = add_accessor(
      m, add_view(m, out_weights.data(), out_weights.size() * f4, TINYGLTF_TARGET_ARRAY_BUFFER),
      TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, count);
  prim.indices = add_accessor(
      m, add_view(m, indices.data(), indices.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
      TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices.size());
  prim.material = 0;
  tinygltf::Material skin;
  skin.name = "skin";
  skin.pbrMetallicRoughness.baseColorFactor = {0.80, 0.60, 0.50, 1.0};
  skin.pbrMetallicRoughness.metallicFactor = 0;
  skin.pbrMetallicRoughness.roughnessFactor = 0.7;
  m.materials.push_back(skin);
  tinygltf::Mesh mesh;
  mesh.name = "hand";
  mesh.primitives.push_back(prim);
  m.meshes.push_back(mesh);

  // Nodes: 0 the untransformed root, 1 the skinned mesh, 2.. the joints, flat as in the template.
  tinygltf::Node root;
  root.name = std::string(handedness_name(model.handedness())) + " hand";
  tinygltf::Node mesh_node;
  mesh_node.name = "hand mesh";
  mesh_node.mesh = 0;
  mesh_node.skin = 0;
  root.children.push_back(1);
  m.nodes.push_back(root);
  m.nodes.push_back(mesh_node);
  tinygltf::Skin skin_def;
  skin_def.name = "hand skeleton";
  skin_def.skeleton = 0;
  for (int j = 0; j < kNumJoints; ++j) {
    tinygltf::Node joint;
    joint.name = joint_names()[j];
    joint.translation = {joints(0, j), joints(1, j), joints(2, j)};
    const Eigen::Quaterniond q(frame[j]);
    joint.rotation = {q.x(), q.y(), q.z(), q.w()};
    m.nodes[0].children.push_back(static_cast<int>(m.nodes.size()));
    skin_def.joints.push_back(static_cast<int>(m.nodes.size()));
    m.nodes.push_back(joint);
  }
  skin_def.inverseBindMatrices =
      add_accessor(m, add_view(m, inverse_bind.data(), inverse_bind.size() * f4, 0),
                   TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, kNumJoints);
  m.skins.push_back(skin_def);
  tinygltf::Scene scene;
  scene.name = "hand";
  scene.nodes = {0};
  m.scenes.push_back(scene);
  m.defaultScene = 0;

  // A degenerate shape (a bone of no length, a collapsed fan) would give NaN, which the JSON
  // writer turns into null: an invalid file, refused here instead.
  bool finite = positions.allFinite() && normals.allFinite();
  for (const Eigen::Matrix3d& r : frame) finite = finite && r.allFinite();
  if (!finite)
    throw Error(what, "the shape is degenerate (a non-finite vertex, normal or joint frame)");

  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&m, out, false, true))
    throw Error(what, "tinygltf could not serialize the hand");
  return std::move(out).str();
}

void write_hand_glb(const std::string& path, const HandModel& model, const Eigen::VectorXd& beta) {
  write_file_atomic(path, hand_glb(model, beta));
}

}  // namespace glove
