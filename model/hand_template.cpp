#include "model/hand_template.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <tuple>
#include <unordered_map>

#include <tiny_gltf.h>
#include <Eigen/Geometry>

#include "common/error.h"

namespace glove {
namespace {

constexpr std::array<const char*, kNumJoints> kJointNames = {
    "wrist",
    "thumb-metacarpal",
    "thumb-phalanx-proximal",
    "thumb-phalanx-distal",
    "thumb-tip",
    "index-finger-metacarpal",
    "index-finger-phalanx-proximal",
    "index-finger-phalanx-intermediate",
    "index-finger-phalanx-distal",
    "index-finger-tip",
    "middle-finger-metacarpal",
    "middle-finger-phalanx-proximal",
    "middle-finger-phalanx-intermediate",
    "middle-finger-phalanx-distal",
    "middle-finger-tip",
    "ring-finger-metacarpal",
    "ring-finger-phalanx-proximal",
    "ring-finger-phalanx-intermediate",
    "ring-finger-phalanx-distal",
    "ring-finger-tip",
    "pinky-finger-metacarpal",
    "pinky-finger-phalanx-proximal",
    "pinky-finger-phalanx-intermediate",
    "pinky-finger-phalanx-distal",
    "pinky-finger-tip",
};

// Digits are chains hanging off the wrist: thumb joints 1..4, finger d joints 5d..5d+4.
constexpr std::array<int, kNumJoints> kParents = {
    -1, 0, 1, 2, 3, 0, 5, 6, 7, 8, 0, 10, 11, 12, 13, 0, 15, 16, 17, 18, 0, 20, 21, 22, 23,
};

// Reads accessor `index` as `n` x `comps` doubles, checking it has the expected layout.
std::vector<double> read_accessor(const tinygltf::Model& m, int index, int comps,
                                  const std::string& what, const char* attribute) {
  if (index < 0 || index >= static_cast<int>(m.accessors.size()))
    throw Error(what, std::string("mesh has no ") + attribute + " accessor");
  const auto& acc = m.accessors[index];
  if (tinygltf::GetNumComponentsInType(acc.type) != comps)
    throw Error(what, std::string(attribute) + " has the wrong number of components");
  if (acc.bufferView < 0 || acc.bufferView >= static_cast<int>(m.bufferViews.size()))
    throw Error(what, std::string(attribute) + " refers to a missing buffer view");
  const auto& view = m.bufferViews[acc.bufferView];
  if (view.buffer < 0 || view.buffer >= static_cast<int>(m.buffers.size()))
    throw Error(what, std::string(attribute) + " refers to a missing buffer");
  const auto& buf = m.buffers[view.buffer].data;
  const int csize = tinygltf::GetComponentSizeInBytes(acc.componentType);
  if (csize <= 0) throw Error(what, std::string(attribute) + " has an unknown component type");
  if (acc.sparse.isSparse)
    throw Error(what, std::string(attribute) + " is a sparse accessor, which is not supported");
  const size_t elem = size_t(csize) * comps;
  const size_t stride = view.byteStride ? view.byteStride : elem;
  // Without wrapping (a crafted count near 2^64 / 3 would pass a check written as a sum): the
  // view within its buffer, then the accessor's count elements within its view.
  if (view.byteOffset > buf.size() || view.byteLength > buf.size() - view.byteOffset)
    throw Error(what, std::string(attribute) + "'s buffer view reaches past the end of its buffer");
  if (acc.count == 0 || acc.byteOffset > view.byteLength ||
      elem > view.byteLength - acc.byteOffset ||
      acc.count - 1 > (view.byteLength - acc.byteOffset - elem) / stride)
    throw Error(what, std::string(attribute) + " reaches past the end of its buffer view");
  const size_t start = view.byteOffset + acc.byteOffset;
  std::vector<double> out(acc.count * comps);
  for (size_t i = 0; i < acc.count; ++i) {
    const unsigned char* p = buf.data() + start + i * stride;
    for (int c = 0; c < comps; ++c) {
      const unsigned char* q = p + size_t(c) * csize;
      double v = 0;
      switch (acc.componentType) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: {
          float f;
          std::memcpy(&f, q, 4);
          v = f;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
          v = *q;
          break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
          uint16_t s;
          std::memcpy(&s, q, 2);
          v = s;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
          uint32_t s;
          std::memcpy(&s, q, 4);
          v = s;
          break;
        }
        default:
          throw Error(what, std::string(attribute) + " has an unsupported component type");
      }
      if (acc.normalized && acc.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE) v /= 255.0;
      if (acc.normalized && acc.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT)
        v /= 65535.0;
      if (!std::isfinite(v)) throw Error(what, std::string(attribute) + " holds a NaN or infinity");
      out[i * comps + c] = v;
    }
  }
  return out;
}

HandPart part_of_joint(int joint) {
  if (joint == kWristJoint) return HandPart::kForearm;  // the wrist stub below the palm
  if (joint <= 4) return joint == 1 ? HandPart::kPalm : HandPart::kThumb;
  const int digit = (joint - 5) / 5 + 1;
  const int j = (joint - 5) % 5;
  if (j == 0) return HandPart::kPalm;  // finger metacarpals are inside the palm
  return static_cast<HandPart>(static_cast<int>(HandPart::kThumb) + digit);
}

}  // namespace

