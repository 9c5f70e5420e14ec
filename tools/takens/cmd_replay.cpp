// SPDX-License-Identifier: Apache-2.0
// takens replay: logs streamed through the anticipator, scored against what they hold next.
#include "commands.hpp"
#include "sites.hpp"

#include "output.hpp"

#include "takens/app/prior.hpp"
#include "takens/app/replay.hpp"
#include "takens/defaults.hpp"
#include "takens/sim/output_file.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>

namespace takens::cli {
namespace {

// --stride: origins this far apart are hours apart at any rate a log has.
constexpr double kMaxStrideFrames = 1e9;
// --plot's window when none is given: at 100 Hz 500 forecasts over the picture's 1300 pixels,
// two to three pixels a frame, so that each stride of a gait (about 1 s) keeps its shape. The
// whole of a 25 s walk at a pixel a frame or less is a solid block; decimating it would drop
// the heel strikes (20 to 50 ms peaks) that the forecasts are to be judged on.
constexpr double kDefaultPlotWindowS = 5.0;
// --plot-from, --plot-to: a month of log.
constexpr double kMaxPlotTimeS = 30 * 86400.0;

struct ReplayArgs {
  std::vector<std::string> logs;
  std::string config;
  std::string sites;
  std::string targets;
  int context = takens::defaults::kContext;
  int delays = takens::defaults::kDelays;
  std::string horizons = "5,10,20";
  int stride = 1;
  bool realtime = false;
  std::string predictions;
  std::string plot;
  std::string plot_site;
  int plot_horizon = 0;                     // 0: the longest of --horizons
  double plot_from_s = -1, plot_to_s = -1;  // -1: not given
  std::string format = "table";
  std::string method = "adaptive";
  std::string prior;
};

std::string fmt(double v) {
  std::ostringstream s;
  s << std::setprecision(6) << v;
  return s.str();
}

// What replay's results hold, for their metadata; `r` as on_start gives it (sites, targets,
// methods, rate).
OutputMeta replay_meta(const ReplayArgs& a, const app::ReplaySettings& o,
                       const app::ReplayResult& r) {
  OutputMeta m;
  m.command = "replay";
  m.inputs = a.logs;
  m.rate_hz = r.rate_hz;
  m.horizons_frames = o.horizons;
  m.units = "(m/s^2)^2";
  m.error =
      "squared error of the forecast accelerations, averaged over the site's channels (three "
      "per site; site all: every target channel) and the N frames ahead (N: horizons_frames); "
      "mean and median over forecast origins; worst_vs_zero: the largest ratio over origins of "
      "the method's error to zero-order hold's (a ratio, no unit)";
  m.settings = {
      {"methods", r.methods},
      {"context_frames", o.context},
      {"delays", o.delays},
      {"stride_frames", o.stride},
      {"sites", r.sites},
      {"targets", r.targets},
      {"prior", a.prior.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(a.prior)},
      {"realtime", o.realtime}};
  return m;
}

// The run's own counts, after the settings.
nlohmann::ordered_json replay_summary(const app::ReplayResult& r) {
  return {{"frames", r.frames},
          {"origins_scored", r.origins_scored},
          {"origins_dropped_future", r.origins_dropped_future},
          {"gaps", r.gaps},
          {"failed_fits", r.failed_fits}};
}

void print(const app::ReplayResult& r, const std::vector<int>& horizons, const std::string& format,
           double rate_hz, const OutputMeta& meta) {
  if (format == "csv") {
    write_csv_metadata(std::cout, meta, replay_summary(r));
    std::cout << "method,site,origins";
    for (int h : horizons) std::cout << ",mean_h" << h;
    for (int h : horizons) std::cout << ",median_h" << h;
    for (int h : horizons) std::cout << ",worst_vs_zero_h" << h;
    std::cout << "\n";
    for (const auto& row : r.rows) {
      std::cout << csv_field(row.method) << "," << csv_field(row.site) << "," << row.origins;
      for (double v : row.mean) std::cout << "," << fmt(v);
      for (double v : row.median) std::cout << "," << fmt(v);
      for (double v : row.worst_vs_zero) std::cout << "," << fmt(v);
      std::cout << "\n";
    }
    return;
  }
  if (format == "json") {
    nlohmann::ordered_json rows = nlohmann::ordered_json::array();
    for (const auto& row : r.rows)
      rows.push_back({{"method", row.method},
                      {"site", row.site},
                      {"origins", row.origins},
                      {"mean", row.mean},
                      {"median", row.median},
                      {"worst_vs_zero", row.worst_vs_zero}});
    nlohmann::ordered_json doc = json_document(meta);
    doc.update(replay_summary(r));
    doc["rows"] = std::move(rows);
    print_json(std::cout, doc);
    return;
  }
  std::cout << "mean squared error, (m/s^2)^2, over " << r.origins_scored << " forecast origins";
  if (rate_hz > 0) std::cout << " (" << rate_hz << " Hz)";
  std::cout << "\n";
  std::cout << std::left << std::setw(10) << "method" << std::setw(12) << "site" << std::right;
  for (int h : horizons) {
    std::ostringstream c;
    c << "mean " << h;
    if (rate_hz > 0) c << " (" << std::setprecision(2) << h / rate_hz << "s)";
    std::cout << std::setw(16) << c.str();
  }
  for (int h : horizons) std::cout << std::setw(12) << ("median " + std::to_string(h));
  std::cout << "\n";
  for (const auto& row : r.rows) {
    std::cout << std::left << std::setw(10) << row.method << std::setw(12) << row.site
              << std::right;
    for (double v : row.mean) std::cout << std::setw(16) << std::setprecision(4) << v;
    for (double v : row.median) std::cout << std::setw(12) << std::setprecision(4) << v;
    std::cout << "\n";
  }
  // How badly each streaming method can fail: its worst origin against holding.
  std::cout << "worst error / zero-order hold's on the same origin (all channels):";
  for (const auto& row : r.rows) {
    if (row.site != "all" || row.method == "zero") continue;
    std::cout << "  " << row.method;
    for (double v : row.worst_vs_zero) std::cout << " " << std::setprecision(3) << v;
  }
  std::cout << "\n";
  std::cout << "frames " << r.frames << ", gaps (dropped context samples) " << r.gaps
            << ", origins not scored for a dropped sample ahead " << r.origins_dropped_future
            << ", forecasts that held the last frame " << r.failed_fits << "\n";
}

// Why nothing was scored, for the error message.
std::string why_nothing_scored(const app::ReplayResult& r, const app::ReplaySettings& o, int hmax) {
  std::ostringstream s;
  s << "no forecast origin scored: " << r.frames << " frames read";
  if (r.gaps > 0) s << ", " << r.gaps << " with a dropped context sample";
  if (r.origins_dropped_future > 0)
    s << ", " << r.origins_dropped_future << " origins with a dropped sample ahead";
  s << "; an origin needs " << o.context << " whole frames of context (--context) and " << hmax
    << " more to score it (the longest horizon)";
  return s.str();
}

}  // namespace

void add_replay_command(CLI::App& app) {
  auto a = std::make_shared<ReplayArgs>();
  CLI::App* cmd = app.add_subcommand(
      "replay", "Stream accelerometer logs through the anticipator and score its forecasts");
  cmd->add_option("LOG", a->logs,
                  "one or more logs (their origins are pooled); - reads one from standard input "
                  "(a pipe: takens simulate WALK.bvh -o - | takens replay -)")
      ->required();
  cmd->add_option("--config", a->config, "M<n>F<k>: context and forecast site sets, e.g. M5F5");
  cmd->add_option("--sites", a->sites, "context sites (M1/M5/M17 or names); default: the log's");
  cmd->add_option("--targets", a->targets, "forecast sites; default: the context sites");
  cmd->add_option("--context", a->context, "frames the model sees")
      ->check(number_in(3, app::kHostMaxContext, "frames"))
      ->capture_default_str();
  cmd->add_option("--delays", a->delays, "delays d")
      ->check(number_in(0, app::kHostMaxContext, "delays"))
      ->capture_default_str();
  cmd->add_option("--method", a->method,
                  "adaptive (the default: the robust DMDd clipped to the context's range and "
                  "held in proportion to stillness), robust (differences, forward-backward ridge, "
                  "clamp, bag of three embeddings), paper (DMDd as published), both (robust and "
                  "paper) or all (the three)")
      ->check(
          CLI::IsMember({"adaptive", "default", "robust", "paper", "dmdd", "prior", "both", "all"}))
      ->capture_default_str();
  cmd->add_option("--prior", a->prior,
                  "a prior (takens train) for the logs' sites and rate: method prior (the prior "
                  "gated with the adaptive DMDd and holding) comes first, the adaptive DMDd "
                  "beside it unless --method says otherwise");
  cmd->add_option("--horizons", a->horizons,
                  "forecast horizons, frames (at the log's rate), comma-separated, each 1 to " +
                      std::to_string(app::kHostMaxHorizon))
      ->capture_default_str();
  cmd->add_option("--stride", a->stride, "frames between forecast origins")
      ->check(number_in(1, kMaxStrideFrames, "frames"))
      ->capture_default_str();
  cmd->add_flag("--realtime", a->realtime, "pace the log at its timestamps, as a live stream");
  CLI::Option* predictions_option =
      cmd->add_option("--predictions", a->predictions, "write every scored forecast to this CSV");
  CLI::Option* plot_option =
      cmd->add_option("--plot", a->plot, "draw forecasts against the log for one site (PNG)");
  cmd->add_option("--plot-site", a->plot_site, "the site to plot; default: the first target");
  cmd->add_option("--plot-horizon", a->plot_horizon,
                  "frames ahead to plot, up to the longest of --horizons; default: that longest")
      ->check(number_in(1, app::kHostMaxHorizon, "frames"));
  cmd->add_option("--plot-from", a->plot_from_s,
                  "seconds: the plot's window starts here (the log's clock, the time a forecast "
                  "is for); default: the first forecast")
      ->check(number_in(0, kMaxPlotTimeS, "seconds"));
  cmd->add_option("--plot-to", a->plot_to_s,
                  "seconds: the window ends here; default: 5 s after its start")
      ->check(number_in(0, kMaxPlotTimeS, "seconds"));
  cmd->add_option("--format", a->format, "table, csv or json")
      ->check(CLI::IsMember({"table", "csv", "json"}))
      ->capture_default_str();
  cmd->callback([a, cmd, predictions_option, plot_option] {
    for (const CLI::Option* given : {predictions_option, plot_option})
      if (given->count() > 0 && (given == plot_option ? a->plot : a->predictions).empty())
        throw UsageError(given->get_name() + ": an empty file name");
    app::ReplaySettings o;
    if (!a->config.empty()) {
      const app::SiteSelection c =
          usage_checked("--config", [&] { return app::parse_site_config(a->config); });
      o.sites = c.sites;
      o.targets = c.targets;
    }
    if (!a->sites.empty()) o.sites = parse_sites(a->sites);
    if (!a->targets.empty()) o.targets = parse_sites(a->targets);
    o.context = a->context;
    o.delays = a->delays;
    o.horizons = parse_horizons(a->horizons, app::kHostMaxHorizon);
    o.stride = a->stride;
    o.realtime = a->realtime;
    o.warn = [](const std::string& w) { std::cerr << "takens: warning: " << w << "\n"; };
    // An interrupted replay writes nothing: its temporary files go (OutputFile, ScratchDir).
    install_stop_signals();
    o.cancel = &stop_flag();
    o.on_log = [](const std::string& log) {
      detail("reading " + (log == "-" ? std::string("standard input") : log));
    };
    if (a->method == "both")
      o.methods = {app::StreamMethod::kRobust, app::StreamMethod::kPaper};
    else if (a->method == "all")
      o.methods = {app::StreamMethod::kAdaptive, app::StreamMethod::kRobust,
                   app::StreamMethod::kPaper};
    else
      o.methods = {app::parse_stream_method(a->method)};
    std::optional<app::Prior> prior;
    if (!a->prior.empty()) {
      // The prior-using method first: with no --method, beside today's default.
      if (cmd->count("--method") == 0) o.methods = {app::StreamMethod::kAdaptive};
      o.methods.erase(std::remove(o.methods.begin(), o.methods.end(), app::StreamMethod::kPrior),
                      o.methods.end());
      o.methods.insert(o.methods.begin(), app::StreamMethod::kPrior);
      prior = app::read_prior(a->prior);
      o.prior = &*prior;
    } else if (a->method == "prior") {
      throw UsageError("--method prior needs --prior FILE (takens train)");
    }
    if (const std::string p = app::replay_settings_problem(a->logs, o); !p.empty())
      throw UsageError(p);
    std::vector<std::string> methods;  // ReplayResult::methods, for the sink
    const int hmax = *std::max_element(o.horizons.begin(), o.horizons.end());
    if (a->plot.empty())
      for (const char* only : {"--plot-site", "--plot-horizon", "--plot-from", "--plot-to"})
        if (cmd->count(only) > 0) throw UsageError(std::string(only) + " needs --plot FILE");
    if (a->plot_horizon > hmax)
      throw UsageError("--plot-horizon " + std::to_string(a->plot_horizon) +
                       ": forecasts go up to the longest of --horizons, " + std::to_string(hmax) +
                       " frames");
    if (a->plot_from_s >= 0 && a->plot_to_s >= 0 && a->plot_to_s <= a->plot_from_s)
      throw UsageError("--plot-to must be after --plot-from");
    const int plot_h = a->plot_horizon > 0 ? a->plot_horizon : hmax;

    // Outputs (and the table on standard output): never one of the logs, never each other;
    // written whole or not at all.
    sim::refuse_inputs("-", a->logs);
    for (const std::string* out : {&a->predictions, &a->plot})
      if (!out->empty()) sim::refuse_inputs(*out, a->logs);
    if (!a->predictions.empty() && !a->plot.empty() && a->predictions != "-") {
      if (a->predictions == a->plot) throw UsageError("--predictions and --plot name one file");
      sim::refuse_inputs(a->plot, {a->predictions});
    }
    std::optional<sim::OutputFile> predictions, png;
    if (!a->predictions.empty()) {
      predictions.emplace(a->predictions);
    }
    std::optional<sim::ScratchDir> scratch;  // gnuplot's data, removed on the way out
    std::ofstream plot_out;
    if (!a->plot.empty()) {
      png.emplace(a->plot);
      scratch.emplace();
      plot_out.open(scratch->path() / "forecasts.csv");
      if (!plot_out) throw sim::Failure("--plot: cannot write in " + scratch->path().string());
    }
    std::vector<std::string> targets;  // forecast rows: 3 per target site
    double rate_hz = 0;
    int plot_target = -1;
    std::string plot_site;
    o.on_start = [&](const app::ReplayResult& r) {
      targets = r.targets;
      methods = r.methods;
      rate_hz = r.rate_hz;
      echo_settings(replay_meta(*a, o, r));
      if (predictions) {
        OutputMeta meta = replay_meta(*a, o, r);
        meta.units = "m/s^2";
        meta.error =
            "no error column: each forecast beside the truth it is scored against (m/s^2); log: "
            "the log's index in inputs (0 first); h: frames ahead of the origin, 1 to the "
            "longest horizon";
        write_csv_metadata(predictions->stream(), meta);
        predictions->stream() << "log,origin_frame,origin_t_s,method,site,axis,h,forecast,truth\n";
      }
      if (!png) return;
      plot_site = a->plot_site.empty() ? targets.front() : a->plot_site;
      auto it = std::find(targets.begin(), targets.end(), plot_site);
      if (it == targets.end())
        throw UsageError("--plot-site '" + plot_site + "' is not a forecast site");
      plot_target = static_cast<int>(it - targets.begin());
    };
    // The window is chosen at the end (the middle of the log by default): every forecast of
    // the first log goes to the scratch file, in the window when one was given.
    double plot_first_s = 0, plot_last_s = 0;
    std::size_t plot_rows = 0;
    std::vector<std::string> site_fields;  // csv_field of each target, made once
    auto sink = [&](const app::OriginForecast& f) {
      static const char* axes[] = {"ax", "ay", "az"};
      if (predictions) {
        if (site_fields.empty())
          for (const auto& t : targets) site_fields.push_back(csv_field(t));
        std::ostream& p = predictions->stream();
        for (std::size_t k = 0; k < f.forecasts.size(); ++k)
          for (Eigen::Index r = 0; r < f.truth.rows(); ++r)
            for (Eigen::Index h = 0; h < f.truth.cols(); ++h)
              p << f.log << "," << f.frame << "," << fmt(f.t_s) << "," << methods[k] << ","
                << site_fields[static_cast<std::size_t>(r / 3)] << "," << axes[r % 3] << ","
                << h + 1 << "," << fmt(f.forecasts[k](r, h)) << "," << fmt(f.truth(r, h)) << "\n";
      }
      if (plot_out.is_open() && f.log == 0) {
        const Eigen::Index h = plot_h - 1;
        const double t = f.t_s + double(plot_h) / (rate_hz > 0 ? rate_hz : 1.0);
        if ((a->plot_from_s >= 0 && t < a->plot_from_s) || (a->plot_to_s >= 0 && t > a->plot_to_s))
          return;
        if (plot_rows++ == 0) plot_first_s = t;
        plot_last_s = t;
        plot_out << fmt(t);
        for (int ax = 0; ax < 3; ++ax) plot_out << "," << fmt(f.truth(3 * plot_target + ax, h));
        // Every method scored: the streaming ones asked for, then the two baselines.
        for (const auto& forecast : f.forecasts)
          for (int ax = 0; ax < 3; ++ax) plot_out << "," << fmt(forecast(3 * plot_target + ax, h));
        plot_out << "\n";
      }
    };
    const app::ReplayResult r = app::replay(a->logs, o, sink);
    if (stop_requested()) throw Interrupted();
    for (const auto& note : r.notes) std::cerr << "takens: " << note << "\n";
    if (r.origins_scored == 0) throw sim::Failure(why_nothing_scored(r, o, hmax));
    print(r, o.horizons, a->format, rate_hz, replay_meta(*a, o, r));
    if (predictions) predictions->commit();
    if (png) {
      plot_out.close();
      if (!plot_out) throw sim::Failure("--plot: cannot write in " + scratch->path().string());
      if (plot_rows == 0)
        throw sim::Failure(cmd->count("--plot-from") + cmd->count("--plot-to") > 0
                               ? "--plot: no forecast between --plot-from and --plot-to"
                               : "--plot: no scored forecast to draw");
      ReplayPlot plot;
      plot.site = plot_site;
      plot.horizon = plot_h;
      plot.rate_hz = rate_hz;
      plot.methods = methods;
      const double mid = 0.5 * (plot_first_s + plot_last_s);
      const double half = 0.5 * kDefaultPlotWindowS;
      plot.from_s = a->plot_from_s >= 0 ? a->plot_from_s
                    : a->plot_to_s >= 0 ? std::max(plot_first_s, a->plot_to_s - 2 * half)
                                        : std::max(plot_first_s, mid - half);
      plot.to_s = a->plot_to_s >= 0     ? a->plot_to_s
                  : a->plot_from_s >= 0 ? plot.from_s + 2 * half
                                        : std::min(plot_last_s, plot.from_s + 2 * half);
      plot =
          window_of_plot(scratch->path() / "forecasts.csv", scratch->path() / "window.csv", plot);
      const std::string drawn = (scratch->path() / "plot.png").string();
      run_gnuplot(replay_plot_script(drawn, (scratch->path() / "window.csv").string(), plot));
      if (stop_requested()) throw Interrupted();  // gnuplot was stopped by the same signal
      check_png(drawn);
      std::ifstream in(drawn, std::ios::binary);
      png->stream() << in.rdbuf();
      png->commit();
      note("wrote " + a->plot);
    }
  });
}

}  // namespace takens::cli
