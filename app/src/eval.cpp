// SPDX-License-Identifier: Apache-2.0
#include "takens/app/eval.hpp"

#include "takens/app/prior.hpp"
#include "takens/batch/adaptive_dmdd.hpp"
#include "takens/batch/baselines.hpp"
#include "takens/batch/dmd_operator.hpp"
#include "takens/batch/robust_dmdd.hpp"
#include "takens/sim/h36m.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <numbers>
#include <span>
#include <thread>
#include <utility>

namespace takens::app {

Method parse_method(const std::string& name) {
  if (name == "dmdd" || name == "paper") return Method::kDmdd;
  if (name == "zero") return Method::kZero;
  if (name == "cv") return Method::kCv;
  if (name == "robust") return Method::kRobust;
  if (name == "adaptive" || name == "default") return Method::kAdaptive;
  if (name == "prior") return Method::kPrior;
  throw sim::Failure("unknown method '" + name +
                     "' (expected dmdd, adaptive, robust, prior, zero or cv)");
}

Metric parse_metric(const std::string& name) {
  if (name == "mse") return Metric::kMse;
  if (name == "pskl") return Metric::kPskl;
  throw sim::Failure("unknown metric '" + name + "' (expected mse or pskl)");
}

Signal parse_signal(const std::string& name) {
  if (name == "position") return Signal::kPosition;
  if (name == "acceleration") return Signal::kAcceleration;
  throw sim::Failure("unknown signal '" + name + "' (expected position or acceleration)");
}

Solver parse_solver(const std::string& name) {
  if (name == "auto") return Solver::kAutomatic;
  if (name == "svd") return Solver::kSvd;
  if (name == "snapshots") return Solver::kSnapshots;
  throw sim::Failure("unknown solver '" + name + "' (expected auto, svd or snapshots)");
}

const char* to_string(Method m) {
  switch (m) {
    case Method::kDmdd:
      return "dmdd";
    case Method::kZero:
      return "zero";
    case Method::kCv:
      return "cv";
    case Method::kRobust:
      return "robust";
    case Method::kAdaptive:
      return "adaptive";
    case Method::kPrior:
      return "prior";
  }
  return "?";
}

std::vector<std::filesystem::path> h5_files_in(const std::filesystem::path& dir) {
  if (!std::filesystem::is_directory(dir)) throw sim::Failure(dir.string() + ": no such folder");
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".h5") files.push_back(e.path());
  if (files.empty()) throw sim::Failure(dir.string() + ": no *.h5 files in this folder");
  std::sort(files.begin(), files.end());
  return files;
}

// --- power-spectrum KL ------------------------------------------------------------------------
// Definition (Hernandez et al.'s released code): per feature, the power spectrum |DFT|^2 of each
// sequence over time, summed over all sequences of the set, plus 1e-8, normalised to sum 1
// over frequencies; KL(p_truth || p_pred) summed over frequencies, averaged over features.
// value() reports the mean of KL(truth || pred) and KL(pred || truth).

PowerSpectrumKl::PowerSpectrumKl(int channels, int length)
    : channels_(channels),
      length_(length),
      truth_power_(Eigen::MatrixXd::Zero(channels, length)),
      predicted_power_(Eigen::MatrixXd::Zero(channels, length)) {}

namespace {
void add_power(const Eigen::MatrixXd& seq, Eigen::MatrixXd& acc) {
  const auto n = seq.cols();
  for (Eigen::Index k = 0; k < n; ++k) {
    for (Eigen::Index c = 0; c < seq.rows(); ++c) {
      std::complex<double> s = 0;
      for (Eigen::Index t = 0; t < n; ++t)
        s += seq(c, t) * std::polar(1.0, -2.0 * std::numbers::pi * double(k * t) / double(n));
      acc(c, k) += std::norm(s);
    }
  }
}
double kl(const Eigen::MatrixXd& p_raw, const Eigen::MatrixXd& q_raw) {
  double total = 0;
  for (Eigen::Index c = 0; c < p_raw.rows(); ++c) {
    Eigen::ArrayXd p = p_raw.row(c).transpose().array() + 1e-8;
    Eigen::ArrayXd q = q_raw.row(c).transpose().array() + 1e-8;
    p /= p.sum();
    q /= q.sum();
    total += (p * (p / q).log()).sum();
  }
  return total / double(p_raw.rows());
}
}  // namespace

