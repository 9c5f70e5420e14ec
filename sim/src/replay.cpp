#include "takens/sim/replay.hpp"

#include "takens/baselines.hpp"
#include "takens/delay_embedding.hpp"

#include <algorithm>
#include <chrono>
#include <deque>
#include <memory>
#include <thread>

namespace takens::sim {
namespace {

// The host's anticipators: capacities large enough for every setting the tools accept (M17
// plus spare channels, 8 s of context at 50 Hz, 4 s at 100 Hz); their loops run over the
// runtime sizes.
std::unique_ptr<Forecaster> make_replay_forecaster(const ForecasterSettings& s) {
  return make_forecaster<kReplayMaxChannels, kReplayMaxContext, kReplayMaxColumns,
                         kReplayMaxHorizon>(s);
}

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  double m = v[mid];
  if (v.size() % 2 == 0)
    m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid)));
  return m;
}

struct Pending {
  OriginForecast f;
  int filled = 0;  // future frames received
  bool dropped = false;
};

}  // namespace

ReplayResult replay(const std::vector<std::string>& logs, const ReplayOptions& o,
                    const std::function<void(const OriginForecast&)>& sink) {
  if (logs.empty()) throw Error("no log given");
  if (o.horizons.empty()) throw Error("no horizons given");
  for (int h : o.horizons)
    if (h < 1) throw Error("horizons must be 1 frame or more");
  if (o.stride < 1) throw Error("--stride must be 1 or more");
  if (o.context < 3) throw Error("--context must be at least 3 frames");
  if (o.horizons.size() &&
      *std::max_element(o.horizons.begin(), o.horizons.end()) > kReplayMaxHorizon)
    throw Error("horizons longer than " + std::to_string(kReplayMaxHorizon) + " frames");
  if (o.delays < 0 || delay_columns(o.context, o.delays) < 3)
    throw Error(std::to_string(o.delays) + " delays do not fit a context of " +
                std::to_string(o.context) + " frames (at most " + std::to_string(o.context - 3) +
                ")");
  const int hmax = *std::max_element(o.horizons.begin(), o.horizons.end());
  if (o.methods.empty()) throw Error("no method given");
  const std::size_t n_stream = o.methods.size();
  const std::size_t n_methods = n_stream + 2;

  ReplayResult result;
  for (StreamMethod m : o.methods) result.methods.push_back(method_label(m));
  result.methods.push_back("zero");
  result.methods.push_back("cv");
  std::vector<std::string> sites, targets;
  // errors[method][target][horizon] -> one value per scored origin
  std::vector<std::vector<std::vector<std::vector<double>>>> errors;

  for (std::size_t li = 0; li < logs.size(); ++li) {
    LogReader reader(logs[li]);
    const LogHeader& header = reader.header();
    std::vector<int> site_cols;  // log site index of each context site
    if (li == 0) {
      sites = o.sites.empty() ? header.sites : o.sites;
      targets = o.targets.empty() ? sites : o.targets;
      for (const auto& t : targets)
        if (std::find(sites.begin(), sites.end(), t) == sites.end())
          throw Error("target site '" + t + "' is not one of the context sites");
      errors.assign(n_methods,
                    std::vector<std::vector<std::vector<double>>>(
                        targets.size() + 1, std::vector<std::vector<double>>(o.horizons.size())));
      result.targets = targets;
    }
    for (const auto& s : sites) {
      auto it = std::find(header.sites.begin(), header.sites.end(), s);
      if (it == header.sites.end()) {
        std::string have;
        for (const auto& h : header.sites) have += (have.empty() ? "" : ", ") + h;
        throw Error(logs[li] + ": no site '" + s + "' (the log has " + have + ")");
      }
      site_cols.push_back(static_cast<int>(it - header.sites.begin()));
    }
    std::vector<int> target_of;  // context-site index of each target
    for (const auto& t : targets)
      target_of.push_back(
          static_cast<int>(std::find(sites.begin(), sites.end(), t) - sites.begin()));
    const int m = 3 * static_cast<int>(sites.size());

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
    std::deque<Eigen::VectorXd> window;  // the last two whole frames (no gap between)
    std::deque<Pending> pending;
    LogRow row;
    std::int64_t frame = -1;
    std::int64_t run = 0;  // whole frames since the last gap
    const auto wall_start = std::chrono::steady_clock::now();
    double t0 = 0;
    Eigen::VectorXd x(m);
    Eigen::MatrixXd win(m, 2);
    while (reader.next(row)) {
      ++frame;
      ++result.frames;
      if (frame == 0) t0 = row.t_s;
      if (o.realtime)
        std::this_thread::sleep_until(wall_start + std::chrono::duration<double>(row.t_s - t0));
      bool whole = true;
      for (std::size_t s = 0; s < sites.size(); ++s) {
        const int c = site_cols[s];
        if (!row.present(c)) whole = false;
        x.segment(3 * static_cast<Eigen::Index>(s), 3) = row.accel.segment(3 * c, 3);
      }
      // Feed the pending forecasts' truth.
      for (auto& p : pending) {
        if (!whole) {
          p.dropped = true;
        } else {
          for (std::size_t t = 0; t < targets.size(); ++t)
            p.f.truth.block(3 * static_cast<Eigen::Index>(t), p.filled, 3, 1) =
                x.segment(3 * target_of[t], 3);
        }
        ++p.filled;
      }
      while (!pending.empty() && pending.front().filled == hmax) {
        Pending& p = pending.front();
        if (p.dropped) {
          ++result.origins_dropped_future;
        } else {
          ++result.origins_scored;
          for (std::size_t k = 0; k < n_methods; ++k) {
            const Eigen::MatrixXd diff = p.f.forecasts[k] - p.f.truth;
            for (std::size_t hi = 0; hi < o.horizons.size(); ++hi) {
              const int h = o.horizons[hi];
              for (std::size_t t = 0; t < targets.size(); ++t)
                errors[k][t][hi].push_back(
                    diff.block(3 * static_cast<Eigen::Index>(t), 0, 3, h).squaredNorm() /
                    (3.0 * h));
              errors[k][targets.size()][hi].push_back(diff.leftCols(h).squaredNorm() /
                                                      double(diff.rows() * h));
            }
          }
          if (sink) sink(p.f);
        }
        pending.pop_front();
      }
      if (!whole) {
        ++result.gaps;
        window.clear();
        for (auto& f : streams) f->reset();
        run = 0;
        continue;
      }
      window.push_back(x);
      if (window.size() > 2) window.pop_front();
      for (auto& f : streams) (void)f->push(x.data());  // whole frames: ok or not_ready
      ++run;
      if (run < o.context || (run - o.context) % o.stride != 0) continue;

      for (std::size_t k = 0; k < window.size(); ++k)
        win.col(static_cast<Eigen::Index>(k)) = window[k];
      Pending p;
      p.f.log = static_cast<int>(li);
      p.f.t_s = row.t_s;
      p.f.frame = frame;
      p.f.truth = Eigen::MatrixXd::Zero(3 * static_cast<Eigen::Index>(targets.size()), hmax);
      std::vector<Eigen::MatrixXd> all;  // every method's forecast, m x hmax
      for (auto& f : streams) {
        all.emplace_back(m, hmax);
        if (f->forecast(hmax, all.back().data()) != Status::ok) ++result.failed_fits;
      }
      const auto last_two = win.leftCols(static_cast<Eigen::Index>(window.size()));
      all.push_back(forecast_zero_order_hold(last_two, hmax));
      all.push_back(forecast_constant_velocity(last_two, hmax));
      for (const Eigen::MatrixXd& f : all) {
        Eigen::MatrixXd sel(3 * static_cast<Eigen::Index>(targets.size()), hmax);
        for (std::size_t t = 0; t < targets.size(); ++t)
          sel.middleRows(3 * static_cast<Eigen::Index>(t), 3) = f.middleRows(3 * target_of[t], 3);
        p.f.forecasts.push_back(std::move(sel));
      }
      pending.push_back(std::move(p));
    }
    if (reader.truncated()) {
      ++result.truncated_logs;
      result.notes.push_back(logs[li] + ": last line " + std::to_string(reader.truncated_line()) +
                             " cut off; read up to the last whole row");
    }
    // Origins whose future runs past the end of the log are not scored (nothing to score them on).
  }

  for (std::size_t k = 0; k < n_methods; ++k) {
    for (std::size_t t = 0; t <= targets.size(); ++t) {
      ReplayRow r;
      r.method = result.methods[k];
      r.site = t < targets.size() ? targets[t] : "all";
      r.origins = errors[k][t].empty() ? 0 : errors[k][t][0].size();
      for (std::size_t hi = 0; hi < o.horizons.size(); ++hi) {
        const auto& v = errors[k][t][hi];
        double sum = 0;
        for (double e : v) sum += e;
        r.mean.push_back(v.empty() ? std::numeric_limits<double>::quiet_NaN()
                                   : sum / double(v.size()));
        r.median.push_back(median(v));
        const auto& z = errors[n_stream][t][hi];  // zero-order hold, the same origins
        double worst = 0;
        for (std::size_t i = 0; i < v.size() && i < z.size(); ++i)
          if (z[i] > 0) worst = std::max(worst, v[i] / z[i]);
        r.worst_vs_zero.push_back(v.empty() ? std::numeric_limits<double>::quiet_NaN() : worst);
      }
      result.rows.push_back(std::move(r));
    }
  }
  return result;
}

}  // namespace takens::sim
