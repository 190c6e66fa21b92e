#include "calibrate/real_eval.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <span>
#include <vector>

#include "common/error.h"

namespace glove {
namespace {

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Frame f fitted with (pose, β): its metrics at its own resolution and in the tile; the render
// and its part labels at its own resolution go to `depth` and `parts` when given.
FitMetrics frame_metrics(const HandModel& model, const RealEvalResult& r, size_t f,
                         const Pose& pose, const Eigen::VectorXd& beta, DepthImage* depth = nullptr,
                         LabelImage* parts = nullptr) {
  const Eigen::Matrix3Xf mesh = model.upsilon(pose, beta);
  const PreparedImage& im = r.images[f];
  const TileRenderer image_renderer(model.triangles(), model.triangle_parts(), im.camera.width,
                                    im.camera.height);
  DepthImage d;
  const LabelImage labels = image_renderer.render_labels(mesh, im.camera, &d);
  FitMetrics fm = fit_metrics(r.names[f], im.observed, im.mask, d);
  const TileRenderer renderer(model.triangles(), {}, r.frames[f].observed.width,
                              r.frames[f].observed.height);
  fm.iou_tile = fit_metrics(r.names[f], r.frames[f].observed, r.tile_masks[f],
                            renderer.render(mesh, r.frames[f].camera))
                    .iou;
  if (depth) *depth = std::move(d);
  if (parts) *parts = labels;
  return fm;
}

void measure(ModelEval& m, const HandModel& model, const RealEvalResult& r) {
  double abs_sum = 0;
  long n = 0;
  m.frames.clear();
  m.image_renders.clear();
  m.error_parts.clear();
  m.iou_min = 1, m.iou_mean = 0, m.iou_known_mean = 0, m.iou_tile_mean = 0, m.energy = 0;
  for (size_t f = 0; f < r.frames.size(); ++f) {
    const PreparedImage& im = r.images[f];
    DepthImage depth;
    LabelImage parts;
    FitMetrics fm = frame_metrics(model, r, f, m.result.poses[f], m.result.beta, &depth, &parts);
    m.image_renders.push_back(std::move(depth));
    m.error_parts.push_back(
        silhouette_error_parts(r.names[f], im.observed, im.mask, m.image_renders.back(), parts));
    fm.golden = m.result.energies_final[f].golden;
    fm.prior = m.result.energies_final[f].prior;
    abs_sum += fm.depth_mae_mm * fm.depth_pixels;
    n += fm.depth_pixels;
    m.iou_mean += fm.iou / r.frames.size();
    m.iou_min = std::min(m.iou_min, fm.iou);
    m.iou_known_mean += fm.iou_known / r.frames.size();
    m.iou_tile_mean += fm.iou_tile / r.frames.size();
    m.energy += fm.energy();
    m.frames.push_back(fm);
  }
  m.depth_mae_mm = n ? abs_sum / n : 0;
}

// The pose prior of the whole evaluation: the initializer's, and the calibrations' with it.
const PosePrior& eval_prior(const RealEvalOptions& o) {
  return o.init.prior ? *o.init.prior : PosePrior::default_prior();
}

// The settings of both fits: `fit` with the initializer's search settings and seed.
PersonalizationOptions fit_options(const RealEvalOptions& o) {
  PersonalizationOptions p = o.fit;
  p.search = o.init;
  return p;
}

// RealEvalOptions::holdout.
template <class Log>
void run_holdout(RealEvalResult& r, const HandModel& model, const PosePrior& prior,
                 const RealEvalOptions& o, const Log& log) {
  const auto t = std::chrono::steady_clock::now();
  HoldoutEval& h = r.holdout;
  // The held-out frame's pose gets every step of the template fit (a pose-only fit with a fixed
  // β, the re-search and the polish), so the two compare shapes, not searches. The fold's β
  // itself is one calibrate() from the initializer's poses.
  PersonalizationOptions pose_only = fit_options(o);
  pose_only.calibration.energy.optimize_shape = false;
  pose_only.log = nullptr;
  double abs_sum = 0;
  long n = 0;
  h.iou_min = 1;
  for (size_t f = 0; f < r.frames.size(); ++f) {
    std::vector<CalibrationFrame> others;
    for (size_t g = 0; g < r.frames.size(); ++g)
      if (g != f) others.push_back(r.frames[g]);
    const Eigen::VectorXd beta =
        calibrate(model, others, prior, o.fit.calibration, model.mean_shape()).beta;
    const std::vector<CalibrationFrame> one{r.frames[f]};
    const CalibrationResult fit = personalize(model, one, prior, pose_only, beta).fit;
    FitMetrics fm = frame_metrics(model, r, f, fit.poses[0], beta);
    fm.golden = fit.energies_final[0].golden;
    fm.prior = fit.energies_final[0].prior;
    char line[256];
    std::snprintf(line, sizeof line, "held out %s: IoU %.3f, depth MAE %.2f mm (template %.3f)",
                  r.names[f].c_str(), fm.iou, fm.depth_mae_mm, r.template_fit.frames[f].iou);
    log(line);
    abs_sum += fm.depth_mae_mm * fm.depth_pixels;
    n += fm.depth_pixels;
    h.iou_mean += fm.iou / r.frames.size();
    h.iou_min = std::min(h.iou_min, fm.iou);
    h.betas.push_back(beta);
    h.poses.push_back(fit.poses[0]);
    h.frames.push_back(fm);
  }
  h.depth_mae_mm = n ? abs_sum / n : 0;
  h.seconds = since(t);
  r.holdout_run = true;
}

}  // namespace

FitMetrics fit_metrics(const std::string& name, const DepthImage& obs, const LabelImage& mask,
                       const DepthImage& rendered) {
  if (rendered.width != obs.width || rendered.height != obs.height || mask.width != obs.width ||
      mask.height != obs.height)
    throw Error(name, "fit metrics: image sizes differ");
  long inter = 0, uni = 0, uni_known = 0, n = 0;
  double abs_sum = 0;
  for (size_t i = 0; i < obs.depth.size(); ++i) {
    const bool hit = rendered.depth[i] < kBackgroundDepth;
    const bool hand = mask.label[i] != 0;
    inter += hit && hand;
    uni += hit || hand;
    const float z = obs.depth[i];
    // Unknown pixels outside the mask (wrist, forearm, occluders; observed 0) do not count
    // against the model in this variant.
    uni_known += hand || (hit && z != 0);
    if (hit && hand && z > 0 && z < kBackgroundDepth) {
      abs_sum += std::abs(double(z) - rendered.depth[i]);
      ++n;
    }
  }
  FitMetrics m;
  m.iou = uni ? double(inter) / uni : 0;
  m.iou_known = uni_known ? double(inter) / uni_known : 0;
  m.depth_pixels = n;
  m.depth_mae_mm = n ? 1000.0 * abs_sum / n : 0;
  return m;
}

const char* patch_kind_name(SilhouetteErrorParts::Kind kind) {
  switch (kind) {
    case SilhouetteErrorParts::Kind::kModelOverFree:
      return "model over free space";
    case SilhouetteErrorParts::Kind::kMaskMissed:
      return "mask missed";
    case SilhouetteErrorParts::Kind::kModelOverUnknown:
      return "model over unknown";
    case SilhouetteErrorParts::Kind::kNone:
      break;
  }
  return "none";
}

SilhouetteErrorParts silhouette_error_parts(const std::string& name, const DepthImage& obs,
                                            const LabelImage& mask, const DepthImage& rendered,
                                            const LabelImage& labels, int radius) {
  const int W = obs.width, H = obs.height;
  for (const auto& [w, h] :
       {std::pair{rendered.width, rendered.height}, std::pair{mask.width, mask.height},
        std::pair{labels.width, labels.height}})
    if (w != W || h != H) throw Error(name, "silhouette error parts: image sizes differ");
  SilhouetteErrorParts out;
  auto part_at = [&](int i) {
    const int p = labels.label[i];
    return p < kNumHandParts ? p : 0;
  };
  // Whether a pixel across the mask's edge (outside the image counts as outside the mask) is
  // among the 8 neighbours of (x, y).
  auto at_edge = [&](int x, int y, bool hand) {
    for (int v = y - 1; v <= y + 1; ++v)
      for (int u = x - 1; u <= x + 1; ++u) {
        const bool in = u >= 0 && v >= 0 && u < W && v < H && mask.label[v * W + u] != 0;
        if (in != hand) return true;
      }
    return false;
  };
  // Each error pixel's kind, for the patches below.
  using Kind = SilhouetteErrorParts::Kind;
  std::vector<Kind> kind(size_t(W) * H, Kind::kNone);
  long inter = 0, uni = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const int i = y * W + x;
      const bool hit = rendered.depth[i] < kBackgroundDepth, hand = mask.label[i] != 0;
      inter += hit && hand;
      uni += hit || hand;
      if (hit != hand && at_edge(x, y, hand)) ++out.at_mask_edge;
      if (hit && !hand) {
        if (obs.depth[i] == 0) {
          ++out.model_over_unknown;
          kind[i] = Kind::kModelOverUnknown;
        } else {
          ++out.model_only[part_at(i)];
          kind[i] = Kind::kModelOverFree;
        }
      } else if (hand && !hit) {
        kind[i] = Kind::kMaskMissed;
        // The nearest model pixel (Euclidean, within the radius) names the part that falls short.
        int best = 0, best_d2 = radius * radius + 1;
        for (int v = std::max(0, y - radius); v <= std::min(H - 1, y + radius); ++v)
          for (int u = std::max(0, x - radius); u <= std::min(W - 1, x + radius); ++u) {
            const int k = v * W + u, d2 = (u - x) * (u - x) + (v - y) * (v - y);
            if (d2 < best_d2 && rendered.depth[k] < kBackgroundDepth)
              best_d2 = d2, best = part_at(k);
          }
        ++out.mask_only[best];
      }
    }

