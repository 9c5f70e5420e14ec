// SPDX-License-Identifier: Apache-2.0
// takens anticipate: live devices through a streaming anticipator, forecasts as they are made.
//
// The session's assembled frames go through app::StreamRunner (takens/app/stream_runner.hpp),
// the loop `takens replay` runs on logs: the context sites mapped to channels, the fixed-memory
// core of the method chosen (forecaster.hpp: the adaptive DMDd by default, the paper's with
// --method paper, a trained prior gated with the adaptive DMDd and holding with --prior) fed
// frame by frame; once it holds `context` frames, every frame gives a
// forecast `horizon` frames ahead of the target sites, scored `horizon` frames later against
// zero-order hold and constant velocity as replay scores it. One or two frames with a context
// site missing (or skipped) are bridged, the missing values held over (counted, flagged
// "bridged", never scored as measured); a longer gap restarts the window, said with its cause
// to the page and over OSC. The latency is measured
// from the arrival of the sample that completed the frame (the last one the frame waited for) to
// the forecast being ready; the frame age is from the frame's time (its samples' time on the host
// clock) to the same moment. Every forecast goes to ForecastSinks::on_forecast (stdout, checked: a
// failed write is an error, a closed pipe ends the command); another sink is one more call there.
#include "commands.hpp"
#include "live.hpp"

#include "takens/app/prior.hpp"
#include "takens/app/stream_runner.hpp"
#include "takens/defaults.hpp"
#include "takens/sim/motion.hpp"
#include "takens/sinks/live_outputs.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>

