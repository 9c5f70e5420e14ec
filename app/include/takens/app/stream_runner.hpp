// SPDX-License-Identifier: Apache-2.0
// Stream runner: frames -> channel map -> forecasters -> scorer -> sinks, the one loop of both
// `takens replay` (frames from logs, replay.hpp) and `takens anticipate` (frames the live
// drivers::Session assembled; the tool adapts them, so app does not depend on drivers).
//
// Frame by frame, as a live sensor delivers them: a frame with any context site missing (or a
// non-finite value) restarts the stream (the forecasters are reset, the next origin needs
// `context` whole frames again; counted as a gap) and nothing is filled in, unless bridging is
// asked for (Settings::bridge_frames, live): then up to that many consecutive incomplete frames
// are bridged, each missing value (NaN, or the whole frame when none is given) held from the
// frame before, so that one late sample does not black the forecast out for a context's span;
// bridged frames are counted, flagged on the origins made at them, and never scored as measured
// (an origin whose future holds one is not scored). A longer gap restarts the stream. At each
// forecast origin (every `stride` frames from the `context`-th whole frame of a run on) every
// method forecasts the next max(horizons) frames beside zero-order hold and constant velocity (from
// the last two whole frames), and the forecast waits in a ring of pending origins until those
// frames have arrived, then is scored: per target site, the mean squared error over its three axes
// and the h frames, in (m/s^2)^2. An origin whose future holds a gap is not scored (counted).
//
// Memory is fixed, whatever the length of the stream: the forecasters, the ring (made once:
// O(horizon / stride x horizon x channels)) and, per method, site and horizon, a running sum, a
// running worst ratio to zero-order hold (exact) and a MedianHistogram (the medians within
// MedianHistogram::kRelativeError, 0.049 %, of the exact ones). No allocation per frame.
#pragma once

#include "takens/app/forecaster.hpp"
#include "takens/app/median_histogram.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace takens::app {

// The sites of an M<n>F<k> configuration: "M5F1" -> context M5, targets RightHand (F1 = the
// right hand, F5 = the M5 sites, F17 = M17; case-insensitive). Throws sim::Failure naming the
// configuration when it is malformed or a forecast site is not among the context sites.
struct SiteSelection {
  std::vector<std::string> sites;    // context (M)
  std::vector<std::string> targets;  // forecast (F), a subset of sites
};
SiteSelection parse_site_config(const std::string& config);

// Which site of a source (a log's header, a session's sensors) each context site reads.
class ChannelMap {
 public:
  // Throws sim::Failure "no site 'X' (SOURCE has A, B)" when a context site is absent.
  ChannelMap(const std::vector<std::string>& source_sites,
             const std::vector<std::string>& context_sites, const std::string& source);
  // The first context site `source_sites` lacks, or empty when it has them all.
  static std::string missing(const std::vector<std::string>& source_sites,
                             const std::vector<std::string>& context_sites);
  int channels() const { return 3 * static_cast<int>(source_of_.size()); }
  // Copies the context sites' accelerations into out (3 per site, in context order) and says
  // whether every one was present: present(s) -> bool, accel(s) -> 3 doubles of source site s.
  template <typename Present, typename Accel>
  bool gather(const Present& present, const Accel& accel, double* out) const {
    bool whole = true;
    for (std::size_t i = 0; i < source_of_.size(); ++i) {
      const std::size_t s = source_of_[i];
      if (!present(s)) whole = false;
      const auto& a = accel(s);
      for (int ax = 0; ax < 3; ++ax) out[3 * i + static_cast<std::size_t>(ax)] = a[ax];
    }
    return whole;
  }

 private:
  std::vector<std::size_t> source_of_;
};

// One forecast origin's forecasts: per method (streaming ones, then zero-order hold and constant
// velocity), targets x 3 rows by max(horizons) columns, column h-1 = h frames ahead; the truth of
// the same shape, filled as it arrives (whole when handed to on_scored).
struct OriginForecast {
  int log = 0;             // index of the stream (the log)
  double t_s = 0.0;        // timestamp of the origin frame
  std::int64_t frame = 0;  // index of the origin frame in its stream
  std::vector<Eigen::MatrixXd> forecasts;
  std::vector<char> held;  // per streaming method: its forecast failed and held the last frame
  bool bridged = false;    // made at a bridged frame (some of its values held over)
  Eigen::MatrixXd truth;
};

