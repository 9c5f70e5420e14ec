// SPDX-License-Identifier: Apache-2.0
// Replay: logs streamed through the anticipators and scored (see replay.hpp): the log side of a
// StreamRunner.
#include "takens/app/replay.hpp"

#include "takens/app/prior.hpp"

#include "takens/batch/delay_embedding.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

namespace takens::app {

std::string replay_settings_problem(const std::vector<std::string>& logs, const ReplaySettings& o) {
  if (logs.empty()) return "no log given";
  if (std::count(logs.begin(), logs.end(), std::string("-")) > 1)
    return "standard input ('-') can be read once only";
  if (o.horizons.empty()) return "no horizons given";
  for (int h : o.horizons)
    if (h < 1 || h > kHostMaxHorizon)
      return "horizon " + std::to_string(h) + " is outside 1.." + std::to_string(kHostMaxHorizon) +
             " frames";
  if (o.stride < 1) return "--stride must be 1 or more";
  if (o.context < 3) return "--context must be at least 3 frames";
  if (std::string p = stream_window_problem(o.context, o.delays); !p.empty()) return p;
  if (o.methods.empty()) return "no method given";
  return {};
}

ReplayResult replay(const std::vector<std::string>& logs, const ReplaySettings& o,
                    const std::function<void(const OriginForecast&)>& sink) {
  if (std::string p = replay_settings_problem(logs, o); !p.empty()) throw sim::Failure(p);
  auto warn = [&](const std::string& what, ReplayResult& r) {
    if (o.warn)
      o.warn(what);
    else
      r.notes.push_back(what);
  };

  ReplayResult result;
  std::vector<std::string> labels;
  for (StreamMethod m : o.methods) labels.push_back(method_label(m));
  std::vector<std::string> sites, targets;
  std::unique_ptr<Scorer> scorer;  // pooled over the logs

  for (std::size_t li = 0; li < logs.size(); ++li) {
    if (o.on_log) o.on_log(logs[li]);
    sim::LogReader reader(logs[li]);
    const sim::LogHeader& header = reader.header();
    if (li == 0) {
      sites = o.sites.empty() ? header.sites : o.sites;
      targets = o.targets.empty() ? sites : o.targets;
      for (const auto& t : targets)
        if (std::find(sites.begin(), sites.end(), t) == sites.end())
          throw sim::Failure("target site '" + t + "' is not one of the context sites");
      if (3 * static_cast<int>(sites.size()) > kHostMaxChannels)
        throw sim::Failure(std::to_string(sites.size()) + " context sites: replay takes up to " +
                           std::to_string(kHostMaxChannels / 3) + " (" +
                           std::to_string(kHostMaxChannels) + " channels)");
      scorer = std::make_unique<Scorer>(labels, targets, o.horizons);
      result.methods = scorer->methods();
      result.sites = sites;
      result.targets = targets;
      result.rate_hz = header.rate_hz;
      if (o.on_start) o.on_start(result);
    }
    // Logs of one rate only: a horizon is a number of frames, and scores pooled over two rates
    // would mix two horizons in seconds.
    if (header.rate_hz != result.rate_hz)
      throw sim::Failure(logs[li] + ": " + std::to_string(header.rate_hz) + " Hz, but " +
                         logs.front() + " is " + std::to_string(result.rate_hz) +
                         " Hz: replay pools logs of one rate (replay each on its own)");
    const ChannelMap map(header.sites, sites, logs[li]);
    StreamRunner::Settings rs;
    rs.sites = static_cast<int>(sites.size());
    for (const auto& t : targets)
      rs.targets.push_back(
          static_cast<int>(std::find(sites.begin(), sites.end(), t) - sites.begin()));
    rs.context = o.context;
    rs.stride = o.stride;
    rs.stream = static_cast<int>(li);
    // The streaming anticipators, made anew for each log (each is its own stream).
    std::vector<std::unique_ptr<Forecaster>> streams;
    for (StreamMethod method : o.methods) {
      ForecasterSettings fs;
      fs.method = method;
      fs.channels = map.channels();
      fs.context = o.context;
      fs.delays = o.delays;
      fs.clamp_unstable = o.clamp_unstable;
      fs.runaway_factor = o.runaway_factor;
      if (method == StreamMethod::kPrior) {
        if (!o.prior) throw sim::Failure("method prior needs a prior (--prior FILE)");
        PriorLayout stream = o.prior->layout;
        stream.sites = sites;
        stream.rate_hz = header.rate_hz;
        stream.signal = "acceleration";
        stream.units = "m/s^2";
        std::string why = o.prior->layout.mismatch(stream);
        if (why.empty() && header.rate_hz != o.prior->layout.rate_hz)
          why = "it was trained at " + std::to_string(o.prior->layout.rate_hz) +
                " Hz, the log is at " + std::to_string(header.rate_hz) + " Hz";
        if (!why.empty()) throw sim::Failure(logs[li] + ": the prior does not fit: " + why);
        fs.prior = o.prior->view();
        fs.gate_horizon = *std::max_element(o.horizons.begin(), o.horizons.end());
        if (fs.gate_horizon > o.prior->layout.horizon)
          throw sim::Failure(
              "horizon " + std::to_string(fs.gate_horizon) + " frames is beyond the prior's " +
              std::to_string(o.prior->layout.horizon) + " (train it with a longer --horizon)");
      }
      streams.push_back(make_host_forecaster(fs));
    }
    StreamRunner runner(rs, std::move(streams), *scorer);
    runner.on_scored = sink;
    std::vector<double> x(static_cast<std::size_t>(map.channels()));
    sim::LogRow row;
    std::int64_t frame = -1;
    const auto wall_start = std::chrono::steady_clock::now();
    double t0 = 0, t_prev = 0, skipped_s = 0;
    while ((o.cancel == nullptr || !o.cancel->load()) && reader.next(row)) {
      ++frame;
      ++result.frames;
      if (frame == 0) t0 = row.t_s;
      if (o.realtime) {
        // A jump of more than kRealtimeMaxJump is not slept through: said and skipped.
        if (frame > 0 && row.t_s - t_prev > kRealtimeMaxJumpS) {
          skipped_s += row.t_s - t_prev;
          warn(logs[li] + ":" + std::to_string(reader.line()) + ": time jumps by " +
                   std::to_string(row.t_s - t_prev) + " s; --realtime does not wait for it",
               result);
        }
        std::this_thread::sleep_until(wall_start +
                                      std::chrono::duration<double>(row.t_s - t0 - skipped_s));
      }
      // A step of more than kReplayMaxStepPeriods periods is a gap (the frames between are
      // missing), not consecutive rows: the stream restarts and no forecast spans it.
      if (frame > 0 && row.t_s - t_prev > kReplayMaxStepPeriods / header.rate_hz)
        runner.push(nullptr, false, t_prev, frame);
      t_prev = row.t_s;
      const bool whole = map.gather(
          [&](std::size_t c) { return row.present(static_cast<int>(c)); },
          [&](std::size_t c) { return row.accel.segment(3 * static_cast<Eigen::Index>(c), 3); },
          x.data());
      runner.push(x.data(), whole, row.t_s, frame);
    }
    result.gaps += runner.gaps();
    result.origins_dropped_future += runner.dropped_future();
    result.failed_fits += runner.failed_fits();
    if (reader.truncated()) {
      ++result.truncated_logs;
      result.notes.push_back(logs[li] + ": last line " + std::to_string(reader.truncated_line()) +
                             " cut off; read up to the last whole row");
    }
    // Origins whose future runs past the end of the log are not scored (nothing to score them on).
  }

  result.origins_scored = scorer->scored();
  result.rows = scorer->rows();
  return result;
}

}  // namespace takens::app
