// The rigged glb export: read back by tinygltf and by Glove's own template loader, and skinned
// with glTF's formula against Υ(θ, β).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <tiny_gltf.h>
#include <Eigen/Geometry>

#include "common/error.h"
#include "io/file.h"
#include "io/hand_glb.h"
#include "model/hand_model.h"
#include "model/skinning.h"
#include "tests/test_support.h"

namespace glove {
namespace {

using testing_support::expect_error;

class HandGlb : public testing_support::TempDirTest {
 protected:
  HandGlb() : TempDirTest("glove_hand_glb_") {}
};

Eigen::VectorXd some_beta() {
  Eigen::VectorXd b(5);
  b << 1.06, 1.2, -0.8, 0.9, -1.1;
  return b;
}

tinygltf::Model load(const std::string& bytes) {
  tinygltf::Model m;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  const bool ok = loader.LoadBinaryFromMemory(&m, &err, &warn,
                                              reinterpret_cast<const unsigned char*>(bytes.data()),
                                              static_cast<unsigned>(bytes.size()));
  EXPECT_TRUE(ok) << err;
  EXPECT_TRUE(warn.empty()) << warn;
  return m;
}

// Accessor `index` as floats (tightly packed, as the export writes them).
template <typename T>
std::vector<T> read(const tinygltf::Model& m, int index) {
  const tinygltf::Accessor& a = m.accessors.at(index);
  const tinygltf::BufferView& v = m.bufferViews.at(a.bufferView);
  const size_t n = a.count * tinygltf::GetNumComponentsInType(a.type);
  EXPECT_EQ(size_t(tinygltf::GetComponentSizeInBytes(a.componentType)), sizeof(T));
  EXPECT_EQ(v.byteLength, n * sizeof(T));
  std::vector<T> out(n);
  std::memcpy(out.data(), m.buffers.at(v.buffer).data.data() + v.byteOffset + a.byteOffset,
              n * sizeof(T));
  return out;
}

Eigen::Matrix3d node_rotation(const tinygltf::Node& n) {
  EXPECT_EQ(n.rotation.size(), 4u);
  // Normalized: the template's quaternions are floats, unit only to float precision.
  return Eigen::Quaterniond(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2])
      .normalized()
      .toRotationMatrix();
}

TEST_F(HandGlb, HoldsTheShapedRestSurfaceAndJointsAndReadsBackAsATemplate) {
  const HandModel model = HandModel::load_default(5);
  const Eigen::VectorXd beta = some_beta();
  const std::string bytes = hand_glb(model, beta);
  const Eigen::Matrix3Xd joints = model.shape_basis().joints(beta);

  // Glove's own loader (which recentres on the wrist): the same surface (the seam copies merge
  // back into the fine vertices), joints and triangles, the wrist where the template has it.
  const HandTemplate t = parse_hand_glb(
      std::span(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size()), "export");
  ASSERT_EQ(t.vertices.cols(), model.num_vertices());
  EXPECT_LT((t.vertices.cast<float>() - model.upsilon(rest_pose(), beta)).cwiseAbs().maxCoeff(),
            1e-6f);
  EXPECT_LT((t.joints - joints).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((t.glb_wrist - model.hand_template().glb_wrist).norm(), 1e-12);
  EXPECT_GT(t.glb_wrist.norm(), 0.01);  // the template's wrist is not at the origin
  // The file's own coordinates, which the bounds below are in.
  const Eigen::Matrix3Xf rest = (t.vertices.colwise() + t.glb_wrist).cast<float>();
  EXPECT_EQ(t.triangles, model.triangles());
  // And it builds a model: the loader subdivides once more.
  const std::string path = write_text("hand.glb", bytes);
  EXPECT_GT(HandModel::load_glb(path).num_vertices(), model.num_vertices());

  // What tinygltf reads: the provenance, the bounds glTF requires, outward unit normals.
  const tinygltf::Model m = load(bytes);
  const tinygltf::Value& glove = m.asset.extras.Get("glove");
  EXPECT_EQ(glove.Get("K").GetNumberAsInt(), 5);
  ASSERT_EQ(glove.Get("beta").ArrayLen(), 5u);
  for (int k = 0; k < 5; ++k)
    EXPECT_DOUBLE_EQ(glove.Get("beta").Get(k).GetNumberAsDouble(), beta[k]);
  EXPECT_EQ(glove.Get("handedness").Get<std::string>(), "right");
  EXPECT_EQ(glove.Get("template").Get<std::string>(), model.hand_template().source);
  EXPECT_NE(model.hand_template().source.find(GLOVE_TEST_TEMPLATE), std::string::npos);
  const tinygltf::Primitive& prim = m.meshes.at(0).primitives.at(0);
  const tinygltf::Accessor& pos = m.accessors.at(prim.attributes.at("POSITION"));
  for (int k = 0; k < 3; ++k) {
    EXPECT_FLOAT_EQ(float(pos.minValues.at(k)), rest.row(k).minCoeff());
    EXPECT_FLOAT_EQ(float(pos.maxValues.at(k)), rest.row(k).maxCoeff());
  }
  const std::vector<float> normals = read<float>(m, prim.attributes.at("NORMAL"));
  const Eigen::Vector3f centroid = rest.rowwise().mean();
  int outward = 0;
  for (int v = 0; v < rest.cols(); ++v) {
    const Eigen::Vector3f nv(normals[3 * v], normals[3 * v + 1], normals[3 * v + 2]);
    EXPECT_NEAR(nv.norm(), 1.0f, 1e-5f);
    outward += nv.dot(rest.col(v) - centroid) > 0;
  }
  EXPECT_GT(outward, 0.8 * rest.cols());  // a hand is not convex, but mostly faces outward
}

TEST_F(HandGlb, AtTheMeanShapeTheJointsAreTheTemplates) {
  const HandModel model = HandModel::load_default(5);
  const HandTemplate& t = model.hand_template();
  const tinygltf::Model m = load(hand_glb(model, model.mean_shape()));
  // The template's own glb, node by node: the same joint positions and frames.
  const std::span<const unsigned char> source = embedded_template_glb();
  const tinygltf::Model webxr =
      load(std::string(reinterpret_cast<const char*>(source.data()), source.size()));
  const tinygltf::Skin& skin = m.skins.at(0);
  ASSERT_EQ(skin.joints.size(), size_t(kNumJoints));
  const std::vector<float> ibm = read<float>(m, skin.inverseBindMatrices);
  for (int j = 0; j < kNumJoints; ++j) {
    const tinygltf::Node& n = m.nodes.at(skin.joints[j]);
    EXPECT_EQ(n.name, joint_names()[j]);
    const Eigen::Matrix3d r = node_rotation(n);
    EXPECT_LT((r - t.rest_frame[j]).cwiseAbs().maxCoeff(), 1e-9) << n.name;
    EXPECT_NEAR(Eigen::Vector4d(n.rotation[0], n.rotation[1], n.rotation[2], n.rotation[3]).norm(),
                1.0, 1e-12)
        << n.name;  // glTF wants unit quaternions
    const auto it = std::find_if(webxr.nodes.begin(), webxr.nodes.end(),
                                 [&](const tinygltf::Node& w) { return w.name == n.name; });
    ASSERT_NE(it, webxr.nodes.end()) << n.name;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(n.translation[k], it->translation[k], 1e-12) << n.name;
    EXPECT_LT((r - node_rotation(*it)).cwiseAbs().maxCoeff(), 1e-9) << n.name;
    // The inverse bind matrix undoes the joint's node transform.
    Eigen::Matrix4d world = Eigen::Matrix4d::Identity();
    world.topLeftCorner<3, 3>() = r;
    world.topRightCorner<3, 1>() =
        Eigen::Vector3d(n.translation[0], n.translation[1], n.translation[2]);
    const Eigen::Matrix4d inv =
        Eigen::Map<const Eigen::Matrix4f>(ibm.data() + 16 * j).cast<double>();
    EXPECT_LT((inv * world - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-6) << n.name;
    // The WebXR joint frame: -z along the bone (a tip continues its last one), within 6° in
    // the template (the metacarpals' frames lean most).
    const int child = joint_child(j);
    if (j == kWristJoint) continue;
    const Eigen::Vector3d bone = child >= 0 ? t.joints.col(child) - t.joints.col(j)
                                            : t.joints.col(j) - t.joints.col(joint_parents()[j]);
    EXPECT_GT(-r.col(2).dot(bone.normalized()), std::cos(6.0 * std::numbers::pi / 180)) << n.name;
  }
}

TEST_F(HandGlb, TurnsEachJointFrameWithItsBone) {
  const HandModel model = HandModel::load_default(5);
  Eigen::VectorXd beta = model.mean_shape();
  beta[1] = 3;   // elongation: longer and narrower, which turns each bone by its own direction
  beta[2] = 3;   // finger/palm ratio: the palm's joints move along the hand, the bones turn
  beta[4] = -3;  // palm breadth: the metacarpals fan in
  const tinygltf::Model m = load(hand_glb(model, beta));
  const Eigen::Matrix3Xd base = model.shape_basis().joints(model.mean_shape());
  const Eigen::Matrix3Xd shaped = model.shape_basis().joints(beta);
  // A joint's bone: to its child; a tip's continues the last bone; the wrist's runs to the
  // middle finger's MCP.
  const auto bone = [](const Eigen::Matrix3Xd& l, int j) -> Eigen::Vector3d {
    const int to = j == kWristJoint ? digit_joint(kMiddle, 1) : joint_child(j);
    return (to >= 0 ? l.col(to) - l.col(j) : l.col(j) - l.col(joint_parents()[j])).normalized();
  };
  double largest_turn = 0;
  for (int j = 0; j < kNumJoints; ++j) {
    const Eigen::Vector3d before = bone(base, j), after = bone(shaped, j);
    const Eigen::Matrix3d r = node_rotation(m.nodes.at(m.skins[0].joints[j]));
    const Eigen::Matrix3d r0 = model.hand_template().rest_frame[j];
    // The bone's direction in the joint's own frame is the template's: the frame turned with it.
    EXPECT_LT((r.transpose() * after - r0.transpose() * before).norm(), 1e-9) << joint_names()[j];
    EXPECT_NEAR(r.determinant(), 1.0, 1e-9);
    // And by the least rotation that does so: r r0ᵀ turns by the angle between the bones, no
    // more (a twist about the bone would add to it).
    const double turn = std::acos(std::clamp(before.dot(after), -1.0, 1.0));
    const double applied = Eigen::AngleAxisd(r * r0.transpose()).angle();
    EXPECT_NEAR(applied, turn, 1e-7) << joint_names()[j];
    largest_turn = std::max(largest_turn, turn);
  }
  EXPECT_GT(largest_turn, 0.01);  // this β turns some bone, so the check above is not idle
}

TEST_F(HandGlb, SkinnedWithGltfsFormulaItFollowsThePosedModel) {
  const HandModel model = HandModel::load_default(5);
  const Eigen::VectorXd beta = some_beta();
  const tinygltf::Model m = load(hand_glb(model, beta));
  const tinygltf::Primitive& prim = m.meshes.at(0).primitives.at(0);
  const std::vector<float> pos = read<float>(m, prim.attributes.at("POSITION"));
  const std::vector<std::uint8_t> ids = read<std::uint8_t>(m, prim.attributes.at("JOINTS_0"));
  const std::vector<float> w = read<float>(m, prim.attributes.at("WEIGHTS_0"));
  const std::vector<float> ibm = read<float>(m, m.skins.at(0).inverseBindMatrices);

  Pose theta = rest_pose(0.02, -0.01, 0.4);
  theta[kRotX] = 0.4, theta[kWristFlexion] = 0.3;
  for (int d = 0; d < kDigits; ++d) {
    theta[digit_param(d, kSlotProximalFlexion)] = 0.5 + 0.1 * d;
    theta[digit_param(d, kSlotMiddleFlexion)] = 0.7;
    theta[digit_param(d, kSlotDistalFlexion)] = 0.4;
  }
  // The joint transforms Glove poses with, x ↦ R_j (x − l_j) + t_j, as glTF node transforms:
  // a joint's world matrix is [R_j · frame_j, t_j], and skinning applies world · inverse bind.
  const LinearBlendSkinning lbs(model.hand_template());
  JointTransforms tf;
  lbs.joint_transforms(theta, model.shape_basis().joints(beta), tf);
  std::vector<Eigen::Matrix4d> skin_matrix(kNumJoints);
  for (int j = 0; j < kNumJoints; ++j) {
    Eigen::Matrix4d world = Eigen::Matrix4d::Identity();
    world.topLeftCorner<3, 3>() = tf.rotation[j] * node_rotation(m.nodes.at(m.skins[0].joints[j]));
    world.topRightCorner<3, 1>() = tf.position[j];
    skin_matrix[j] = world * Eigen::Map<const Eigen::Matrix4f>(ibm.data() + 16 * j).cast<double>();
  }
  const Eigen::Matrix3Xf want = model.upsilon(theta, beta);
  double sum = 0, worst = 0;
  const int n = static_cast<int>(want.cols());
  for (int v = 0; v < n; ++v) {
    const Eigen::Vector4d x(pos[3 * v], pos[3 * v + 1], pos[3 * v + 2], 1);
    Eigen::Vector4d y = Eigen::Vector4d::Zero();
    double wsum = 0;
    for (int c = 0; c < 4; ++c) {
      ASSERT_LT(ids[4 * v + c], kNumJoints);
      y += w[4 * v + c] * (skin_matrix[ids[4 * v + c]] * x);
      wsum += w[4 * v + c];
    }
    EXPECT_NEAR(wsum, 1.0, 1e-6);
    for (int c = 0; c < 4; ++c) {
      EXPECT_GE(w[4 * v + c], 0.0f);
      for (int c2 = 0; c2 < c; ++c2)  // no joint twice
        EXPECT_FALSE(w[4 * v + c] > 0 && w[4 * v + c2] > 0 && ids[4 * v + c] == ids[4 * v + c2]);
    }
    const double e = (y.head<3>() - want.col(v).cast<double>()).norm();
    sum += e, worst = std::max(worst, e);
  }
  // How many joints the stencil gives a fine vertex (docs/io.md): up to eight, and more than the
  // four kept on a fifth of the vertices.
  const HandTemplate& t = model.hand_template();
  Eigen::MatrixXd coarse = Eigen::MatrixXd::Zero(t.vertices.cols(), kNumJoints);
  for (int v = 0; v < t.vertices.cols(); ++v)
    for (int c = 0; c < kMaxInfluences; ++c) coarse(v, t.skin_joints(c, v)) += t.skin_weights(c, v);
  const Eigen::MatrixXd fine = model.subdivision().stencil() * coarse;
  int most = 0, over_four = 0;
  for (int v = 0; v < n; ++v) {
    const int count = static_cast<int>((fine.row(v).array() > 0).count());
    most = std::max(most, count);
    over_four += count > 4;
  }
  EXPECT_EQ(most, 8);
  EXPECT_GT(over_four, n / 10);
  RecordProperty("most_influences", std::to_string(most));
  RecordProperty("vertices_over_four", std::to_string(over_four));
  // Skinning the subdivided surface is not subdividing the skinned one, and four weights are
  // kept of up to eight: a fraction of a millimetre on average. A joint mapped wrongly is
  // centimetres off.
  EXPECT_LT(sum / n, 0.5e-3);
  EXPECT_LT(worst, 4e-3);
  RecordProperty("mean_mm", std::to_string(1e3 * sum / n));
  RecordProperty("worst_mm", std::to_string(1e3 * worst));
}

TEST_F(HandGlb, TheLeftHandIsTheMirrorImage) {
  const Eigen::VectorXd beta = some_beta();
  const HandModel left_model = HandModel::load_default(5, Handedness::kLeft);
  const tinygltf::Model right = load(hand_glb(HandModel::load_default(5), beta));
  const tinygltf::Model left = load(hand_glb(left_model, beta));
  EXPECT_EQ(left.asset.extras.Get("glove").Get("handedness").Get<std::string>(), "left");
  const auto pr = read<float>(right, right.meshes[0].primitives[0].attributes.at("POSITION"));
  const auto pl = read<float>(left, left.meshes[0].primitives[0].attributes.at("POSITION"));
  // The left model's own surface (its flipped winding orders the subdivision's new vertices
  // differently), and as a whole the right one's mirror image.
  const Eigen::Matrix3Xf rest = (left_model.upsilon(rest_pose(), beta).cast<double>().colwise() +
                                 left_model.hand_template().glb_wrist)
                                    .cast<float>();
  // The fine vertices first, then the copies on UV seams: as many as the right hand's.
  ASSERT_GT(pl.size(), size_t(rest.size()));
  ASSERT_EQ(pl.size(), pr.size());
  for (Eigen::Index i = 0; i < rest.size(); ++i) EXPECT_NEAR(pl[i], rest.data()[i], 1e-6f);
  const Eigen::Map<const Eigen::Matrix3Xf> r(pr.data(), 3, pr.size() / 3);
  const Eigen::Map<const Eigen::Matrix3Xf> l(pl.data(), 3, pl.size() / 3);
  EXPECT_FLOAT_EQ(l.row(0).minCoeff(), -r.row(0).maxCoeff());
  EXPECT_NEAR(l.row(0).mean(), -r.row(0).mean(), 1e-6);
  EXPECT_NEAR(l.row(1).mean(), r.row(1).mean(), 1e-6);
  // Its normals point out of it as the right hand's do (the mirror flips the winding).
  const auto nl = read<float>(left, left.meshes[0].primitives[0].attributes.at("NORMAL"));
  const Eigen::Vector3f centroid = l.rowwise().mean();
  int outward = 0;
  for (Eigen::Index v = 0; v < l.cols(); ++v)
    outward +=
        Eigen::Vector3f(nl[3 * v], nl[3 * v + 1], nl[3 * v + 2]).dot(l.col(v) - centroid) > 0;
  EXPECT_GT(outward, 0.8 * l.cols());
  const Eigen::Matrix3d mirror = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  for (int j = 0; j < kNumJoints; ++j) {
    const Eigen::Matrix3d rr = node_rotation(right.nodes.at(right.skins[0].joints[j]));
    const Eigen::Matrix3d rl = node_rotation(left.nodes.at(left.skins[0].joints[j]));
    EXPECT_LT((rl - mirror * rr * mirror).cwiseAbs().maxCoeff(), 1e-9);
  }
}

// The template's UV layout survives: each corner's texture coordinate is the template's,
// subdivided linearly within its triangle, and a vertex on a seam is written once per UV.
// Checks one export of `model` and returns its UVs, sorted.
std::vector<std::pair<float, float>> expect_template_uvs(const HandModel& model,
                                                         const std::string& bytes) {
  const tinygltf::Model m = load(bytes);
  const tinygltf::Primitive& prim = m.meshes.at(0).primitives.at(0);
  EXPECT_EQ(prim.attributes.count("TEXCOORD_0"), 1u);
  if (!prim.attributes.count("TEXCOORD_0")) return {};
  const auto pos = read<float>(m, prim.attributes.at("POSITION"));
  const auto nrm = read<float>(m, prim.attributes.at("NORMAL"));
  const auto ids = read<std::uint8_t>(m, prim.attributes.at("JOINTS_0"));
  const auto w = read<float>(m, prim.attributes.at("WEIGHTS_0"));
  const auto uv = read<float>(m, prim.attributes.at("TEXCOORD_0"));
  const auto idx = read<std::uint32_t>(m, prim.indices);
  const Eigen::Matrix3Xi& tris = model.triangles();
  const int n = model.num_vertices();
  const size_t count = pos.size() / 3;
  EXPECT_EQ(uv.size(), 2 * count);
  EXPECT_EQ(idx.size(), size_t(tris.size()));
  EXPECT_GT(count, size_t(n));  // the template has seams
  EXPECT_EQ(model.hand_template().corner_uv.cols(), 3 * model.hand_template().triangles.cols());
  const Eigen::MatrixXd want =
      model.subdivision().face_varying_linear(model.hand_template().corner_uv);
  std::vector<int> copies_of(count, -1);  // the fine vertex each written vertex is
  for (Eigen::Index c = 0; c < tris.size(); ++c) {
    const std::uint32_t i = idx[c];
    const int v = tris.data()[c];
    if (i >= count) {
      ADD_FAILURE() << "corner " << c << " names vertex " << i << " of " << count;
      return {};
    }
    EXPECT_EQ(uv[2 * i], float(want(0, c))) << "corner " << c;
    EXPECT_EQ(uv[2 * i + 1], float(want(1, c))) << "corner " << c;
    if (i < std::uint32_t(n)) {
      EXPECT_EQ(int(i), v) << "the first n are the fine vertices";
    }
    EXPECT_TRUE(copies_of[i] == -1 || copies_of[i] == v) << "vertex " << i << " is two";
    copies_of[i] = v;
  }
  // Every written vertex is used; a seam copy is its fine vertex but for the UV, which differs.
  std::set<std::tuple<int, float, float>> distinct;
  std::vector<std::pair<float, float>> uvs;
  for (size_t i = 0; i < count; ++i) {
    if (copies_of[i] < 0) {
      ADD_FAILURE() << "vertex " << i << " is in no triangle";
      return {};
    }
    const size_t v = size_t(copies_of[i]);
    EXPECT_TRUE(distinct.insert({copies_of[i], uv[2 * i], uv[2 * i + 1]}).second)
        << "vertex " << i << " repeats another's UV";
    uvs.emplace_back(uv[2 * i], uv[2 * i + 1]);
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(pos[3 * i + k], pos[3 * v + k]);
      EXPECT_EQ(nrm[3 * i + k], nrm[3 * v + k]);
    }
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(ids[4 * i + k], ids[4 * v + k]);
      EXPECT_EQ(w[4 * i + k], w[4 * v + k]);
    }
  }
  // Read back, the copies merge into their vertices and every corner keeps its UV.
  const HandTemplate back = parse_hand_glb(
      std::span(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size()), "export");
  EXPECT_EQ(back.triangles, tris);
  EXPECT_EQ(back.corner_uv.cols(), want.cols());
  if (back.corner_uv.cols() == want.cols()) {
    EXPECT_EQ(back.corner_uv, want.cast<float>().cast<double>().eval());
  }
  std::sort(uvs.begin(), uvs.end());
  return uvs;
}

TEST_F(HandGlb, KeepsTheTemplatesTextureCoordinatesWithAVertexPerSeamSide) {
  const HandModel right = HandModel::load_default(5);
  const HandModel left = HandModel::load_default(5, Handedness::kLeft);
  const auto right_uvs = expect_template_uvs(right, hand_glb(right, some_beta()));
  // The left hand, the mirror image, has the same UVs on as many vertices.
  const auto left_uvs = expect_template_uvs(left, hand_glb(left, some_beta()));
  EXPECT_FALSE(right_uvs.empty());
  EXPECT_EQ(left_uvs, right_uvs);
}

// A hand without texture coordinates loads, and exports none: the fine vertices only.
TEST_F(HandGlb, AHandWithoutTextureCoordinatesExportsNone) {
  tinygltf::Model m = load(hand_glb(HandModel::load_default(5), some_beta()));
  m.meshes[0].primitives[0].attributes.erase("TEXCOORD_0");
  std::ostringstream out;
  tinygltf::TinyGLTF io;
  ASSERT_TRUE(io.WriteGltfSceneToStream(&m, out, false, true));
  const std::string glb = write_text("no_uv.glb", out.str());
  const HandModel model = HandModel::load_glb(glb);
  EXPECT_EQ(model.hand_template().corner_uv.cols(), 0);
  const tinygltf::Model again = load(hand_glb(model, model.mean_shape()));
  const tinygltf::Primitive& prim = again.meshes.at(0).primitives.at(0);
  EXPECT_EQ(prim.attributes.count("TEXCOORD_0"), 0u);
  EXPECT_EQ(again.accessors.at(prim.attributes.at("POSITION")).count, size_t(model.num_vertices()));
}

// K = 25: the local thickness components reach the surface, not the joints.
TEST_F(HandGlb, ExportsAShapeWithTheLocalComponents) {
  const HandModel model = HandModel::load_default(25);
  Eigen::VectorXd beta = model.mean_shape();
  beta[7] = 2.5, beta[12] = -2;
  const std::string bytes = hand_glb(model, beta);
  const tinygltf::Model m = load(bytes);
  EXPECT_EQ(m.asset.extras.Get("glove").Get("beta").ArrayLen(), 25u);
  const HandTemplate t = parse_hand_glb(
      std::span(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size()), "export");
  EXPECT_LT((t.joints - model.hand_template().joints).cwiseAbs().maxCoeff(), 1e-12);
  const float moved = (t.vertices.cast<float>() - model.upsilon(rest_pose(), model.mean_shape()))
                          .colwise()
                          .norm()
                          .maxCoeff();
  EXPECT_GT(moved, 1e-4f);
  EXPECT_LT((t.vertices.cast<float>() - model.upsilon(rest_pose(), beta)).cwiseAbs().maxCoeff(),
            1e-6f);
}

TEST_F(HandGlb, RefusesABadShapeOrAMissingFolderAndIsDeterministic) {
  const HandModel model = HandModel::load_default(5);
  expect_error([&] { hand_glb(model, Eigen::VectorXd::Ones(4)); }, "hand glb export",
               {"beta has 4 entries", "K = 5"});
  Eigen::VectorXd nan = some_beta();
  nan[3] = std::nan("");
  expect_error([&] { hand_glb(model, nan); }, "hand glb export", {"non-finite"});
  const std::string missing = path("no/such/folder/hand.glb");
  EXPECT_THROW(write_hand_glb(missing, model, some_beta()), Error);
  EXPECT_FALSE(std::filesystem::exists(path("no")));
  write_hand_glb(path("hand.glb"), model, some_beta());
  EXPECT_EQ(read_file(path("hand.glb")), hand_glb(model, some_beta()));  // and deterministic
}

}  // namespace
}  // namespace glove
