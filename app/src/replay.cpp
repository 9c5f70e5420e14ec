// Replay: logs streamed through the anticipators and scored (see replay.hpp).
#include "takens/app/replay.hpp"

#include "takens/batch/delay_embedding.hpp"
#include "takens/app/median_histogram.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

namespace takens::app {
namespace {

// The host's anticipators: capacities large enough for every setting the tools accept (32
// sensors, as record writes; 8 s of context at 50 Hz, 4 s at 100 Hz); their loops run over the
// runtime sizes.
std::unique_ptr<Forecaster> make_replay_forecaster(const ForecasterSettings& s) {
  return make_forecaster<kReplayMaxChannels, kReplayMaxContext, kReplayMaxColumns,
                         kReplayMaxHorizon>(s);
}

// One origin waiting for its future: every method's forecast of the targets, and the truth as
// it arrives. Slots are made once and reused (no allocation per origin).
struct Pending {
  OriginForecast f;
  int filled = 0;  // future frames received
  bool dropped = false;
};

// The running statistics of one method, site (or "all") and horizon over the scored origins.
struct Score {
  double sum = 0.0;
  double worst_vs_zero = 0.0;
  MedianHistogram median;
};

}  // namespace

ReplayResult replay(const std::vector<std::string>& logs, const ReplaySettings& o,
                    const std::function<void(const OriginForecast&)>& sink) {
  if (logs.empty()) throw sim::Failure("no log given");
  if (std::count(logs.begin(), logs.end(), std::string("-")) > 1)
    throw sim::Failure("standard input ('-') can be read once only");
  if (o.horizons.empty()) throw sim::Failure("no horizons given");
  for (int h : o.horizons)
    if (h < 1) throw sim::Failure("horizons must be 1 frame or more");
  if (o.stride < 1) throw sim::Failure("--stride must be 1 or more");
  if (o.context < 3) throw sim::Failure("--context must be at least 3 frames");
  if (*std::max_element(o.horizons.begin(), o.horizons.end()) > kReplayMaxHorizon)
    throw sim::Failure("horizons longer than " + std::to_string(kReplayMaxHorizon) + " frames");
  if (o.delays < 0 || delay_columns(o.context, o.delays) < 3)
    throw sim::Failure(std::to_string(o.delays) + " delays do not fit a context of " +
                std::to_string(o.context) + " frames (at most " + std::to_string(o.context - 3) +
                ")");
  const int hmax = *std::max_element(o.horizons.begin(), o.horizons.end());
  if (o.methods.empty()) throw sim::Failure("no method given");
  const std::size_t n_stream = o.methods.size();
  const std::size_t n_methods = n_stream + 2;
  const std::size_t n_h = o.horizons.size();
  auto warn = [&](const std::string& what, ReplayResult& r) {
    if (o.warn)
      o.warn(what);
    else
      r.notes.push_back(what);
  };

  ReplayResult result;
  for (StreamMethod m : o.methods) result.methods.push_back(method_label(m));
  result.methods.push_back("zero");
  result.methods.push_back("cv");
  std::vector<std::string> sites, targets;
  std::vector<Score> scores;  // [method][target or all][horizon]
  auto score = [&](std::size_t k, std::size_t t, std::size_t hi) -> Score& {
    return scores[(k * (targets.size() + 1) + t) * n_h + hi];
  };
  std::vector<double> origin_error;  // one origin's errors, same indexing

  for (std::size_t li = 0; li < logs.size(); ++li) {
    sim::LogReader reader(logs[li]);
    const sim::LogHeader& header = reader.header();
    std::vector<int> site_cols;  // log site index of each context site
    if (li == 0) {
      sites = o.sites.empty() ? header.sites : o.sites;
      targets = o.targets.empty() ? sites : o.targets;
      for (const auto& t : targets)
        if (std::find(sites.begin(), sites.end(), t) == sites.end())
          throw sim::Failure("target site '" + t + "' is not one of the context sites");
      if (3 * static_cast<int>(sites.size()) > kReplayMaxChannels)
        throw sim::Failure(std::to_string(sites.size()) + " context sites: replay takes up to " +
                    std::to_string(kReplayMaxChannels / 3) + " (" +
                    std::to_string(kReplayMaxChannels) + " channels)");
      scores = std::vector<Score>(n_methods * (targets.size() + 1) * n_h);
      origin_error.assign(scores.size(), 0.0);
      result.targets = targets;
      result.rate_hz = header.rate_hz;
      if (o.on_start) o.on_start(result);
    }
    for (const auto& s : sites) {
      auto it = std::find(header.sites.begin(), header.sites.end(), s);
      if (it == header.sites.end()) {
        std::string have;
        for (const auto& h : header.sites) have += (have.empty() ? "" : ", ") + h;
        throw sim::Failure(logs[li] + ": no site '" + s + "' (the log has " + have + ")");
      }
      site_cols.push_back(static_cast<int>(it - header.sites.begin()));
    }
    std::vector<int> target_of;  // context-site index of each target
    for (const auto& t : targets)
      target_of.push_back(
          static_cast<int>(std::find(sites.begin(), sites.end(), t) - sites.begin()));
    const int m = 3 * static_cast<int>(sites.size());
    const auto rows_t = 3 * static_cast<Eigen::Index>(targets.size());

    // The streaming anticipators, fed frame by frame as live sensors would feed them; the
    // baselines need only the last two frames.
    std::vector<std::unique_ptr<Forecaster>> streams;
    for (StreamMethod method : o.methods) {
      ForecasterSettings fs;
      fs.method = method;
      fs.channels = m;
      fs.context = o.context;
      fs.delays = o.delays;
      fs.clamp_unstable = o.clamp_unstable;
      fs.runaway_factor = o.runaway_factor;
      streams.push_back(make_replay_forecaster(fs));
    }
    // At most hmax / stride + 1 origins wait at once: a ring of slots made here, reused.
    std::vector<Pending> ring(static_cast<std::size_t>(hmax / o.stride + 2));
    for (auto& p : ring) {
      p.f.log = static_cast<int>(li);
      p.f.forecasts.assign(n_methods, Eigen::MatrixXd(rows_t, hmax));
      p.f.truth.resize(rows_t, hmax);
    }
    std::size_t ring_first = 0, ring_size = 0;
    Eigen::MatrixXd full(m, hmax);                // one streaming method's forecast, all sites
    Eigen::VectorXd x(m), prev(m);                // this frame and the previous whole one
    Eigen::Array<double, Eigen::Dynamic, 1> cum;  // per target, squared error summed over h
    cum.resize(static_cast<Eigen::Index>(targets.size()));
    sim::LogRow row;
    std::int64_t frame = -1;
    std::int64_t run = 0;  // whole frames since the last gap
    const auto wall_start = std::chrono::steady_clock::now();
    double t0 = 0, t_prev = 0, skipped_s = 0;
    while (reader.next(row)) {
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
      t_prev = row.t_s;
      bool whole = true;
      for (std::size_t s = 0; s < sites.size(); ++s) {
        const int c = site_cols[s];
        if (!row.present(c)) whole = false;
        x.segment(3 * static_cast<Eigen::Index>(s), 3) = row.accel.segment(3 * c, 3);
      }
      // Feed the pending forecasts' truth.
      for (std::size_t i = 0; i < ring_size; ++i) {
        Pending& p = ring[(ring_first + i) % ring.size()];
        if (!whole) {
          p.dropped = true;
        } else {
          for (std::size_t t = 0; t < targets.size(); ++t)
            p.f.truth.block(3 * static_cast<Eigen::Index>(t), p.filled, 3, 1) =
                x.segment(3 * target_of[t], 3);
        }
        ++p.filled;
      }
      while (ring_size > 0 && ring[ring_first].filled == hmax) {
        Pending& p = ring[ring_first];
        if (p.dropped) {
          ++result.origins_dropped_future;
        } else {
          ++result.origins_scored;
          const auto T = targets.size();
          for (std::size_t k = 0; k < n_methods; ++k) {
            const Eigen::MatrixXd& f = p.f.forecasts[k];
            cum.setZero();
            for (int h = 1; h <= hmax; ++h) {
              for (std::size_t t = 0; t < T; ++t)
                cum(static_cast<Eigen::Index>(t)) +=
                    (f.block(3 * static_cast<Eigen::Index>(t), h - 1, 3, 1) -
                     p.f.truth.block(3 * static_cast<Eigen::Index>(t), h - 1, 3, 1))
                        .squaredNorm();
              for (std::size_t j = 0; j < n_h; ++j) {
                if (o.horizons[j] != h) continue;
                for (std::size_t t = 0; t < T; ++t)
                  origin_error[(k * (T + 1) + t) * n_h + j] =
                      cum(static_cast<Eigen::Index>(t)) / (3.0 * h);
                origin_error[(k * (T + 1) + T) * n_h + j] = cum.sum() / (3.0 * double(T) * h);
              }
            }
          }
          for (std::size_t k = 0; k < n_methods; ++k)
            for (std::size_t t = 0; t <= T; ++t)
              for (std::size_t j = 0; j < n_h; ++j) {
                const double e = origin_error[(k * (T + 1) + t) * n_h + j];
                const double z = origin_error[(n_stream * (T + 1) + t) * n_h + j];
                Score& s = score(k, t, j);
                s.sum += e;
                s.median.add(e);
                if (z > 0) s.worst_vs_zero = std::max(s.worst_vs_zero, e / z);
              }
          if (sink) sink(p.f);
        }
        p.filled = 0;
        p.dropped = false;
        ring_first = (ring_first + 1) % ring.size();
        --ring_size;
      }
      if (!whole) {
        ++result.gaps;
        for (auto& f : streams) f->reset();
        run = 0;
        continue;
      }
      for (auto& f : streams) (void)f->push(x.data());  // whole frames: ok or not_ready
      ++run;
      const bool origin = run >= o.context && (run - o.context) % o.stride == 0;
      if (origin) {
        Pending& p = ring[(ring_first + ring_size) % ring.size()];
        ++ring_size;
        p.f.t_s = row.t_s;
        p.f.frame = frame;
        auto select = [&](const Eigen::MatrixXd& all, Eigen::MatrixXd& out) {
          for (std::size_t t = 0; t < targets.size(); ++t)
            out.middleRows(3 * static_cast<Eigen::Index>(t), 3) =
                all.middleRows(3 * target_of[t], 3);
        };
        for (std::size_t k = 0; k < n_stream; ++k) {
          if (streams[k]->forecast(hmax, full.data()) != Status::kOk) ++result.failed_fits;
          select(full, p.f.forecasts[k]);
        }
        // Zero-order hold and constant velocity from the last two whole frames (one: it holds).
        Eigen::MatrixXd& zero = p.f.forecasts[n_stream];
        Eigen::MatrixXd& cv = p.f.forecasts[n_stream + 1];
        for (std::size_t t = 0; t < targets.size(); ++t) {
          const auto r0 = 3 * static_cast<Eigen::Index>(t);
          const auto last = x.segment(3 * target_of[t], 3);
          const Eigen::Vector3d step =
              run >= 2 ? Eigen::Vector3d(last - prev.segment(3 * target_of[t], 3))
                       : Eigen::Vector3d::Zero();
          for (int h = 1; h <= hmax; ++h) {
            zero.block(r0, h - 1, 3, 1) = last;
            cv.block(r0, h - 1, 3, 1) = last + double(h) * step;
          }
        }
      }
      prev = x;
    }
    if (reader.truncated()) {
      ++result.truncated_logs;
      result.notes.push_back(logs[li] + ": last line " + std::to_string(reader.truncated_line()) +
                             " cut off; read up to the last whole row");
    }
    // Origins whose future runs past the end of the log are not scored (nothing to score them on).
  }

  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t k = 0; k < n_methods; ++k) {
    for (std::size_t t = 0; t <= targets.size(); ++t) {
      ReplayRow r;
      r.method = result.methods[k];
      r.site = t < targets.size() ? targets[t] : "all";
      r.origins = static_cast<std::size_t>(result.origins_scored);
      for (std::size_t j = 0; j < n_h; ++j) {
        const Score& s = score(k, t, j);
        const bool any = s.median.count() > 0;
        r.mean.push_back(any ? s.sum / double(s.median.count()) : nan);
        r.median.push_back(s.median.median());
        r.worst_vs_zero.push_back(any ? s.worst_vs_zero : nan);
      }
      result.rows.push_back(std::move(r));
    }
  }
  return result;
}

}  // namespace takens::app
