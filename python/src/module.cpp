// takens._takens: the pybind11 module behind the `takens` Python package (python/takens).
//
// numpy in and out, arrays shaped (frames, channels): a C-contiguous (frames, channels) array is
// exactly the channels x frames column-major matrix the C++ core takes, so windows and forecasts
// cross without reordering (one copy into the dtype asked for). Errors: bad sizes, non-finite
// input and bad options raise ValueError with the core's message; I/O and format errors of the
// sim library (takens::sim::Failure) raise ValueError too, with its "file:line:column: problem".
#include "takens/batch/adaptive_dmdd.hpp"
#include "takens/batch/dmd.hpp"
#include "takens/batch/dmd_snapshots.hpp"
#include "takens/batch/robust_dmdd.hpp"
#include "takens/app/forecaster.hpp"
#include "takens/sim/log.hpp"
#include "takens/app/eval.hpp"
#include "takens/app/replay.hpp"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

namespace py = pybind11;
namespace ts = takens::sim;
namespace ta = takens::app;

namespace {

template <typename T>
using Array = py::array_t<T, py::array::c_style | py::array::forcecast>;

[[noreturn]] void fail(const std::string& what, takens::Status st) {
  throw py::value_error(what + ": " + takens::to_string(st));
}

// ---- batch forecasts ------------------------------------------------------------------------

// (frames, channels) window -> (horizon, channels) forecast; `held` says the method fell back to
// holding the last frame (the Python side warns).
py::tuple forecast_batch(const Array<double>& window, int horizon, int delays,
                         const std::string& method) {
  if (window.ndim() != 2) throw py::value_error("window must be 2-D: (frames, channels)");
  const auto frames = window.shape(0), channels = window.shape(1);
  if (frames < 1 || channels < 1) throw py::value_error("window is empty");
  if (horizon < 1) throw py::value_error("horizon must be at least 1");
  const Eigen::Map<const Eigen::MatrixXd> x(window.data(), channels, frames);
  Eigen::MatrixXd out;
  bool held = false;
  if (method == "adaptive" || method == "default") {
    takens::AdaptiveDmddSettings<double> o;
    o.robust.delays = delays;
    takens::AdaptiveDmddInfo info;
    const takens::Status st = takens::forecast_adaptive_dmdd(x, horizon, o, out, &info);
    if (st != takens::Status::kOk) fail("adaptive forecast", st);
    held = info.robust.held;
  } else if (method == "robust") {
    takens::RobustDmddSettings<double> o;
    o.delays = delays;
    takens::RobustDmddInfo info;
    const takens::Status st = takens::forecast_robust_dmdd(x, horizon, o, out, &info);
    if (st != takens::Status::kOk) fail("robust forecast", st);
    held = info.held;
  } else if (method == "paper" || method == "dmdd") {
    // As `takens eval --method dmdd --solver auto`: snapshots, redone with the SVD of the delay
    // matrix when the kept singular values span more than kSnapshotsMaxCondition.
    if (!x.allFinite()) fail("paper forecast", takens::Status::kNonFiniteInput);
    takens::DmdSettings<double> o;
    takens::DmdModel<double> model;
    takens::Status st = takens::fit_dmd_snapshots(x, delays, o, model);
    if (st == takens::Status::kBadArgument || st == takens::Status::kWindowTooShort)
      fail("paper forecast", st);
    if (st != takens::Status::kOk ||
        model.singular(model.rank - 1) * ta::kSnapshotsMaxCondition < model.singular(0))
      st = takens::fit_dmd(x, delays, o, model);
    if (st == takens::Status::kOk) {
      out = takens::forecast(model, horizon);
    } else {
      held = true;
      out = x.col(frames - 1).replicate(1, horizon);
    }
  } else {
    throw py::value_error("unknown batch method '" + method +
                          "' (expected adaptive, robust or paper)");
  }
  Array<double> result({static_cast<py::ssize_t>(horizon), static_cast<py::ssize_t>(channels)});
  std::copy(out.data(), out.data() + out.size(), result.mutable_data());
  return py::make_tuple(result, held);
}

// ---- streaming cores ------------------------------------------------------------------------

// Capacities: the host tools' (app/forecaster.hpp); the loops run over the runtime sizes.
constexpr int kChannels = ta::kHostMaxChannels;
constexpr int kContext = ta::kHostMaxContext;
constexpr int kColumns = ta::kHostMaxColumns;
constexpr int kHorizon = ta::kHostMaxHorizon;
constexpr int kRobustColumns = kColumns * 3 / 2 + 1;  // as app::make_forecaster
constexpr int kRobustContext = kContext > kRobustColumns ? kContext : kRobustColumns;

class Stream {
 public:
  virtual ~Stream() = default;
  virtual void push(const py::array& frame) = 0;
  virtual bool ready() const = 0;
  virtual py::array forecast(int h) = 0;
  virtual py::dict stats() const = 0;
  virtual void reset() = 0;
  virtual int channels() const = 0;
  virtual int targets() const = 0;
};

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

template <typename Core>
class CoreStream final : public Stream {
  using Scalar = typename Core::scalar_type;

