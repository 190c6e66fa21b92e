// End-to-end calibration on small synthetic problems, and the finite-difference machinery.
#include <gtest/gtest.h>

#include "calibrate/calibrator.h"
#include "calibrate/synthetic.h"
#include "common/error.h"

namespace glove {
namespace {

TEST(Calibration, SmallSyntheticSubjectRecoversShape) {
  const HandModel model = HandModel::load_default(2);
  SyntheticOptions so;
  so.frames = 3;
  so.shape_dims = 2;
  so.tile_size = 64;
  so.seed = 4;
  const PosePrior& prior = PosePrior::default_prior();
  SyntheticSubject s = make_synthetic_subject(model, prior, so);
  s.beta_gt << 1.08, 0.8;  // a clearly non-template subject
  // Re-render with the chosen ground truth.
  so.seed = 4;
  const TileRenderer r(model.triangles(), {}, 64, 64);
  for (int f = 0; f < so.frames; ++f)
    s.frames[f].observed = r.render(model.upsilon(s.poses_gt[f], s.beta_gt), s.frames[f].camera);
  const CalibrationResult res = calibrate(model, s.frames, prior);
  std::printf("%s\nbeta_est %f %f  gt %f %f\n", res.summary.brief_report().c_str(), res.beta[0],
              res.beta[1], s.beta_gt[0], s.beta_gt[1]);
  EXPECT_LT(res.summary.final_energy, res.summary.initial_energy);
  EXPECT_NEAR(res.beta[0], s.beta_gt[0], 0.02);
  const Eigen::VectorXd err = rest_vertex_errors(model, res.beta, s.beta_gt);
  const Eigen::VectorXd err0 = rest_vertex_errors(model, model.mean_shape(), s.beta_gt);
  // At 64 x 64 (≈4 mm pixels) and three frames the scale is found well, the 2.3 %-per-SD
  // elongation only roughly: the stated tolerance is half the template's error.
  EXPECT_LT(err.mean(), 0.5 * err0.mean());
}

}  // namespace
}  // namespace glove
