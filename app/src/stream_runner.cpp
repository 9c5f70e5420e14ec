// SPDX-License-Identifier: Apache-2.0
// Stream runner: frames through the forecasters, scored (see stream_runner.hpp).
#include "takens/app/stream_runner.hpp"

#include "takens/sim/motion.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace takens::app {

SiteSelection parse_site_config(const std::string& config) {
  const auto f = config.find_first_of("Ff");
  if (config.size() < 4 || (config[0] != 'M' && config[0] != 'm') || f == std::string::npos ||
      f < 2 || f + 1 == config.size())
    throw sim::Failure("--config '" + config + "': expected M<n>F<k>, e.g. M5F5 or M17F1");
  SiteSelection s;
  s.sites = sim::site_names(sim::parse_site_set(config.substr(0, f)));
  std::string forecast_set = "M";  // F<k> names the sites of M<k>
  forecast_set.append(config, f + 1);
  s.targets = sim::site_names(sim::parse_site_set(forecast_set));
  for (const auto& t : s.targets)
    if (std::find(s.sites.begin(), s.sites.end(), t) == s.sites.end())
      throw sim::Failure("--config '" + config +
                         "': forecast sites must be among the context sites");
  return s;
}

std::string ChannelMap::missing(const std::vector<std::string>& source_sites,
                                const std::vector<std::string>& context_sites) {
  for (const auto& s : context_sites)
    if (std::find(source_sites.begin(), source_sites.end(), s) == source_sites.end()) return s;
  return {};
}

ChannelMap::ChannelMap(const std::vector<std::string>& source_sites,
                       const std::vector<std::string>& context_sites, const std::string& source) {
  for (const auto& s : context_sites) {
    auto it = std::find(source_sites.begin(), source_sites.end(), s);
    if (it == source_sites.end()) {
      std::string have;
      for (const auto& h : source_sites) have += (have.empty() ? "" : ", ") + h;
      throw sim::Failure(source + ": no site '" + s + "' (it has " + have + ")");
    }
    source_of_.push_back(static_cast<std::size_t>(it - source_sites.begin()));
  }
}

Scorer::Scorer(const std::vector<std::string>& methods, std::vector<std::string> targets,
               std::vector<int> horizons)
    : methods_(methods), targets_(std::move(targets)), horizons_(std::move(horizons)) {
  if (methods_.empty()) throw sim::Failure("no method given");
  if (targets_.empty()) throw sim::Failure("no target site");
  if (horizons_.empty()) throw sim::Failure("no horizons given");
  for (int h : horizons_)
    if (h < 1) throw sim::Failure("horizons must be 1 frame or more");
  methods_.push_back("zero");
  methods_.push_back("cv");
  scores_ = std::vector<Score>(methods_.size() * (targets_.size() + 1) * horizons_.size());
  origin_error_.assign(scores_.size(), 0.0);
  cum_.resize(static_cast<Eigen::Index>(targets_.size()));
}

void Scorer::add(const OriginForecast& p) {
  ++scored_;
  const std::size_t T = targets_.size(), n_h = horizons_.size();
  const std::size_t n_stream = methods_.size() - 2;
  const int hmax = static_cast<int>(p.truth.cols());
  for (std::size_t k = 0; k < methods_.size(); ++k) {
    const Eigen::MatrixXd& f = p.forecasts[k];
    cum_.setZero();
    for (int h = 1; h <= hmax; ++h) {
      for (std::size_t t = 0; t < T; ++t)
        cum_(static_cast<Eigen::Index>(t)) +=
            (f.block(3 * static_cast<Eigen::Index>(t), h - 1, 3, 1) -
             p.truth.block(3 * static_cast<Eigen::Index>(t), h - 1, 3, 1))
                .squaredNorm();
      for (std::size_t j = 0; j < n_h; ++j) {
        if (horizons_[j] != h) continue;
        for (std::size_t t = 0; t < T; ++t)
          origin_error_[at(k, t, j)] = cum_(static_cast<Eigen::Index>(t)) / (3.0 * h);
        origin_error_[at(k, T, j)] = cum_.sum() / (3.0 * double(T) * h);
      }
    }
  }
  for (std::size_t k = 0; k < methods_.size(); ++k)
    for (std::size_t t = 0; t <= T; ++t)
      for (std::size_t j = 0; j < n_h; ++j) {
        const double e = origin_error_[at(k, t, j)];
        const double z = origin_error_[at(n_stream, t, j)];
        Score& s = scores_[at(k, t, j)];
        s.sum += e;
        s.median.add(e);
        if (z > 0) s.worst_vs_zero = std::max(s.worst_vs_zero, e / z);
      }
}

