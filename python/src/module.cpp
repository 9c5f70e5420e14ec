// SPDX-License-Identifier: Apache-2.0
// takens._takens: the pybind11 module that is the `takens` Python package's API (python/takens
// re-exports it; python/takens/_takens.pyi is its typed stub).
//
// numpy in and out, arrays shaped (frames, channels): a C-contiguous (frames, channels) array is
// exactly the channels x frames column-major matrix the C++ core takes, so windows and forecasts
// cross without reordering (one copy into the dtype computed in, when the caller's differs).
// Every call that computes releases the GIL while it does; an Anticipator serialises its own
// calls with a mutex, so threads may share one. Defaults and capacities come from the C++ side
// (takens/defaults.hpp, app/forecaster.hpp, app/eval.hpp) and are written into the docstrings.
// Errors: TypeError for a wrong type or dtype, FileNotFoundError for a missing file, ValueError
// naming the argument and its range for a bad value, ValueError with the core's message for
// input the core refuses (NaN, a malformed log: takens::sim::Failure, "file:line:column: ...").
#include "takens/app/eval.hpp"
#include "takens/app/eval_check.hpp"
#include "takens/app/forecaster.hpp"
#include "takens/app/mpjpe.hpp"
#include "takens/app/prior.hpp"
#include "takens/app/version.hpp"
#include "takens/batch/adaptive_dmdd.hpp"
#include "takens/batch/dmd.hpp"
#include "takens/batch/dmd_snapshots.hpp"
#include "takens/batch/robust_dmdd.hpp"
#include "takens/defaults.hpp"
#include "takens/sim/log.hpp"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace py = pybind11;
namespace ts = takens::sim;
namespace ta = takens::app;