void PowerSpectrumKl::add(const Eigen::MatrixXd& truth, const Eigen::MatrixXd& predicted) {
  add_power(truth, truth_power_);
  add_power(predicted, predicted_power_);
}

double PowerSpectrumKl::value() const {
  return 0.5 * (kl(truth_power_, predicted_power_) + kl(predicted_power_, truth_power_));
}

// --- one window, one method -------------------------------------------------------------

namespace {

// The prior's forecast of a window whose frames come `step` times faster than the prior's:
// it reads every step-th frame back from the newest and forecasts in its own frames; the frames
// between two of its own are interpolated linearly (from the newest frame for the first).
bool forecast_prior_window(const Prior& prior, const Eigen::Ref<const Eigen::MatrixXd>& input,
                           int hmax, int step, Eigen::MatrixXd& pred) {
  const PriorView<double> v = prior.view();
  const Eigen::Index last = input.cols() - 1;
  const int need = (hmax + step - 1) / step;
  if (input.rows() != v.channels || last - Eigen::Index(v.window - 1) * step < 0 ||
      need > v.horizon)
    throw sim::Failure("the prior does not fit this window (" + std::to_string(v.channels) +
                       " channels, " + std::to_string(v.window) + " frames of context, " +
                       std::to_string(v.horizon) + " ahead)");
  Eigen::VectorXd phi(v.features());
  const Eigen::VectorXd newest = input.col(last);
  prior_features(
      v, [&](int back) { return input.col(last - Eigen::Index(back) * step).data(); }, phi.data());
  Eigen::VectorXd own(Eigen::Index(need) * v.channels);
  auto span_of = [](auto& x) { return std::span(x.data(), static_cast<std::size_t>(x.size())); };
  if (prior_forecast<double>(v, span_of(std::as_const(phi)), span_of(std::as_const(newest)), need,
                             span_of(own)) != Status::kOk) {
    pred = forecast_zero_order_hold(input, hmax);
    return false;
  }
  pred.resize(input.rows(), hmax);
  for (int j = 1; j <= hmax; ++j) {
    const int lo = j / step, hi = (j + step - 1) / step;
    const double f = double(j - lo * step) / step;
    const Eigen::VectorXd a =
        lo == 0 ? newest : Eigen::VectorXd(own.segment((lo - 1) * v.channels, v.channels));
    const Eigen::VectorXd b = own.segment((hi - 1) * v.channels, v.channels);
    pred.col(j - 1) = (1 - f) * a + f * b;
  }
  return pred.allFinite();
}

// The prior's expected error (RMS per channel) j frames ahead at the window's rate: its
// held-out RMS, interpolated in log horizon between the horizons scored; NaN when it has none
// (trained on one group).
double expected_rms(const Prior& prior, int step, int j) {
  const double h = double(j) / step;  // in the prior's frames
  int below = -1, above = -1;
  for (int k = 0; k < static_cast<int>(prior.heldout_rms.size()); ++k) {
    if (!std::isfinite(prior.heldout_rms[static_cast<std::size_t>(k)])) continue;
    if (k + 1 <= h) below = k;
    if (k + 1 >= h && above < 0) above = k;
  }
  if (below < 0 && above < 0) return std::numeric_limits<double>::quiet_NaN();
  if (below < 0) return prior.heldout_rms[static_cast<std::size_t>(above)];
  if (above < 0 || above == below) return prior.heldout_rms[static_cast<std::size_t>(below)];
  const double f = std::log(h / (below + 1)) / std::log(double(above + 1) / (below + 1));
  return std::exp((1 - f) * std::log(prior.heldout_rms[static_cast<std::size_t>(below)]) +
                  f * std::log(prior.heldout_rms[static_cast<std::size_t>(above)]));
}

// The gate of a batch window: the prior's and the adaptive DMDd's forecasts averaged, each site
// (3 channels) and frame on its own, as long as they agree within what the prior's own
// held-out error allows; beyond a 3-sigma disagreement the DMDd's share falls as
// (3 sigma / distance)^2, so a DMDd that diverges (unstable modes past 0.5 s) is left out and
// the prior, stable by construction, carries the forecast. Equal shares where both are
// trusted: with no evidence which is better, equal weights are the combination hardest to beat.
void gate_with_dmdd(const Prior& prior, int step, const Eigen::MatrixXd& dmdd,
                    Eigen::MatrixXd& pred) {
  const Eigen::Index sites = pred.rows() / 3;
  for (Eigen::Index j = 0; j < pred.cols(); ++j) {
    const double sigma = expected_rms(prior, step, static_cast<int>(j + 1));
    for (Eigen::Index s = 0; s < sites; ++s) {
      const auto p = pred.col(j).segment(3 * s, 3);
      const auto d = dmdd.col(j).segment(3 * s, 3);
      const double dist2 = (d - p).squaredNorm();
      // Without a held-out error (a prior trained on one group) nothing bounds the DMDd's share.
      const double scale2 = std::isfinite(sigma) ? 3 * sigma * sigma : 1e300;
      const double tolerance2 = 9 * scale2;
      const double share = 0.5 * (dist2 > tolerance2 ? tolerance2 / dist2 : 1.0);
      pred.col(j).segment(3 * s, 3) = (1 - share) * p + share * d;
    }
  }
}

}  // namespace