double Scorer::mean(std::size_t k, std::size_t t, std::size_t j) const {
  const Score& s = scores_[at(k, t, j)];
  return s.median.count() > 0 ? s.sum / double(s.median.count())
                              : std::numeric_limits<double>::quiet_NaN();
}

double Scorer::median(std::size_t k, std::size_t t, std::size_t j) const {
  return scores_[at(k, t, j)].median.median();
}

std::vector<ScoreRow> Scorer::rows() const {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<ScoreRow> out;
  for (std::size_t k = 0; k < methods_.size(); ++k) {
    for (std::size_t t = 0; t <= targets_.size(); ++t) {
      ScoreRow r;
      r.method = methods_[k];
      r.site = t < targets_.size() ? targets_[t] : "all";
      r.origins = static_cast<std::size_t>(scored_);
      for (std::size_t j = 0; j < horizons_.size(); ++j) {
        const Score& s = scores_[at(k, t, j)];
        r.mean.push_back(mean(k, t, j));
        r.median.push_back(s.median.median());
        r.worst_vs_zero.push_back(s.median.count() > 0 ? s.worst_vs_zero : nan);
      }
      out.push_back(std::move(r));
    }
  }
  return out;
}

StreamRunner::StreamRunner(const Settings& s, std::vector<std::unique_ptr<Forecaster>> methods,
                           Scorer& scorer)
    : s_(s), methods_(std::move(methods)), scorer_(scorer) {
  const auto& hs = scorer_.horizons();
  hmax_ = *std::max_element(hs.begin(), hs.end());
  if (methods_.size() + 2 != scorer_.methods().size())
    throw sim::Failure("the stream runner has " + std::to_string(methods_.size()) +
                       " methods, its scorer " + std::to_string(scorer_.methods().size() - 2));
  if (s_.targets.size() != scorer_.targets().size())
    throw sim::Failure("the stream runner's targets are not its scorer's");
  for (int t : s_.targets)
    if (t < 0 || t >= s_.sites) throw sim::Failure("a target site is not a context site");
  if (s_.stride < 1) throw sim::Failure("--stride must be 1 or more");
  if (s_.context < 3) throw sim::Failure("--context must be at least 3 frames");
  for (const auto& f : methods_)
    if (hmax_ > f->max_horizon())
      throw sim::Failure("horizons longer than " + std::to_string(f->max_horizon()) + " frames");
  const int m = 3 * s_.sites;
  const auto rows_t = 3 * static_cast<Eigen::Index>(s_.targets.size());
  // At most hmax / stride + 1 origins wait at once: a ring of slots made here, reused.
  ring_.resize(static_cast<std::size_t>(hmax_ / s_.stride + 2));
  for (auto& p : ring_) {
    p.f.log = s_.stream;
    p.f.forecasts.assign(methods_.size() + 2, Eigen::MatrixXd(rows_t, hmax_));
    p.f.held.assign(methods_.size(), 0);
    p.f.truth.resize(rows_t, hmax_);
  }
  full_.resize(s_.targets_only ? rows_t : m, hmax_);
  x_.resize(m);
  prev_.resize(m);
}

std::uint64_t StreamRunner::refits() const {
  std::uint64_t n = refits_before_;
  for (const auto& f : methods_) n += f->refits();
  return n;
}