namespace {

template <typename T>
using Array = py::array_t<T, py::array::c_style | py::array::forcecast>;

// Capacities: the host tools' (app/forecaster.hpp), for the streams and the batch calls alike.
constexpr int kChannels = ta::kHostMaxChannels;
constexpr int kContext = ta::kHostMaxContext;
constexpr int kColumns = ta::kHostMaxColumns;
constexpr int kHorizon = ta::kHostMaxHorizon;
constexpr int kRobustColumns = kColumns * 3 / 2 + 1;  // as app::make_forecaster
constexpr int kRobustContext = kContext > kRobustColumns ? kContext : kRobustColumns;

[[noreturn]] void fail(const std::string& what, takens::Status st) {
  throw py::value_error(what + ": " + takens::to_string(st));
}

[[noreturn]] void file_not_found(const std::filesystem::path& path) {
  PyErr_SetObject(PyExc_FileNotFoundError,
                  py::make_tuple(ENOENT, std::strerror(ENOENT), path.string()).ptr());
  throw py::error_already_set();
}

void check_horizon(int horizon, int max) {
  if (horizon < 1 || horizon > max)
    throw py::value_error("horizon " + std::to_string(horizon) + " outside 1.." +
                          std::to_string(max) + " (MAX_HORIZON)");
}

// `obj` as a C-contiguous array of T with `ndim` dimensions: any real dtype (float, int, uint)
// is converted; another dtype (complex, bool, object, text) is a TypeError naming `name`.
template <typename T>
Array<T> real_array(const py::handle& obj, const char* name, int ndim, const char* shape) {
  const py::array a = py::array::ensure(obj);
  if (!a)
    throw py::type_error(std::string(name) + " must be array_like, not " +
                         std::string(py::str(obj.get_type().attr("__name__"))));
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw py::type_error(std::string(name) +
                         " must hold real numbers (a float or int dtype), not " +
                         std::string(py::str(py::handle(a.dtype()))));
  if (a.ndim() != ndim)
    throw py::value_error(std::string(name) + " must be " + std::to_string(ndim) + "-D " + shape +
                          ", not " + std::to_string(a.ndim()) + "-D");
  return Array<T>::ensure(a);
}

// Docstrings are written with the C++ constants in them; pybind11 keeps the pointer.
const char* doc(std::string text) {
  static std::deque<std::string> kept;
  return kept.emplace_back(std::move(text)).c_str();
}
std::string str(int v) {
  return std::to_string(v);
}

// ---- batch forecasts ------------------------------------------------------------------------

py::array_t<double> forecast_with_prior(const py::object& window_in, int horizon, int delays,
                                        const ta::Prior& prior);

py::array_t<double> forecast(const py::object& window_in, int horizon, int delays,
                             const std::string& method_name,
                             const std::shared_ptr<ta::Prior>& prior) {
  if (prior) {
    if (method_name != ta::method_label(ta::kDefaultStreamMethod) && method_name != "prior")
      throw py::value_error("prior= goes with method 'prior', not '" + method_name + "'");
    return forecast_with_prior(window_in, horizon, delays, *prior);
  }
  const Array<double> window = real_array<double>(window_in, "window", 2, "(frames, channels)");
  const auto frames = window.shape(0), channels = window.shape(1);
  if (frames < 1 || channels < 1) throw py::value_error("window is empty");
  if (frames > kContext)
    throw py::value_error("window has " + std::to_string(frames) + " frames; the capacity is " +
                          str(kContext) + " (MAX_CONTEXT)");
  check_horizon(horizon, kHorizon);
  if (delays < 1) throw py::value_error("delays " + str(delays) + ": must be 1 or more");
  const ta::StreamMethod method = ta::parse_stream_method(method_name);
  if (method == ta::StreamMethod::kPrior)
    throw py::value_error("method 'prior' needs prior= (a takens.Prior)");
  const std::string what = "forecast(method='" + method_name + "', delays=" + str(delays) +
                           ") of a window of " + std::to_string(frames) + " frames";
  const Eigen::Map<const Eigen::MatrixXd> x(window.data(), channels, frames);
  Eigen::MatrixXd out;
  bool held = false;
  takens::Status st = takens::Status::kOk;
  {
    py::gil_scoped_release release;
    switch (method) {
      case ta::StreamMethod::kPrior:
        break;  // refused above
      case ta::StreamMethod::kAdaptive: {
        takens::AdaptiveDmddSettings<double> o;
        o.robust.delays = delays;
        takens::AdaptiveDmddInfo info;
        st = takens::forecast_adaptive_dmdd(x, horizon, o, out, &info);
        held = info.robust.held;
        break;
      }
      case ta::StreamMethod::kRobust: {
        takens::RobustDmddSettings<double> o;
        o.delays = delays;
        takens::RobustDmddInfo info;
        st = takens::forecast_robust_dmdd(x, horizon, o, out, &info);
        held = info.held;
        break;
      }
      case ta::StreamMethod::kPaper: {
        // As `takens eval --method dmdd --solver auto`: snapshots, redone with the SVD of the
        // delay matrix when the kept singular values span more than kSnapshotsMaxCondition.
        if (!x.allFinite()) {
          st = takens::Status::kNonFiniteInput;
          break;
        }
        takens::DmdSettings<double> o;
        takens::DmdModel<double> model;
        st = takens::fit_dmd_snapshots(x, delays, o, model);
        if (st == takens::Status::kBadArgument || st == takens::Status::kWindowTooShort) break;
        if (st != takens::Status::kOk ||
            model.singular(model.rank - 1) * ta::kSnapshotsMaxCondition < model.singular(0))
          st = takens::fit_dmd(x, delays, o, model);
        if (st == takens::Status::kOk) {
          out = takens::forecast(model, horizon);
        } else {
          held = true;
          st = takens::Status::kOk;
          out = x.col(frames - 1).replicate(1, horizon);
        }
        break;
      }
    }
  }
  if (st != takens::Status::kOk) fail(what, st);
  Array<double> result({static_cast<py::ssize_t>(horizon), static_cast<py::ssize_t>(channels)});
  std::copy(out.data(), out.data() + out.size(), result.mutable_data());
  if (held && PyErr_WarnEx(PyExc_RuntimeWarning,
                           (what + ": no usable model, holding the last frame").c_str(), 1) != 0)
    throw py::error_already_set();
  return result;
}

// The batch form of method prior, as `takens eval --protocol h36m-mpjpe` runs it: the prior
// gated with the adaptive DMDd (eval.hpp's forecast_window).
py::array_t<double> forecast_with_prior(const py::object& window_in, int horizon, int delays,
                                        const ta::Prior& prior) {
  const Array<double> window = real_array<double>(window_in, "window", 2, "(frames, channels)");
  const auto frames = window.shape(0), channels = window.shape(1);
  if (frames > kContext)
    throw py::value_error("window has " + std::to_string(frames) + " frames; the capacity is " +
                          str(kContext) + " (MAX_CONTEXT)");
  check_horizon(horizon, prior.layout.horizon);
  if (channels != prior.layout.channels())
    throw py::value_error("window has " + std::to_string(channels) + " channels; the prior " +
                          str(prior.layout.channels()));
  if (frames < prior.layout.window)
    throw py::value_error("window has " + std::to_string(frames) + " frames; the prior reads " +
                          str(prior.layout.window));
  if (delays < 1) throw py::value_error("delays " + str(delays) + ": must be 1 or more");
  ta::WindowMethod wm;
  wm.method = ta::Method::kPrior;
  wm.delays = delays;
  wm.signal = prior.layout.signal == "position" ? ta::Signal::kPosition : ta::Signal::kAcceleration;
  wm.prior = &prior;
  const Eigen::Map<const Eigen::MatrixXd> x(window.data(), channels, frames);
  Eigen::MatrixXd out;
  bool ok;
  {
    py::gil_scoped_release release;
    ok = ta::forecast_window(x, horizon, wm, out);
  }
  Array<double> result({static_cast<py::ssize_t>(horizon), static_cast<py::ssize_t>(channels)});
  std::copy(out.data(), out.data() + out.size(), result.mutable_data());
  if (!ok && PyErr_WarnEx(PyExc_RuntimeWarning,
                          "forecast with a prior: no usable model, holding the last frame", 1) != 0)
    throw py::error_already_set();
  return result;
}

// ---- the prior: statistics, training, the file -----------------------------------------------

ta::PriorStats prior_stats(const std::filesystem::path& log, double window_s, double horizon_s,
                           bool levels, const std::optional<std::string>& group) {
  if (!std::filesystem::exists(log)) file_not_found(log);
  if (!(window_s > 0) || !(horizon_s > 0))
    throw py::value_error("window and horizon: seconds, more than 0");
  ta::PriorStats stats;
  {
    py::gil_scoped_release release;
    const ts::LogHeader h = ts::read_log(log.string()).header;
    ta::PriorLayout layout = ta::log_prior_layout(h.sites, h.rate_hz, window_s, horizon_s);
    layout.levels = levels;
    stats = ta::PriorStats(layout, group.value_or(log.string()));
    ta::add_log(stats, log.string());
  }
  return stats;
}

std::shared_ptr<ta::Prior> fit_prior(const std::vector<const ta::PriorStats*>& groups) {
  std::vector<ta::PriorStats> copies;
  for (const auto* g : groups) copies.push_back(*g);
  py::gil_scoped_release release;
  return std::make_shared<ta::Prior>(ta::fit_prior(copies));
}

// takens.train: as `takens train LOG... -o PRIOR` (a folder is one person's group).
std::shared_ptr<ta::Prior> train(const std::vector<std::filesystem::path>& inputs,
                                 const std::optional<std::filesystem::path>& output,
                                 double window_s, double horizon_s, bool levels) {
  std::vector<std::string> names;
  for (const auto& i : inputs) {
    if (!std::filesystem::exists(i)) file_not_found(i);
    names.push_back(i.string());
  }
  if (names.empty()) throw py::value_error("inputs: no logs given");
  if (!(window_s > 0) || !(horizon_s > 0))
    throw py::value_error("window and horizon: seconds, more than 0");
  py::gil_scoped_release release;
  const auto groups = ta::log_groups(names);
  const ts::LogHeader h = ts::read_log(groups.front().front()).header;
  ta::PriorLayout layout = ta::log_prior_layout(h.sites, h.rate_hz, window_s, horizon_s);
  layout.levels = levels;
  std::vector<ta::PriorStats> stats;
  for (std::size_t g = 0; g < groups.size(); ++g)
    stats.push_back(ta::group_stats(layout, names[g], groups[g]));
  auto prior = std::make_shared<ta::Prior>(ta::fit_prior(stats));
  if (output) ta::write_prior(output->string(), *prior);
  return prior;
}

// Pickling (for Dask and multiprocessing): the layout and the sums, as numpy arrays.
py::tuple stats_state(const ta::PriorStats& s) {
  const auto& l = s.layout;
  auto vec = [](const Eigen::VectorXd& v) { return py::array_t<double>(v.size(), v.data()); };
  auto mat = [](const Eigen::MatrixXd& m) {  // column-major
    return py::array_t<double>(
        {m.rows(), m.cols()}, {sizeof(double), sizeof(double) * static_cast<std::size_t>(m.rows())},
        m.data());
  };
  return py::make_tuple(l.signal, l.units, l.sites, l.rate_hz, l.window, l.horizon, l.levels,
                        s.group, s.origins, vec(s.feature_sum), vec(s.target_sum),
                        vec(s.target_squares), mat(s.feature_gram), mat(s.cross));
}

ta::PriorStats stats_from_state(const py::tuple& t) {
  if (t.size() != 14) throw py::value_error("not the state of a PriorStats");
  ta::PriorLayout l;
  l.signal = t[0].cast<std::string>();
  l.units = t[1].cast<std::string>();
  l.sites = t[2].cast<std::vector<std::string>>();
  l.rate_hz = t[3].cast<double>();
  l.window = t[4].cast<int>();
  l.horizon = t[5].cast<int>();
  l.levels = t[6].cast<bool>();
  ta::PriorStats s(l, t[7].cast<std::string>());
  s.origins = t[8].cast<double>();
  auto get = [](const py::handle& h, Eigen::Index rows, Eigen::Index cols) {
    const auto a = py::array_t<double, py::array::f_style | py::array::forcecast>::ensure(h);
    if (!a || a.size() != rows * cols) throw py::value_error("PriorStats state of the wrong size");
    return Eigen::MatrixXd(Eigen::Map<const Eigen::MatrixXd>(a.data(), rows, cols));
  };
  const Eigen::Index p = l.features(), q = l.targets();
  s.feature_sum = get(t[9], p, 1);
  s.target_sum = get(t[10], q, 1);
  s.target_squares = get(t[11], q, 1);
  s.feature_gram = get(t[12], p, p);
  s.cross = get(t[13], p, q);
  return s;
}

// ---- streaming cores ------------------------------------------------------------------------

py::dict stats_dict(const auto& s) {
  py::dict d;
  d["frames"] = s.frames;
  d["rejected_frames"] = s.rejected_frames;
  d["refits"] = s.refits;
  d["forecasts"] = s.forecasts;
  d["fallback_forecasts"] = s.fallback_forecasts;
  d["guarded_forecasts"] = s.guarded_forecasts;
  d["root_failures"] = s.root_failures;
  // The counters only one core has (anticipator.hpp / robust_anticipator.hpp).
  if constexpr (requires { s.clamped_refits; }) {
    d["truncated_refits"] = s.truncated_refits;
    d["rank_zero_refits"] = s.rank_zero_refits;
    d["clamped_refits"] = s.clamped_refits;
  }
  if constexpr (requires { s.clamped_models; }) {
    d["still_models"] = s.still_models;
    d["failed_models"] = s.failed_models;
    d["clamped_models"] = s.clamped_models;
  }
  if constexpr (requires { s.still_forecasts; }) {  // adaptive_anticipator.hpp
    d["adapted_forecasts"] = s.adapted_forecasts;
    d["still_forecasts"] = s.still_forecasts;
    d["shrunk_forecasts"] = s.shrunk_forecasts;
    d["clipped_values"] = s.clipped_values;
  }
  return d;
}

// One streaming core of either scalar type behind the calls the Python class makes.
class Stream {
 public:
  virtual ~Stream() = default;
  virtual void push(const py::handle& frame) = 0;
  virtual bool ready() = 0;
  virtual py::array forecast(int horizon) = 0;
  virtual py::array run(const py::handle& frames, int horizon, int stride) = 0;
  virtual py::dict stats() = 0;
  virtual void reset() = 0;
  // What the core reads and does not own (a prior's arrays), kept as long as the stream.
  void keep(std::shared_ptr<const void> p) { kept_ = std::move(p); }