namespace takens::cli {
namespace {

using HostGate = app::HostGatedCore;

// One or two incomplete frames (a late sample) are bridged rather than restarting the window.
constexpr int kBridgeFrames = 2;

// A refit every frame is the default; every hour at 100 Hz the rarest that means anything.
constexpr int kMaxRefitFrames = 360000;

struct AnticipateArgs {
  std::vector<std::string> specs;
  std::string config = "M5F5";
  int horizon = 20;
  int context = takens::defaults::kContext;
  int delays = takens::defaults::kDelays;
  int refit = 1;
  bool clamp = takens::defaults::kPaperClampStream;
  std::string method = "adaptive";
  std::string prior;  // a prior file (takens train): method prior
  std::string output = "csv";
  double rate_hz = 100;
  double seconds = 0;
  double max_latency_s = 0.1;
  bool configure = false;
  std::string serve, osc;  // HOST:PORT of the live view and of the OSC receiver
};

std::string hz(double rate_hz) {
  char b[64];
  std::snprintf(b, sizeof b, "%g Hz", rate_hz);
  return b;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// One forecast as it is made: what every sink of anticipate receives.
struct LiveForecast {
  double t_s = 0, forecast_t_s = 0;  // the frame's time, and the time forecast
  double latency_us = 0, frame_age_us = 0;
  bool held = false;                   // the core held the last frame (no fit yet, or guarded)
  bool bridged = false;                // made at a bridged frame (a value held over)
  const double* accel_mps2 = nullptr;  // 3 per target site, at forecast_t_s
  const double* trust = nullptr;       // method prior: the gate's 3 shares over every site
};

// The sinks of the forecasts: stdout (CSV, or a terminal line four times a second). Every
// forecast goes through on_forecast(); false means the output was closed and anticipate ends.
class ForecastSinks {
 public:
  ForecastSinks(const std::vector<std::string>& target_sites, bool csv)
      : sites_(target_sites), csv_(csv) {}
  bool start() {
    if (!csv_) return true;
    std::printf("t_s,forecast_t_s,latency_us,frame_age_us,status");
    static const char* axes[] = {"ax", "ay", "az"};
    for (const auto& t : sites_)
      for (const char* ax : axes) std::printf(",%s_%s", t.c_str(), ax);
    std::printf("\n");
    return live::stdout_ok();
  }
  bool on_forecast(const LiveForecast& f, std::uint64_t now_us) {
    const double* v = f.accel_mps2;
    if (csv_) {
      std::printf("%.4f,%.4f,%.0f,%.0f,%s", f.t_s, f.forecast_t_s, f.latency_us, f.frame_age_us,
                  f.held      ? "hold"
                  : f.bridged ? "bridged"
                              : "ok");
      for (std::size_t k = 0; k < 3 * sites_.size(); ++k) std::printf(",%.6g", v[k]);
      std::printf("\n");
      return live::stdout_ok();
    }
    if (now_us < next_line_us_) return true;
    next_line_us_ = now_us + 250000;
    std::printf("t %8.2f s  +%.2f s:", f.t_s, f.forecast_t_s - f.t_s);
    for (std::size_t s = 0; s < sites_.size(); ++s)
      std::printf("  %s (%6.2f %6.2f %6.2f)", sites_[s].c_str(), v[3 * s], v[3 * s + 1],
                  v[3 * s + 2]);
    std::printf("  m/s^2, latency %.2f ms%s", f.latency_us * 1e-3, f.held ? " (hold)" : "");
    if (f.trust != nullptr)
      std::printf(", trusting prior %.0f%% adaptive %.0f%% hold %.0f%%", 100 * f.trust[0],
                  100 * f.trust[1], 100 * f.trust[2]);
    std::printf("\n");
    return live::stdout_ok();
  }

 private:
  const std::vector<std::string>& sites_;
  bool csv_;
  std::uint64_t next_line_us_ = 0;
};

}  // namespace

void add_anticipate_command(CLI::App& app) {
  auto a = std::make_shared<AnticipateArgs>();
  CLI::App* cmd =
      app.add_subcommand("anticipate", "Forecast live accelerometers with the streaming DMDd");
  cmd->add_option("SPEC", a->specs,
                  "devices, PROTOCOL:PATH[@BAUD][=SITE]; without =SITE the config's context sites "
                  "are given in order")
      ->required();
  cmd->add_option("--config", a->config, "M<n>F<k>: context and forecast site sets")
      ->capture_default_str();
  cmd->add_option("--horizon", a->horizon, "frames ahead")
      ->check(number_in(1, app::kHostMaxHorizon, "frames"))
      ->capture_default_str();
  cmd->add_option("--context", a->context, "frames the model sees")
      ->check(number_in(3, app::kHostMaxContext, "frames"))
      ->capture_default_str();
  cmd->add_option("--delays", a->delays, "delays d")
      ->check(number_in(0, app::kHostMaxContext, "delays"))
      ->capture_default_str();
  cmd->add_option("--refit", a->refit, "frames between refits")
      ->check(number_in(1, kMaxRefitFrames, "frames"))
      ->capture_default_str();
  cmd->add_option("--method", a->method,
                  "adaptive (the default: the robust DMDd clipped to the context's range and "
                  "held in proportion to stillness), robust (differences, forward-backward ridge, "
                  "clamp, bag of three embeddings) or paper (DMDd as published)")
      ->check(CLI::IsMember({"adaptive", "default", "robust", "paper", "dmdd", "prior"}))
      ->capture_default_str();
  cmd->add_option("--prior", a->prior,
                  "a prior (takens train) for the context sites and --rate: method prior (the "
                  "prior gated with the adaptive DMDd and holding; the page and OSC show which "
                  "it trusts)");
  // A callback, not a negated bool flag: CLI11 would print the bool's default as "{false}".
  cmd->add_flag_callback(
      "--no-clamp", [a] { a->clamp = false; },
      "--method paper: keep unstable eigenvalues (as the paper does)");
  cmd->add_option("--output", a->output, "csv (one line per forecast) or terminal")
      ->check(CLI::IsMember({"csv", "terminal"}))
      ->capture_default_str();
  cmd->add_option("--rate", a->rate_hz, "frames per second")
      ->check(number_in(0, drivers::kMaxRateHz, "Hz", true))
      ->capture_default_str();
  cmd->add_option("--seconds", a->seconds, "stop after this long (0: at Ctrl-C)")
      ->check(number_in(0, kMaxRunSeconds, "seconds"));
  cmd->add_option("--max-latency", a->max_latency_s, "seconds a frame waits for a late sensor")
      ->check(number_in(0, live::kMaxLatencyS, "seconds"))
      ->capture_default_str();
  cmd->add_flag("--configure", a->configure, "configure the devices at every connection");
  cmd->add_option("--serve", a->serve, "HOST:PORT: the live view in a browser (127.0.0.1:8080)");
  cmd->add_option("--osc", a->osc, "HOST:PORT: each forecast as OSC messages over UDP");
  cmd->callback([a, cmd] {
    install_stop_signals();
    // Every option is checked before a device is opened (usage errors).
    if (!a->prior.empty() && cmd->count("--method") == 0) a->method = "prior";
    detail("method: " + a->method + ", config: " + a->config + ", context_frames: " +
           std::to_string(a->context) + ", delays: " + std::to_string(a->delays) +
           ", horizon_frames: " + std::to_string(a->horizon) + ", refit_frames: " +
           std::to_string(a->refit) + (a->prior.empty() ? "" : ", prior: " + a->prior));
    const app::StreamMethod method = app::parse_stream_method(a->method);
    if (method == app::StreamMethod::kPrior && a->prior.empty())
      throw UsageError("--method prior needs --prior FILE (takens train)");
    if (method != app::StreamMethod::kPrior && !a->prior.empty())
      throw UsageError("--prior is the prior of --method prior, not of --method " + a->method);
    if (!a->clamp && method != app::StreamMethod::kPaper)
      throw UsageError("--no-clamp applies to --method paper (the robust method always clamps)");
    const app::SiteSelection config =
        usage_checked("--config", [&] { return app::parse_site_config(a->config); });
    if (const std::string p = app::stream_window_problem(a->context, a->delays); !p.empty())
      throw UsageError(p);
    // The prior is read and matched to the stream (the context sites in order, --rate, the
    // horizon) before a device is opened: a prior for another stream is a usage error.
    std::optional<app::Prior> prior;
    if (!a->prior.empty()) {
      prior = app::read_prior(a->prior);
      app::PriorLayout stream = prior->layout;
      stream.sites = config.sites;
      stream.rate_hz = a->rate_hz;
      stream.signal = "acceleration";
      stream.units = "m/s^2";
      std::string why = prior->layout.mismatch(stream);
      if (why.empty() && a->rate_hz != prior->layout.rate_hz)
        why = "it was trained at " + hz(prior->layout.rate_hz) + ", --rate is " + hz(a->rate_hz);
      if (!why.empty()) throw UsageError("--prior " + a->prior + " does not fit: " + why);
      if (a->horizon > prior->layout.horizon)
        throw UsageError("--horizon " + std::to_string(a->horizon) +
                         " frames is beyond the prior's " + std::to_string(prior->layout.horizon) +
                         " (train it with a longer --horizon)");
    }

    const auto specs = live::parse_specs(a->specs);
    const auto session = live::open_session(specs, a->rate_hz, a->max_latency_s, a->configure);
    const auto names = session->site_names([&](std::size_t i) {
      return i < config.sites.size() ? config.sites[i] : "Sensor" + std::to_string(i + 1);
    });
    if (const std::string site = app::ChannelMap::missing(names, config.sites); !site.empty())
      throw sim::Failure("--config " + a->config + ": no device for site " + site +
                         " (give SPEC=" + site + ")");
    const app::ChannelMap map(names, config.sites, "the devices");
    app::ForecasterSettings cc;
    cc.method = method;
    cc.channels = map.channels();
    cc.context = a->context;
    cc.delays = a->delays;
    cc.refit_period = a->refit;
    cc.clamp_unstable = a->clamp;
    cc.runaway_factor = takens::defaults::kRunawayFactor;  // a live forecast never runs away
    if (prior) {
      cc.prior = prior->view();
      cc.gate_horizon = a->horizon;
    }
    app::StreamRunner::Settings rs;
    rs.sites = static_cast<int>(config.sites.size());
    rs.context = a->context;
    rs.targets_only = true;  // the core forecasts the target channels only
    rs.bridge_frames = kBridgeFrames;
    for (const auto& t : config.targets) {
      const auto site = std::find(config.sites.begin(), config.sites.end(), t);
      rs.targets.push_back(static_cast<int>(site - config.sites.begin()));
      for (int ax = 0; ax < 3; ++ax) cc.targets.push_back(3 * rs.targets.back() + ax);
    }
    std::vector<std::unique_ptr<Forecaster>> cores;
    cores.push_back(app::make_host_forecaster(cc));
    app::Scorer scorer({app::method_label(method)}, config.targets, {a->horizon});
    app::StreamRunner runner(rs, std::move(cores), scorer);
    const std::string label =
        method == app::StreamMethod::kPaper ? "DMDd" : app::method_title(method);
    sinks::LiveOutputs outputs(a->serve, a->osc, config.targets, label, [&session] {
      sinks::DevicesEvent e;
      for (const auto& d : session->devices())
        e.devices.push_back({d->spec().text, d->counters().connected, d->counters().disconnects,
                             d->counters().reconnects});
      return e;
    });
    // Method prior: which expert the gate trusts, at the horizon forecast (a scored horizon of
    // the gate, as gate_horizon is), per target site and over all of them.
    static_assert(HostGate::kExperts == 3, "the experts' names, in the gate's order");
    const std::vector<std::string> experts = {"prior", "adaptive", "hold"};
    std::vector<double> trust;
    const HostGate* gate = app::host_gate(runner.method(0));
    int gate_k = -1;
    if (gate != nullptr) {
      for (int k = 0; k < gate->scored_horizons(); ++k)
        if (gate->scored_horizon(k) == a->horizon) gate_k = k;
      if (gate_k < 0)
        throw sim::Failure("the gate scores no forecast " + std::to_string(a->horizon) +
                           " frames ahead");
      trust.resize(experts.size() * (config.targets.size() + 1));
      outputs.set_gate(experts, a->horizon);
    }
    const double channels = 3.0 * static_cast<double>(config.targets.size());
    std::vector<double> frame(static_cast<std::size_t>(map.channels()));
    const double period_s = static_cast<double>(session->period_us()) * 1e-6;
    ForecastSinks sinks(config.targets, a->output == "csv");
    bool output_closed = !sinks.start();
    std::vector<double> latencies, ages;
    std::uint64_t next_index = 0;
    const std::uint64_t start = drivers::host_now_us();
    // The frames' host times (steady clock) on the wall clock, for OSC's timetags.
    const double wall_minus_host_s =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count() -
        static_cast<double>(start) * 1e-6;
    // Which source site each context site reads (a restart names the one missing).
    std::vector<std::size_t> source_of;
    for (const auto& site : config.sites)
      source_of.push_back(
          static_cast<std::size_t>(std::find(names.begin(), names.end(), site) - names.begin()));
    // A restart is said once, at the first frame of its gap, with its cause.
    bool in_gap = false;
    auto push = [&](const double* x, bool whole, double t_s, std::uint64_t index,
                    const std::string& cause) {
      const std::int64_t gaps = runner.gaps();
      const app::OriginForecast* made =
          runner.push(x, whole, t_s, static_cast<std::int64_t>(index));
      const bool gap = runner.gaps() > gaps;
      if (gap && !in_gap) outputs.status(sinks::StatusEvent{"restart", cause, t_s});
      in_gap = gap;
      return made;
    };
    session->run(
        [&](const drivers::Frame& fr, std::uint64_t arrival_us) {
          const double t = static_cast<double>(fr.index) * period_s;
          // A frame index skipped is a gap, as a missing sample is: one or two are bridged.
          if (fr.index > next_index && next_index > 0) {
            const std::string cause = std::to_string(fr.index - next_index) + " frames skipped";
            for (std::uint64_t k = next_index; k < fr.index && k < next_index + 3; ++k)
              push(nullptr, false, static_cast<double>(k) * period_s, k, cause);
          }
          next_index = fr.index + 1;
          const bool whole = map.gather(
              [&](std::size_t s) { return fr.present[s]; },
              [&](std::size_t s) -> const std::array<double, 3>& { return fr.accel_mps2[s]; },
              frame.data());
          std::string missing;
          for (std::size_t i = 0; i < source_of.size(); ++i)
            if (!fr.present[source_of[i]]) {
              if (missing.empty()) missing = config.sites[i];
              for (std::size_t ax = 0; ax < 3; ++ax)
                frame[3 * i + ax] = std::numeric_limits<double>::quiet_NaN();  // bridged: held
            }
          const app::OriginForecast* f =
              push(frame.data(), whole, t, fr.index,
                   missing.empty() ? "a value not finite" : "a sample of " + missing + " missing");
          if (f == nullptr) return;
          const std::uint64_t done = drivers::host_now_us();
          const double latency = static_cast<double>(done - std::min(arrival_us, done));
          const double age = static_cast<double>(static_cast<std::int64_t>(done) -
                                                 static_cast<std::int64_t>(fr.time_us));
          latencies.push_back(latency);
          ages.push_back(age);
          const double* forecast = f->forecasts[0].col(a->horizon - 1).data();
          const double* measured = f->forecasts[1].col(a->horizon - 1).data();  // held
          if (gate != nullptr) {
            const int sites = static_cast<int>(config.targets.size());
            for (int s = 0; s <= sites; ++s)
              for (int e = 0; e < HostGate::kExperts; ++e)
                trust[static_cast<std::size_t>(HostGate::kExperts * s + e)] =
                    s < sites ? gate->trust(e, gate_k, 3 * s, 3) : gate->trust(e, gate_k);
          }
          const std::int64_t n = scorer.scored();
          const double se = n > 0 ? static_cast<double>(n) * channels : 0.0;
          sinks::ForecastInput out;
          out.frame = static_cast<std::int64_t>(fr.index);
          out.t_s = t;
          out.forecast_t_s = t + a->horizon * period_s;
          out.wall_time_s = static_cast<double>(fr.time_us) * 1e-6 + wall_minus_host_s;
          out.age_us = age;
          out.latency_us = latency;
          out.forecast_mps2 = forecast;
          out.measured_mps2 = measured;
          out.se_model = n > 0 ? scorer.mean(0, config.targets.size(), 0) * se : 0.0;
          out.se_hold = n > 0 ? scorer.mean(1, config.targets.size(), 0) * se : 0.0;
          out.scored = static_cast<std::uint64_t>(n);
          out.held = f->held[0] != 0;
          out.bridged = f->bridged;
          out.trust = gate != nullptr ? trust.data() : nullptr;
          outputs.forecast(out);
          LiveForecast lf;
          lf.t_s = t;
          lf.forecast_t_s = t + a->horizon * period_s;
          lf.latency_us = latency;
          lf.frame_age_us = age;
          lf.held = f->held[0] != 0;
          lf.bridged = f->bridged;
          lf.accel_mps2 = forecast;
          if (gate != nullptr) lf.trust = trust.data() + 3 * config.targets.size();
          if (!sinks.on_forecast(lf, done)) output_closed = true;
        },
        [&] {
          return output_closed || stop_requested() ||
                 (a->seconds > 0 &&
                  static_cast<double>(drivers::host_now_us() - start) >= a->seconds * 1e6);
        },
        {});
    const std::size_t all = config.targets.size();
    if (quiet()) return;
    if (scorer.scored() > 0)
      std::fprintf(stderr,
                   "takens: live score over %lld forecasts %d frames ahead, mean squared error "
                   "per channel over the %d frames, (m/s^2)^2: %s %.4g, zero-order hold %.4g, "
                   "constant velocity %.4g (medians %.4g, %.4g, %.4g)\n",
                   static_cast<long long>(scorer.scored()), a->horizon, a->horizon, label.c_str(),
                   scorer.mean(0, all, 0), scorer.mean(1, all, 0), scorer.mean(2, all, 0),
                   scorer.median(0, all, 0), scorer.median(1, all, 0), scorer.median(2, all, 0));
    if (gate != nullptr && !latencies.empty()) {
      const std::size_t all3 = 3 * all;
      std::fprintf(stderr,
                   "takens: the gate's shares at the end, %d frames ahead, over every site: "
                   "prior %.3f, adaptive %.3f, hold %.3f\n",
                   a->horizon, trust[all3], trust[all3 + 1], trust[all3 + 2]);
    }
    std::fprintf(stderr,
                 "takens: %zu forecasts (%llu held the last frame), %llu frames bridged (one or "
                 "two missing held over, never scored), %llu window restarts for missing "
                 "samples, %llu refits; latency from sample arrival to forecast: median "
                 "%.0f us, 99th percentile %.0f us, max %.0f us; frame age at forecast: median "
                 "%.0f us; %llu checksum errors, %llu reconnects\n",
                 latencies.size(), static_cast<unsigned long long>(runner.failed_fits()),
                 static_cast<unsigned long long>(runner.bridged()),
                 static_cast<unsigned long long>(runner.gaps()),
                 static_cast<unsigned long long>(runner.refits()), percentile(latencies, 0.5),
                 percentile(latencies, 0.99),
                 latencies.empty() ? 0.0 : *std::max_element(latencies.begin(), latencies.end()),
                 percentile(ages, 0.5), static_cast<unsigned long long>(session->checksum_errors()),
                 static_cast<unsigned long long>(session->reconnects()));
  });
}

}  // namespace takens::cli
