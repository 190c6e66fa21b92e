#pragma once
// Shared output helpers of the CLI: progress lines, JSON files, the HTML report.
#include <functional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "calibrate/calibrator.h"
#include "common/handedness.h"
#include "io/frame_manifest.h"
#include "report/html_report.h"

namespace glove::cli {

// An LM callback printing one line per iteration to stderr (a redrawn bar on a terminal).
std::function<bool(const IterationRecord&)> progress_printer(const std::string& label,
                                                             int max_iterations = 0);
void finish_progress();

std::string format_vector(const Eigen::VectorXd& v);
// "1 frame", "3 frames": a count with its noun (the plural by an s).
std::string count_of(long long n, const std::string& noun);

// --out DIR, checked before any work (a bad --out must not surface after minutes of fitting):
// DIR is a writable directory, or its nearest existing ancestor is one, so it can be created.
// Throws glove::Error naming DIR otherwise.
void check_output_dir(const std::string& dir);
// The same, and refuses when one of the files the command writes into DIR (`outputs`, names
// relative to DIR) is one of its input files (`inputs`; empty entries ignored): `glove track
// --frames poses.json --out .` would otherwise replace its manifest with its results. Each
// path component of DIR must also fit the file system's name limit.
void check_output_dir(const std::string& dir, const std::vector<std::string>& inputs,
                      const std::vector<std::string>& outputs);
// Every file a frame set was read from: the manifest (not a folder) and each frame's depth, mask,
// pose and intrinsics file. These are inputs to check outputs against.
std::vector<std::string> frame_set_files(const FrameSet& set);
// load_frames (io/frame_manifest.h), printing the loader's notices to stderr as
// "<command>: warning: ...".
FrameSet load_frames_with_warnings(const std::string& path, const char* command);
// What the frames alone show (check_frames, calibrate/fit_checks.h: a mask over pixels without
// depth, an inverted one), printed as "<command>: warning: ..." before the work; returned for
// the report and metrics.json after the loader's notices (a copied frame), which
// load_frames_with_warnings has printed already.
std::vector<std::string> warn_about_frames(const FrameSet& set, const char* command);
// The overlay files (`overlay_<f>.png`) write_report draws for a fit of `frames` frames: those of
// the frames it picks (evenly_spaced_frames, CalibrationReportInputs::max_overlays).
std::vector<std::string> report_overlay_names(int frames);
// The per-frame output names `<stem><i><ext>` for i in [0, count).
std::vector<std::string> numbered_names(const std::string& stem, int count, const std::string& ext);
// --out FILE: its folder exists and is writable, FILE is no folder, no symbolic link (the
// rename would replace the link), no device or FIFO, and none of `inputs`.
void check_output_file(const std::string& file, const std::vector<std::string>& inputs,
                       const std::string& option = "--out");
// Just before the first file is written: checks and creates DIR and removes `marker` (the file
// whose presence says a run finished, written last), so a run that fails part way through a
// rerun leaves no finished-looking mix of old and new files.
void begin_output_dir(const std::string& dir, const std::string& marker = "");
// After begin_output_dir: removes the files in DIR named like a per-frame output
// (`<stem><digits><ext>` for one of `families`) that this run does not write (`outputs`), so a
// rerun with fewer or other frames leaves no figure or mesh of the old run beside the new ones.
// `retired`: names of files earlier versions wrote there and this one does not (e.g. a report's
// heatmap_initial.png without ground truth), removed likewise. Inputs (`inputs`, compared by
// device and inode) are never removed. Throws glove::Error naming a file it cannot remove.
void remove_stale_frame_outputs(const std::string& dir,
                                const std::vector<std::pair<std::string, std::string>>& families,
                                const std::vector<std::string>& outputs,
                                const std::vector<std::string>& inputs,
                                const std::vector<std::string>& retired = {});
void write_json(const std::string& path, const nlohmann::json& j);
// Keeps the keys in the order they were added.
void write_ordered_json(const std::string& path, const nlohmann::ordered_json& j);

// {"K", "beta", "handedness"}: a model as a model file (io/model_file.h) spells it; the head of
// personalized.json, and the "model" of the pose files `glove track` and `synth-sequence` write.
nlohmann::ordered_json model_file_json(const Eigen::VectorXd& beta, Handedness hand);

// The personalized model file (io/model_file.h: K, beta, handedness, which `glove track --model`
// reads) with what the fit saw and found: per frame its name, depth file (absolute) and, when
// `mesh_stem` is not empty, the mesh file mesh_stem<f>.ply; the poses (each a complete pose
// file) and energies; and the LM summary over `seconds`.
nlohmann::ordered_json personalized_model_json(const CalibrationResult& r, int K, Handedness hand,
                                               const std::vector<std::string>& names,
                                               const std::vector<std::string>& depth_paths,
                                               const std::string& mesh_stem, double seconds);

// report.html and its figures in dir. fit_seconds: the whole fit's wall time when it is more
// than the LM's (CalibrationReportInputs::fit_seconds; 0: not shown); warnings: shown at the top.
void write_report(const std::string& dir, const std::string& title, const HandModel& model,
                  std::span<const CalibrationFrame> frames, const CalibrationResult& result,
                  const Eigen::VectorXd& beta_gt, const nlohmann::json& metrics,
                  double fit_seconds = 0, const std::vector<std::string>& warnings = {},
                  const std::vector<CalibrationReportInputs::ResultFile>& result_files = {});
// How the reports describe the rigged hand file, personalized.glb.
inline constexpr const char* kRiggedHandFileWhat =
    "the hand rigged and skinned, glTF 2.0 with the WebXR hand skeleton: open it in a glTF viewer "
    "or an engine, or use it in place of the generic WebXR hand";

}  // namespace glove::cli