WindowMethod window_method(const EvalSettings& o) {
  return {o.method, o.delays, o.signal, o.dmd, o.solver};
}

bool forecast_window(const Eigen::Ref<const Eigen::MatrixXd>& input, int hmax,
                     const WindowMethod& m, Eigen::MatrixXd& pred) {
  bool failed = false;
  switch (m.method) {
    case Method::kZero:
      pred = forecast_zero_order_hold(input, hmax);
      break;
    case Method::kCv:
      pred = forecast_constant_velocity(input, hmax);
      break;
    case Method::kRobust: {
      RobustDmddSettings<double> ro;
      ro.delays = m.delays;
      RobustDmddInfo info;
      if (forecast_robust_dmdd(input, hmax, ro, pred, &info) != Status::kOk || info.held) {
        failed = true;
        pred = forecast_zero_order_hold(input, hmax);
      }
      break;
    }
    case Method::kAdaptive: {
      AdaptiveDmddSettings<double> ao;
      ao.robust.delays = m.delays;
      // Positions are neither bounded by the range they took nor noise around a pose: smooth
      // motion has s_J ~ J s_1 and would be shrunk by ~1/J everywhere. Both decisions are for
      // accelerations; on positions this is the robust batch.
      ao.range_clip = ao.still_shrink = m.signal == Signal::kAcceleration;
      AdaptiveDmddInfo info;
      if (forecast_adaptive_dmdd(input, hmax, ao, pred, &info) != Status::kOk || info.robust.held) {
        failed = true;
        pred = forecast_zero_order_hold(input, hmax);
      }
      break;
    }
    case Method::kPrior: {
      if (!m.prior) throw sim::Failure("method prior needs a prior (--prior FILE)");
      WindowMethod adaptive = m;
      adaptive.method = Method::kAdaptive;
      Eigen::MatrixXd dmdd;
      const bool dmdd_ok = forecast_window(input, hmax, adaptive, dmdd);
      failed = !forecast_prior_window(*m.prior, input, hmax, m.prior_step, pred);
      if (!failed && dmdd_ok) gate_with_dmdd(*m.prior, m.prior_step, dmdd, pred);
      break;
    }
    case Method::kDmdd: {
      // The snapshots in operator form (dmd_operator.hpp), its buffers kept per thread; the
      // SVD where asked for, or where the Gram's squared condition leaves too few digits.
      thread_local DmdOperator<double> snapshots;
      Status st = Status::kNotReady;
      if (m.solver != Solver::kSvd) {
        st = snapshots.fit(input, m.delays, m.dmd);
        if (st == Status::kOk) st = snapshots.forecast(hmax, pred);
      }
      const bool use_svd = m.solver == Solver::kSvd ||
                           (m.solver == Solver::kAutomatic &&
                            (st != Status::kOk ||
                             snapshots.singular()(snapshots.rank() - 1) * kSnapshotsMaxCondition <
                                 snapshots.singular()(0)));
      if (use_svd) {
        DmdModel<double> model;
        st = fit_dmd(input, m.delays, m.dmd, model);
        if (st == Status::kOk) pred = forecast(model, hmax);
      }
      if (st != Status::kOk) {
        failed = true;
        pred = forecast_zero_order_hold(input, hmax);
      }
      break;
    }
  }
  if (!failed && !pred.allFinite()) {
    failed = true;
    pred = forecast_zero_order_hold(input, hmax);
  }
  return !failed;
}