 private:
  std::shared_ptr<const void> kept_;
};

template <typename Core>
class CoreStream final : public Stream {
  using Scalar = typename Core::scalar_type;

 public:
  CoreStream(typename Core::Settings cfg, const char* name) : core_(new Core) {
    if (const takens::Status st = core_->configure(cfg); st != takens::Status::kOk)
      throw py::value_error(std::string("the ") + name + " anticipator cannot take context " +
                            str(cfg.context) + ", delays " + str(cfg.delays) + ", " +
                            str(cfg.channels) + " channels: " + takens::to_string(st) +
                            " (capacity: " + str(Core::max_channels) + " channels, context " +
                            str(Core::max_context) + ", columns " + str(Core::max_columns) +
                            ", horizon " + str(Core::max_horizon) + ")");
    channels_ = cfg.channels;
    targets_ = core_->config().target_count;
  }

  void push(const py::handle& frame_in) override {
    const Array<Scalar> frame = real_array<Scalar>(frame_in, "frame", 1, "(channels,)");
    takens::Status st;
    {
      py::gil_scoped_release release;
      std::lock_guard lock(mutex_);
      st = core_->push(std::span<const Scalar>(frame.data(), frame.size()));
    }
    check_push(st, frame.size(), "frame");
  }

  bool ready() override {
    py::gil_scoped_release release;
    std::lock_guard lock(mutex_);
    return core_->ready();
  }

  py::array forecast(int horizon) override {
    check_horizon(horizon, Core::max_horizon);
    Array<Scalar> out({static_cast<py::ssize_t>(horizon), static_cast<py::ssize_t>(targets_)});
    Scalar* data = out.mutable_data();
    takens::Status st;
    {
      py::gil_scoped_release release;
      std::lock_guard lock(mutex_);
      st = forecast_into(horizon, data);
    }
    if (st != takens::Status::kOk) fail("forecast", st);
    return out;
  }

  py::array run(const py::handle& frames_in, int horizon, int stride) override {
    const Array<Scalar> frames = real_array<Scalar>(frames_in, "frames", 2, "(frames, channels)");
    check_horizon(horizon, Core::max_horizon);
    if (stride < 1) throw py::value_error("stride " + str(stride) + ": must be 1 or more");
    if (frames.shape(1) != channels_)
      throw py::value_error("frames has " + std::to_string(frames.shape(1)) +
                            " channels, expected " + str(channels_));
    const auto n = frames.shape(0);
    const auto block = static_cast<std::size_t>(horizon) * static_cast<std::size_t>(targets_);
    std::vector<Scalar> out;
    takens::Status st = takens::Status::kOk;
    py::ssize_t k = 0;
    {
      py::gil_scoped_release release;
      std::lock_guard lock(mutex_);
      py::ssize_t first = -1;  // the first frame after which the core was ready
      for (; k < n; ++k) {
        st = core_->push(std::span<const Scalar>(frames.data(k, 0), channels_));
        if (st != takens::Status::kOk && st != takens::Status::kNotReady) break;
        st = takens::Status::kOk;
        if (!core_->ready()) continue;
        if (first < 0) first = k;
        if ((k - first) % stride) continue;
        out.resize(out.size() + block);
        st = forecast_into(horizon, out.data() + out.size() - block);
        if (st != takens::Status::kOk) break;
      }
    }
    if (st != takens::Status::kOk)
      check_push(st, channels_, ("frames[" + std::to_string(k) + "]").c_str());
    const auto origins = static_cast<py::ssize_t>(out.size() / (block ? block : 1));
    Array<Scalar> result(
        {origins, static_cast<py::ssize_t>(horizon), static_cast<py::ssize_t>(targets_)});
    std::copy(out.begin(), out.end(), result.mutable_data());
    return result;
  }

  py::dict stats() override {
    typename std::remove_cvref_t<decltype(core_->stats())> s;
    {
      py::gil_scoped_release release;
      std::lock_guard lock(mutex_);
      s = core_->stats();
    }
    return stats_dict(s);
  }

  void reset() override {
    py::gil_scoped_release release;
    std::lock_guard lock(mutex_);
    core_->reset();
  }

 private:
  // fallback_hold (no usable model, or the forecast ran away) is counted in stats, not an error.
  takens::Status forecast_into(int horizon, Scalar* out) {
    const takens::Status st = core_->forecast(
        horizon, std::span<Scalar>(out, static_cast<std::size_t>(horizon) * targets_));
    return st == takens::Status::kFallbackHold ? takens::Status::kOk : st;
  }
  void check_push(takens::Status st, py::ssize_t size, const char* what) const {
    if (st == takens::Status::kOk || st == takens::Status::kNotReady) return;
    if (st == takens::Status::kBadArgument)
      throw py::value_error(std::string(what) + " has " + std::to_string(size) +
                            " values, expected " + str(channels_) + ": " + takens::to_string(st));
    fail(what, st);
  }

  std::unique_ptr<Core> core_;  // megabytes at the host capacities: on the heap
  std::mutex mutex_;
  int channels_ = 0, targets_ = 0;
};

// THE method -> core mapping of the streaming methods (names as app::parse_stream_method reads
// them, settings as app::make_forecaster gives them to `takens replay` and `anticipate`, in
// either scalar type). A new method is one more case here.
// A prior's arrays in the core's scalar type, and the view over them.
template <typename Scalar>
struct PriorArrays {
  std::vector<Scalar> feature_mean, target_mean, weights, basis;
  takens::PriorView<Scalar> view;
  explicit PriorArrays(const ta::Prior& p)
      : feature_mean(p.feature_mean.data(), p.feature_mean.data() + p.feature_mean.size()),
        target_mean(p.target_mean.data(), p.target_mean.data() + p.target_mean.size()),
        weights(p.weights.data(), p.weights.data() + p.weights.size()),
        basis(p.basis.data(), p.basis.data() + p.basis.size()) {
    view = {p.layout.channels(),
            p.layout.window,
            p.layout.horizon,
            p.layout.levels,
            feature_mean.data(),
            target_mean.data(),
            weights.data(),
            p.rank,
            p.rank > 0 ? basis.data() : nullptr};
  }
};

template <typename Scalar>
std::unique_ptr<Stream> make_stream(ta::StreamMethod method, int channels, int context, int delays,
                                    const std::vector<int>& targets,
                                    const std::shared_ptr<ta::Prior>& prior) {
  const ta::ForecasterSettings defaults;
  auto fill = [&](auto cfg, auto core_tag) {
    using Core = typename decltype(core_tag)::type;
    cfg.channels = channels;
    cfg.context = context;
    cfg.delays = delays;
    if (targets.size() > static_cast<std::size_t>(Core::max_targets))
      throw py::value_error("targets: " + std::to_string(targets.size()) + " of them; capacity " +
                            str(Core::max_targets));
    cfg.target_count = targets.empty() ? -1 : static_cast<int>(targets.size());
    for (std::size_t i = 0; i < targets.size(); ++i) cfg.targets[i] = targets[i];
    return std::unique_ptr<Stream>(new CoreStream<Core>(cfg, ta::method_label(method)));
  };
  switch (method) {
    case ta::StreamMethod::kPaper: {
      using Core = takens::Anticipator<Scalar, kChannels, kContext, kColumns, kHorizon, kChannels>;
      typename Core::Settings cfg;
      cfg.clamp_unstable = defaults.clamp_unstable;  // the published method: no clamp, no guard
      cfg.runaway_factor = static_cast<Scalar>(defaults.runaway_factor);
      return fill(cfg, std::type_identity<Core>{});
    }
    case ta::StreamMethod::kRobust: {
      using Core = takens::RobustAnticipator<Scalar, kChannels, kRobustContext, kRobustColumns,
                                             kHorizon, kChannels>;
      return fill(typename Core::Settings{}, std::type_identity<Core>{});
    }
    case ta::StreamMethod::kAdaptive: {
      using Core = takens::AdaptiveAnticipator<Scalar, kChannels, kRobustContext, kRobustColumns,
                                               kHorizon, kChannels>;
      typename Core::Settings cfg;
      cfg.range_clip = defaults.range_clip;
      return fill(cfg, std::type_identity<Core>{});
    }
    case ta::StreamMethod::kPrior: {
      if (!prior) throw py::value_error("method 'prior' needs prior= (a takens.Prior)");
      if (prior->layout.channels() != channels)
        throw py::value_error("prior: trained for " + str(prior->layout.channels()) +
                              " channels, the anticipator has " + str(channels));
      using Core = takens::GatedAnticipator<Scalar, kChannels, kRobustContext, kRobustColumns,
                                            kHorizon, kChannels>;
      auto arrays = std::make_shared<const PriorArrays<Scalar>>(*prior);
      typename Core::Settings cfg;
      cfg.range_clip = defaults.range_clip;
      cfg.prior = arrays->view;
      cfg.gate_horizon = std::min(prior->layout.horizon, kHorizon);
      auto stream = fill(cfg, std::type_identity<Core>{});
      stream->keep(arrays);
      return stream;
    }
  }
  throw py::value_error("unknown streaming method");
}

// The Python class `Anticipator`: the arguments it was built with and its core.
class Anticipator {
 public:
  Anticipator(int channels, int context, int delays, std::string method,
              std::optional<std::vector<int>> targets, const py::object& dtype,
              std::shared_ptr<ta::Prior> prior)
      : channels_(channels),
        context_(context),
        delays_(delays),
        method_(std::move(method)),
        targets_(std::move(targets)),
        dtype_(py::dtype::from_args(dtype)) {
    // prior= makes the default method the prior's; another method with it is a mistake.
    if (prior && method_ == ta::method_label(ta::kDefaultStreamMethod)) method_ = "prior";
    const ta::StreamMethod m = ta::parse_stream_method(method_);
    if (prior && m != ta::StreamMethod::kPrior)
      throw py::value_error("prior= goes with method 'prior', not '" + method_ + "'");
    if (channels < 1 || channels > kChannels)
      throw py::value_error("channels " + str(channels) + " outside 1.." + str(kChannels) +
                            " (MAX_CHANNELS)");
    const std::vector<int> t = targets_.value_or(std::vector<int>{});
    for (int c : t)
      if (c < 0 || c >= channels)
        throw py::value_error("targets: " + str(c) + " outside 0.." + str(channels - 1) +
                              " (channels - 1)");
    if (dtype_.is(py::dtype::of<double>()))
      stream_ = make_stream<double>(m, channels, context, delays, t, prior);
    else if (dtype_.is(py::dtype::of<float>()))
      stream_ = make_stream<float>(m, channels, context, delays, t, prior);
    else
      throw py::type_error("dtype must be float32 or float64, not " +
                           std::string(py::str(py::handle(dtype_))));
  }

