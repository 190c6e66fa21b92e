// glove render: pose and shape a hand, render it with given intrinsics, write depth and mesh.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "apps/commands.h"
#include "apps/output.h"
#include "common/error.h"
#include "io/depth_io.h"
#include "io/frame_manifest.h"
#include "io/intrinsics_io.h"
#include "io/mesh_io.h"
#include "io/pose_io.h"
#include "model/hand_model.h"
#include "render/tile_renderer.h"

namespace glove::cli {
namespace {

constexpr double kCoarsestRenderUnitM = 0.01;

struct RenderArgs {
  std::string pose, beta, intrinsics, out = "render-out";
  int K = 5;
};

void run_render(const RenderArgs& a) {
  check_output_dir(a.out, {a.pose, a.intrinsics}, {"depth.png", "mesh.ply"});
  const Intrinsics K = read_intrinsics_json(a.intrinsics);
  const Pose theta = read_pose_json(a.pose);
  const HandModel model = HandModel::load_default(a.K, K.handedness);
  const Eigen::VectorXd beta =
      a.beta.empty() ? model.mean_shape() : parse_beta(a.beta, a.K, "--beta");
  const Eigen::Matrix3Xf mesh = model.upsilon(theta, beta);
  const TileRenderer renderer(model.triangles(), model.triangle_parts(), K.width, K.height);
  const DepthImage depth = renderer.render(mesh, K);
  int hits = 0;
  float z_near = kBackgroundDepth, z_far = 0;
  for (float z : depth.depth)
    if (z < kBackgroundDepth) ++hits, z_near = std::min(z_near, z), z_far = std::max(z_far, z);
  // An all-background depth.png is a file every other command refuses as an empty frame.
  if (hits == 0)
    throw Error(a.pose,
                "the posed hand is not in view of the camera of " + a.intrinsics +
                    " (behind it, outside the image, or nearer than " +
                    std::to_string(static_cast<int>(std::lround(100 * renderer.near_plane()))) +
                    " cm): nothing written");
  // Nor is a hand where no depth camera sees one: the loaders would take it for a wrong
  // depth_unit. Measured as they measure a frame without a mask.
  if (const double at = *hand_distance_m(depth); at < kNearestHandM || at > kFarthestHandM) {
    char what[200];
    std::snprintf(what, sizeof what,
                  "the posed hand lies %.3g m from the camera, where no depth camera sees a hand "
                  "(%.2g to %.0f m) and no command reads a frame; nothing written",
                  at, kNearestHandM, kFarthestHandM);
    throw Error(a.pose, what);
  }
  // Counts of depth_unit in 16 bits: the hand's depths must neither round to 0 (read back as no
  // measurement) nor pass 65535 units (clamped).
  if (std::round(z_near / K.depth_unit) < 1 || z_far / K.depth_unit > 65535) {
    char what[200];
    std::snprintf(what, sizeof what,
                  "depth_unit %g m cannot hold the hand's depths, %.3f to %.3f m, in a 16-bit PNG "
                  "(1 to 65535 units); nothing written",
                  K.depth_unit, z_near, z_far);
    throw Error(a.intrinsics, what);
  }
  // Nor a unit so coarse that the hand's relief is gone: at 0.5 m per unit every hand pixel is
  // one value. A centimetre is the coarsest that keeps a hand's few centimetres of depth.
  if (K.depth_unit > kCoarsestRenderUnitM) {
    const long levels = std::lround(z_far / K.depth_unit) - std::lround(z_near / K.depth_unit) + 1;
    char what[240];
    std::snprintf(what, sizeof what,
                  "depth_unit %g m would store the hand's depths, %.3f to %.3f m, as %ld value%s: "
                  "its shape would be lost (at most %g m per unit); nothing written",
                  K.depth_unit, z_near, z_far, levels, levels == 1 ? "" : "s",
                  kCoarsestRenderUnitM);
    throw Error(a.intrinsics, what);
  }
  begin_output_dir(a.out);
  // In the camera's own depth unit, so the same intrinsics file reads it back.
  write_depth_png(a.out + "/depth.png", depth, K.depth_unit);
  write_ply(a.out + "/mesh.ply", mesh, model.triangles(), {}, model.corner_uv());
  std::printf(
      "rendered %dx%d, %d hand pixels; wrote %s/depth.png (16-bit, units of %g m) and %s/mesh.ply "
      "(%d vertices, %d triangles)\n",
      K.width, K.height, hits, a.out.c_str(), K.depth_unit, a.out.c_str(), model.num_vertices(),
      static_cast<int>(model.triangles().cols()));
}

}  // namespace

void add_render_command(CLI::App& app) {
  auto a = std::make_shared<RenderArgs>();
  auto* c =
      app.add_subcommand("render", "Render a posed, shaped hand to a 16-bit depth PNG and a PLY");
  c->add_option("--pose", a->pose, "pose JSON (28 named parameters; metres and degrees)")
      ->required()
      ->check(kNonEmptyPath);
  c->add_option("--beta", a->beta, "shape coefficients, comma separated (default beta_mean)")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            if (text.empty()) return "a list of numbers, not \"\" (leave --beta out for beta_mean)";
            // The list itself here (exit 105, as for other option values); what depends on --K
            // (the count, the range of each beta_k) when the command runs.
            try {
              parse_number_list(text, "--beta");
            } catch (const Error& e) {
              return e.problem();
            }
            return {};
          },
          "LIST"));
  c->add_option("--K", a->K, "shape basis size")
      ->check(CLI::Range(1, kMaxShapeDims))
      ->capture_default_str();
  c->add_option("--intrinsics", a->intrinsics, "camera intrinsics JSON")
      ->required()
      ->check(kNonEmptyPath);
  c->add_option("--out", a->out, "output directory")->check(kPathValue)->capture_default_str();
  c->callback([a] { run_render(*a); });
}

}  // namespace glove::cli