// One method's score on one target site (or "all": every target channel).
struct ScoreRow {
  std::string method;  // adaptive, robust, dmdd (the paper's), zero, cv
  std::string site;
  std::size_t origins = 0;
  std::vector<double> mean, median;  // per horizon; NaN when nothing was scored
  // Per horizon, the largest ratio over origins of this method's error to zero-order hold's on
  // the same origin (origins where holding is exact are left out): how badly it can fail.
  std::vector<double> worst_vs_zero;
};

// The running statistics over scored origins, pooled over any number of streams.
class Scorer {
 public:
  // methods: the streaming methods' labels (the baselines "zero" and "cv" are added after them).
  Scorer(const std::vector<std::string>& methods, std::vector<std::string> targets,
         std::vector<int> horizons);
  void add(const OriginForecast& f);  // f.truth whole
  std::int64_t scored() const { return scored_; }
  const std::vector<std::string>& methods() const { return methods_; }  // with zero, cv
  const std::vector<std::string>& targets() const { return targets_; }
  const std::vector<int>& horizons() const { return horizons_; }
  // method k, target t (targets().size(): all), horizon index j.
  double mean(std::size_t k, std::size_t t, std::size_t j) const;
  double median(std::size_t k, std::size_t t, std::size_t j) const;
  std::vector<ScoreRow> rows() const;  // method-major, sites in target order, then "all"

 private:
  struct Score {
    double sum = 0.0;
    double worst_vs_zero = 0.0;
    MedianHistogram median;
  };
  std::size_t at(std::size_t k, std::size_t t, std::size_t j) const {
    return (k * (targets_.size() + 1) + t) * horizons_.size() + j;
  }
  std::vector<std::string> methods_, targets_;
  std::vector<int> horizons_;
  std::vector<Score> scores_;
  std::vector<double> origin_error_;  // one origin's errors, same indexing
  Eigen::ArrayXd cum_;                // per target, squared error summed over h
  std::int64_t scored_ = 0;
};

class StreamRunner {
 public:
  struct Settings {
    int sites = 0;             // context sites (3 channels each)
    std::vector<int> targets;  // the context-site index of each target site
    int context = 100;         // frames before the first origin
    int stride = 1;            // frames between origins
    int stream = 0;            // OriginForecast::log
    // The forecasters forecast the target channels only (ForecasterSettings::targets: 3 per
    // target site, in target order), not every channel (cheaper when there are few targets).
    bool targets_only = false;
    int bridge_frames = 0;  // consecutive incomplete frames bridged before a restart (0: none)
  };
  // One forecaster per streaming method, in the Scorer's order; each takes 3 x sites channels.
  // Throws sim::Failure when the settings do not fit the scorer or the forecasters.
  StreamRunner(const Settings& s, std::vector<std::unique_ptr<Forecaster>> methods, Scorer& scorer);

  // One frame (3 x sites values, context order), `whole` false when a site is missing (its
  // values are then ignored). Returns the origin made at this frame (its forecasts; the truth
  // still to come), or nullptr. Scored origins go to the scorer, then to on_scored.
  const OriginForecast* push(const double* frame, bool whole, double t_s, std::int64_t index);

  std::function<void(const OriginForecast&)> on_scored;

  // Streaming method k (in the scorer's order), to read what it exposes (a gate's trust).
  const Forecaster& method(std::size_t k) const { return *methods_.at(k); }

  std::int64_t gaps() const { return gaps_; }        // frames that restarted the stream
  std::int64_t bridged() const { return bridged_; }  // frames bridged (Settings::bridge_frames)
  bool last_bridged() const { return bridged_run_ > 0; }           // the frame last pushed was
  std::int64_t dropped_future() const { return dropped_future_; }  // origins not scored
  std::int64_t failed_fits() const { return failed_fits_; }        // forecasts that held
  std::uint64_t refits() const;                                    // over every restart
  int max_horizon() const { return hmax_; }

 private:
  struct Pending {
    OriginForecast f;
    int filled = 0;  // future frames received
    bool dropped = false;
  };
  Settings s_;
  std::vector<std::unique_ptr<Forecaster>> methods_;
  Scorer& scorer_;
  int hmax_ = 0;
  std::vector<Pending> ring_;
  std::size_t ring_first_ = 0, ring_size_ = 0;
  Eigen::MatrixXd full_;      // one method's forecast, every channel
  Eigen::VectorXd x_, prev_;  // this frame and the previous whole one
  std::int64_t run_ = 0;      // whole frames since the last gap
  std::int64_t gaps_ = 0, dropped_future_ = 0, failed_fits_ = 0, bridged_ = 0;
  int bridged_run_ = 0;  // consecutive bridged frames up to this one
  std::uint64_t refits_before_ = 0;
};

}  // namespace takens::app