  Stream& stream() { return *stream_; }
  int channels() const { return channels_; }
  int context() const { return context_; }
  int delays() const { return delays_; }
  const std::string& method() const { return method_; }
  const std::optional<std::vector<int>>& targets() const { return targets_; }
  const py::dtype& dtype() const { return dtype_; }
  std::string repr() const {
    std::string t = "None";
    if (targets_) {
      t = "[";
      for (std::size_t i = 0; i < targets_->size(); ++i) t += (i ? ", " : "") + str((*targets_)[i]);
      t += "]";
    }
    return "Anticipator(channels=" + str(channels_) + ", context=" + str(context_) +
           ", delays=" + str(delays_) + ", method='" + method_ + "', targets=" + t + ", dtype='" +
           std::string(py::str(py::handle(dtype_))) + "')";
  }

 private:
  int channels_, context_, delays_;
  std::string method_;
  std::optional<std::vector<int>> targets_;
  py::dtype dtype_;
  std::unique_ptr<Stream> stream_;
};

// ---- logs -----------------------------------------------------------------------------------

// The Python class `Log`: an accelerometer log in memory, (frames, 3 x sites) as numpy has it.
struct Log {
  Array<double> t_s, accel;
  std::vector<std::string> sites;
  double rate_hz = 0.0;
  std::string model, frame, source;
  std::vector<std::pair<std::string, std::string>> extra;
  bool truncated = false;
  int version = ts::kLogFormatVersion;