int digit_joint(int digit, int j) { return digit == 0 ? 1 + j : 5 * digit + j; }
const std::array<const char*, kNumJoints>& joint_names() { return kJointNames; }
const std::array<int, kNumJoints>& joint_parents() { return kParents; }
int joint_child(int j) {
  if (j <= kWristJoint) return -1;
  for (int c = j + 1; c < kNumJoints; ++c)
    if (kParents[c] == j) return c;
  return -1;
}

const char* hand_part_name(HandPart p) {
  switch (p) {
    case HandPart::kBackground:
      return "background";
    case HandPart::kThumb:
      return "thumb";
    case HandPart::kIndex:
      return "index";
    case HandPart::kMiddle:
      return "middle";
    case HandPart::kRing:
      return "ring";
    case HandPart::kPinky:
      return "pinky";
    case HandPart::kPalm:
      return "palm";
    case HandPart::kForearm:
      return "forearm";
  }
  return "unknown";
}

std::string check_closed_manifold(const Eigen::Matrix3Xi& tris, int num_vertices) {
  if (tris.cols() == 0) return "mesh has no triangles";
  // Each directed edge must appear exactly once and its reverse exactly once: that makes every
  // edge shared by two triangles with opposite orientation (closed, consistently oriented).
  std::unordered_map<uint64_t, int> directed;
  directed.reserve(tris.cols() * 3 * 2);
  auto key = [](int a, int b) { return (uint64_t(uint32_t(a)) << 32) | uint32_t(b); };
  for (int t = 0; t < tris.cols(); ++t) {
    for (int e = 0; e < 3; ++e) {
      const int a = tris(e, t), b = tris((e + 1) % 3, t);
      if (a < 0 || a >= num_vertices || b < 0 || b >= num_vertices)
        return "triangle " + std::to_string(t) + " has a vertex index out of range";
      if (a == b) return "triangle " + std::to_string(t) + " is degenerate (repeated vertex)";
      if (++directed[key(a, b)] > 1)
        return "edge " + std::to_string(a) + "-" + std::to_string(b) +
               " is used twice in the same direction (non-manifold or inconsistently oriented)";
    }
  }
  for (const auto& [k, n] : directed) {
    const int a = int(k >> 32), b = int(k & 0xffffffffu);
    if (!directed.count(key(b, a)))
      return "edge " + std::to_string(a) + "-" + std::to_string(b) +
             " has only one triangle (the mesh has a hole)";
  }
  // Every vertex must be used, and its triangle fan must be a single disc (no pinched vertex).
  std::vector<std::vector<std::pair<int, int>>> fan(num_vertices);
  for (int t = 0; t < tris.cols(); ++t)
    for (int e = 0; e < 3; ++e)
      fan[tris(e, t)].push_back({tris((e + 1) % 3, t), tris((e + 2) % 3, t)});
  for (int v = 0; v < num_vertices; ++v) {
    if (fan[v].empty()) return "vertex " + std::to_string(v) + " belongs to no triangle";
    std::map<int, int> next;
    for (auto [b, c] : fan[v]) next[b] = c;
    int start = fan[v][0].first, cur = start;
    size_t steps = 0;
    do {
      auto it = next.find(cur);
      if (it == next.end()) return "vertex " + std::to_string(v) + " has an open fan";
      cur = it->second;
      ++steps;
    } while (cur != start && steps <= fan[v].size());
    if (steps != fan[v].size())
      return "vertex " + std::to_string(v) + " is non-manifold (its triangles form several fans)";
  }
  return {};
}