 public:
  CoreStream(typename Core::Settings cfg, const std::string& name) : core_(new Core), name_(name) {
    if (const takens::Status st = core_->configure(cfg); st != takens::Status::kOk)
      throw py::value_error(
          "the " + name + " anticipator cannot take context " + std::to_string(cfg.context) +
          ", delays " + std::to_string(cfg.delays) + ", " + std::to_string(cfg.channels) +
          " channels: " + takens::to_string(st) +
          " (capacity: " + std::to_string(Core::max_channels) + " channels, context " +
          std::to_string(Core::max_context) + ", columns " + std::to_string(Core::max_columns) +
          ", horizon " + std::to_string(Core::max_horizon) + ")");
  }
  void push(const py::array& frame) override {
    const Array<Scalar> f = Array<Scalar>::ensure(frame);
    if (!f || f.ndim() != 1) throw py::value_error("frame must be 1-D: (channels,)");
    const takens::Status st = core_->push(std::span<const Scalar>(f.data(), f.size()));
    if (st == takens::Status::kBadArgument)
      throw py::value_error("frame has " + std::to_string(f.size()) + " values, expected " +
                            std::to_string(channels()) + ": " + takens::to_string(st));
    if (st != takens::Status::kOk && st != takens::Status::kNotReady) fail("push", st);
  }
  bool ready() const override { return core_->ready(); }
  py::array forecast(int h) override {
    if (h < 1 || h > Core::max_horizon)
      throw py::value_error("horizon " + std::to_string(h) + " outside 1.." +
                            std::to_string(Core::max_horizon));
    Array<Scalar> out({static_cast<py::ssize_t>(h), static_cast<py::ssize_t>(targets())});
    const takens::Status st = core_->forecast(
        h, std::span<Scalar>(out.mutable_data(), static_cast<std::size_t>(out.size())));
    // fallback_hold (no usable model, or the forecast ran away) is counted in stats; not_ready:
    // nothing was pushed yet.
    if (st == takens::Status::kNotReady) fail("forecast", st);
    if (st != takens::Status::kOk && st != takens::Status::kFallbackHold) fail("forecast", st);
    return out;
  }
  py::dict stats() const override { return stats_dict(core_->stats()); }
  void reset() override { core_->reset(); }
  int channels() const override { return core_->config().channels; }
  int targets() const override { return core_->config().target_count; }