  std::string repr() const {
    std::string s;
    for (std::size_t i = 0; i < sites.size(); ++i) s += (i ? ", '" : "'") + sites[i] + "'";
    return "Log(frames=" + std::to_string(t_s.shape(0)) + ", sites=[" + s +
           "], rate_hz=" + std::string(py::repr(py::float_(rate_hz))) + ", model='" + model + "'" +
           (truncated ? ", truncated=True" : "") + ")";
  }
};

Log make_log(const py::object& t_s_in, const py::object& accel_in, std::vector<std::string> sites,
             double rate_hz, std::string model, std::string frame, std::string source,
             std::vector<std::pair<std::string, std::string>> extra) {
  Log log{real_array<double>(t_s_in, "t_s", 1, "(frames,)"),
          real_array<double>(accel_in, "accel", 2, "(frames, 3 x sites)"),
          std::move(sites),
          rate_hz,
          std::move(model),
          std::move(frame),
          std::move(source),
          std::move(extra)};
  const auto n = log.t_s.shape(0);
  if (log.accel.shape(0) != n ||
      log.accel.shape(1) != 3 * static_cast<py::ssize_t>(log.sites.size()))
    throw py::value_error("accel must be (frames, 3 x sites) = (" + std::to_string(n) + ", " +
                          std::to_string(3 * log.sites.size()) + "), not (" +
                          std::to_string(log.accel.shape(0)) + ", " +
                          std::to_string(log.accel.shape(1)) + ")");
  return log;
}

Log read_log(const std::filesystem::path& path) {
  if (path != "-" && !std::filesystem::exists(path)) file_not_found(path);
  ts::AccelerometerLog in;
  {
    py::gil_scoped_release release;
    in = ts::read_log(path.string());
  }
  const auto n = static_cast<py::ssize_t>(in.samples());
  const auto c = static_cast<py::ssize_t>(in.accel.rows());
  Log log{Array<double>(n), Array<double>({n, c}), in.header.sites,  in.header.rate_hz,
          in.header.model,  in.header.frame,       in.header.source, in.header.extra,
          in.truncated,     in.header.version};
  std::copy(in.t_s.data(), in.t_s.data() + n, log.t_s.mutable_data());
  std::copy(in.accel.data(), in.accel.data() + in.accel.size(), log.accel.mutable_data());
  return log;
}

void write_log(const std::filesystem::path& path, const Log& log, int precision) {
  if (precision < 0 || precision > 17)
    throw py::value_error("precision " + str(precision) +
                          " outside 0..17 (0: the shortest text that reads back exactly)");
  const auto n = log.t_s.shape(0);
  ts::AccelerometerLog out;
  out.header.sites = log.sites;
  out.header.rate_hz = log.rate_hz;
  out.header.model = log.model;
  out.header.frame = log.frame;
  out.header.source = log.source;
  out.header.extra = log.extra;
  out.t_s = Eigen::Map<const Eigen::VectorXd>(log.t_s.data(), n);
  out.accel = Eigen::Map<const Eigen::MatrixXd>(log.accel.data(), log.accel.shape(1), n);
  const auto s = static_cast<Eigen::Index>(log.sites.size());
  out.present.resize(s, n);
  // A site is present when its three values are finite; NaN marks a dropped sample.
  for (Eigen::Index k = 0; k < n; ++k)
    for (Eigen::Index i = 0; i < s; ++i) {
      const auto v = out.accel.block(3 * i, k, 3, 1);
      out.present(i, k) = v.allFinite();
      if (!out.present(i, k) && !v.array().isNaN().all())
        throw py::value_error("accel[" + std::to_string(k) + "], site " + log.sites[i] +
                              ": a dropped sample is three NaN, not inf or a partial NaN");
    }
  ts::LogWriterSettings o;
  o.precision = precision;
  py::gil_scoped_release release;
  ts::write_log(path.string(), out, o);
}

// ---- the paper's protocol -------------------------------------------------------------------

// The field's benchmark (protocol "h36m-mpjpe"), as `takens eval --protocol h36m-mpjpe` runs it.
py::list eval_mpjpe(const std::filesystem::path& folder, int context, int delays,
                    const std::string& method, int rate, int threads,
                    const std::optional<std::filesystem::path>& prior_file) {
  ta::MpjpeSettings o;
  if (method == "all") {
    o.methods = {ta::Method::kZero, ta::Method::kCv};
    if (prior_file) o.methods.push_back(ta::Method::kPrior);
    for (auto m : {ta::Method::kDmdd, ta::Method::kRobust, ta::Method::kAdaptive})
      o.methods.push_back(m);
  } else {
    o.methods = {ta::parse_method(method)};
  }
  o.context = context;
  o.delays = delays;
  o.rate_hz = rate;
  o.threads = threads;
  std::optional<ta::Prior> prior;
  if (prior_file) {
    if (!std::filesystem::exists(*prior_file)) file_not_found(*prior_file);
    prior = ta::read_prior(*prior_file);
    o.prior = &*prior;
  }
  std::vector<ta::MpjpeRow> rows;
  {
    py::gil_scoped_release release;
    rows = ta::evaluate_mpjpe(ta::mpjpe_actions(folder), o);
  }
  py::list out;
  for (const auto& r : rows) {
    py::dict d;
    d["method"] = r.method;
    d["action"] = r.action;
    for (std::size_t h = 0; h < r.mean_mm.size(); ++h)
      d[("mpjpe_" + str(ta::mpjpe::kHorizonsMs[h]) + "ms").c_str()] = r.mean_mm[h];
    d["windows"] = r.windows;
    d["failed"] = r.failed;
    out.append(d);
  }
  return out;
}

py::list eval_h36m(const std::filesystem::path& folder, int context, int delays,
                   const std::vector<int>& horizons, const std::string& method,
                   const std::optional<std::string>& sites,
                   const std::optional<std::string>& signal,
                   const std::optional<std::vector<std::string>>& targets, int threads,
                   const std::string& protocol, int rate,
                   const std::optional<std::filesystem::path>& prior) {
  if (!std::filesystem::exists(folder)) file_not_found(folder);
  if (protocol == "h36m-mpjpe") {
    if (sites || signal || targets)
      throw py::value_error(
          "sites, signal and targets belong to protocol 'paper' (h36m-mpjpe "
          "fixes its joints and metric)");
    return eval_mpjpe(folder, context, delays, method, rate, threads, prior);
  }
  if (protocol != "paper")
    throw py::value_error("protocol '" + protocol + "': 'paper' or 'h36m-mpjpe'");
  if (prior) throw py::value_error("prior belongs to protocol 'h36m-mpjpe'");
  ta::EvalSettings o;
  o.context = context;
  o.delays = delays;
  o.horizons = horizons;
  o.method = ta::parse_method(method);
  if (signal) o.signal = ta::parse_signal(*signal);
  if (sites) o.sites = ts::site_names(ts::parse_site_set(*sites));
  o.targets = targets.value_or(std::vector<std::string>{});
  o.threads = threads;
  ta::check_eval_settings(o);
  std::vector<ta::ActionResult> results;
  {
    py::gil_scoped_release release;
    results = ta::evaluate(ta::h5_files_in(folder), o);
  }
  py::list rows;
  for (const auto& r : results) {
    py::dict d;
    d["action"] = r.action;
    d["windows"] = r.windows;
    for (std::size_t i = 0; i < horizons.size(); ++i)
      d[("h" + str(horizons[i])).c_str()] = r.errors[i];
    rows.append(d);
  }
  return rows;
}

// ---- docstrings (numpydoc) ------------------------------------------------------------------

std::string fill(std::string text) {
  const ta::EvalSettings eval;
  std::string horizons;
  for (int h : eval.horizons) horizons += (horizons.empty() ? "" : ", ") + str(h);
  const std::pair<const char*, std::string> values[] = {
      {"{eval_horizons}", "[" + horizons + "]"},
      {"{eval_method}", ta::to_string(eval.method)},
      {"{chunk_extra}", str(eval.chunk_extra)},
      {"{context}", str(takens::defaults::kContext)},
      {"{delays}", str(takens::defaults::kDelays)},
      {"{method}", ta::method_label(ta::kDefaultStreamMethod)},
      {"{max_channels}", str(kChannels)},
      {"{max_context}", str(kContext)},
      {"{max_horizon}", str(kHorizon)},
      {"{eval_threads}", str(ta::kMaxEvalThreads)},
  };
  for (const auto& [key, value] : values)
    for (auto at = text.find(key); at != std::string::npos; at = text.find(key, at))
      text.replace(at, std::strlen(key), value);
  return text;
}

constexpr const char* kForecastDoc =
    R"(Forecast the ``horizon`` frames that follow ``window``, by a batch method.

Parameters
----------
window : array_like, shape (frames, channels)
    The past, oldest frame first, in the signal's units (m/s^2 for accelerations, mm for
    positions). Any real dtype; computed in float64. 1..{max_context} frames (MAX_CONTEXT); the
    model needs at least ``delays + 3`` of them.
horizon : int
    Frames to forecast, 1..{max_horizon} (MAX_HORIZON).
delays : int, default {delays}
    Delays d of the embedding (frames), 1 or more.
method : str, default '{method}'
    ``'adaptive'`` (the default of ``takens replay``: the robust DMDd clipped to each channel's
    range and held in proportion to stillness, for accelerations), ``'robust'`` (the robust
    DMDd) or ``'paper'`` (alias ``'dmdd'``: Algorithm 1 as ``takens eval`` runs it); with
    ``prior``, ``'prior'``.
prior : Prior, optional
    A trained prior (``takens.Prior``, ``takens.train``) for the window's channels: the prior
    gated with the adaptive DMDd, as ``takens eval --protocol h36m-mpjpe --method prior``;
    ``horizon`` up to the prior's.

Returns
-------
numpy.ndarray of float64, shape (horizon, channels)
    The forecast frames, in the window's units.

Warns
-----
RuntimeWarning
    When the method found no usable model and the forecast holds the last frame.

Raises
------
TypeError
    ``horizon`` or ``delays`` not an integer; ``window`` of a non-real dtype.
ValueError
    ``window`` not 2-D, with NaN or infinity, or too long; ``horizon`` or ``delays`` out of
    range; an unknown ``method``.

Examples
--------
>>> import numpy as np, takens
>>> t = np.arange(200) / 100.0                       # 2 s at 100 Hz
>>> window = np.stack([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)], axis=1)
>>> f = takens.forecast(window, 10, delays=80, method="paper")
>>> f.shape
(10, 2)
>>> truth = np.sin(2 * np.pi * (2.0 + np.arange(10) / 100.0))
>>> bool(np.abs(f[:, 0] - truth).max() < 1e-6)
True
)";

constexpr const char* kAnticipatorDoc =
    R"(A streaming forecaster: fixed memory, its model refitted at every frame.

Parameters
----------
channels : int
    Values per frame, 1..{max_channels} (MAX_CHANNELS).
context : int, default {context}
    Frames the model sees (the newest ones), up to {max_context} (MAX_CONTEXT).
delays : int, default {delays}
    Delays d of the embedding (frames); ``context - delays`` delay vectors, within the core's
    capacity (the error names it).
method : str, default '{method}' (DEFAULT_METHOD)
    ``'adaptive'``, ``'robust'`` or ``'paper'`` (alias ``'dmdd'``), as ``takens replay
    --method`` takes them; ``'prior'`` with ``prior``.
prior : Prior, optional
    A trained prior for these channels: the core is then the gated one (the prior, the
    adaptive DMDd and holding mixed by their errors on this stream), as ``takens replay
    --prior``; forecasts up to the prior's horizon.
targets : sequence of int, optional
    The channel indices forecast, in this order; default: every channel.
dtype : numpy dtype or its name, default 'float32'
    What the core computes in: ``float32`` (what a wearable runs) or ``float64``.

Attributes
----------
channels, context, delays, method, targets, dtype
    As given (``targets`` None when every channel is forecast).
ready : bool
    True once ``context`` frames are held.
stats : dict of int
    The core's counters: frames, rejected_frames, refits, forecasts, fallback_forecasts, ...

Notes
-----
Memory is allocated once, here (a few MB at the capacities). Each call releases the GIL while
it computes; calls on one Anticipator from several threads take turns.