  // The largest 8-connected patch of error pixels of one kind.
  std::vector<char> seen(kind.size(), 0);
  std::vector<int> stack;
  for (int s = 0; s < W * H; ++s) {
    if (kind[s] == Kind::kNone || seen[s]) continue;
    SilhouetteErrorParts::Patch p;
    p.kind = kind[s];
    p.x0 = W, p.y0 = H;
    seen[s] = 1, stack.push_back(s);
    while (!stack.empty()) {
      const int i = stack.back(), x = i % W, y = i / W;
      stack.pop_back();
      ++p.pixels;
      p.x0 = std::min(p.x0, x), p.x1 = std::max(p.x1, x);
      p.y0 = std::min(p.y0, y), p.y1 = std::max(p.y1, y);
      for (int v = std::max(0, y - 1); v <= std::min(H - 1, y + 1); ++v)
        for (int u = std::max(0, x - 1); u <= std::min(W - 1, x + 1); ++u) {
          const int k = v * W + u;
          if (kind[k] == kind[s] && !seen[k]) seen[k] = 1, stack.push_back(k);
        }
    }
    if (p.pixels > out.largest_patch.pixels) out.largest_patch = p;
  }
  // Missed mask pixels would join the intersection; model pixels would leave the union.
  const long n = out.largest_patch.pixels;
  const bool missed = out.largest_patch.kind == Kind::kMaskMissed;
  const long inter_without = inter + (missed ? n : 0), uni_without = uni - (missed ? 0 : n);
  out.iou_without_largest_patch = uni_without ? double(inter_without) / uni_without : 0;
  return out;
}