HandTemplate parse_hand_glb(std::span<const unsigned char> glb, const std::string& what) {
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  if (glb.size() < 12 || std::memcmp(glb.data(), "glTF", 4) != 0)
    throw Error(what, "not a binary glTF (.glb) file: the 'glTF' magic is missing");
  if (!loader.LoadBinaryFromMemory(&model, &err, &warn, glb.data(),
                                   static_cast<unsigned>(glb.size())))
    throw Error(what, "corrupt glb: " + (err.empty() ? std::string("tinygltf failed") : err));
  if (model.meshes.size() != 1 || model.meshes[0].primitives.size() != 1)
    throw Error(what, "expected exactly one mesh with one primitive");
  const auto& prim = model.meshes[0].primitives[0];
  if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1)
    throw Error(what, "the mesh primitive is not a triangle list");
  auto attr = [&](const char* name) {
    auto it = prim.attributes.find(name);
    return it == prim.attributes.end() ? -1 : it->second;
  };
  const auto pos = read_accessor(model, attr("POSITION"), 3, what, "POSITION");
  const auto joints = read_accessor(model, attr("JOINTS_0"), 4, what, "JOINTS_0");
  const auto weights = read_accessor(model, attr("WEIGHTS_0"), 4, what, "WEIGHTS_0");
  const auto idx = read_accessor(model, prim.indices, 1, what, "indices");
  const size_t n = pos.size() / 3;
  if (joints.size() / 4 != n || weights.size() / 4 != n)
    throw Error(what, "POSITION, JOINTS_0 and WEIGHTS_0 have different vertex counts");
  // Texture coordinates are optional: a hand without them loads, and exports none.
  std::vector<double> uv;
  if (attr("TEXCOORD_0") >= 0) {
    uv = read_accessor(model, attr("TEXCOORD_0"), 2, what, "TEXCOORD_0");
    if (uv.size() / 2 != n)
      throw Error(what, "TEXCOORD_0 has " + std::to_string(uv.size() / 2) + " entries, POSITION " +
                            std::to_string(n));
  }
  if (idx.size() % 3 != 0) throw Error(what, "index count is not a multiple of 3");

  // Skeleton: map skin joint slots to our joint order by name.
  if (model.skins.size() != 1) throw Error(what, "expected exactly one skin");
  const auto& skin = model.skins[0];
  std::array<int, kNumJoints> node_of{};
  node_of.fill(-1);
  std::vector<int> slot_to_joint(skin.joints.size(), -1);
  for (size_t s = 0; s < skin.joints.size(); ++s) {
    const int node = skin.joints[s];
    if (node < 0 || node >= static_cast<int>(model.nodes.size()))
      throw Error(what, "skin refers to a missing node");
    for (int j = 0; j < kNumJoints; ++j)
      if (model.nodes[node].name == kJointNames[j]) {
        node_of[j] = node;
        slot_to_joint[s] = j;
      }
  }
  // Every node's parent, to check that nothing above a joint moves it.
  std::vector<int> parent(model.nodes.size(), -1);
  for (size_t i = 0; i < model.nodes.size(); ++i)
    for (int c : model.nodes[i].children)
      if (c >= 0 && c < static_cast<int>(model.nodes.size())) parent[c] = static_cast<int>(i);
  const auto untransformed = [](const tinygltf::Node& nd) {
    const auto near = [](const std::vector<double>& v, std::initializer_list<double> want) {
      if (v.empty()) return true;
      if (v.size() != want.size()) return false;
      size_t i = 0;
      for (double w : want)
        if (std::abs(v[i++] - w) > 1e-6) return false;
      return true;
    };
    return nd.matrix.empty() && near(nd.translation, {0, 0, 0}) &&
           near(nd.rotation, {0, 0, 0, 1}) && near(nd.scale, {1, 1, 1});
  };
  HandTemplate t;
  for (int j = 0; j < kNumJoints; ++j) {
    if (node_of[j] < 0)
      throw Error(what, std::string("skeleton has no joint '") + kJointNames[j] + "'");
    for (int a = parent[node_of[j]]; a >= 0; a = parent[a])
      if (!untransformed(model.nodes[a]))
        throw Error(what, std::string("joint '") + kJointNames[j] + "' hangs under node '" +
                              model.nodes[a].name +
                              "', which has a transform: only the flat WebXR skeleton layout "
                              "(untransformed parents) is supported");
    // Joint translations are taken as rest positions, which holds for the WebXR layout: every
    // joint a childless sibling under untransformed parents. Refuse anything else.
    const auto& sc = model.nodes[node_of[j]].scale;
    const bool unit_scale =
        sc.empty() || (sc.size() == 3 && std::abs(sc[0] - 1) < 1e-6 && std::abs(sc[1] - 1) < 1e-6 &&
                       std::abs(sc[2] - 1) < 1e-6);
    if (!model.nodes[node_of[j]].children.empty() || !model.nodes[node_of[j]].matrix.empty() ||
        !unit_scale)
      throw Error(what, std::string("joint '") + kJointNames[j] +
                            "' has children, a matrix or a scale: only the flat WebXR skeleton "
                            "layout is supported");
    const auto& tr = model.nodes[node_of[j]].translation;
    if (tr.size() != 3)
      throw Error(what, std::string("joint '") + kJointNames[j] + "' has no translation");
    t.joints.col(j) = Eigen::Vector3d(tr[0], tr[1], tr[2]);
    const auto& q = model.nodes[node_of[j]].rotation;  // x, y, z, w
    const Eigen::Quaterniond rot =
        q.size() == 4 ? Eigen::Quaterniond(q[3], q[0], q[1], q[2]) : Eigen::Quaterniond::Identity();
    t.rest_frame[j] = rot.normalized().toRotationMatrix();
    t.dorsal.col(j) = t.rest_frame[j].col(1);
  }

  // Merge UV-seam duplicates: vertices at the same position are one surface point.
  std::map<std::tuple<double, double, double>, int> by_pos;
  std::vector<int> remap(n);
  std::vector<size_t> first_of;
  for (size_t i = 0; i < n; ++i) {
    auto k = std::make_tuple(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
    auto [it, fresh] = by_pos.try_emplace(k, static_cast<int>(first_of.size()));
    if (fresh) first_of.push_back(i);
    remap[i] = it->second;
  }
  const int m = static_cast<int>(first_of.size());
  const Eigen::Vector3d wrist = t.joints.col(kWristJoint);
  t.vertices.resize(3, m);
  t.skin_joints.resize(kMaxInfluences, m);
  t.skin_weights.resize(kMaxInfluences, m);
  t.vertex_parts.resize(m);
  for (int v = 0; v < m; ++v) {
    const size_t i = first_of[v];
    t.vertices.col(v) = Eigen::Vector3d(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]) - wrist;
    double sum = 0, best = -1;
    int best_joint = 0;
    for (int c = 0; c < kMaxInfluences; ++c) {
      const int slot = static_cast<int>(joints[4 * i + c]);
      const double w = weights[4 * i + c];
      if (w < 0) throw Error(what, "negative skin weight");
      int j = 0;
      if (w > 0) {
        if (slot < 0 || slot >= static_cast<int>(slot_to_joint.size()) || slot_to_joint[slot] < 0)
          throw Error(what, "a skin weight refers to an unknown joint");
        j = slot_to_joint[slot];
      }
      t.skin_joints(c, v) = j;
      t.skin_weights(c, v) = w;
      sum += w;
      if (w > best) best = w, best_joint = j;
    }
    if (!(sum > 1e-6)) throw Error(what, "vertex " + std::to_string(i) + " has no skin weight");
    t.skin_weights.col(v) /= sum;
    t.vertex_parts[v] = static_cast<std::uint8_t>(part_of_joint(best_joint));
  }
  t.joints.colwise() -= wrist;
  t.glb_wrist = wrist;
  t.source = what;

  // Triangles; one that collapsed in the merge is refused below as degenerate.
  std::vector<Eigen::Vector3i> tris;
  for (size_t f = 0; f + 2 < idx.size(); f += 3) {
    const size_t a = size_t(idx[f]), b = size_t(idx[f + 1]), c = size_t(idx[f + 2]);
    if (a >= n || b >= n || c >= n) throw Error(what, "triangle index out of range");
    tris.emplace_back(remap[a], remap[b], remap[c]);
  }
  t.triangles.resize(3, static_cast<int>(tris.size()));
  for (size_t f = 0; f < tris.size(); ++f) t.triangles.col(f) = tris[f];
  if (!uv.empty()) {
    t.corner_uv.resize(2, static_cast<Eigen::Index>(idx.size()));
    for (size_t c = 0; c < idx.size(); ++c) {
      const size_t i = size_t(idx[c]);
      t.corner_uv.col(static_cast<Eigen::Index>(c)) = Eigen::Vector2d(uv[2 * i], uv[2 * i + 1]);
    }
  }
  if (const std::string bad = check_closed_manifold(t.triangles, m); !bad.empty())
    throw Error(what,
                "the hand mesh is not a closed, consistently oriented 2-manifold after "
                "merging seam vertices (" +
                    std::to_string(m) + " vertices, " + std::to_string(t.triangles.cols()) +
                    " triangles): " + bad);
  // Outward orientation: the signed volume of a closed, outward-oriented mesh is positive.
  double volume = 0;
  for (int f = 0; f < t.triangles.cols(); ++f)
    volume += t.vertices.col(t.triangles(0, f))
                  .dot(t.vertices.col(t.triangles(1, f)).cross(t.vertices.col(t.triangles(2, f))));
  if (volume < 0) {
    t.triangles.row(1).swap(t.triangles.row(2));
    swap_corners_1_2(t.corner_uv);
  }
  return t;
}