Examples
--------
>>> import numpy as np, takens
>>> t = np.arange(300) / 100.0                       # 3 s at 100 Hz
>>> frames = np.stack([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)], axis=1)
>>> a = takens.Anticipator(2, context=100, delays=80, dtype="float64")
>>> a
Anticipator(channels=2, context=100, delays=80, method='adaptive', targets=None, dtype='float64')
>>> for frame in frames[:100]:
...     a.push(frame)
>>> a.ready, a.forecast(20).shape
(True, (20, 2))
)";

constexpr const char* kPushDoc = R"(Take the newest frame.

Parameters
----------
frame : array_like, shape (channels,)
    One value per channel, any real dtype (converted to ``dtype``).

Raises
------
TypeError
    ``frame`` of a non-real dtype.
ValueError
    A frame of the wrong size, or with NaN or infinity: it is not taken
    (``stats["rejected_frames"]`` counts it).

Examples
--------
>>> import takens
>>> a = takens.Anticipator(3, context=40, delays=20)
>>> a.push([0.0, 9.81, 0.0])
>>> a.stats["frames"]
1
)";

constexpr const char* kStreamForecastDoc = R"(Forecast the next ``horizon`` frames of the targets.

Before ``ready``, or without a usable model, the forecast holds the last frame
(``stats["fallback_forecasts"]`` counts it).

Parameters
----------
horizon : int
    Frames ahead, 1..{max_horizon} (MAX_HORIZON).

Returns
-------
numpy.ndarray of ``dtype``, shape (horizon, targets)

Raises
------
TypeError
    ``horizon`` not an integer.
ValueError
    ``horizon`` out of range, or no frame pushed yet.

Examples
--------
>>> import takens
>>> a = takens.Anticipator(3, context=40, delays=20, targets=[1])
>>> a.push([0.0, 9.81, 0.0])
>>> a.forecast(5).ravel().tolist()                   # not ready: the last frame, held
[9.8100004196167, 9.8100004196167, 9.8100004196167, 9.8100004196167, 9.8100004196167]
)";

constexpr const char* kRunDoc =
    R"(Push every frame and forecast at every ``stride``-th origin, in one call.

The same as the loop (and equal to it, value for value)::

    out = []
    for k, frame in enumerate(frames):
        a.push(frame)
        if a.ready and (k - first) % stride == 0:
            out.append(a.forecast(horizon))

where ``first`` is the first ``k`` after which the anticipator is ready (``context - 1`` for a
new or reset one).

Parameters
----------
frames : array_like, shape (frames, channels)
    The stream, oldest frame first; any real dtype.
horizon : int
    Frames ahead, 1..{max_horizon} (MAX_HORIZON).
stride : int, default 1
    Frames between two origins, 1 or more.

Returns
-------
numpy.ndarray of ``dtype``, shape (origins, horizon, targets)
    Forecast i was made after frame ``first + i * stride``.

Raises
------
TypeError
    ``horizon`` or ``stride`` not an integer; ``frames`` of a non-real dtype.
ValueError
    ``frames`` not 2-D or of the wrong width; ``horizon`` or ``stride`` out of range; a frame
    with NaN or infinity (the error names its index; the frames before it are taken).

Examples
--------
>>> import numpy as np, takens
>>> t = np.arange(300) / 100.0
>>> frames = np.stack([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)], axis=1)
>>> a = takens.Anticipator(2, context=100, delays=80)
>>> a.run(frames, 20, stride=50).shape             # origins: frames 99, 149, ..., 299
(5, 20, 2)
)";

constexpr const char* kLogDoc = R"(An accelerometer log in memory (docs/log-format.md).

Parameters
----------
t_s : array_like, shape (frames,)
    Timestamps, s, increasing.
accel : array_like, shape (frames, 3 x sites)
    Accelerations, m/s^2: ``ax, ay, az`` of each site in ``sites`` order; three NaN where a
    site's sample was dropped.
sites : list of str
    Site names (no commas, spaces or '#').
rate_hz : float
    Nominal sample rate, Hz (the timestamps are authoritative).
model, frame, source : str, optional
    How the values were made (``'ideal'``, ``'imu'``, ...), their axes (``'world'`` or
    ``'sensor'``), where they came from.
extra : list of (str, str), optional
    Further header lines, in order; not one of the log's own fields.

Attributes
----------
t_s, accel, sites, rate_hz, model, frame, source, extra
    As above (read-only).
truncated : bool
    ``read_log``: the file's last line was cut off and skipped.
version : int
    The log format's version.

Examples
--------
>>> import numpy as np, takens
>>> log = takens.Log(np.arange(3) / 100.0, np.zeros((3, 6)), sites=["Root", "RightHand"],
...                  rate_hz=100, model="ideal")
>>> log
Log(frames=3, sites=['Root', 'RightHand'], rate_hz=100.0, model='ideal')
)";

constexpr const char* kReadLogDoc = R"(Read an accelerometer log (docs/log-format.md).

Parameters
----------
path : str or os.PathLike
    The log file (CSV with a '#' header), or ``'-'`` for standard input.

Returns
-------
Log

Raises
------
FileNotFoundError
    ``path`` does not exist.
ValueError
    Malformed input, as ``"file:line:column: problem"``.

Examples
--------
>>> import os, tempfile, numpy as np, takens
>>> path = os.path.join(tempfile.mkdtemp(), "log.csv")
>>> takens.write_log(path, takens.Log([0.0, 0.01], [[0.0, 0.0, 9.81], [0.1, 0.0, 9.8]],
...                                   sites=["Root"], rate_hz=100))
>>> takens.read_log(path).accel
array([[0.  , 0.  , 9.81],
       [0.1 , 0.  , 9.8 ]])
)";

constexpr const char* kWriteLogDoc =
    R"(Write a log (docs/log-format.md), replacing ``path`` once whole.

Parameters
----------
path : str or os.PathLike
    The file to write, or ``'-'`` for standard output.
log : Log
precision : int, default 0
    Significant digits of the accelerations, 0..17; 0 writes the shortest text that reads back
    to the same value.

Raises
------
ValueError
    A bad header (no sites, a bad site name, rate_hz <= 0, an extra key that is one of the
    log's own fields), timestamps not increasing, a partly dropped sample, an I/O failure.

Examples
--------
>>> import os, tempfile, takens
>>> path = os.path.join(tempfile.mkdtemp(), "log.csv")
>>> takens.write_log(path, takens.Log([0.0], [[0.0, 0.0, 9.81]], sites=["Root"], rate_hz=100))
>>> open(path).read().splitlines()[-1]
'0,0,0,9.81'
)";

constexpr const char* kEvalDoc =
    R"(The paper's protocol (``takens eval``) on the Human3.6M takes of a folder.

Each take is cut into chunks of ``context + {chunk_extra}`` frames (50 Hz); a chunk's error at horizon h is
the mean squared difference over the targets' coordinates and the h forecast frames, and an
action's error the mean over its chunks (docs/protocol.md). The same settings are refused as by
``takens eval``.

Parameters
----------
folder : str or os.PathLike
    A folder of Human3.6M ``*.h5`` position takes (one subject).
context : int, default {context}
    Frames the model sees, 3 or more.
delays : int, default {delays}
    Delays d; at most ``context - 3``; 0 (plain DMD) only with reconstructions.
horizons : sequence of int, default {eval_horizons}
    Forecast horizons, frames, each in 1..{chunk_extra} and given once.
method : str, default '{eval_method}'
    ``'dmdd'`` (alias ``'paper'``), ``'adaptive'``, ``'robust'``, ``'zero'`` or ``'cv'``.
sites : str, optional
    The context site set, ``'M17'`` (default), ``'M5'`` or ``'M1'``.
signal : str, optional
    ``'position'`` (default; errors in mm^2) or ``'acceleration'`` (second difference; errors in
    (mm/frame^2)^2).
targets : list of str, optional
    The sites scored, among the context sites; default: all of them.
threads : int, default 0
    Worker threads, 0..{eval_threads}; 0: every hardware thread.
protocol : str, default 'paper'
    ``'paper'`` (the paper's chunks and MSE) or ``'h36m-mpjpe'`` (the field's benchmark:
    256 seeded windows per action, MPJPE in mm at 80 ... 1000 ms; then ``method`` may also be
    ``'prior'`` or ``'all'``, and ``horizons``, ``sites``, ``signal``, ``targets`` do not apply).
