// SPDX-License-Identifier: Apache-2.0
// Replay: a recorded accelerometer log streamed through the anticipator as live sensors would be.
//
// Rows are read one at a time (sim::LogReader), mapped to the context sites and handed to a
// StreamRunner (stream_runner.hpp: the loop `takens anticipate` runs too). Every frame goes to
// the streaming anticipators of the methods asked for (forecaster.hpp: the adaptive DMDd by
// default; each refits every frame, at the host's capacities kHostMax*); at each forecast
// origin (every `stride` frames from frame `context` on) each method forecasts the next
// max(horizons) frames, and the forecast waits in a queue until the log has delivered those
// frames, then is scored: per target site, the mean squared error over its three axes and the
// h frames, in (m/s^2)^2. Several logs pool their origins; each is its own stream.
//
// Dropped samples (empty cells) are never filled in, nor are time jumps (rows more than
// kReplayMaxStepPeriods apart): a frame with any context site missing, or a jump, restarts the
// stream (the next origin needs `context` whole frames again; counted as a gap), and an origin
// whose future holds a dropped sample is not scored (counted). Memory is fixed, whatever the length
// of the logs: the anticipators, the pending forecasts (O(horizon / stride x horizon x channels),
// made once), and per method, site and horizon a running sum, a running worst ratio to zero-order
// hold (exact) and a MedianHistogram: the medians are within MedianHistogram::kRelativeError (0.049
// %) of the exact ones (median_histogram.hpp).
#pragma once

#include "takens/app/stream_runner.hpp"
#include "takens/sim/log.hpp"

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace takens::app {

// Rows further apart than this many periods (of the log's rate_hz) are not consecutive: a gap
// between them, as a dropped sample is. Recorders and converters write the nominal period; half
// a period more is a frame missing, not jitter.
inline constexpr double kReplayMaxStepPeriods = 1.5;

// --realtime: a step between rows longer than this is said (ReplaySettings::warn) and not slept.
inline constexpr double kRealtimeMaxJumpS = 10.0;

struct ReplayResult;
struct Prior;

struct ReplaySettings {
  std::vector<std::string> sites;    // context sites (M); empty: every site of the log
  std::vector<std::string> targets;  // forecast sites (F), a subset of sites; empty: all of them
  int context = 100;                 // frames
  int delays = 80;
  std::vector<int> horizons{5, 10, 20};  // frames
  int stride = 1;                        // frames between forecast origins
  bool realtime = false;                 // pace the rows by their timestamps
  // The streaming methods scored, in this order, before the two baselines.
  std::vector<StreamMethod> methods{kDefaultStreamMethod};
  // The paper's method's settings. Defaults: as published (numerical rank, no eigenvalue
  // clamping, no runaway guard), as the paper's reproduction needs.
  bool clamp_unstable = false;
  double runaway_factor = 0.0;
  // StreamMethod::kPrior's prior (prior.hpp): trained for the logs' context sites and rate.
  const Prior* prior = nullptr;
  // Called once the first log's header is read: result.targets and result.rate_hz are set.
  std::function<void(const ReplayResult&)> on_start;
  // Called before each log is opened, with its name.
  std::function<void(const std::string& log)> on_log;
  // Warnings while replaying (a time jump under --realtime); unset: they go to ReplayResult::notes.
  std::function<void(const std::string&)> warn;
  // Set (by a signal handler, say) to stop before the next row: replay() returns what it scored.
  const std::atomic<bool>* cancel = nullptr;
};

struct ReplayResult {
  std::vector<std::string> methods;  // the streaming methods' labels, then "zero", "cv"
  std::vector<std::string> sites;    // the context sites
  std::vector<std::string> targets;
  double rate_hz = 0.0;        // the first log's
  std::vector<ScoreRow> rows;  // method-major, sites in target order, then "all"
  std::int64_t frames = 0;     // rows read over all logs
  std::int64_t origins_scored = 0;
  std::int64_t origins_dropped_future = 0;  // not scored: a dropped sample in their future
  std::int64_t gaps = 0;                    // frames with a dropped context site (stream restarts)
  std::int64_t failed_fits = 0;     // forecasts (any streaming method) that held the last frame
  std::int64_t truncated_logs = 0;  // logs whose last line was cut off (skipped)
  std::vector<std::string> notes;   // one line per truncated log, ...
};

// What is wrong with `options` for `logs` before any is opened (standard input named twice, no
// horizon or one out of 1..kHostMaxHorizon, a stride or context too small, delays that do not
// fit the context or the capacity), naming the setting; empty when nothing is. replay() throws
// it as a sim::Failure; the command line checks it first, as a usage error.
std::string replay_settings_problem(const std::vector<std::string>& logs,
                                    const ReplaySettings& options);

// Replays `logs` (all with the same sites), each read once, front to back ("-": standard input,
// once at most). `sink`, when set, receives each scored origin.
// Throws sim::Failure for unreadable or malformed logs, sites absent from a log, bad options.
ReplayResult replay(const std::vector<std::string>& logs, const ReplaySettings& options,
                    const std::function<void(const OriginForecast&)>& sink = {});

}  // namespace takens::app