void swap_corners_1_2(Eigen::Matrix2Xd& per_corner) {
  for (Eigen::Index c = 0; c + 2 < per_corner.cols(); c += 3)
    per_corner.col(c + 1).swap(per_corner.col(c + 2));
}

HandTemplate load_hand_glb(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path, "cannot open the hand model file");
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
  if (bytes.empty()) throw Error(path, "the hand model file is empty");
  return parse_hand_glb(bytes, path);
}

HandTemplate default_hand_template() {
  return parse_hand_glb(embedded_template_glb(),
                        "embedded hand template (@webxr-input-profiles/assets@1.0.20 right.glb)");
}

HandTemplate mirror_hand(const HandTemplate& right) {
  HandTemplate left = right;
  left.handedness = other_hand(right.handedness);
  left.vertices.row(0) *= -1;
  left.joints.row(0) *= -1;
  left.dorsal.row(0) *= -1;
  left.glb_wrist.x() *= -1;
  // M R M with M = diag(-1, 1, 1): the mirrored y and z axes, and x = y × z, a proper rotation.
  const Eigen::Matrix3d m = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  for (Eigen::Matrix3d& r : left.rest_frame) r = m * r * m;
  left.triangles.row(1).swap(left.triangles.row(2));  // a reflection flips the winding
  swap_corners_1_2(left.corner_uv);                   // each corner keeps its texture coordinate
  return left;
}

}  // namespace glove
