#include "track/tracking_experiment.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "calibrate/calibrator.h"
#include "calibrate/frame_preparation.h"
#include "common/error.h"
#include "render/tile_renderer.h"

namespace glove {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Name of the part-accuracy run with K components.
std::string part_setting(int K) {
  std::string s = "K";
  s += static_cast<char>('0' + K);
  return s;
}

// Tracks the frames `which` of the sequence with (model, β).
TrackingRun track_run(const std::string& setting, const HandModel& model,
                      const Eigen::VectorXd& beta, const SyntheticSequence& seq,
                      const std::vector<int>& which, bool temporal, const PosePrior& prior,
                      const TrackingExperimentOptions& o) {
  TrackingRun run;
  run.setting = setting;
  run.K = model.num_shape_params();
  run.beta = beta;
  run.frames = which;
  TrackerOptions to = o.tracker;
  to.temporal_coherence = temporal;
  Tracker tracker(model, beta, prior, to);
  const Clock::time_point t0 = Clock::now();
  for (const int f : which) {
    const TrackedFrame tf = tracker.step(seq.frames[f]);
    run.poses.push_back(tf.pose);
    run.reinitializations += tf.lost;
    run.refinements += tf.refined;
  }
  run.seconds = since(t0);
  return run;
}

// Marker errors (fit on an equally spaced fraction of the run's frames) and part accuracy.
void score_run(TrackingRun& run, const HandModel& model, const SyntheticSequence& seq,
               const TileRenderer& label_renderer, double marker_fraction) {
  const int n = static_cast<int>(run.frames.size());
  MarkerFrames truth(n);
  for (int i = 0; i < n; ++i) truth[i] = seq.markers_gt[run.frames[i]];
  run.markers = evaluate_markers(model, run.beta, run.poses, truth, marker_fraction).errors;
  run.parts = {};
  const Intrinsics& cam = seq.frames[0].camera;
  for (int i = 0; i < n; ++i) {
    const LabelImage shown =
        label_renderer.render_labels(model.upsilon(run.poses[i], run.beta), cam);
    run.parts.add(part_accuracy(shown, seq.labels_gt[run.frames[i]]));
  }
}

// β of `model` calibrated on F evenly spaced frames of a run's track (their poses as the start).
Eigen::VectorXd calibrate_from_run(const HandModel& model, const TrackingRun& run,
                                   const SyntheticSequence& seq, const PosePrior& prior,
                                   const TrackingExperimentOptions& o) {
  const int n = static_cast<int>(run.frames.size());
  const std::vector<int> pick = equally_spaced_subset(n, double(o.calibration_frames) / n);
  std::vector<CalibrationFrame> frames;
  for (const int i : pick) {
    frames.push_back(
        prepare_calibration_frame(seq.frames[run.frames[i]], run.poses[i], o.calibration_tile));
  }
  return calibrate(model, frames, prior).beta;
}

}  // namespace

const TrackingRun* SubjectTracking::run(const std::string& setting) const {
  for (const TrackingRun& r : runs)
    if (r.setting == setting) return &r;
  return nullptr;
}

const PooledSetting* TrackingExperimentResult::setting(const std::string& name) const {
  for (const PooledSetting& p : pooled)
    if (p.setting == name) return &p;
  return nullptr;
}