// --- the protocol -----------------------------------------------------------------------------
namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// A take's signal in the file's layout (row-major channels x frames). A few slots are reused in
// turn: the reader fills a slot once its windows are all done, so buffers keep their pages and
// the memory held is that of a few takes, not of the whole folder.
struct TakeSlot {
  sim::RowBuffer raw;      // the 51 rows as read
  sim::RowBuffer derived;  // other sites, or accelerations: the signal; else unused
  const double* signal = nullptr;
  Eigen::Index channels = 0, frames = 0;
  std::size_t pending = 0;  // windows of this take not yet done (guarded by the queue's mutex)
};
constexpr std::size_t kTakeSlots = 4;

struct Window {
  int action;          // index into the action list
  std::size_t slot;    // the take's slot
  Eigen::Index start;  // first frame of the chunk
};

struct WindowResult {
  std::vector<double> errors;
  std::vector<double> vs_zero;  // forecasts: error / zero-order hold's error, per horizon
  bool failed = false;
  Eigen::MatrixXd truth, predicted;  // pskl only: targets x max horizon
};

// x: the window's chunk (channels x chunk frames), the context from its first frame.
WindowResult run_window(const Eigen::MatrixXd& x, const EvalSettings& o,
                        const std::vector<int>& target_rows) {
  WindowResult res;
  const auto input = x.middleCols(0, o.context);
  if (o.reconstruct) {
    DmdModel<double> model;
    const Status st = fit_dmd(input, o.delays, o.dmd, model);
    if (st != Status::kOk) {
      res.failed = true;
      res.errors = {std::numeric_limits<double>::quiet_NaN()};
      return res;
    }
    const Eigen::MatrixXd rec = reconstruct(model);
    const Eigen::MatrixXd truth = input.rightCols(o.context - 1);
    res.errors = {(rec(target_rows, Eigen::all) - truth(target_rows, Eigen::all)).squaredNorm() /
                  double(target_rows.size() * rec.cols())};
    return res;
  }
  const int hmax = *std::max_element(o.horizons.begin(), o.horizons.end());
  Eigen::MatrixXd pred;
  res.failed = !forecast_window(input, hmax, window_method(o), pred);
  const Eigen::MatrixXd truth = x.middleCols(o.context, hmax)(target_rows, Eigen::all);
  const Eigen::MatrixXd p = pred(target_rows, Eigen::all);
  const Eigen::MatrixXd hold = forecast_zero_order_hold(input, hmax)(target_rows, Eigen::all);
  for (int h : o.horizons) {
    const double e = (p.leftCols(h) - truth.leftCols(h)).squaredNorm() / double(p.rows() * h);
    const double z = (hold.leftCols(h) - truth.leftCols(h)).squaredNorm() / double(p.rows() * h);
    res.errors.push_back(e);
    res.vs_zero.push_back(z > 0 ? e / z : 0.0);
  }
  if (o.metric == Metric::kPskl) {
    res.truth = truth;
    res.predicted = p;
  }
  return res;
}

}  // namespace

