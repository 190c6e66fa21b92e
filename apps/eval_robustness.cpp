// glove eval robustness: the synthetic calibration under growing perturbations (issue 4, §5;
// calibrate/robustness.h, docs/robustness.md): a table, DIR/robustness.json and a plot.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>

#include <omp.h>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/output.h"
#include "calibrate/robustness.h"
#include "report/plots.h"

namespace glove::cli {
namespace {

struct RobustnessArgs {
  RobustnessOptions options;
  std::string out = "robustness-out";
};

void run_robustness(const RobustnessArgs& a) {
  check_seed_range(a.options.first_seed, a.options.seeds);
  const RobustnessOptions& o = a.options;
  check_output_dir(a.out, {}, {"robustness.json", "robustness.png"});
  const HandModel model = HandModel::load_default(o.K);
  const PosePrior& prior = PosePrior::default_prior();
  std::printf(
      "Robustness sweep: F = %d, K = %d, %dx%d tiles, %d seed%s from %llu, %d threads\n"
      "success: mean rest-pose vertex error < %.2f mm and |beta1 - gt| < %.3f\n",
      o.frames, o.K, o.tile, o.tile, o.seeds, o.seeds == 1 ? "" : "s",
      (unsigned long long)o.first_seed, omp_get_max_threads(), o.vertex_tolerance_mm,
      o.beta1_tolerance);
  std::printf("%-20s %-26s %8s %12s %10s %8s\n", "family", "level", "success", "vtx_med_mm",
              "|db1|_med", "s_med");
  nlohmann::json rows = nlohmann::json::array();
  std::map<std::string, Series> series;
  std::map<std::string, std::string> units;
  std::vector<std::string> order;
  for (const RobustnessLevel& l : default_robustness_levels()) {
    const RobustnessRow r = run_robustness_level(model, prior, l, o);
    std::printf("%-20s %-26s %7.0f%% %12.3f %10.4f %8.2f\n", l.family.c_str(), l.label.c_str(),
                100 * r.success_rate, r.median_vertex_err_mm, r.median_beta1_abs_err,
                r.median_seconds);
    std::fflush(stdout);
    nlohmann::json runs = nlohmann::json::array();
    for (const RobustnessRun& run : r.runs)
      runs.push_back({{"seed", run.seed},
                      {"vertex_err_mean_mm", run.vertex_err_mean_mm},
                      {"beta1_abs_err", run.beta1_abs_err},
                      {"blob_pixels", run.blob_pixels},
                      {"seconds", run.seconds},
                      {"success", run.success}});
    rows.push_back({{"family", l.family},
                    {"level", l.label},
                    {"value", l.value},
                    {"success_rate", r.success_rate},
                    {"median_vertex_err_mm", r.median_vertex_err_mm},
                    {"median_beta1_abs_err", r.median_beta1_abs_err},
                    {"median_seconds", r.median_seconds},
                    {"runs", runs}});
    if (!series.count(l.family)) {
      order.push_back(l.family);
      units[l.family] = l.unit;
      series[l.family].dots = true;
    }
    Series& s = series[l.family];
    s.x.push_back(l.value);
    s.y.push_back(r.success_rate);
  }
  begin_output_dir(a.out);
  write_json(a.out + "/robustness.json", {{"frames", o.frames},
                                          {"K", o.K},
                                          {"tile", o.tile},
                                          {"seeds", o.seeds},
                                          {"first_seed", o.first_seed},
                                          {"success",
                                           {{"vertex_err_mean_mm_below", o.vertex_tolerance_mm},
                                            {"beta1_abs_err_below", o.beta1_tolerance}}},
                                          {"levels", rows}});
  // One panel per family: their levels are in different units.
  std::vector<LinePlot> panels;
  for (const std::string& f : order) {
    LinePlot p;
    p.title = f;
    p.xlabel = units[f];
    p.ylabel = "success rate";
    p.y_range = std::pair{-0.05, 1.05};
    p.legend = false;
    Series s = series[f];
    s.colour = static_cast<int>(panels.size());
    p.series = {s};
    const auto [lo, hi] = std::minmax_element(s.x.begin(), s.x.end());
    const double pad = 0.08 * std::max(*hi - *lo, 1e-9);
    p.x_range = std::pair{*lo - pad, *hi + pad};
    panels.push_back(p);
  }
  char title[160];
  std::snprintf(title, sizeof title,
                "Calibration success rate per perturbation level (%d seed%s per level, F = %d)",
                o.seeds, o.seeds == 1 ? "" : "s", o.frames);
  write_line_plots_png(a.out + "/robustness.png", panels, title, 300, 300);
  std::printf("wrote %s/robustness.json and robustness.png\n", a.out.c_str());
}

}  // namespace

void add_eval_robustness_subcommand(CLI::App& eval) {
  auto a = std::make_shared<RobustnessArgs>();
  auto* cmd = eval.add_subcommand(
      "robustness", "Synthetic calibration under pose errors, noise, missing pixels, wrong masks");
  cmd->add_option("--seeds", a->options.seeds, "seeds per level")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--first-seed", a->options.first_seed, "first seed")
      ->check(kSeed)
      ->capture_default_str();
  cmd->add_option("--frames", a->options.frames, "frames F per calibration")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--tile", a->options.tile, "tile size")
      ->check(CLI::Range(16, 1024))
      ->capture_default_str();
  cmd->add_option("--out", a->out, "output folder")->check(kPathValue)->capture_default_str();
  cmd->callback([a] { run_robustness(*a); });
}

}  // namespace glove::cli
