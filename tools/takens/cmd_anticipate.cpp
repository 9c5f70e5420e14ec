// takens anticipate: live devices through a streaming anticipator, forecasts as they are made.
//
// Each frame of the context sites goes into the fixed-memory core of the method chosen
// (takens/app/forecaster.hpp: the adaptive DMDd by default, adaptive_anticipator.hpp; the paper's
// with --method paper, anticipator.hpp);
// once it holds `context` frames, every frame gives a forecast `horizon` frames ahead of the
// target sites. A frame with a context site missing restarts the window (as `takens replay`
// does: nothing is filled in). The latency is measured from the arrival of the sample that
// completed the frame (the last one the frame waited for) to the forecast being ready; the
// frame age is from the frame's time (its samples' time on the host clock) to the same moment.
// Every forecast goes to ForecastSinks::on_forecast (stdout, checked: a failed write is an
// error, a closed pipe ends the command); another sink is one more call there.
#include "commands.hpp"
#include "live.hpp"

#include "takens/app/forecaster.hpp"
#include "takens/sim/motion.hpp"
#include "takens/sinks/live_outputs.hpp"

#include <algorithm>
#include <cstdio>
#include <deque>
#include <memory>

namespace takens::cli {
namespace {

// Capacities: the frame assembler's 32 sensors (M17F17 uses 51 of the 96 channels), windows up
// to 1000 frames with up to 100 delay vectors (the robust core's largest model: 150), forecasts
// up to 500 frames ahead (about 1.9 MB for the paper's core, 3 MB for the robust one, allocated
// once).
constexpr int kMaxSensors = static_cast<int>(drivers::kMaxSensors);
constexpr int kMaxHorizon = 500;
std::unique_ptr<app::Forecaster> make_core(const app::ForecasterSettings& s) {
  return app::make_forecaster<3 * kMaxSensors, 1000, 100, kMaxHorizon>(s);
}

struct AnticipateArgs {
  std::vector<std::string> specs;
  std::string config = "M5F5";
  int horizon = 20;
  int context = 100;
  int delays = 80;
  int refit = 1;
  bool clamp = true;
  std::string method = "adaptive";
  std::string output = "csv";
  double rate_hz = 100;
  double seconds = 0;
  double max_latency_s = 0.1;
  bool configure = false;
  std::string serve, osc;  // HOST:PORT of the live view and of the OSC receiver
};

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
  const double* accel_mps2 = nullptr;  // 3 per target site, at forecast_t_s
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
                  f.held ? "hold" : "ok");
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
    std::printf("  m/s^2, latency %.2f ms%s\n", f.latency_us * 1e-3, f.held ? " (hold)" : "");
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
  cmd->add_option("--horizon", a->horizon, "frames ahead")->capture_default_str();
  cmd->add_option("--context", a->context, "frames the model sees")->capture_default_str();
  cmd->add_option("--delays", a->delays, "delays d")->capture_default_str();
  cmd->add_option("--refit", a->refit, "frames between refits")->capture_default_str();
  cmd->add_option("--method", a->method,
                  "adaptive (the default: the robust DMDd clipped to the context's range and "
                  "held in proportion to stillness), robust (differences, forward-backward ridge, "
                  "clamp, bag of three embeddings) or paper (DMDd as published)")
      ->check(CLI::IsMember({"adaptive", "default", "robust", "paper", "dmdd"}))
      ->capture_default_str();
  cmd->add_flag("!--no-clamp", a->clamp,
                "--method paper: keep unstable eigenvalues (as the paper does)");
  cmd->add_option("--output", a->output, "csv (one line per forecast) or terminal")
      ->check(CLI::IsMember({"csv", "terminal"}))
      ->capture_default_str();
  cmd->add_option("--rate", a->rate_hz, "frames per second")->capture_default_str();
  cmd->add_option("--seconds", a->seconds, "stop after this long (0: at Ctrl-C)");
  cmd->add_option("--max-latency", a->max_latency_s, "seconds a frame waits for a late sensor")
      ->capture_default_str();
  cmd->add_flag("--configure", a->configure, "configure the devices at every connection");
  cmd->add_option("--serve", a->serve, "HOST:PORT: the live view in a browser (127.0.0.1:8080)");
  cmd->add_option("--osc", a->osc, "HOST:PORT: each forecast as OSC messages over UDP");
  cmd->callback([a] {
    live::install_stop_signals();
    if (!a->clamp && app::parse_stream_method(a->method) != app::StreamMethod::kPaper)
      throw sim::Failure("--no-clamp applies to --method paper (the robust method always clamps)");
    const auto f = a->config.find_first_of("Ff");
    if (a->config.size() < 4 || (a->config[0] != 'M' && a->config[0] != 'm') ||
        f == std::string::npos)
      throw sim::Failure("--config '" + a->config + "': expected M<n>F<k>, e.g. M5F5 or M5F1");
    const auto context_sites = sim::site_names(sim::parse_site_set(a->config.substr(0, f)));
    const auto target_sites = sim::site_names(sim::parse_site_set("M" + a->config.substr(f + 1)));

    const auto session = live::open_session(a->specs, a->rate_hz, a->max_latency_s, a->configure);
    const auto names = session->site_names([&](std::size_t i) {
      return i < context_sites.size() ? context_sites[i] : "Sensor" + std::to_string(i + 1);
    });
    // Context channel c reads sensor sensor_of[c / 3], axis c % 3.
    std::vector<std::size_t> sensor_of;
    for (const auto& site : context_sites) {
      auto it = std::find(names.begin(), names.end(), site);
      if (it == names.end())
        throw sim::Failure("--config " + a->config + ": no device for site " + site +
                         " (give SPEC=" + site + ")");
      sensor_of.push_back(static_cast<std::size_t>(it - names.begin()));
    }
    app::ForecasterSettings cc;
    cc.method = app::parse_stream_method(a->method);
    cc.channels = 3 * static_cast<int>(context_sites.size());
    cc.context = a->context;
    cc.delays = a->delays;
    cc.refit_period = a->refit;
    cc.clamp_unstable = a->clamp;
    cc.runaway_factor = 1000;  // a live forecast is never allowed to run away
    for (const auto& t : target_sites) {
      auto it = std::find(context_sites.begin(), context_sites.end(), t);
      if (it == context_sites.end())
        throw sim::Failure("--config " + a->config +
                         ": forecast sites must be among the context sites");
      const int base = 3 * static_cast<int>(it - context_sites.begin());
      for (int ax = 0; ax < 3; ++ax) cc.targets.push_back(base + ax);
    }
    if (a->horizon < 1 || a->horizon > kMaxHorizon)
      throw sim::Failure("--horizon: 1 to " + std::to_string(kMaxHorizon));
    const std::unique_ptr<app::Forecaster> core = make_core(cc);
    const std::string label =
        cc.method == app::StreamMethod::kPaper ? "DMDd" : app::method_title(cc.method);
    sinks::LiveOutputs outputs(a->serve, a->osc, target_sites, label, [&session] {
      sinks::DevicesEvent e;
      for (const auto& d : session->devices())
        e.devices.push_back({d->spec().text, d->counters().connected, d->counters().disconnects,
                             d->counters().reconnects});
      return e;
    });
    const int T = static_cast<int>(cc.targets.size());
    std::vector<double> frame(static_cast<std::size_t>(cc.channels));
    std::vector<double> out(static_cast<std::size_t>(T * a->horizon));
    const double period_s = static_cast<double>(session->period_us()) * 1e-6;
    ForecastSinks sinks(target_sites, a->output == "csv");
    bool output_closed = !sinks.start();
    std::vector<double> latencies, ages;
    // Live score: each forecast against the frame it forecast, when that frame comes (and the
    // window did not restart in between), with zero-order hold alongside.
    struct Pending {
      std::uint64_t index;
      std::vector<double> forecast, hold;
    };
    std::deque<Pending> pending;
    double se_dmdd = 0, se_hold = 0;
    std::uint64_t scored = 0;
    std::uint64_t gaps = 0, held = 0, refits = 0;
    const std::uint64_t start = drivers::host_now_us();
    session->run(
        [&](const drivers::Frame& fr, std::uint64_t arrival_us) {
          for (std::size_t c = 0; c < frame.size(); ++c) {
            const std::size_t s = sensor_of[c / 3];
            if (!fr.present[s]) {
              refits += core->refits();
              core->reset();
              pending.clear();
              ++gaps;
              return;
            }
            frame[c] = fr.accel_mps2[s][c % 3];
          }
          while (!pending.empty() &&
                 pending.front().index + static_cast<std::uint64_t>(a->horizon) <= fr.index) {
            const Pending& p = pending.front();
            if (p.index + static_cast<std::uint64_t>(a->horizon) == fr.index) {
              for (int k = 0; k < T; ++k) {
                const double truth =
                    frame[static_cast<std::size_t>(cc.targets[static_cast<std::size_t>(k)])];
                se_dmdd += (p.forecast[static_cast<std::size_t>(k)] - truth) *
                           (p.forecast[static_cast<std::size_t>(k)] - truth);
                se_hold += (p.hold[static_cast<std::size_t>(k)] - truth) *
                           (p.hold[static_cast<std::size_t>(k)] - truth);
              }
              ++scored;
            }
            pending.pop_front();
          }
          if (core->push(frame.data()) != Status::kOk) return;
          const Status st = core->forecast(a->horizon, out.data());
          const std::uint64_t done = drivers::host_now_us();
          held += st == Status::kOk ? 0 : 1;
          const double latency = static_cast<double>(done - std::min(arrival_us, done));
          const double age = static_cast<double>(static_cast<std::int64_t>(done) -
                                                 static_cast<std::int64_t>(fr.time_us));
          latencies.push_back(latency);
          ages.push_back(age);
          const double t = static_cast<double>(fr.index) * period_s;
          const double* last = &out[static_cast<std::size_t>((a->horizon - 1) * T)];
          Pending pf{fr.index, std::vector<double>(last, last + T),
                     std::vector<double>(static_cast<std::size_t>(T))};
          for (int k = 0; k < T; ++k)
            pf.hold[static_cast<std::size_t>(k)] =
                frame[static_cast<std::size_t>(cc.targets[static_cast<std::size_t>(k)])];
          pending.push_back(std::move(pf));
          outputs.forecast(t, t + a->horizon * period_s, last, pending.back().hold.data(), se_dmdd,
                           se_hold, scored, latency, st != Status::kOk);
          LiveForecast lf;
          lf.t_s = t;
          lf.forecast_t_s = t + a->horizon * period_s;
          lf.latency_us = latency;
          lf.frame_age_us = age;
          lf.held = st != Status::kOk;
          lf.accel_mps2 = last;
          if (!sinks.on_forecast(lf, done)) output_closed = true;
        },
        [&] {
          return output_closed || live::stop_requested() ||
                 (a->seconds > 0 &&
                  static_cast<double>(drivers::host_now_us() - start) >= a->seconds * 1e6);
        },
        {});
    if (scored > 0) {
      const double n = static_cast<double>(scored) * static_cast<double>(T);
      std::fprintf(stderr,
                   "takens: live score over %llu forecasts %d frames ahead, mean squared error "
                   "per channel, (m/s^2)^2: %s %.4g, zero-order hold %.4g\n",
                   static_cast<unsigned long long>(scored), a->horizon, label.c_str(), se_dmdd / n,
                   se_hold / n);
    }
    std::fprintf(stderr,
                 "takens: %zu forecasts (%llu held the last frame), %llu window restarts for "
                 "missing samples, %llu refits; latency from sample arrival to forecast: median "
                 "%.0f us, 99th percentile %.0f us, max %.0f us; frame age at forecast: median "
                 "%.0f us; %llu checksum errors, %llu reconnects\n",
                 latencies.size(), static_cast<unsigned long long>(held),
                 static_cast<unsigned long long>(gaps),
                 static_cast<unsigned long long>(refits + core->refits()),
                 percentile(latencies, 0.5), percentile(latencies, 0.99),
                 latencies.empty() ? 0.0 : *std::max_element(latencies.begin(), latencies.end()),
                 percentile(ages, 0.5), static_cast<unsigned long long>(session->checksum_errors()),
                 static_cast<unsigned long long>(session->reconnects()));
  });
}

}  // namespace takens::cli