TrackingExperimentResult run_tracking_experiment(const PosePrior& prior,
                                                 const TrackingExperimentOptions& o) {
  if (o.subjects < 1) throw Error("tracking experiment", "need at least one subject");
  if (o.frames < 2) throw Error("tracking experiment", "need at least two frames");
  if (o.calibration_frames < 1) throw Error("tracking experiment", "need calibration frames");
  if (o.calibration_rounds < 1)
    throw Error("tracking experiment", "calibration_rounds must be at least 1");
  if (o.calibration_tile < 1)
    throw Error("tracking experiment", "calibration_tile must be positive");
  check_options(o.tracker, "tracking experiment");  // before minutes of sequence generation
  for (size_t i = 0; i < o.part_K.size(); ++i) {
    if (o.part_K[i] < 1 || o.part_K[i] > 5)
      throw Error("tracking experiment", "part_K values must be in 1..5");
    // A K twice would run its setting twice under one name; the pooled figures would mix them.
    for (size_t j = 0; j < i; ++j)
      if (o.part_K[j] == o.part_K[i])
        throw Error("tracking experiment",
                    "part_K holds " + std::to_string(o.part_K[i]) + " twice");
  }
  auto log = [&](const std::string& s) {
    if (o.log) o.log(s);
  };
  const Clock::time_point t0 = Clock::now();
  std::map<int, HandModel> models;
  for (int K = 1; K <= 5; ++K) models.emplace(K, HandModel::load_default(K));
  const HandModel& model5 = models.at(5);
  const TileRenderer label_renderer(model5.triangles(), model5.triangle_parts(),
                                    o.sequence.sensor.width, o.sequence.sensor.height);
  TrackingExperimentResult result;
  for (int s = 0; s < o.subjects; ++s) {
    SyntheticSequenceOptions so = o.sequence;
    so.frames = o.frames;
    so.seed = o.seed * 1000 + s;
    const SyntheticSequence seq = make_synthetic_sequence(model5, prior, so);
    result.marker_names = seq.marker_names;
    SubjectTracking subject;
    subject.beta_gt = seq.beta_gt;
    std::vector<int> all(o.frames);
    for (int f = 0; f < o.frames; ++f) all[f] = f;
    char buf[256];
    auto done = [&](TrackingRun run, const HandModel& m) {
      score_run(run, m, seq, label_renderer, o.marker_fraction);
      std::snprintf(buf, sizeof buf,
                    "subject %d %s (K = %d): marker error %.1f mm, parts %.3f, %.1f frames/s, "
                    "%d refinements, %d re-inits",
                    s + 1, run.setting.c_str(), run.K, run.markers.mean_m * 1000,
                    run.parts.accuracy(), run.frames_per_second(), run.refinements,
                    run.reinitializations);
      log(buf);
      subject.runs.push_back(std::move(run));
      return &subject.runs.back();
    };
    subject.runs.reserve(5 + o.part_K.size());
    const TrackingRun* s3 =
        done(track_run("S3", model5, model5.mean_shape(), seq, all, true, prior, o), model5);
    for (const int K : o.part_K) {
      const HandModel& mk = models.at(K);
      const std::string name = K == 5 ? std::string("S4") : part_setting(K);
      Eigen::VectorXd beta = calibrate_from_run(mk, *s3, seq, prior, o);
      auto log_round = [&](int round, const Eigen::VectorXd& b) {
        std::string line = "subject " + std::to_string(s + 1) + " " + name + " round " +
                           std::to_string(round) + ": beta";
        for (Eigen::Index k = 0; k < b.size(); ++k) {
          std::snprintf(buf, sizeof buf, " %.3f", b[k]);
          line += buf;
        }
        log(line);
      };
      log_round(1, beta);
      for (int round = 2; round <= o.calibration_rounds; ++round) {
        const TrackingRun between = track_run(name, mk, beta, seq, all, true, prior, o);
        beta = calibrate_from_run(mk, between, seq, prior, o);
        log_round(round, beta);
      }
      done(track_run(name, mk, beta, seq, all, true, prior, o), mk);
      s3 = subject.run("S3");  // runs may have moved
    }
    if (o.oracle) done(track_run("GT", model5, seq.beta_gt, seq, all, true, prior, o), model5);
    if (o.independent_stride > 0) {
      std::vector<int> some;
      for (int f = 0; f < o.frames; f += o.independent_stride) some.push_back(f);
      const TrackingRun* s1 =
          done(track_run("S1", model5, model5.mean_shape(), seq, some, false, prior, o), model5);
      const Eigen::VectorXd beta = calibrate_from_run(model5, *s1, seq, prior, o);
      done(track_run("S2", model5, beta, seq, some, false, prior, o), model5);
    }
    result.subjects.push_back(std::move(subject));
  }
  // Pool each setting over subjects.
  std::vector<std::string> names = {"S1", "S2", "S3", "S4", "GT"};
  for (const int K : o.part_K)
    if (K != 5) names.push_back(part_setting(K));
  for (const std::string& name : names) {
    PooledSetting p;
    p.setting = name;
    double err_sum = 0, held_sum = 0, seconds = 0;
    long err_count = 0, held_count = 0, frames = 0;
    std::vector<double> worst;
    PartAccuracy parts;
    for (const SubjectTracking& st : result.subjects) {
      const TrackingRun* r = st.run(name);
      if (!r) continue;
      const Eigen::MatrixXd& err = r->markers.error_m;
      for (Eigen::Index f = 0; f < err.rows(); ++f)
        for (Eigen::Index t = 0; t < err.cols(); ++t) {
          const double e = err(f, t);
          if (std::isnan(e)) continue;
          err_sum += e, ++err_count;
          if (!r->markers.fitted[f]) held_sum += e, ++held_count;
        }
      worst.insert(worst.end(), r->markers.worst_m.begin(), r->markers.worst_m.end());
      parts.add(r->parts);
      seconds += r->seconds;
      frames += static_cast<long>(r->frames.size());
      p.reinitializations += r->reinitializations;
      p.refinements += r->refinements;
    }
    if (frames == 0) continue;
    p.marker_mean_mm = err_count > 0 ? 1000 * err_sum / err_count : 0;
    p.marker_held_out_mean_mm = held_count > 0 ? 1000 * held_sum / held_count : 0;
    p.part_accuracy = parts.accuracy();
    p.frames_per_second = seconds > 0 ? frames / seconds : 0;
    for (int d = 0; d <= 80; ++d) {  // D = 0, 1, ..., 80 mm
      const double D = d;
      long below = 0, n = 0;
      for (const double w : worst) {
        if (std::isnan(w)) continue;
        ++n;
        below += w * 1000 < D;
      }
      p.d_mm.push_back(D);
      p.fraction.push_back(n > 0 ? double(below) / n : 0);
    }
    result.pooled.push_back(std::move(p));
  }
  result.marker_fraction = o.marker_fraction;
  result.seconds = since(t0);
  return result;
}

}  // namespace glove