rate : int, default 50
    h36m-mpjpe: the frames the methods see, 50 (the files) or 25 Hz (give ``context=50,
    delays=30`` there).
prior : str or path, optional
    h36m-mpjpe: a prior file (``takens train --protocol h36m-mpjpe``) for method ``'prior'``.

Returns
-------
list of dict
    protocol 'paper': one per action, sorted: ``action``, ``windows`` and ``h5``, ``h10``, ...
    (one per horizon), the CLI's CSV columns. 'h36m-mpjpe': one per method and action (then
    ``'average'``): ``method``, ``action``, ``mpjpe_80ms`` ... ``mpjpe_1000ms`` (mm),
    ``windows``, ``failed``.

Raises
------
FileNotFoundError
    ``folder`` does not exist.
ValueError
    A setting out of range (the message names it), no takes in ``folder``, an unreadable take.

Examples
--------
>>> rows = takens.eval_h36m("../shared/data/h36m/S5", sites="M5")   # doctest: +SKIP
>>> rows[0]                                                          # doctest: +SKIP
{'action': 'Directions', 'windows': ..., 'h5': ..., 'h10': ..., 'h20': ...}
)";

constexpr const char* kPriorDoc =
    R"(A trained prior (``takens train``): a linear map from a stream's recent window to its next frames.

Parameters
----------
path : str or path
    A prior file (docs/prior-format.md). A missing file raises FileNotFoundError; a corrupt,
    truncated or foreign one ValueError naming it.

Notes
-----
``sites``, ``rate_hz``, ``window`` and ``horizon`` (frames), ``signal``, ``units``, ``groups``
(what it was trained on), ``ridge`` and ``heldout_rms`` (per horizon) say what it is;
``save(path)`` writes it. Give it to ``Anticipator(..., prior=)`` or ``forecast(..., prior=)``.

Examples
--------
>>> import os, tempfile, numpy as np, takens
>>> d = tempfile.mkdtemp(); t = np.arange(600) / 100.0
>>> for i in range(2):
...     a = np.stack([np.sin(3 * t + i), np.cos(2 * t), 9.81 + 0 * t], axis=1)
...     takens.write_log(os.path.join(d, f"{i}.csv"), takens.Log(t, a, sites=["Root"], rate_hz=100))
>>> prior = takens.train([os.path.join(d, "0.csv"), os.path.join(d, "1.csv")])
>>> prior.save(os.path.join(d, "walk.prior"))
>>> takens.Prior(os.path.join(d, "walk.prior")).horizon
100
)";

constexpr const char* kPriorStatsDoc =
    R"(The sufficient statistics of one log for a prior: they merge by adding.

Made by ``prior_stats(log, ...)``; ``merge(other)`` adds another's (the same layout: else
ValueError); ``fit_prior([...])`` fits a prior from a list of groups' statistics, one group per
person (leave-one-group-out chooses the ridge strength). They pickle, so the statistics of many
files can be made on a cluster (python/examples/train_dask.py) and merged there.

Parameters
----------
state : tuple
    Only for unpickling; make them with ``prior_stats``.

Examples
--------
>>> import os, tempfile, numpy as np, takens
>>> d = tempfile.mkdtemp(); t = np.arange(400) / 100.0
>>> takens.write_log(os.path.join(d, "a.csv"), takens.Log(t, np.stack(
...     [np.sin(3 * t), np.cos(3 * t), 0 * t], axis=1), sites=["Root"], rate_hz=100))
>>> s = takens.prior_stats(os.path.join(d, "a.csv"), horizon=0.2)
>>> s.origins
331.0
)";

constexpr const char* kPriorStatsFnDoc =
    R"(The statistics of one accelerometer log for training a prior.

Parameters
----------
log : str or path
    A log (docs/log-format.md); its sites and rate are the prior's.
window : float, default 0.5
    Seconds of context the prior reads.
horizon : float, default 1.0
    Seconds ahead it forecasts.
levels : bool, default False
    Whether the newest frame itself is a feature (False: its changes only).
group : str, optional
    The group (person) these origins belong to; default: the log's path.

Returns
-------
PriorStats

Examples
--------
>>> import os, tempfile, numpy as np, takens
>>> d = tempfile.mkdtemp(); t = np.arange(300) / 100.0
>>> takens.write_log(os.path.join(d, "a.csv"), takens.Log(t, np.stack(
...     [np.sin(3 * t), 0 * t, 0 * t], axis=1), sites=["Root"], rate_hz=100))
>>> takens.prior_stats(os.path.join(d, "a.csv"), window=0.1, horizon=0.1).origins
281.0
)";

constexpr const char* kFitPriorDoc = R"(Fit a prior from groups' statistics (one group per person).

Parameters
----------
groups : list of PriorStats
    Merge a person's files into one group first; with one group the default ridge strength is
    taken (full rank), with several the strength per horizon and the rank (``Prior.rank``) are
    chosen by leaving each group out.

Returns
-------
Prior

Examples
--------
>>> import os, tempfile, numpy as np, takens
>>> d = tempfile.mkdtemp(); t = np.arange(500) / 100.0
>>> paths = [os.path.join(d, f"{i}.csv") for i in range(2)]
>>> for i, p in enumerate(paths):
...     takens.write_log(p, takens.Log(t, np.stack([np.sin(2 * t + i), 0 * t, 0 * t], axis=1),
...                                   sites=["Root"], rate_hz=100))
>>> prior = takens.fit_prior([takens.prior_stats(p, horizon=0.2) for p in paths])
>>> len(prior.ridge)
20
)";

constexpr const char* kTrainDoc =
    R"(Train a prior from accelerometer logs, as ``takens train`` does.

Parameters
----------
inputs : list of str or path
    Logs, or folders of logs: a folder is one group (one person), a file its own.
output : str or path, optional
    Where to write the prior file too.
window : float, default 0.5
    Seconds of context.
horizon : float, default 1.0
    Seconds ahead.
levels : bool, default False
    The newest frame as a feature too.

Returns
-------
Prior

Examples
--------
>>> import os, tempfile, numpy as np, takens
>>> d = tempfile.mkdtemp(); t = np.arange(500) / 100.0
>>> takens.write_log(os.path.join(d, "a.csv"), takens.Log(t, np.stack(
...     [np.sin(2 * t), 0 * t, 0 * t], axis=1), sites=["Root"], rate_hz=100))
>>> takens.train([os.path.join(d, "a.csv")], horizon=0.5).horizon
50
)";

}  // namespace

