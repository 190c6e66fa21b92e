// Calibrates a small synthetic subject through the installed headers and libraries, writes a
// depth PNG (io: libpng) and a convergence plot (report: cairo), and says how far it got.
// Exit status: 0 when everything agreed and the fit recovered the size, 1 otherwise.
#include <cmath>
#include <cstdio>
#include <string>

#include "calibrate/calibrator.h"
#include "calibrate/synthetic.h"
#include "energy/pose_prior.h"
#include "io/depth_io.h"
#include "model/build_info.h"
#include "model/hand_model.h"
#include "report/plots.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: glove_consumer OUT_DIR\n");
    return 2;
  }
  const std::string out = argv[1];
  const std::string disagreement = glove::check_build_agrees_with_library();
  if (!disagreement.empty()) {
    std::fprintf(stderr, "%s\n", disagreement.c_str());
    return 1;
  }
  try {
    const glove::HandModel model = glove::HandModel::load_default(2);
    const glove::PosePrior& prior = glove::PosePrior::default_prior();
    glove::SyntheticOptions so;
    so.frames = 2;
    so.shape_dims = 2;
    so.tile_size = 64;
    so.seed = 4;
    const glove::SyntheticSubject s = glove::make_synthetic_subject(model, prior, so);
    const glove::CalibrationResult r = glove::calibrate(model, s.frames, prior);
    glove::write_depth_png_mm(out + "/observed_0.png", s.frames[0].observed);
    glove::write_convergence_png(out + "/convergence.png", r.summary);
    const double err = std::abs(r.beta[0] - s.beta_gt[0]);
    std::printf("vertices %d, triangles %d; %s; |beta1 - gt| = %.4f\n", model.num_vertices(),
                int(model.triangles().cols()), r.summary.brief_report().c_str(), err);
    return r.summary.final_energy < r.summary.initial_energy && err < 0.02 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "glove_consumer: %s\n", e.what());
    return 1;
  }
}
