// glove track: pose tracking of a depth sequence with a template or personalized model
// (issue 5, §1; track/tracker.h, docs/track.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/output.h"
#include "apps/prior_json.h"
#include "common/error.h"
#include "energy/pose_prior.h"
#include "io/file.h"
#include "io/frame_manifest.h"
#include "io/model_file.h"
#include "io/pose_io.h"
#include "report/html_report.h"
#include "report/overlay.h"
#include "report/plots.h"
#include "track/tracker.h"

namespace glove::cli {
namespace {

// summary.json as a two-column table, numbers to 4 digits (β on one line).
std::string summary_table(const nlohmann::ordered_json& summary) {
  const auto number = [](const nlohmann::ordered_json& x) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g", x.get<double>());
    return std::string(buf);
  };
  std::string h = "<table><tbody>\n";
  for (const auto& [key, value] : summary.items()) {
    if (key == "warnings") continue;  // the page shows them in its warning box
    std::string v;
    if (value.is_number_float()) {
      v = number(value);
    } else if (value.is_array()) {
      for (const auto& x : value)
        v += (v.empty() ? "" : ", ") + (x.is_number() ? number(x) : x.dump());
    } else {
      v = value.is_string() ? value.get<std::string>() : value.is_null() ? "—" : value.dump();
    }
    h += "<tr><td class=\"l\">" + html_escape(key) + "</td><td>" + html_escape(v) + "</td></tr>\n";
  }
  return h + "</tbody></table>\n";
}

// JSON has no NaN: null for "none".
nlohmann::ordered_json finite_or_null(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json();
}

// One row per frame: energies, LM iterations, how it was started, time.
std::string frame_table(const TrackingResult& r, const FrameSet& set) {
  std::string h =
      "<table><thead><tr><th class=\"l\">frame</th><th>E<sub>gold</sub> [m²]</th>"
      "<th>λ E<sub>prior</sub></th><th>iterations</th><th class=\"l\">start</th>"
      "<th>judged against</th><th class=\"l\">events</th><th>seconds</th></tr></thead>"
      "<tbody>\n";
  char buf[160];
  for (size_t i = 0; i < r.frames.size(); ++i) {
    const TrackedFrame& f = r.frames[i];
    // Where the kept fit started: a lost frame's re-initialization may have won over its
    // manifest pose.
    const char* start = f.initialized                ? "initializer"
                        : set.frames[i].initial_pose ? "manifest pose"
                                                     : "previous frame";
    std::string events = f.refined ? "refined" : "";
    if (f.lost) events += std::string(events.empty() ? "" : ", ") + "lost: re-initialized";
    std::snprintf(buf, sizeof buf, "<td>%.4g</td><td>%.3g</td><td>%d</td>", f.golden, f.prior,
                  f.iterations);
    h += "<tr><td class=\"l\">" + html_escape(f.name) + "</td>" + buf + "<td class=\"l\">" + start +
         "</td>";
    if (f.reference_golden > 0)
      std::snprintf(buf, sizeof buf, "<td>%.4g</td>", f.reference_golden);
    else
      std::snprintf(buf, sizeof buf, "<td>—</td>");
    h += buf + std::string("<td class=\"l\">") + events + "</td>";
    std::snprintf(buf, sizeof buf, "<td>%.3f</td></tr>\n", f.seconds);
    h += buf;
  }
  return h +
         "</tbody></table>\n<p class=\"sub\">Start: where the frame's LM began (its pose "
         "in the manifest, the initializer, or the previous frame's fit). Refined: the "
         "digit-search refinement ran (on the --refine-every-th frame since the last one, and "
         "when E_gold passed --refine-factor times the median of the last frames, the "
         "\u201cjudged against\u201d column); lost: E_gold still passed --lost-factor times "
         "that median, and the initializer re-seeded the frame.</p>\n";
}

// Frames of the sequence drawn as overlays in the report.
constexpr int kOverlays = 4;

struct TrackArgs {
  std::string frames, model = "template", out = "track-out";
  std::string prior;  // empty: the built-in one
  int K = 5;
  bool K_given = false;  // --K on the command line (a model file sets its own K)
  TrackerOptions tracker;
  bool independent = false;
  std::uint64_t seed = PoseInitOptions{}.seed;
};

void run_track(const TrackArgs& a) {
  namespace fs = std::filesystem;
  if (a.K_given && a.model != "template")
    throw Error("--K", "the model file " + a.model + " sets K; --K is for the template only");
  check_output_dir(a.out, {a.frames, a.model == "template" ? "" : a.model, a.prior},
                   {"poses.json", "summary.json", "energy.png", "report.html"});
  const PosePrior prior = a.prior.empty() ? PosePrior::default_prior() : read_prior_json(a.prior);
  const FrameSet set = load_frames_with_warnings(a.frames, "track");
  std::vector<std::string> warnings = warn_about_frames(set, "track");
  // Now that the frames are known: none of their files, nor the model, is an output.
  std::vector<std::string> inputs = frame_set_files(set);
  inputs.push_back(a.model == "template" ? "" : a.model);
  inputs.push_back(a.prior);
  std::vector<std::string> outputs = {"poses.json", "summary.json", "energy.png", "report.html"};
  for (const int i : evenly_spaced_frames(static_cast<int>(set.frames.size()), kOverlays))
    outputs.push_back("overlay_" + std::to_string(i) + ".png");
  check_output_dir(a.out, inputs, outputs);
  const Handedness hand = frame_set_handedness(set, "track one hand at a time");
  int K = a.K;
  Eigen::VectorXd beta;
  if (a.model != "template") {
    const PersonalizedModel pm = read_personalized_model(a.model);
    if (pm.handedness != hand)
      throw Error(a.model, std::string("the model is a ") + handedness_name(pm.handedness) +
                               " hand but the intrinsics of " + set.source + " name a " +
                               handedness_name(hand) + " hand");
    K = pm.K;
    beta = pm.beta;
  }
  const HandModel model = HandModel::load_default(K, hand);
  if (beta.size() == 0) beta = model.mean_shape();
  TrackerOptions o = a.tracker;
  o.temporal_coherence = !a.independent;
  o.init.seed = a.seed;
  // A frame with a pose in the manifest starts from it whatever the mode (docs/track.md): a
  // manifest from `glove init` has one for every frame, so its frames do not follow each other.
  int from_manifest = 0;
  for (size_t i = 1; i < set.frames.size(); ++i)
    from_manifest += set.frames[i].initial_pose ? 1 : 0;
  const bool all_from_manifest = from_manifest + 1 == static_cast<int>(set.frames.size()) &&
                                 set.frames.front().initial_pose.has_value();
  const std::string but_later =
      ", but " + std::to_string(from_manifest) +
      (from_manifest == 1 ? " later frame from its" : " later frames from their") +
      " manifest pose";
  const std::string mode =
      !o.temporal_coherence ? "every frame on its own" + (from_manifest ? but_later : "")
      : from_manifest == 0  ? "temporal coherence"
      : all_from_manifest   ? "every frame from its manifest pose (no temporal coherence)"
                            : "temporal coherence" + but_later;
  // Every frame is prepared once before the first is tracked, so a frame without a usable hand
  // fails the run at once, not minutes in; a manifest pose must touch its frame's hand.
  const TrackingInputReport input = check_tracking_inputs(model, beta, set.frames, o, set.source);
  std::fprintf(stderr, "tracking %zu frames of %s with %s (K = %d), %s\n", set.frames.size(),
               set.source.c_str(), a.model == "template" ? "the template" : a.model.c_str(), K,
               mode.c_str());
  if (std::string w = not_a_sequence_warning(set.frames, input, o.temporal_coherence); !w.empty()) {
    std::fprintf(stderr, "track: warning: %s\n", w.c_str());
    warnings.push_back(std::move(w));
  }
  // Only the overlays' frames keep their tiles (each a --tile² of floats and labels).
  const std::vector<int> overlaid =
      evenly_spaced_frames(static_cast<int>(set.frames.size()), kOverlays);
  std::map<int, CalibrationFrame> overlay_tiles;
  o.keep_tiles = false;
  const TrackingResult r =
      track_sequence(model, beta, set.frames, prior, o, [&](int i, const TrackedFrame& f) {
        std::fprintf(stderr, "  %s: golden %.3g, %d iterations%s%s%s, %.2f s\n", f.name.c_str(),
                     f.golden, f.iterations, f.initialized ? ", initialized" : "",
                     f.refined ? ", refined" : "", f.lost ? ", lost: re-initialized" : "",
                     f.seconds);
        if (std::find(overlaid.begin(), overlaid.end(), i) != overlaid.end())
          overlay_tiles.emplace(i, f.tile);
      });
  begin_output_dir(a.out, "poses.json");
  remove_stale_frame_outputs(a.out, {{"overlay_", ".png"}}, outputs, inputs);
  nlohmann::ordered_json frames = nlohmann::ordered_json::array();
  Series golden;
  golden.label = "golden energy";
  golden.dots = true;
  for (size_t i = 0; i < r.frames.size(); ++i) {
    const TrackedFrame& f = r.frames[i];
    frames.push_back({{"name", f.name},
                      {"pose", nlohmann::ordered_json::parse(pose_to_json(f.pose))},
                      {"golden", f.golden},
                      {"prior", f.prior},
                      {"iterations", f.iterations},
                      {"from_manifest_pose", set.frames[i].initial_pose.has_value()},
                      {"initialized", f.initialized},
                      {"refined", f.refined},
                      {"lost", f.lost},
                      {"reference_golden", f.reference_golden},
                      {"seconds", f.seconds}});
    golden.x.push_back(double(i + 1));  // frames are named from 1 ("frame 1")
    golden.y.push_back(f.golden);
  }
  nlohmann::ordered_json summary = {
      {"source", set.source},
      {"model", a.model},
      {"K", K},
      {"beta", std::vector<double>(beta.data(), beta.data() + K)},
      // Whether some frame started from its predecessor's fit.
      {"temporal_coherence",
       o.temporal_coherence && from_manifest + 1 < static_cast<int>(set.frames.size())},
      {"prior", a.prior.empty() ? std::string("built-in") : a.prior},
      {"mode", mode},
      {"later_frames_from_manifest_pose", from_manifest},
      // The hand masks' IoU from one frame to the next, over every pair of one size (null for
      // none); the warning counts only the pairs tracked frame to frame.
      {"consecutive_mask_iou_min", finite_or_null(input.min_iou())},
      {"consecutive_mask_iou_median", finite_or_null(input.median_iou())},
      {"warnings", warnings},
      {"tile", o.tile},
      {"frames", r.frames.size()},
      {"reinitializations", r.reinitializations},
      {"refinements", r.refinements},
      {"seconds", r.seconds},
      {"frames_per_second", r.frames_per_second()}};
  // Figures: golden energy per frame and overlays of a few frames (start pose -> fit).
  LinePlot plot;
  plot.title = "Golden energy per frame";
  plot.xlabel = "frame (numbered from 1, as in the progress lines)";
  plot.ylabel = "E_gold [m²]";
  plot.log_y = true;
  plot.series = {golden};
  write_line_plot_png(a.out + "/energy.png", plot);
  std::string body = "<h1>Tracking of " + html_escape(set.source) + "</h1>\n<p class=\"sub\">" +
                     std::to_string(r.frames.size()) + " frames, " +
                     html_escape(a.model == "template" ? "template" : a.model) + ", " +
                     html_escape(mode) + "</p>\n" + warnings_html(warnings) +
                     summary_table(summary) +
                     "<h2>Energy</h2>\n<figure><img src=\"energy.png\" alt=\"energy\">"
                     "<figcaption>Golden energy (eq. 4) of each frame's kept fit, in m² per "
                     "tile pixel (log scale): a frame far above its neighbours is one the "
                     "track may have lost (docs/track.md).</figcaption></figure>\n"
                     "<h2>Frames</h2>\n";
  for (const int i : overlaid) {
    const TrackedFrame& f = r.frames[i];
    const CalibrationFrame& tile = overlay_tiles.at(i);
    const std::string name = "overlay_" + std::to_string(i) + ".png";
    write_frame_overlay_png(a.out + "/" + name, model, tile, tile.initial_pose, beta, f.pose, beta,
                            GoldenEnergyOptions{}.truncation, {"start pose", "tracked"});
    body += "<figure><img src=\"" + name + "\" alt=\"" + name + "\"><figcaption>" +
            html_escape(f.name) + ": start pose (before) and tracked pose (after)" +
            "</figcaption></figure>\n";
  }
  body += frame_table(r, set);
  write_file_atomic(a.out + "/report.html", html_document("Glove tracking", body));
  write_ordered_json(a.out + "/summary.json", summary);
  // Last, so that its presence means the run finished.
  // The shape beside the poses: joints are the pose's and the shape's (glove eval markers
  // scores the poses with it).
  const nlohmann::ordered_json poses = {
      {"model", model_file_json(beta, hand)}, {"model_file", a.model}, {"frames", frames}};
  write_file_atomic(a.out + "/poses.json", poses.dump(2) + "\n");
  std::printf(
      "%zu frames in %.2f s (%.1f frames/s), %d refinements, %d re-initializations; wrote "
      "%s/poses.json, summary.json, report.html, energy.png and the overlays\n",
      r.frames.size(), r.seconds, r.frames_per_second(), r.refinements, r.reinitializations,
      a.out.c_str());
}

}  // namespace

