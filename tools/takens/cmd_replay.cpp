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
  std::string format = "table";
  std::string method = "adaptive";
  std::string prior;
};

std::string fmt(double v) {
  std::ostringstream s;
  s << std::setprecision(6) << v;
  return s.str();
}

void print(const app::ReplayResult& r, const std::vector<int>& horizons, const std::string& format,
           double rate_hz) {
  if (format == "csv") {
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
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& row : r.rows)
      rows.push_back({{"method", row.method},
                      {"site", row.site},
                      {"origins", row.origins},
                      {"mean", row.mean},
                      {"median", row.median},
                      {"worst_vs_zero", row.worst_vs_zero}});
    print_json(std::cout, {{"frames", r.frames},
                           {"origins_scored", r.origins_scored},
                           {"origins_dropped_future", r.origins_dropped_future},
                           {"gaps", r.gaps},
                           {"failed_fits", r.failed_fits},
                           {"horizons", horizons},
                           {"rows", std::move(rows)}});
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
  cmd->add_option("LOG", a->logs, "one or more logs (their origins are pooled)")->required();
  cmd->add_option("--config", a->config, "M<n>F<k>: context and forecast site sets, e.g. M5F5");
  cmd->add_option("--sites", a->sites, "context sites (M1/M5/M17 or names); default: the log's");
  cmd->add_option("--targets", a->targets, "forecast sites; default: the context sites");
  cmd->add_option("--context", a->context, "frames the model sees")
      ->check(CLI::Range(3, app::kHostMaxContext))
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
  cmd->add_option("--horizons", a->horizons, "horizons in frames")->capture_default_str();
  cmd->add_option("--stride", a->stride, "frames between forecast origins")
      ->check(number_in(1, kMaxStrideFrames, "frames"))
      ->capture_default_str();
  cmd->add_flag("--realtime", a->realtime, "pace the log at its timestamps, as a live stream");
  CLI::Option* predictions_option =
      cmd->add_option("--predictions", a->predictions, "write every scored forecast to this CSV");
  CLI::Option* plot_option =
      cmd->add_option("--plot", a->plot, "draw forecasts against the log for one site (PNG)");
  cmd->add_option("--plot-site", a->plot_site, "the site to plot; default: the first target");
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
      predictions->stream() << "log,origin_frame,origin_t_s,method,site,axis,h,forecast,truth\n";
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
      if (!png) return;
      plot_site = a->plot_site.empty() ? targets.front() : a->plot_site;
      auto it = std::find(targets.begin(), targets.end(), plot_site);
      if (it == targets.end())
        throw UsageError("--plot-site '" + plot_site + "' is not a forecast site");
      plot_target = static_cast<int>(it - targets.begin());
    };
    Eigen::Array3d plot_lo = Eigen::Array3d::Constant(1e300), plot_hi = -plot_lo;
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
        const Eigen::Index h = hmax - 1;
        plot_out << fmt(f.t_s + double(hmax) / (rate_hz > 0 ? rate_hz : 1.0));
        for (int ax = 0; ax < 3; ++ax) {
          const double v = f.truth(3 * plot_target + ax, h);
          plot_lo(ax) = std::min(plot_lo(ax), v);
          plot_hi(ax) = std::max(plot_hi(ax), v);
          plot_out << "," << fmt(v);
        }
        // The first streaming method and the two baselines.
        const std::size_t n = f.forecasts.size();
        for (std::size_t k : {std::size_t{0}, n - 2, n - 1})
          for (int ax = 0; ax < 3; ++ax)
            plot_out << "," << fmt(f.forecasts[k](3 * plot_target + ax, h));
        plot_out << "\n";
      }
    };
    const app::ReplayResult r = app::replay(a->logs, o, sink);
    if (stop_requested()) throw Interrupted();
    for (const auto& note : r.notes) std::cerr << "takens: " << note << "\n";
    if (r.origins_scored == 0) throw sim::Failure(why_nothing_scored(r, o, hmax));
    print(r, o.horizons, a->format, rate_hz);
    if (predictions) predictions->commit();
    if (png) {
      plot_out.close();
      if (!plot_out) throw sim::Failure("--plot: cannot write in " + scratch->path().string());
      if (plot_lo(0) > plot_hi(0)) throw sim::Failure("--plot: no scored forecast to draw");
      const std::string drawn = (scratch->path() / "plot.png").string();
      run_gnuplot(replay_plot_script(drawn, (scratch->path() / "forecasts.csv").string(), plot_site,
                                     hmax, rate_hz, plot_lo, plot_hi, methods.front()));
      if (stop_requested()) throw Interrupted();  // gnuplot was stopped by the same signal
      check_png(drawn);
      std::ifstream in(drawn, std::ios::binary);
      png->stream() << in.rdbuf();
      png->commit();
      std::cerr << "takens: wrote " << a->plot << "\n";
    }
  });
}

}  // namespace takens::cli