std::vector<ActionResult> evaluate(const std::vector<std::filesystem::path>& files,
                                   const EvalSettings& o) {
  if (o.context < 3) throw sim::Failure("--context must be at least 3 frames");
  if (o.horizons.empty()) throw sim::Failure("no horizons given");
  for (int h : o.horizons)
    if (h < 1 || h > o.chunk_extra)
      throw sim::Failure("horizon " + std::to_string(h) + " outside 1.." +
                         std::to_string(o.chunk_extra));
  const bool robust_family = o.method == Method::kRobust || o.method == Method::kAdaptive;
  if (robust_family && o.delays < 1) throw sim::Failure("--delays must be 1 or more");
  if (o.method == Method::kDmdd || robust_family || o.reconstruct) {
    if (o.delays < 0) throw sim::Failure("--delays must be 0 or more");
    if (delay_columns(o.context, o.delays) < 3)
      throw sim::Failure(std::to_string(o.delays) + " delays do not fit a context of " +
                         std::to_string(o.context) + " frames (at most " +
                         std::to_string(o.context - 3) + ")");
  }
  const std::vector<std::string>& targets = o.targets.empty() ? o.sites : o.targets;
  // Targets are scored from the context sites' rows: every target must be a context site.
  std::vector<int> target_rows;
  for (const auto& t : targets) {
    auto it = std::find(o.sites.begin(), o.sites.end(), t);
    if (it == o.sites.end())
      throw sim::Failure("target '" + t + "' is not one of the context sites");
    const int j = static_cast<int>(it - o.sites.begin());
    for (int k = 0; k < 3; ++k) target_rows.push_back(3 * j + k);
  }

  // The signal's rows among the 51 read: all of them, in order, for the default sites.
  const bool all_sites = o.sites == sim::h36m_joint_names();
  std::vector<int> site_rows;
  if (!all_sites) {
    sim::Motion names_only;
    names_only.joint_names = sim::h36m_joint_names();
    site_rows = sim::rows_of(names_only, o.sites);
  }
  const bool acceleration = o.signal == Signal::kAcceleration;

  // Workers start at once and take windows as the takes are read (one take at a time, on this
  // thread, into a free slot): reading overlaps the fits. A worker copies its window into a
  // buffer of its own (column-major, a frame per column, as the fits take it). Deques keep the
  // windows and results where they are while more are appended.
  const int chunk = o.reconstruct ? o.context : o.context + o.chunk_extra;
  std::vector<std::string> actions;
  std::array<TakeSlot, kTakeSlots> slots;
  std::deque<Window> windows;
  std::deque<WindowResult> results;
  std::mutex mutex;  // guards windows, results, next, reading_done, slots' pending
  std::condition_variable more, freed;
  std::size_t next = 0;
  bool reading_done = false;
  std::atomic<std::size_t> done{0};
  std::mutex progress_mutex;
  const auto loop_start = std::chrono::steady_clock::now();
  // Runs the next queued window (the lock held on entry and on return, released while it runs);
  // false when none is queued.
  auto run_one = [&](std::unique_lock<std::mutex>& lock) -> bool {
    if (next >= windows.size()) return false;
    const std::size_t i = next++;
    const Window w = windows[i];
    WindowResult& res = results[i];
    const std::size_t total = reading_done ? windows.size() : 0;
    lock.unlock();
    thread_local Eigen::MatrixXd x;
    const TakeSlot& take = slots[w.slot];
    // Row by row: each read is a run of contiguous frames, the writes stay in this buffer (a
    // column-major copy reads 51 rows a frame at a time, a cache miss per row: in perf, 12 % of
    // eval's CPU before, 6.5 % after).
    x.resize(take.channels, chunk);
    for (Eigen::Index r = 0; r < take.channels; ++r)
      x.row(r) =
          Eigen::Map<const Eigen::RowVectorXd>(take.signal + r * take.frames + w.start, chunk);
    res = run_window(x, o, target_rows);
    const std::size_t d = done.fetch_add(1) + 1;
    if (o.progress && total > 0 && (d % 16 == 0 || d == total)) {
      std::lock_guard progress_lock(progress_mutex);
      o.progress(d, total);
    }
    lock.lock();
    if (--slots[w.slot].pending == 0) freed.notify_all();
    return true;
  };
  auto worker = [&] {
    std::unique_lock lock(mutex);
    for (;;) {
      more.wait(lock, [&] { return next < windows.size() || reading_done; });
      if (!run_one(lock)) return;
    }
  };
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const unsigned n_threads = o.threads > 0 ? unsigned(o.threads) : hw;
  std::vector<std::thread> pool;
  auto finish = [&] {
    {
      std::lock_guard lock(mutex);
      reading_done = true;
    }
    more.notify_all();
  };
  try {
    for (unsigned t = 1; t < n_threads; ++t) pool.emplace_back(worker);
    for (std::size_t file = 0; file < files.size(); ++file) {
      TakeSlot& take = slots[file % kTakeSlots];
      {
        // The slot's last take must be done: meanwhile this thread runs windows too.
        std::unique_lock lock(mutex);
        while (take.pending > 0)
          if (!run_one(lock)) freed.wait(lock);
      }
      if (o.on_file) o.on_file(files[file]);
      const auto n = static_cast<Eigen::Index>(sim::read_h36m_rows(files[file], take.raw));
      const Eigen::Map<const RowMajor> raw(take.raw.data(), 51, n);
      if (all_sites && !acceleration) {
        take.signal = take.raw.data();
        take.channels = raw.rows();
        take.frames = n;
      } else {
        take.channels = all_sites ? raw.rows() : static_cast<Eigen::Index>(site_rows.size());
        take.frames = acceleration ? std::max<Eigen::Index>(n - 2, 0) : n;
        take.derived.resize(static_cast<std::size_t>(take.channels * take.frames));
        Eigen::Map<RowMajor> sig(take.derived.data(), take.channels, take.frames);
        auto second_difference = [&](const auto& v) {
          if (n >= 3) sig = v.rightCols(n - 2) - 2.0 * v.middleCols(1, n - 2) + v.leftCols(n - 2);
        };
        if (all_sites)
          second_difference(raw);
        else if (acceleration)
          second_difference(raw(site_rows, Eigen::all));
        else
          sig = raw(site_rows, Eigen::all);
        take.signal = take.derived.data();
      }
      const std::string a = sim::h36m_action(files[file]);
      auto it = std::find(actions.begin(), actions.end(), a);
      const int action = static_cast<int>(it - actions.begin());
      if (it == actions.end()) actions.push_back(a);
      std::lock_guard lock(mutex);
      for (Eigen::Index s0 = 0; s0 + chunk <= take.frames; s0 += chunk) {
        windows.push_back({action, file % kTakeSlots, s0});
        results.emplace_back();
        ++take.pending;
      }
      more.notify_all();
    }
  } catch (...) {
    finish();
    for (auto& t : pool) t.join();
    throw;
  }
  finish();
  if (windows.empty()) {
    for (auto& t : pool) t.join();
    throw sim::Failure("no take is long enough for one chunk of " + std::to_string(chunk) +
                       " frames");
  }
  worker();
  for (auto& t : pool) t.join();
  if (o.loop_seconds)
    *o.loop_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - loop_start).count();

  const std::size_t n_err = o.reconstruct ? 1 : o.horizons.size();
  std::vector<ActionResult> out(actions.size());
  for (std::size_t a = 0; a < actions.size(); ++a) {
    out[a].action = actions[a];
    out[a].errors.assign(n_err, 0.0);
  }
  const int hmax = *std::max_element(o.horizons.begin(), o.horizons.end());
  std::vector<std::vector<PowerSpectrumKl>> pskl(actions.size());
  if (o.metric == Metric::kPskl && !o.reconstruct)
    for (auto& v : pskl)
      for (int h : o.horizons) v.emplace_back(static_cast<int>(target_rows.size()), h);
  for (std::size_t i = 0; i < windows.size(); ++i) {
    ActionResult& r = out[windows[i].action];
    ++r.windows;
    if (results[i].failed) ++r.failed_fits;
    for (std::size_t k = 0; k < n_err; ++k) r.errors[k] += results[i].errors[k];
    const auto& vz = results[i].vs_zero;
    if (r.worst_vs_zero.size() < vz.size()) r.worst_vs_zero.resize(vz.size(), 0.0);
    for (std::size_t k = 0; k < vz.size(); ++k)
      r.worst_vs_zero[k] = std::max(r.worst_vs_zero[k], vz[k]);
    if (!pskl[windows[i].action].empty())
      for (std::size_t k = 0; k < o.horizons.size(); ++k)
        pskl[windows[i].action][k].add(results[i].truth.leftCols(o.horizons[k]),
                                       results[i].predicted.leftCols(o.horizons[k]));
  }
  (void)hmax;
  for (std::size_t a = 0; a < out.size(); ++a) {
    for (auto& e : out[a].errors) e /= double(out[a].windows);
    if (!pskl[a].empty())
      for (std::size_t k = 0; k < o.horizons.size(); ++k) out[a].errors[k] = pskl[a][k].value();
  }
  std::sort(out.begin(), out.end(),
            [](const ActionResult& x, const ActionResult& y) { return x.action < y.action; });
  return out;
}

}  // namespace takens::app