RealEvalResult evaluate_real_frames(const FrameSet& set, const RealEvalOptions& o) {
  auto log = [&](const std::string& s) {
    if (o.log) o.log(s);
  };
  RealEvalResult r;
  r.source = set.source;
  if (set.frames.empty()) throw Error(set.source, "no frames to evaluate");
  const Handedness hand = frame_set_handedness(set, "evaluate one hand at a time");
  if (o.holdout && set.frames.size() < 2)
    throw Error(set.source, "the leave-one-out evaluation needs at least two frames, got " +
                                std::to_string(set.frames.size()));
  const HandModel model = HandModel::load_default(o.K, hand);
  const Eigen::VectorXd beta0 = model.mean_shape();

  // Initialization, and the tiles: cropped from the mask's bounding box, so the tile (and the
  // metrics) do not depend on the poses being compared.
  const auto t_init = std::chrono::steady_clock::now();
  for (const LoadedFrame& f : set.frames) {
    PoseInitReport rep;
    LoadedFrame masked = f;
    masked.mask = f.mask ? *f.mask : initialization_mask(f, o.init);
    masked.initial_pose = initialize_pose(f, model, beta0, o.init, &rep);
    char line[256];
    std::snprintf(line, sizeof line,
                  "init %s: energy %.4g (search %.4g, digit search %.4g), %d tiles, %.2f s",
                  f.name.c_str(), rep.energy, rep.search_energy, rep.digit_energy,
                  rep.hypotheses_rendered, rep.seconds);
    log(line);
    r.init.push_back(rep);
    r.names.push_back(f.name);
    PreparedImage im = prepare_image(masked, o.init.preparation);
    r.frames.push_back(prepare_calibration_frame(masked, im, *masked.initial_pose, o.tile));
    r.tile_masks.push_back(resample_to_tile(im.mask, im.camera, im.window, o.tile, o.tile));
    r.images.push_back(std::move(im));
  }
  r.init_seconds = since(t_init);
  {
    std::vector<double> energies;
    for (const PoseInitReport& rep : r.init) energies.push_back(rep.energy);
    r.handedness = check_handedness(set.frames, energies, o.K, o.init, o.handedness_check);
    if (r.handedness.ran) log(handedness_check_line(r.handedness));
    if (const std::string w = handedness_warning(r.handedness); !w.empty()) log("warning: " + w);
  }

  const PosePrior& prior = eval_prior(o);
  PersonalizationOptions po = fit_options(o);
  po.log = [&](const std::string& s) { log("template " + s); };
  po.calibration.energy.optimize_shape = false;
  auto t = std::chrono::steady_clock::now();
  r.template_steps = personalize(model, r.frames, prior, po, beta0, r.names);
  r.template_fit.result = r.template_steps.fit;
  r.template_fit.seconds = since(t);
  measure(r.template_fit, model, r);
  log("template: " + r.template_fit.result.summary.brief_report());

  po = fit_options(o);
  po.log = [&](const std::string& s) { log("personalized " + s); };
  t = std::chrono::steady_clock::now();
  r.personalized_steps = personalize(model, r.frames, prior, po, beta0, r.names);
  r.personalized.result = r.personalized_steps.fit;
  r.personalized.seconds = since(t);
  measure(r.personalized, model, r);
  log("personalized: " + r.personalized.result.summary.brief_report());
  if (o.holdout) run_holdout(r, model, prior, o, log);
  return r;
}

}  // namespace glove
