// glove eval markers: marker localization error of a tracked sequence against ground-truth joint
// positions (issue 5, §2 and §5; track/markers.h, io/joints_io.h, docs/track.md).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>

#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/output.h"
#include "apps/prior_json.h"
#include "common/error.h"
#include "energy/pose_prior.h"
#include "io/file.h"
#include "io/frame_manifest.h"
#include "io/joints_io.h"
#include "io/json_util.h"
#include "io/model_file.h"
#include "io/pose_io.h"
#include "report/html_report.h"
#include "report/tracking_report.h"
#include "track/markers.h"
#include "track/tracker.h"

namespace glove::cli {
namespace {

struct EvalMarkersArgs {
  // model: empty = the one the --poses file records, else the template.
  std::string frames, joints, format = "text", poses, model, out = "markers-out";
  std::string prior;  // of the tracking when there is no --poses; empty: the built-in one
  double unit = 0.001;
  bool y_up = false, nan_invisible = false;
  int skip_columns = 0;
  std::string select;  // 0-based joint indices, comma separated; empty: all
  double fraction = 0.05;
  TrackerOptions tracker;
};

// "0,3,6" as joint indices: whole numbers 0 or more, no entry empty (an empty --select would
// otherwise read as joint 0 alone, and "0,,3" drop its gap without a word).
std::vector<int> joint_selection(const std::string& text) {
  std::vector<int> joints;
  for (const double v : parse_number_list(text, "--select")) {
    if (!(v >= 0 && v <= 1000000 && v == std::floor(v)))
      throw Error("--select", "a joint index is a whole number 0 or more, got " +
                                  format_number_list(std::span<const double>(&v, 1)));
    joints.push_back(static_cast<int>(v));
  }
  return joints;
}

void run_eval_markers(const EvalMarkersArgs& a) {
  namespace fs = std::filesystem;
  const bool model_file = !a.model.empty() && a.model != "template";
  if (!a.prior.empty() && !a.poses.empty())
    throw Error("--prior", "is the tracking's, and with --poses " + a.poses +
                               " nothing is tracked; leave one out");
  check_output_dir(a.out, {a.frames, a.joints, a.poses, model_file ? a.model : "", a.prior},
                   {"metrics.json", "marker_curve.png", "report.html"});
  const PosePrior prior = a.prior.empty() ? PosePrior::default_prior() : read_prior_json(a.prior);
  const FrameSet set = load_frames_with_warnings(a.frames, "eval markers");
  {
    std::vector<std::string> inputs = frame_set_files(set);
    for (const std::string* p : {&a.joints, &a.poses, &a.model, &a.prior})
      if (!p->empty() && *p != "template") inputs.push_back(*p);
    check_output_dir(a.out, inputs, {"metrics.json", "marker_curve.png", "report.html"});
  }
  const Handedness hand = frame_set_handedness(set, "evaluate one hand at a time");
  MarkerTrack gt;
  if (a.format == "nyu-uvd") {
    NyuUvdOptions o;
    if (!a.select.empty()) o.joints = joint_selection(a.select);
    o.skip_columns = a.skip_columns;
    o.nan_is_invisible = a.nan_invisible;
    // Each line in its own frame's pixels: a manifest may give frames intrinsics of their own.
    std::vector<Intrinsics> cameras;
    for (const LoadedFrame& f : set.frames) cameras.push_back(f.camera);
    gt = load_nyu_uvd_csv(a.joints, cameras, o);
  } else {
    JointsTextOptions o;
    o.unit = a.unit;
    o.y_up = a.y_up;
    o.skip_columns = a.skip_columns;
    o.nan_is_invisible = a.nan_invisible;
    if (!a.select.empty()) o.joints = joint_selection(a.select);
    gt = load_joints_text(a.joints, o);
  }
  if (gt.num_frames() != static_cast<int>(set.frames.size()))
    throw Error(a.joints, std::to_string(gt.num_frames()) + " frames of joints but " +
                              std::to_string(set.frames.size()) + " depth frames in " + set.source);
  PoseSequence given;
  if (!a.poses.empty()) {
    given = read_pose_sequence(a.poses);
    if (given.poses.size() != set.frames.size())
      throw Error(a.poses, std::to_string(given.poses.size()) + " poses but " +
                               std::to_string(set.frames.size()) + " frames in " + set.source);
    // Poses in another order than the frames score each against another frame's joints.
    for (size_t f = 0; f < set.frames.size(); ++f)
      if (!given.names[f].empty() && given.names[f] != set.frames[f].name)
        throw Error(a.poses, "frame " + std::to_string(f + 1) + " is named '" +
                                 json_util::printable(given.names[f]) + "', but " + set.source +
                                 "'s frame " + std::to_string(f + 1) + " is '" +
                                 set.frames[f].name + "': the poses must be in the frames' order");
  }
  // Which shape the poses are posed with. Poses that record theirs are scored with it: the
  // template's joints at poses tracked with a personalized model are not the track's.
  std::optional<PersonalizedModel> pm;
  std::string model_name = "template";
  if (model_file) {
    pm = read_personalized_model(a.model);
    if (pm->handedness != hand)
      throw Error(a.model, std::string("the model is a ") + handedness_name(pm->handedness) +
                               " hand but " + set.source + " shows a " + handedness_name(hand) +
                               " hand");
    model_name = a.model;
  }
  if (given.model) {
    const PersonalizedModel& g = *given.model;
    const bool same = a.model.empty() ||
                      (pm ? pm->K == g.K && pm->beta == g.beta && pm->handedness == g.handedness
                          : g.beta == Eigen::VectorXd::Unit(g.K, 0));  // β_mean = [1, 0, ...]
    if (!same)
      throw Error(a.poses, "its poses were fitted with another shape (K = " + std::to_string(g.K) +
                               ", beta = " + format_beta(g.beta) + ") than --model " + a.model +
                               " gives; leave --model out to score them with theirs");
    if (g.handedness != hand)
      throw Error(a.poses, std::string("its poses are a ") + handedness_name(g.handedness) +
                               " hand's but " + set.source + " shows a " + handedness_name(hand) +
                               " hand");
    if (a.model.empty()) {
      pm = g;
      model_name = a.poses;
    }
  }
  const int K = pm ? pm->K : 5;
  const HandModel model = HandModel::load_default(K, hand);
  const Eigen::VectorXd beta = pm ? pm->beta : model.mean_shape();
  if (a.model.empty() && !a.poses.empty())
    std::fprintf(stderr, "eval markers: the poses are scored with %s (K = %d, beta = %s)\n",
                 given.model ? ("the shape " + a.poses + " records").c_str() : "the template", K,
                 format_beta(beta).c_str());
  std::vector<Pose> poses = given.poses;
  double track_seconds = 0;
  if (a.poses.empty()) {
    TrackerOptions to = a.tracker;
    to.keep_tiles = false;  // only the poses are scored
    check_tracking_inputs(model, beta, set.frames, to, set.source);
    const TrackingResult r =
        track_sequence(model, beta, set.frames, prior, to, [](int i, const TrackedFrame& f) {
          std::fprintf(stderr, "  track %d: golden %.3g%s\n", i + 1, f.golden,
                       f.lost ? " (re-initialized)" : "");
        });
    for (const TrackedFrame& f : r.frames) poses.push_back(f.pose);
    track_seconds = r.seconds;
  }
  MarkerEvaluation ev;
  try {
    ev = evaluate_markers(model, beta, poses, gt.positions, a.fraction);
  } catch (const Error& e) {
    throw Error(a.joints, e.what());  // the ground truth is what lacks the marker
  }
  const MarkerErrors& e = ev.errors;
  begin_output_dir(a.out, "metrics.json");  // written last
  LinePlot plot;
  plot.title = "Marker localization";
  plot.xlabel = "D (mm)";
  plot.ylabel = "fraction of frames with worst marker error < D";
  plot.y_range = {0.0, 1.0};
  plot.series = {marker_curve_series(pm ? "personalized" : "template", e.d_mm, e.fraction)};
  write_line_plot_png(a.out + "/marker_curve.png", plot);
  nlohmann::json per_marker = nlohmann::json::object();
  for (int t = 0; t < gt.num_markers(); ++t) {
    double sum = 0;
    int n = 0;
    for (Eigen::Index f = 0; f < e.error_m.rows(); ++f)
      if (!std::isnan(e.error_m(f, t))) sum += e.error_m(f, t), ++n;
    per_marker[gt.names[t]] = n > 0 ? 1000 * sum / n : 0.0;
  }
  nlohmann::json m = {{"frames", set.frames.size()},
                      {"markers", gt.num_markers()},
                      {"model", model_name},
                      {"K", K},
                      {"fitted_frames", ev.fitted_frames},
                      {"mean_marker_error_mm", 1000 * e.mean_m},
                      {"held_out_mean_marker_error_mm", 1000 * e.held_out_mean_m},
                      {"per_marker_mean_mm", per_marker},
                      {"d_mm", e.d_mm},
                      {"fraction_below", e.fraction},
                      {"tracking_seconds", track_seconds}};
  const std::string body =
      "<h1>Marker localization on " + html_escape(set.source) + "</h1>\n<pre>" +
      html_escape(m.dump(2)) +
      "</pre>\n<figure><img src=\"marker_curve.png\" alt=\"curve\"><figcaption>Fraction of "
      "frames whose worst marker error is below D (paper Fig. 8).</figcaption></figure>\n";
  write_file_atomic(a.out + "/report.html", html_document("Glove marker evaluation", body));
  write_json(a.out + "/metrics.json", m);
  // With every frame in the fitting set there are no others to speak of.
  char others[64] = "no frame held out";
  if (std::isfinite(e.held_out_mean_m))
    std::snprintf(others, sizeof others, "%.2f mm on the others", 1000 * e.held_out_mean_m);
  std::printf(
      "mean marker error %.2f mm over %s, %d markers (fitted on %s; %s); wrote "
      "%s/metrics.json, marker_curve.png, report.html\n",
      1000 * e.mean_m, count_of(static_cast<long long>(set.frames.size()), "frame").c_str(),
      gt.num_markers(), count_of(static_cast<long long>(ev.fitted_frames.size()), "frame").c_str(),
      others, a.out.c_str());
}

}  // namespace

void add_eval_markers_subcommand(CLI::App& eval) {
  auto a = std::make_shared<EvalMarkersArgs>();
  auto* c = eval.add_subcommand(
      "markers", "Marker localization error of a tracked sequence against ground-truth joints");
  c->add_option("--frames", a->frames, "frame manifest JSON or folder (the depth sequence)")
      ->required()
      ->check(kNonEmptyPath);
  c->add_option("--joints", a->joints, "ground-truth joints: one line per frame")
      ->required()
      ->check(kNonEmptyPath);
  c->add_option("--format", a->format,
                "text (x y z per joint) or nyu-uvd (NYU joint_data CSV export: u v d per joint)")
      ->check(CLI::IsMember({"text", "nyu-uvd"}))
      ->capture_default_str();
  c->add_option("--unit", a->unit, "text format: metres per file unit (1e-6 .. 10)")
      ->check(kFiniteNumber)
      ->check(CLI::Range(1e-6, 10.0))
      ->capture_default_str();
  c->add_flag("--y-up", a->y_up, "text format: the file's y axis points up");
  c->add_option("--skip-columns", a->skip_columns, "leading columns per line to ignore")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  c->add_flag("--nan-invisible", a->nan_invisible, "NaN joints are not visible (else an error)");
  c->add_option("--select", a->select, "0-based joint indices to keep (e.g. 0,3,6)")
      ->type_name("LIST")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            try {
              joint_selection(text);
            } catch (const Error& e) {
              return e.problem();
            }
            return {};
          },
          ""));
  c->add_option("--poses", a->poses, "poses.json from glove track (default: track the frames here)")
      ->check(kNonEmptyPath);
  c->add_option("--model", a->model,
                "personalized.json, or 'template' (default: the shape the --poses file records, "
                "else the template)")
      ->check(kNonEmptyPath);
  c->add_option("--fraction", a->fraction,
                "fraction of frames the markers are fitted on (one frame at least)")
      ->check(kFiniteNumber)
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  c->add_option("--tile", a->tracker.tile, "tracker tile size")
      ->check(CLI::Range(16, 1024))
      ->capture_default_str();
  c->add_option("--prior", a->prior,
                "pose prior JSON of the tracking, from `glove prior fit` (default: built in)")
      ->check(kNonEmptyPath);
  c->add_option("--out", a->out, "output directory")->check(kPathValue)->capture_default_str();
  c->callback([a] { run_eval_markers(*a); });
}

}  // namespace glove::cli