 private:
  std::unique_ptr<Core> core_;  // megabytes at the host capacities: on the heap
  std::string name_;
};

// THE method -> core mapping of the streaming methods (names as app::parse_stream_method reads
// them, settings as app::make_forecaster gives them to `takens replay` and `anticipate`). A new
// method is one more case here.
template <typename Scalar>
std::unique_ptr<Stream> make_stream(ta::StreamMethod method, int channels, int context, int delays,
                                    const std::vector<int>& targets) {
  const ta::ForecasterSettings defaults;
  auto fill = [&](auto cfg, auto core_tag) {
    using Core = typename decltype(core_tag)::type;
    cfg.channels = channels;
    cfg.context = context;
    cfg.delays = delays;
    if (targets.size() > static_cast<std::size_t>(Core::max_targets))
      throw py::value_error("too many targets (" + std::to_string(targets.size()) + "; capacity " +
                            std::to_string(Core::max_targets) + ")");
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
  }
  throw py::value_error("unknown streaming method");
}

std::unique_ptr<Stream> make_anticipator(int channels, int context, int delays,
                                         const std::string& method, const std::vector<int>& targets,
                                         const std::string& dtype) {
  ta::StreamMethod m;
  try {
    m = ta::parse_stream_method(method);
  } catch (const ts::Failure& e) {
    throw py::value_error(e.what());
  }
  for (int t : targets)
    if (t < 0 || t >= channels)
      throw py::value_error("target " + std::to_string(t) + " outside 0.." +
                            std::to_string(channels - 1));
  if (dtype == "float64") return make_stream<double>(m, channels, context, delays, targets);
  if (dtype == "float32") return make_stream<float>(m, channels, context, delays, targets);
  throw py::value_error("dtype must be 'float32' or 'float64', not '" + dtype + "'");
}

// ---- logs -----------------------------------------------------------------------------------

py::dict read_log(const std::string& path) {
  const ts::AccelerometerLog log = ts::read_log(path);
  const auto n = static_cast<py::ssize_t>(log.samples());
  const auto c = static_cast<py::ssize_t>(log.accel.rows());
  Array<double> t(n), accel({n, c});
  std::copy(log.t_s.data(), log.t_s.data() + n, t.mutable_data());
  std::copy(log.accel.data(), log.accel.data() + log.accel.size(), accel.mutable_data());
  py::dict header;
  header["sites"] = log.header.sites;
  header["rate_hz"] = log.header.rate_hz;
  header["model"] = log.header.model;
  header["frame"] = log.header.frame;
  header["source"] = log.header.source;
  header["extra"] = log.header.extra;
  header["version"] = log.header.version;
  py::dict d;
  d["t_s"] = t;
  d["accel"] = accel;
  d["header"] = header;
  d["truncated"] = log.truncated;
  return d;
}

void write_log(const std::string& path, const Array<double>& t_s, const Array<double>& accel,
               const std::vector<std::string>& sites, double rate_hz, const std::string& model,
               const std::string& frame, const std::string& source,
               const std::vector<std::pair<std::string, std::string>>& extra, int precision) {
  if (t_s.ndim() != 1 || accel.ndim() != 2)
    throw py::value_error("t_s must be 1-D (frames,) and accel 2-D (frames, 3 x sites)");
  const auto n = t_s.shape(0);
  if (accel.shape(0) != n || accel.shape(1) != 3 * static_cast<py::ssize_t>(sites.size()))
    throw py::value_error("accel must be (frames, 3 x sites) = (" + std::to_string(n) + ", " +
                          std::to_string(3 * sites.size()) + ")");
  ts::AccelerometerLog log;
  log.header.sites = sites;
  log.header.rate_hz = rate_hz;
  log.header.model = model;
  log.header.frame = frame;
  log.header.source = source;
  log.header.extra = extra;
  log.t_s = Eigen::Map<const Eigen::VectorXd>(t_s.data(), n);
  log.accel = Eigen::Map<const Eigen::MatrixXd>(accel.data(), accel.shape(1), n);
  const auto s = static_cast<Eigen::Index>(sites.size());
  log.present.resize(s, n);
  // A site is present when its three values are finite; NaN marks a dropped sample.
  for (Eigen::Index k = 0; k < n; ++k)
    for (Eigen::Index i = 0; i < s; ++i)
      log.present(i, k) = log.accel.block(3 * i, k, 3, 1).allFinite();
  for (Eigen::Index k = 0; k < n; ++k)
    for (Eigen::Index i = 0; i < s; ++i)
      if (!log.present(i, k) && !log.accel.block(3 * i, k, 3, 1).array().isNaN().all())
        throw py::value_error("frame " + std::to_string(k) + ", site " + sites[i] +
                              ": a dropped sample is three NaN, not inf or a partial NaN");
  ts::LogWriterSettings o;
  o.precision = precision;
  ts::write_log(path, log, o);
}

// ---- the paper's protocol -------------------------------------------------------------------

py::list eval_h36m(const std::string& folder, int context, int delays,
                   const std::vector<int>& horizons, const std::string& method,
                   const std::string& sites, const std::string& signal,
                   const std::vector<std::string>& targets, int threads) {
  ta::EvalSettings o;
  o.context = context;
  o.delays = delays;
  o.horizons = horizons;
  o.method = ta::parse_method(method == "paper" ? "dmdd" : method);
  o.signal = ta::parse_signal(signal);
  o.sites = ts::site_names(ts::parse_site_set(sites));
  o.targets = targets;
  o.threads = threads;
  std::vector<ta::ActionResult> results;
  {
    py::gil_scoped_release release;  // the windows run on worker threads
    results = ta::evaluate(ta::h5_files_in(folder), o);
  }
  py::list rows;
  for (const auto& r : results) {
    py::dict d;
    d["action"] = r.action;
    d["windows"] = r.windows;
    for (std::size_t i = 0; i < horizons.size(); ++i)
      d[("h" + std::to_string(horizons[i])).c_str()] = r.errors[i];
    rows.append(d);
  }
  return rows;
}

}  // namespace

PYBIND11_MODULE(_takens, m) {
  m.doc() = "Takens: short-term anticipation of body motion by DMD with delays (C++ core)";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const ts::Failure& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
  m.attr("DEFAULT_METHOD") = ta::method_label(ta::ForecasterSettings{}.method);
  m.attr("MAX_CHANNELS") = kChannels;
  m.attr("MAX_CONTEXT") = kContext;
  m.attr("MAX_HORIZON") = kHorizon;
  m.def("forecast_batch", &forecast_batch, py::arg("window"), py::arg("horizon"), py::arg("delays"),
        py::arg("method"));
  py::class_<Stream>(m, "Stream")
      .def("push", &Stream::push, py::arg("frame"))
      .def_property_readonly("ready", &Stream::ready)
      .def("forecast", &Stream::forecast, py::arg("horizon"))
      .def_property_readonly("stats", &Stream::stats)
      .def("reset", &Stream::reset)
      .def_property_readonly("channels", &Stream::channels)
      .def_property_readonly("targets", &Stream::targets);
  m.def("make_anticipator", &make_anticipator, py::arg("channels"), py::arg("context"),
        py::arg("delays"), py::arg("method"), py::arg("targets"), py::arg("dtype"));
  m.def("read_log", &read_log, py::arg("path"));
  m.def("write_log", &write_log, py::arg("path"), py::arg("t_s"), py::arg("accel"),
        py::arg("sites"), py::arg("rate_hz"), py::arg("model"), py::arg("frame"), py::arg("source"),
        py::arg("extra"), py::arg("precision"));
  m.def("eval_h36m", &eval_h36m, py::arg("folder"), py::arg("context"), py::arg("delays"),
        py::arg("horizons"), py::arg("method"), py::arg("sites"), py::arg("signal"),
        py::arg("targets"), py::arg("threads"));
}