void add_track_command(CLI::App& app) {
  auto a = std::make_shared<TrackArgs>();
  auto* c = app.add_subcommand(
      "track", "Track the hand pose through a depth sequence (pose-only LM per frame)");
  c->add_option("--frames", a->frames,
                "frame manifest JSON, or a folder with intrinsics.json and N/depth.png")
      ->required()
      ->check(kNonEmptyPath);
  c->add_option("--model", a->model,
                "personalized.json from glove calibrate, or 'template' (beta_mean)")
      ->capture_default_str()
      ->check(kNonEmptyPath);
  CLI::Option* K_opt = c->add_option("--K", a->K, "shape basis size of the template")
                           ->check(CLI::Range(1, kMaxShapeDims))
                           ->capture_default_str();
  c->add_option("--tile", a->tracker.tile, "tile size of the per-frame fit")
      ->check(CLI::Range(16, 1024))
      ->capture_default_str();
  c->add_option("--max-iterations", a->tracker.max_iterations, "LM iterations per frame")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  c->add_flag("--independent", a->independent,
              "every frame on its own, seeded by the initializer (paper setting S1)");
  c->add_option("--lost-factor", a->tracker.lost_factor,
                "re-initialize when the golden energy exceeds this x the recent median (0: never)")
      ->check(kFiniteNumber)
      ->check(kNonNegativeNumber)
      ->capture_default_str();
  c->add_option(
       "--refine-every", a->tracker.refine_every,
       "digit search + LM from the tracked pose on the n-th frame since the last (0: never)")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  c->add_option("--refine-factor", a->tracker.refine_factor,
                "the same when the golden energy exceeds this x the recent median (0: never)")
      ->check(kFiniteNumber)
      ->check(kNonNegativeNumber)
      ->capture_default_str();
  c->add_option("--seed", a->seed, "random seed of the initializer")
      ->check(kSeed)
      ->capture_default_str();
  c->add_option("--prior", a->prior, "pose prior JSON from `glove prior fit` (default: built in)")
      ->check(kNonEmptyPath);
  c->add_option("--out", a->out, "output directory")->check(kPathValue)->capture_default_str();
  c->callback([a, K_opt] {
    a->K_given = K_opt->count() > 0;
    run_track(*a);
  });
}

}  // namespace glove::cli
