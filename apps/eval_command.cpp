// glove eval: evaluations. `glove eval real`: init + template + personalized fits on real frames
// with masks (issue 4, §4); `glove eval robustness` lives in apps/eval_robustness.cpp.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/fit_args.h"
#include "apps/output.h"
#include "calibrate/fit_checks.h"
#include "calibrate/real_eval.h"
#include "common/error.h"
#include "io/file.h"
#include "io/frame_manifest.h"
#include "io/hand_glb.h"
#include "model/build_info.h"
#include "report/html_report.h"
#include "report/silhouette.h"

namespace glove::cli {
namespace {

struct EvalRealArgs {
  std::string frames, out = "eval-real-out";
  int K = 5;
  FitArgs fit;
  bool holdout = false;
};

nlohmann::ordered_json vec(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

// The silhouette errors by hand part, summed over frames.
SilhouetteErrorParts total_error_parts(const ModelEval& m) {
  SilhouetteErrorParts t;
  for (const SilhouetteErrorParts& e : m.error_parts) {
    for (int k = 0; k < kNumHandParts; ++k)
      t.model_only[k] += e.model_only[k], t.mask_only[k] += e.mask_only[k];
    t.model_over_unknown += e.model_over_unknown;
    t.at_mask_edge += e.at_mask_edge;
  }
  return t;
}

nlohmann::ordered_json error_parts_json(const SilhouetteErrorParts& e) {
  nlohmann::ordered_json over, missed;
  for (int k = 1; k < kNumHandParts; ++k) over[hand_part_name(HandPart(k))] = e.model_only[k];
  missed["no model part within 8 px"] = e.mask_only[0];
  for (int k = 1; k < kNumHandParts; ++k) missed[hand_part_name(HandPart(k))] = e.mask_only[k];
  return {{"model_over_free_space_by_part", over},
          {"mask_missed_by_nearest_part", missed},
          {"model_over_unknown", e.model_over_unknown},
          {"at_mask_edge", e.at_mask_edge}};
}

// "frame 1: 65 px model over free space at x 138-146, y 132-154 (IoU without it 0.937); ...".
std::string largest_patch_list(const std::vector<std::string>& names,
                               const std::vector<SilhouetteErrorParts>& parts) {
  std::string s;
  for (size_t f = 0; f < parts.size() && f < names.size(); ++f) {
    const SilhouetteErrorParts::Patch& p = parts[f].largest_patch;
    char buf[200];
    std::snprintf(buf, sizeof buf, "%s%s: %ld px %s at x %d-%d, y %d-%d (IoU without it %.3f)",
                  f ? "; " : "", names[f].c_str(), p.pixels, patch_kind_name(p.kind), p.x0, p.x1,
                  p.y0, p.y1, parts[f].iou_without_largest_patch);
    s += buf;
  }
  return s;
}

// A frame's errors with its largest patch, which a sum over frames has not.
nlohmann::ordered_json frame_error_parts_json(const SilhouetteErrorParts& e) {
  nlohmann::ordered_json j = error_parts_json(e);
  const SilhouetteErrorParts::Patch& p = e.largest_patch;
  j["largest_patch"] = {{"pixels", p.pixels},
                        {"kind", patch_kind_name(p.kind)},
                        {"box_x0_y0_x1_y1", {p.x0, p.y0, p.x1, p.y1}}};
  j["iou_without_largest_patch"] = e.iou_without_largest_patch;
  return j;
}

// The share of the silhouette error pixels in `t` that touch the mask's edge, as "82 %".
std::string edge_percent(const SilhouetteErrorParts& t) {
  long all = t.model_over_unknown;
  for (int k = 0; k < kNumHandParts; ++k) all += t.model_only[k] + t.mask_only[k];
  char s[32];
  std::snprintf(s, sizeof s, "%.0f %%", all ? 100.0 * double(t.at_mask_edge) / double(all) : 0.0);
  return s;
}

// "palm 812, index 203, ..." largest first; `with_none` adds the pixels with no part near.
std::string part_list(const std::array<long, kNumHandParts>& n, bool with_none) {
  std::vector<int> k;
  for (int i = 1; i < kNumHandParts; ++i)
    if (n[i] > 0) k.push_back(i);
  std::stable_sort(k.begin(), k.end(), [&](int a, int b) { return n[a] > n[b]; });
  std::string s;
  for (int i : k)
    s += (s.empty() ? "" : ", ") + std::string(hand_part_name(HandPart(i))) + " " +
         std::to_string(n[i]);
  if (with_none && n[0] > 0)
    s += (s.empty() ? "" : ", ") + std::string("no part within 8 px ") + std::to_string(n[0]);
  return s.empty() ? "no part" : s;
}

nlohmann::ordered_json model_json(const ModelEval& m, const RealEvalResult& r) {
  nlohmann::ordered_json frames = nlohmann::ordered_json::array();
  for (size_t f = 0; f < m.frames.size(); ++f)
    frames.push_back({{"name", r.names[f]},
                      {"iou", m.frames[f].iou},
                      {"iou_excluding_unknown", m.frames[f].iou_known},
                      {"iou_tile", m.frames[f].iou_tile},
                      {"depth_mae_mm", m.frames[f].depth_mae_mm},
                      {"depth_pixels", m.frames[f].depth_pixels},
                      {"energy", m.frames[f].energy()},
                      {"golden", m.frames[f].golden},
                      {"prior", m.frames[f].prior},
                      {"silhouette_errors", frame_error_parts_json(m.error_parts[f])}});
  return {{"total",
           {{"iou", m.iou_mean},
            {"iou_min", m.iou_min},
            {"iou_excluding_unknown", m.iou_known_mean},
            {"iou_tile", m.iou_tile_mean},
            {"depth_mae_mm", m.depth_mae_mm},
            {"energy", m.energy},
            {"silhouette_errors", error_parts_json(total_error_parts(m))}}},
          {"beta", vec(m.result.beta)},
          {"seconds", m.seconds},
          {"iterations", m.result.summary.iterations},
          {"termination", to_string(m.result.summary.termination)},
          {"frames", frames}};
}

void run_eval_real(const EvalRealArgs& a) {
  namespace fs = std::filesystem;
  const FrameSet set = load_frames_with_warnings(a.frames, "eval real");
  for (const LoadedFrame& f : set.frames)
    if (!f.mask)
      throw Error(set.source, f.name +
                                  " has no mask; `glove eval real` measures the fit against "
                                  "the mask, so every frame needs one");
  std::vector<std::string> outputs = {
      "metrics.json",      "report.html",       "convergence.png", "heatmap_signed.png",
      "heatmap_final.png", "personalized.json", "personalized.glb"};
  for (const char* stem : {"overlay_", "silhouette_"})
    for (std::string& n : numbered_names(stem, static_cast<int>(set.frames.size()), ".png"))
      outputs.push_back(std::move(n));
  const std::vector<std::string> inputs = frame_set_files(set);
  check_output_dir(a.out, inputs, outputs);
  const std::vector<std::string> frame_warnings = warn_about_frames(set, "eval real");

  int with_pose = 0;
  for (const LoadedFrame& f : set.frames) with_pose += f.initial_pose ? 1 : 0;
  if (with_pose > 0)
    std::fprintf(stderr,
                 "eval real: note: %d frame(s) of %s have a pose; eval real measures the whole "
                 "pipeline, so it initializes every frame itself and does not use them\n",
                 with_pose, set.source.c_str());
  RealEvalOptions o;
  o.K = a.K;
  o.tile = a.fit.tile;
  o.init = a.fit.init();
  o.fit = a.fit.fit();
  o.holdout = a.holdout;
  o.handedness_check = a.fit.handedness_check();
  o.log = [](const std::string& s) { std::fprintf(stderr, "eval real: %s\n", s.c_str()); };
  const RealEvalResult r = evaluate_real_frames(set, o);

  // Targets of issue 4 §4.
  const ModelEval &T = r.template_fit, &P = r.personalized;
  const SilhouetteErrorParts Te = total_error_parts(T), Pe = total_error_parts(P);
  const bool iou_ok = P.iou_min >= 0.90, mae_ok = P.depth_mae_mm <= 8.0,
             better = P.iou_mean > T.iou_mean && P.depth_mae_mm < T.depth_mae_mm;
  nlohmann::ordered_json m;
  m["source"] = set.source;
  m["frames"] = set.frames.size();
  m["K"] = a.K;
  m["tile_size"] = a.fit.tile;
  // The figures below are reproducible to the bit by the same binary (a build of the same
  // compiler and instruction set; docs/architecture.md).
  m["instruction_set"] = library_instruction_set();
  m["init"] = {
      {"seconds", r.init_seconds}, {"seed", a.fit.seed}, {"restarts", a.fit.init_restarts}};
  m["polish_rounds"] = o.fit.polish_rounds;
  nlohmann::ordered_json init_frames = nlohmann::ordered_json::array();
  for (size_t f = 0; f < r.init.size(); ++f)
    init_frames.push_back({{"name", r.names[f]},
                           {"energy", r.init[f].energy},
                           {"golden", r.init[f].golden},
                           {"seconds", r.init[f].seconds}});
  m["init"]["frames"] = init_frames;
  m["handedness_check"] = handedness_check_json(r.handedness);
  m["template"] = model_json(T, r);
  m["personalized"] = model_json(P, r);
  m["template"]["reinit"] = reinit_json(r.template_steps);
  m["template"]["reinit"]["polished_frames"] = r.template_steps.polished_frames;
  m["personalized"]["shape_starts"] = shape_starts_json(r.personalized_steps);
  m["personalized"]["reinit"] = reinit_json(r.personalized_steps);
  m["personalized"]["reinit"]["polished_frames"] = r.personalized_steps.polished_frames;
  if (r.holdout_run) {
    const HoldoutEval& h = r.holdout;
    nlohmann::ordered_json hf = nlohmann::ordered_json::array();
    for (size_t f = 0; f < h.frames.size(); ++f)
      hf.push_back({{"name", r.names[f]},
                    {"iou", h.frames[f].iou},
                    {"iou_excluding_unknown", h.frames[f].iou_known},
                    {"depth_mae_mm", h.frames[f].depth_mae_mm},
                    {"energy", h.frames[f].energy()},
                    {"template_iou", T.frames[f].iou},
                    {"beta", vec(h.betas[f])}});
    m["holdout"] = {
        {"protocol",
         "per frame: beta calibrated on the other frames, then this frame's pose alone fitted "
         "with it; the template fit (beta_mean) sees no frame's shape either"},
        {"total",
         {{"iou", h.iou_mean},
          {"iou_min", h.iou_min},
          {"depth_mae_mm", h.depth_mae_mm},
          {"template_iou", T.iou_mean},
          {"template_depth_mae_mm", T.depth_mae_mm}}},
        {"seconds", h.seconds},
        {"frames", hf}};
  }
  m["targets"] = {{"personalized_iou_min_ge_0.90", iou_ok},
                  {"personalized_depth_mae_le_8mm", mae_ok},
                  {"personalized_better_than_template", better}};

  begin_output_dir(a.out, "report.html");
  remove_stale_frame_outputs(a.out, {{"overlay_", ".png"}, {"silhouette_", ".png"}}, outputs,
                             inputs, {"heatmap_initial.png"});
  const std::string dir = a.out;
  write_ordered_json(dir + "/metrics.json", m);
  const HandModel model = HandModel::load_default(a.K, set.frames.front().camera.handedness);
  {
    // The personalized fit as a model file, for `glove track --model` (the same format as
    // `glove calibrate`'s).
    std::vector<std::string> depth_paths;
    for (const LoadedFrame& f : set.frames) depth_paths.push_back(f.depth_path);
    write_file_atomic(dir + "/personalized.json",
                      personalized_model_json(P.result, a.K, set.frames.front().camera.handedness,
                                              r.names, depth_paths, "", P.seconds)
                              .dump(2) +
                          "\n");
    write_hand_glb(dir + "/personalized.glb", model, P.result.beta);
  }
  // The report's "before" is the template fit (β_mean, poses fitted alone) and its "after" the
  // personalized one, so every overlay compares the two on the same data.
  CalibrationResult shown = P.result;
  shown.beta_initial = T.result.beta;  // β_mean, not the first calibration's start
  shown.poses_initial = T.result.poses;
  shown.energies_initial = T.result.energies_final;
  // E′ before → after as the frames table gives them: the template fit and the personalized
  // one, both after the pose polish (the LM summary's own figures predate the polish).
  shown.summary.initial_energy = 0;
  for (const auto& e : T.result.energies_final) shown.summary.initial_energy += e.golden + e.prior;
  shown.summary.final_energy = 0;
  for (const auto& e : P.result.energies_final) shown.summary.final_energy += e.golden + e.prior;
  nlohmann::json flat = {{"template IoU mean", T.iou_mean},
                         {"template IoU min", T.iou_min},
                         {"template depth MAE (mm)", T.depth_mae_mm},
                         {"personalized IoU mean", P.iou_mean},
                         {"personalized IoU min", P.iou_min},
                         {"personalized depth MAE (mm)", P.depth_mae_mm},
                         {"init seconds", r.init_seconds},
                         {"template seconds", T.seconds},
                         {"personalized seconds", P.seconds},
                         {"overlays",
                          "before = template (beta_mean, poses fitted alone), after = "
                          "personalized"}};
  if (r.holdout_run) {
    // Leave one out: each frame fitted with the β of the other frames.
    flat["held-out personalized IoU mean"] = r.holdout.iou_mean;
    flat["held-out personalized IoU min"] = r.holdout.iou_min;
    flat["held-out personalized depth MAE (mm)"] = r.holdout.depth_mae_mm;
  }
  CalibrationReportInputs in;
  in.title = "Real-data evaluation of " + set.source;
  in.model = &model;
  in.frames = r.frames;
  in.result = &shown;
  in.metrics = flat;
  in.max_overlays = int(r.frames.size());
  in.truncation = o.fit.calibration.energy.golden.truncation;
  in.overlay_labels = {"template", "personalized"};
  const std::string hand_warning = handedness_warning(r.handedness);
  in.warnings = frame_warnings;
  in.result_files = {{"personalized.glb", kRiggedHandFileWhat},
                     {"personalized.json",
                      "the personalized fit as Glove's model file, for glove "
                      "track --model"}};
  if (!hand_warning.empty()) in.warnings.push_back(hand_warning);
  // What calibrate says of its fit, said of the personalized one.
  std::vector<std::string> fit_warnings = check_fit(P.result, r.names);
  for (std::string& w : check_fit_silhouettes(model, r.frames, P.result, r.names))
    fit_warnings.push_back(std::move(w));
  in.warnings.insert(in.warnings.end(), fit_warnings.begin(), fit_warnings.end());
  {
    // The figures stdout prints, and the targets with what was measured against them.
    CalibrationReportInputs::Table per;
    per.title = "Template and personalized fit, per frame";
    per.header = {"frame", "template IoU", "IoU*", "MAE mm", "personalized IoU", "IoU*", "MAE mm"};
    auto fixed = [](double v, int digits) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.*f", digits, v);
      return std::string(buf);
    };
    auto f3 = [&](double v) { return fixed(v, 3); };
    auto f2 = [&](double v) { return fixed(v, 2); };
    for (size_t f = 0; f < r.frames.size(); ++f)
      per.rows.push_back({r.names[f], f3(T.frames[f].iou), f3(T.frames[f].iou_known),
                          f2(T.frames[f].depth_mae_mm), f3(P.frames[f].iou),
                          f3(P.frames[f].iou_known), f2(P.frames[f].depth_mae_mm)});
    per.rows.push_back({"total (IoU mean, MAE pooled)", f3(T.iou_mean), f3(T.iou_known_mean),
                        f2(T.depth_mae_mm), f3(P.iou_mean), f3(P.iou_known_mean),
                        f2(P.depth_mae_mm)});
    per.caption =
        "At the frames' own resolution against the masks as given. IoU*: the model's pixels over "
        "unknown non-mask pixels (wrist, forearm, sensor shadows) left out. MAE: mean absolute "
        "depth residual over the mask pixels the model covers.";
    CalibrationReportInputs::Table targets;
    targets.title = "Targets";
    targets.header = {"target", "measured", "met"};
    targets.rows = {
        {"personalized IoU >= 0.90 on every frame", "min " + f3(P.iou_min), iou_ok ? "yes" : "no"},
        {"personalized depth MAE <= 8 mm overall", f2(P.depth_mae_mm) + " mm",
         mae_ok ? "yes" : "no"},
        {"personalized better than the template on IoU and MAE",
         f3(P.iou_mean) + " vs " + f3(T.iou_mean) + ", " + f2(P.depth_mae_mm) + " vs " +
             f2(T.depth_mae_mm) + " mm",
         better ? "yes" : "no"}};
    in.tables = {per, targets};
  }
  in.extra_title = "Silhouettes against the masks";
  in.extra_text =
      "Each frame at its own resolution, cropped to the mask: grey where model and mask agree, "
      "blue where the mask has hand the model misses, red where the model covers free space "
      "(outside the mask, no depth or depth behind the hand), amber where it covers unknown "
      "pixels (the wrist and forearm the mask leaves out, and holes without depth the mask "
      "encloses: sensor shadows beside a bent finger). The IoU counts red and amber against "
      "the model; IoU* leaves amber out. Summed over the frames, the personalized fit's red "
      "pixels lie on " +
      part_list(Pe.model_only, false) + "; its blue pixels lie nearest to " +
      part_list(Pe.mask_only, true) + ". Of all its red, amber and blue pixels, " +
      edge_percent(Pe) +
      " touch the mask's edge (a pixel across it among their 8 neighbours): a contour off by "
      "one pixel rather than a misplaced part (metrics.json: silhouette_errors, per frame). "
      "The largest 8-connected patch of one kind in each frame (outlined in black on the "
      "personalized panel), and the frame's IoU without it (a part out of place, or a flaw of "
      "the mask such as a crack of missing depth): " +
      largest_patch_list(r.names, P.error_parts) + ".";
  for (size_t f = 0; f < r.frames.size(); ++f) {
    const std::string file = "silhouette_" + std::to_string(f) + ".png";
    const SilhouetteErrorParts::Patch& lp = P.error_parts[f].largest_patch;
    write_silhouette_png(
        dir + "/" + file, r.names[f], r.images[f].mask, r.images[f].observed,
        {{"template", T.image_renders[f], T.frames[f].iou},
         {"personalized", P.image_renders[f], P.frames[f].iou, lp.x0, lp.y0, lp.x1, lp.y1}},
        r.images[f].window);
    in.extra_figures.push_back({file, r.names[f] + " (" + file + ")"});
  }
  in.fit_seconds = P.seconds;
  write_calibration_report(dir, in);

  std::printf("%-12s %29s %29s\n", "", "template", "personalized");
  std::printf("%-12s %6s %6s %6s %7s  %6s %6s %6s %7s\n", "frame", "IoU", "IoU*", "tile", "MAE mm",
              "IoU", "IoU*", "tile", "MAE mm");
  for (size_t f = 0; f < r.frames.size(); ++f)
    std::printf("%-12s %6.3f %6.3f %6.3f %7.2f  %6.3f %6.3f %6.3f %7.2f\n", r.names[f].c_str(),
                T.frames[f].iou, T.frames[f].iou_known, T.frames[f].iou_tile,
                T.frames[f].depth_mae_mm, P.frames[f].iou, P.frames[f].iou_known,
                P.frames[f].iou_tile, P.frames[f].depth_mae_mm);
  std::printf("%-12s %6.3f %6.3f %6.3f %7.2f  %6.3f %6.3f %6.3f %7.2f  (IoU mean; MAE pooled)\n",
              "total", T.iou_mean, T.iou_known_mean, T.iou_tile_mean, T.depth_mae_mm, P.iou_mean,
              P.iou_known_mean, P.iou_tile_mean, P.depth_mae_mm);
  std::printf(
      "IoU and MAE at the frames' own resolution against the masks as given; IoU*: model pixels\n"
      "over unknown non-mask pixels (wrist, forearm, shadows) left out; tile: IoU in the %dx%d\n"
      "fitting tile against the mask upsampled to it\n",
      a.fit.tile, a.fit.tile);
  std::printf("silhouette errors, pixels over all frames (template / personalized), by part:\n");
  std::printf("  %-9s %15s %15s\n", "part", "model over free", "mask missed");
  for (int k = 0; k < kNumHandParts; ++k)
    std::printf("  %-9s %7ld / %5ld %7ld / %5ld\n", k == 0 ? "(none)" : hand_part_name(HandPart(k)),
                Te.model_only[k], Pe.model_only[k], Te.mask_only[k], Pe.mask_only[k]);
  std::printf("  model over unknown (wrist, forearm, shadows): %ld / %ld\n", Te.model_over_unknown,
              Pe.model_over_unknown);
  std::printf("  of all these, touching the mask's edge: %ld / %ld (%s / %s)\n", Te.at_mask_edge,
              Pe.at_mask_edge, edge_percent(Te).c_str(), edge_percent(Pe).c_str());
  std::printf("largest error patch of the personalized fit per frame (8-connected, one kind):\n");
  for (size_t f = 0; f < r.frames.size(); ++f) {
    const SilhouetteErrorParts& e = P.error_parts[f];
    const SilhouetteErrorParts::Patch& p = e.largest_patch;
    std::printf("  %-10s %5ld px %-22s x %d-%d, y %d-%d; IoU without it %.3f\n", r.names[f].c_str(),
                p.pixels, patch_kind_name(p.kind), p.x0, p.x1, p.y0, p.y1,
                e.iou_without_largest_patch);
  }
  std::printf("beta  %s; init %.1f s, template %.1f s, personalized %.1f s\n",
              format_vector(P.result.beta).c_str(), r.init_seconds, T.seconds, P.seconds);
  for (const auto& [label, p] :
       {std::pair{"template", &r.template_steps}, std::pair{"personalized", &r.personalized_steps}})
    if (p->reinit_run)
      std::printf("%s fit re-initialized with its beta: energy %.4g -> %.4g, %s\n", label,
                  p->first_energy, p->reinit_energy, p->reinit_kept ? "kept" : "first fit kept");
  if (r.holdout_run) {
    const HoldoutEval& h = r.holdout;
    std::printf("held out (beta from the other frames, the pose alone), IoU / MAE mm:\n");
    for (size_t f = 0; f < h.frames.size(); ++f)
      std::printf("  %-12s %6.3f %7.2f   (template %6.3f %7.2f)\n", r.names[f].c_str(),
                  h.frames[f].iou, h.frames[f].depth_mae_mm, T.frames[f].iou,
                  T.frames[f].depth_mae_mm);
    std::printf("  %-12s %6.3f %7.2f   (template %6.3f %7.2f), %.1f s\n", "total", h.iou_mean,
                h.depth_mae_mm, T.iou_mean, T.depth_mae_mm, h.seconds);
  }
  std::printf("targets: IoU >= 0.90 every frame: %s; MAE <= 8 mm: %s; better than template: %s\n",
              iou_ok ? "yes" : "NO", mae_ok ? "yes" : "NO", better ? "yes" : "NO");
  if (!hand_warning.empty()) std::fprintf(stderr, "eval real: warning: %s\n", hand_warning.c_str());
  for (const std::string& w : fit_warnings)
    std::fprintf(stderr, "eval real: warning: personalized fit: %s\n", w.c_str());
  std::printf(
      "wrote %s/metrics.json, personalized.json (for glove track --model), personalized.glb (the "
      "rigged hand) and report.html\n",
      dir.c_str());
}

}  // namespace

void add_eval_command(CLI::App& app) {
  auto* eval = app.add_subcommand("eval", "Evaluations on real and synthetic data");
  eval->require_subcommand(1);
  auto a = std::make_shared<EvalRealArgs>();
  auto* c = eval->add_subcommand(
      "real", "Init + template and personalized fits on real frames with masks; IoU, depth MAE");
  c->add_option("--frames", a->frames,
                "frame manifest JSON, or a folder with intrinsics.json, N/depth.png, N/mask.png")
      ->required()
      ->check(kNonEmptyPath);
  c->add_option("--out", a->out, "output directory")->check(kPathValue)->capture_default_str();
  c->add_option("--K", a->K, "shape basis size K")
      ->check(CLI::Range(1, kMaxShapeDims))
      ->capture_default_str();
  add_fit_options(c, a->fit);
  c->add_flag("--holdout", a->holdout,
              "also leave one out: per frame, beta from the other frames, then this frame's "
              "pose alone (metrics.json: holdout)");
  c->callback([a] { run_eval_real(*a); });
  add_eval_robustness_subcommand(*eval);
  add_eval_tracking_subcommand(*eval);
  add_eval_markers_subcommand(*eval);
}

}  // namespace glove::cli
