// glove export: a model file (or the template) as the rigged hand glb, for either hand.
#include <cstdio>
#include <memory>
#include <string>

#include "apps/commands.h"
#include "apps/output.h"
#include "common/handedness.h"
#include "io/hand_glb.h"
#include "io/model_file.h"
#include "model/hand_model.h"

namespace glove::cli {
namespace {

struct ExportArgs {
  std::string model = "template", hand = "model", out = "hand.glb";
  int K = 5;
  bool K_given = false;
};

void run_export(const ExportArgs& a) {
  const bool from_file = a.model != "template";
  if (a.K_given && from_file)
    throw Error("--K", "the model file " + a.model + " sets K; --K is for the template only");
  check_output_file(a.out, {from_file ? a.model : ""});
  PersonalizedModel m;
  if (from_file) {
    m = read_personalized_model(a.model);
  } else {
    m.K = a.K;
    m.beta = HandModel::load_default(a.K).mean_shape();
  }
  // The other hand of the same person: the same β on the mirrored template.
  const Handedness hand = a.hand == "model" ? m.handedness : *parse_handedness(a.hand);
  const HandModel model = HandModel::load_default(m.K, hand);
  write_hand_glb(a.out, model, m.beta);
  std::printf("wrote %s: the %s hand of %s (K = %d, beta %s), %d surface vertices, %d joints%s\n",
              a.out.c_str(), handedness_name(hand), from_file ? a.model.c_str() : "the template",
              m.K, format_vector(m.beta).c_str(), model.num_vertices(), kNumJoints,
              model.corner_uv().cols() > 0 ? ", the template's texture coordinates" : "");
}

}  // namespace

void add_export_command(CLI::App& app) {
  auto a = std::make_shared<ExportArgs>();
  auto* c = app.add_subcommand(
      "export",
      "Write a hand model as a rigged glTF (.glb) with the WebXR hand skeleton, for engines and "
      "WebXR hand rendering");
  c->add_option("--model", a->model,
                "personalized.json from glove calibrate or eval real, or 'template' (beta_mean)")
      ->check(kNonEmptyPath)
      ->capture_default_str();
  c->add_option("--hand", a->hand,
                "right, left, or model (the model file's hand); the other hand is the mirror "
                "image with the same shape")
      ->check(CLI::IsMember({"right", "left", "model"}))
      ->capture_default_str();
  auto* K_opt = c->add_option("--K", a->K, "shape basis size of --model template")
                    ->check(CLI::Range(1, kMaxShapeDims))
                    ->capture_default_str();
  c->add_option("--out", a->out, "output .glb file")->check(kPathValue)->capture_default_str();
  c->callback([a, K_opt] {
    a->K_given = K_opt->count() > 0;
    run_export(*a);
  });
}

}  // namespace glove::cli