PYBIND11_MODULE(_takens, m) {
  m.doc() = "Takens: short-term anticipation of body motion by DMD with delays (the C++ core).";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const ts::Failure& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
  m.attr("__version__") = takens::app::kVersion;
  m.attr("DEFAULT_METHOD") = ta::method_label(ta::kDefaultStreamMethod);
  m.attr("MAX_CHANNELS") = kChannels;
  m.attr("MAX_CONTEXT") = kContext;
  m.attr("MAX_HORIZON") = kHorizon;

  py::class_<ta::Prior, std::shared_ptr<ta::Prior>>(m, "Prior", doc(fill(kPriorDoc)))
      .def(py::init([](const std::filesystem::path& path) {
             if (!std::filesystem::exists(path)) file_not_found(path);
             return std::make_shared<ta::Prior>(ta::read_prior(path));
           }),
           py::arg("path"))
      .def(
          "save",
          [](const ta::Prior& p, const std::filesystem::path& path) {
            ta::write_prior(path.string(), p);
          },
          py::arg("path"), "Write the prior file (atomically: a failure keeps the old file).")
      .def_property_readonly(
          "sites", [](const ta::Prior& p) { return p.layout.sites; }, "Its sites, 3 channels each.")
      .def_property_readonly(
          "rate_hz", [](const ta::Prior& p) { return p.layout.rate_hz; },
          "The rate it was trained at, Hz.")
      .def_property_readonly(
          "window", [](const ta::Prior& p) { return p.layout.window; },
          "Frames of context it reads.")
      .def_property_readonly(
          "horizon", [](const ta::Prior& p) { return p.layout.horizon; },
          "Frames ahead it forecasts.")
      .def_property_readonly(
          "signal", [](const ta::Prior& p) { return p.layout.signal; },
          "'acceleration' or 'position'.")
      .def_property_readonly(
          "units", [](const ta::Prior& p) { return p.layout.units; }, "The units of its channels.")
      .def_property_readonly(
          "groups", [](const ta::Prior& p) { return p.groups; },
          "What it was trained on, one group per person or file.")
      .def_property_readonly(
          "ridge", [](const ta::Prior& p) { return p.ridge; },
          "The ridge strength per horizon (relative to feature variance).")
      .def_property_readonly(
          "heldout_rms", [](const ta::Prior& p) { return p.heldout_rms; },
          "Leave-one-group-out RMS error per horizon (NaN: not scored).")
      .def_property_readonly(
          "weights",
          [](const ta::Prior& p) {
            const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> w =
                p.full_weights();
            return py::array_t<double>({w.rows(), w.cols()}, w.data());
          },
          "The weights, (features, channels x horizon), a copy (a rank's factors multiplied out).")
      .def_property_readonly(
          "rank", [](const ta::Prior& p) { return p.rank; },
          "Target patterns the weights are factored through (0: full weights).")
      .def("__repr__", [](const ta::Prior& p) {
        std::string sites;
        for (const auto& x : p.layout.sites) sites += (sites.empty() ? "'" : ", '") + x + "'";
        return "Prior(sites=[" + sites +
               "], rate_hz=" + std::string(py::str(py::float_(p.layout.rate_hz))) +
               ", window=" + str(p.layout.window) + ", horizon=" + str(p.layout.horizon) + ")";
      });

  py::class_<ta::PriorStats>(m, "PriorStats", doc(fill(kPriorStatsDoc)))
      .def(
          "merge", [](ta::PriorStats& s, const ta::PriorStats& o) { s.merge(o); }, py::arg("other"),
          "Add another group's sums (the same layout).")
      .def_property_readonly(
          "origins", [](const ta::PriorStats& s) { return s.origins; }, "Origins summed.")
      .def_property_readonly(
          "group", [](const ta::PriorStats& s) { return s.group; }, "The group they belong to.")
      .def_property_readonly(
          "sites", [](const ta::PriorStats& s) { return s.layout.sites; }, "The sites.")
      .def_property_readonly(
          "rate_hz", [](const ta::PriorStats& s) { return s.layout.rate_hz; }, "The rate, Hz.")
      .def(py::pickle([](const ta::PriorStats& s) { return stats_state(s); },
                      [](const py::tuple& t) { return stats_from_state(t); }))
      .def("__repr__", [](const ta::PriorStats& s) {
        return "PriorStats(group='" + s.group +
               "', origins=" + std::to_string(static_cast<long long>(s.origins)) + ")";
      });

  m.def("prior_stats", &prior_stats, py::arg("log"), py::kw_only(),
        py::arg("window") = ta::kDefaultPriorWindowS,
        py::arg("horizon") = ta::kDefaultPriorHorizonS, py::arg("levels") = false,
        py::arg("group") = py::none(), doc(fill(kPriorStatsFnDoc)));
  m.def("fit_prior", &fit_prior, py::arg("groups"), doc(fill(kFitPriorDoc)));
  m.def("train", &train, py::arg("inputs"), py::arg("output") = py::none(), py::kw_only(),
        py::arg("window") = ta::kDefaultPriorWindowS,
        py::arg("horizon") = ta::kDefaultPriorHorizonS, py::arg("levels") = false,
        doc(fill(kTrainDoc)));

  m.def("forecast", &forecast, py::arg("window"), py::arg("horizon"), py::kw_only(),
        py::arg("delays") = takens::defaults::kDelays,
        py::arg("method") = ta::method_label(ta::kDefaultStreamMethod),
        py::arg("prior") = py::none(), doc(fill(kForecastDoc)));

  py::class_<Anticipator>(m, "Anticipator", doc(fill(kAnticipatorDoc)))
      .def(py::init<int, int, int, std::string, std::optional<std::vector<int>>, py::object,
                    std::shared_ptr<ta::Prior>>(),
           py::arg("channels"), py::arg("context") = takens::defaults::kContext,
           py::arg("delays") = takens::defaults::kDelays, py::kw_only(),
           py::arg("method") = ta::method_label(ta::kDefaultStreamMethod),
           py::arg("targets") = py::none(), py::arg("dtype") = "float32",
           py::arg("prior") = py::none())
      .def(
          "push", [](Anticipator& a, const py::object& f) { a.stream().push(f); }, py::arg("frame"),
          doc(fill(kPushDoc)))
      .def(
          "forecast", [](Anticipator& a, int h) { return a.stream().forecast(h); },
          py::arg("horizon"), doc(fill(kStreamForecastDoc)))
      .def(
          "run",
          [](Anticipator& a, const py::object& frames, int h, int stride) {
            return a.stream().run(frames, h, stride);
          },
          py::arg("frames"), py::arg("horizon"), py::arg("stride") = 1, doc(fill(kRunDoc)))
      .def(
          "reset", [](Anticipator& a) { a.stream().reset(); },
          "Forget every frame (a gap in the stream); the counters stay.")
      .def_property_readonly(
          "ready", [](Anticipator& a) { return a.stream().ready(); },
          "True once ``context`` frames are held.")
      .def_property_readonly(
          "stats", [](Anticipator& a) { return a.stream().stats(); },
          "The core's counters (dict of int).")
      .def_property_readonly("channels", &Anticipator::channels, "Values per frame.")
      .def_property_readonly("context", &Anticipator::context, "Frames the model sees.")
      .def_property_readonly("delays", &Anticipator::delays, "Delays of the embedding.")
      .def_property_readonly("method", &Anticipator::method, "The method's name, as given.")
      .def_property_readonly("targets", &Anticipator::targets,
                             "The channels forecast (None: every channel).")
      .def_property_readonly("dtype", &Anticipator::dtype, "What the core computes in.")
      .def("__repr__", &Anticipator::repr);

  py::class_<Log>(m, "Log", doc(fill(kLogDoc)))
      .def(py::init(&make_log), py::arg("t_s"), py::arg("accel"), py::kw_only(), py::arg("sites"),
           py::arg("rate_hz"), py::arg("model") = "", py::arg("frame") = "",
           py::arg("source") = "python",
           py::arg("extra") = std::vector<std::pair<std::string, std::string>>{})
      .def_readonly("t_s", &Log::t_s, "Timestamps, s, (frames,).")
      .def_readonly("accel", &Log::accel,
                    "Accelerations, m/s^2, (frames, 3 x sites); NaN: dropped.")
      .def_readonly("sites", &Log::sites, "Site names, in column order.")
      .def_readonly("rate_hz", &Log::rate_hz, "Nominal sample rate, Hz.")
      .def_readonly("model", &Log::model, "How the values were made.")
      .def_readonly("frame", &Log::frame, "Axes of the values: 'world' or 'sensor'.")
      .def_readonly("source", &Log::source, "Where the values came from.")
      .def_readonly("extra", &Log::extra, "Further header lines: (key, value) pairs, in order.")
      .def_readonly("truncated", &Log::truncated, "The file's last line was cut off and skipped.")
      .def_readonly("version", &Log::version, "The log format's version.")
      .def("__repr__", &Log::repr);

  m.def("read_log", &read_log, py::arg("path"), doc(fill(kReadLogDoc)));
  m.def("write_log", &write_log, py::arg("path"), py::arg("log"), py::kw_only(),
        py::arg("precision") = 0, doc(fill(kWriteLogDoc)));

  const ta::EvalSettings eval;
  m.def("eval_h36m", &eval_h36m, py::arg("folder"), py::kw_only(),
        py::arg("context") = eval.context, py::arg("delays") = eval.delays,
        py::arg("horizons") = eval.horizons, py::arg("method") = ta::to_string(eval.method),
        py::arg("sites") = py::none(), py::arg("signal") = py::none(),
        py::arg("targets") = py::none(), py::arg("threads") = eval.threads,
        py::arg("protocol") = "paper", py::arg("rate") = 50, py::arg("prior") = py::none(),
        doc(fill(kEvalDoc)));
}