const OriginForecast* StreamRunner::push(const double* frame, bool whole, double t_s,
                                         std::int64_t index) {
  const int m = 3 * s_.sites;
  if (whole)
    for (int c = 0; c < m; ++c) {
      if (!std::isfinite(frame[c])) {
        whole = false;  // the cores would drop it: a gap, as a missing sample is
        break;
      }
      x_(c) = frame[c];
    }
  // A short gap inside a run is bridged: each missing value held from the frame before.
  bool bridged = false;
  if (!whole && run_ > 0 && bridged_run_ < s_.bridge_frames) {
    for (int c = 0; c < m; ++c)
      x_(c) = frame != nullptr && std::isfinite(frame[c]) ? frame[c] : prev_(c);
    bridged = whole = true;
    ++bridged_run_;
    ++bridged_;
  } else if (whole) {
    bridged_run_ = 0;
  }
  const std::size_t T = s_.targets.size();
  // Feed the pending forecasts' truth.
  for (std::size_t i = 0; i < ring_size_; ++i) {
    Pending& p = ring_[(ring_first_ + i) % ring_.size()];
    if (!whole || bridged) {  // a bridged frame is no truth to score against
      p.dropped = true;
    } else {
      for (std::size_t t = 0; t < T; ++t)
        p.f.truth.block(3 * static_cast<Eigen::Index>(t), p.filled, 3, 1) =
            x_.segment(3 * s_.targets[t], 3);
    }
    ++p.filled;
  }
  while (ring_size_ > 0 && ring_[ring_first_].filled == hmax_) {
    Pending& p = ring_[ring_first_];
    if (p.dropped) {
      ++dropped_future_;
    } else {
      scorer_.add(p.f);
      if (on_scored) on_scored(p.f);
    }
    p.filled = 0;
    p.dropped = false;
    ring_first_ = (ring_first_ + 1) % ring_.size();
    --ring_size_;
  }
  if (!whole) {
    ++gaps_;
    bridged_run_ = 0;
    for (auto& f : methods_) {
      refits_before_ += f->refits();
      f->reset();
    }
    run_ = 0;
    return nullptr;
  }
  for (auto& f : methods_) (void)f->push(x_.data());  // whole, finite frames: ok or kNotReady
  ++run_;
  const OriginForecast* made = nullptr;
  if (run_ >= s_.context && (run_ - s_.context) % s_.stride == 0) {
    Pending& p = ring_[(ring_first_ + ring_size_) % ring_.size()];
    ++ring_size_;
    p.f.t_s = t_s;
    p.f.frame = index;
    p.f.bridged = bridged;
    const std::size_t n_stream = methods_.size();
    for (std::size_t k = 0; k < n_stream; ++k) {
      const bool held = methods_[k]->forecast(hmax_, full_.data()) != Status::kOk;
      p.f.held[k] = static_cast<char>(held);
      if (held) ++failed_fits_;
      if (s_.targets_only)
        p.f.forecasts[k] = full_;  // same shape: no allocation
      else
        for (std::size_t t = 0; t < T; ++t)
          p.f.forecasts[k].middleRows(3 * static_cast<Eigen::Index>(t), 3) =
              full_.middleRows(3 * s_.targets[t], 3);
    }
    // Zero-order hold and constant velocity from the last two whole frames (one: it holds).
    Eigen::MatrixXd& zero = p.f.forecasts[n_stream];
    Eigen::MatrixXd& cv = p.f.forecasts[n_stream + 1];
    for (std::size_t t = 0; t < T; ++t) {
      const auto r0 = 3 * static_cast<Eigen::Index>(t);
      const auto last = x_.segment(3 * s_.targets[t], 3);
      const Eigen::Vector3d step = run_ >= 2
                                       ? Eigen::Vector3d(last - prev_.segment(3 * s_.targets[t], 3))
                                       : Eigen::Vector3d::Zero();
      for (int h = 1; h <= hmax_; ++h) {
        zero.block(r0, h - 1, 3, 1) = last;
        cv.block(r0, h - 1, 3, 1) = last + double(h) * step;
      }
    }
    made = &p.f;
  }
  prev_ = x_;
  return made;
}

}  // namespace takens::app
