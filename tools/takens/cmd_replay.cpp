// takens replay: logs streamed through the anticipator, scored against what they hold next.
#include "commands.hpp"
#include "sites.hpp"

#include "takens/sim/replay.hpp"

#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>

namespace takens::cli {
namespace {

struct ReplayArgs {
  std::vector<std::string> logs;
  std::string config;
  std::string sites;
  std::string targets;
  int context = 100;
  int delays = 80;
  std::string horizons = "5,10,20";
  int stride = 1;
  bool realtime = false;
  std::string predictions;
  std::string plot;
  std::string plot_site;
  std::string format = "table";
  std::string method = "adaptive";
};

// "M5F1" -> context M5, targets RightHand (F1 = the right hand, F5 = the M5 sites, F17 = M17).
void apply_config(const std::string& config, std::vector<std::string>& sites,
                  std::vector<std::string>& targets) {
  const auto f = config.find_first_of("Ff");
  if (config.size() < 4 || (config[0] != 'M' && config[0] != 'm') || f == std::string::npos)
    throw sim::Error("--config '" + config + "': expected M<n>F<k>, e.g. M5F5 or M17F1");
  sites = sim::site_names(sim::parse_site_set(config.substr(0, f)));
  targets = sim::site_names(sim::parse_site_set("M" + config.substr(f + 1)));
  for (const auto& t : targets)
    if (std::find(sites.begin(), sites.end(), t) == sites.end())
      throw sim::Error("--config '" + config + "': forecast sites must be among the context sites");
}

std::string fmt(double v) {
  std::ostringstream s;
  s << std::setprecision(6) << v;
  return s.str();
}

void print(const sim::ReplayResult& r, const std::vector<int>& horizons, const std::string& format,
           double rate_hz) {
  if (format == "csv") {
    std::cout << "method,site,origins";
    for (int h : horizons) std::cout << ",mean_h" << h;
    for (int h : horizons) std::cout << ",median_h" << h;
    for (int h : horizons) std::cout << ",worst_vs_zero_h" << h;
    std::cout << "\n";
    for (const auto& row : r.rows) {
      std::cout << row.method << "," << row.site << "," << row.origins;
      for (double v : row.mean) std::cout << "," << fmt(v);
      for (double v : row.median) std::cout << "," << fmt(v);
      for (double v : row.worst_vs_zero) std::cout << "," << fmt(v);
      std::cout << "\n";
    }
    return;
  }
  if (format == "json") {
    std::cout << "{\n  \"frames\": " << r.frames << ", \"origins_scored\": " << r.origins_scored
              << ", \"origins_dropped_future\": " << r.origins_dropped_future
              << ", \"gaps\": " << r.gaps << ", \"failed_fits\": " << r.failed_fits
              << ",\n  \"horizons\": [";
    for (std::size_t i = 0; i < horizons.size(); ++i) std::cout << (i ? ", " : "") << horizons[i];
    std::cout << "],\n  \"rows\": [\n";
    for (std::size_t i = 0; i < r.rows.size(); ++i) {
      const auto& row = r.rows[i];
      std::cout << "    {\"method\": \"" << row.method << "\", \"site\": \"" << row.site
                << "\", \"origins\": " << row.origins << ", \"mean\": [";
      for (std::size_t k = 0; k < row.mean.size(); ++k)
        std::cout << (k ? ", " : "") << fmt(row.mean[k]);
      std::cout << "], \"median\": [";
      for (std::size_t k = 0; k < row.median.size(); ++k)
        std::cout << (k ? ", " : "") << fmt(row.median[k]);
      std::cout << "], \"worst_vs_zero\": [";
      for (std::size_t k = 0; k < row.worst_vs_zero.size(); ++k)
        std::cout << (k ? ", " : "") << fmt(row.worst_vs_zero[k]);
      std::cout << "]}" << (i + 1 < r.rows.size() ? "," : "") << "\n";
    }
    std::cout << "  ]\n}\n";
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
    std::cout << std::left << std::setw(10) << row.method << std::setw(12) << row.site << std::right;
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

// Forecasts at one horizon against the truth, for one site's three axes, drawn with gnuplot.
void plot(const std::string& png, const std::string& data, const std::string& site, int horizon,
          double rate_hz, const Eigen::Array3d& lo, const Eigen::Array3d& hi,
          const std::string& method) {
  const std::string script = png + ".gp";
  {
    std::ofstream gp(script);
    gp << "set terminal pngcairo size 1200,900 font 'sans,10'\n"
       << "set output '" << png << "'\n"
       << "set datafile separator ','\n"
       << "set multiplot layout 3,1 title 'Forecasts " << horizon << " frames ("
       << std::setprecision(3) << (rate_hz > 0 ? horizon / rate_hz : 0.0) << " s) ahead, site "
       << site << "'\n"
       << "set grid\nset key outside right\n";
    const char* axes[] = {"ax", "ay", "az"};
    for (int a = 0; a < 3; ++a) {
      // Scaled to the log's range: a diverging forecast (constant velocity on accelerations)
      // would otherwise flatten the truth into a line.
      const double pad = 0.25 * (hi(a) - lo(a)) + 1e-9;
      gp << "set yrange [" << lo(a) - pad << ":" << hi(a) + pad << "]\n";
      gp << "set ylabel '" << axes[a] << " (m/s^2)'\n";
      if (a == 2) gp << "set xlabel 'time (s)'\n";
      gp << "plot '" << data << "' using 1:" << 2 + a
         << " with lines lw 2 lc rgb 'black' title 'log', "
         << "'' using 1:" << 5 + a << " with lines lw 1.5 lc rgb '#d62728' title '"
         << sim::method_title(sim::parse_stream_method(method)) << "', "
         << "'' using 1:" << 8 + a
         << " with lines lw 1 dt 2 lc rgb '#1f77b4' title 'zero-order hold', "
         << "'' using 1:" << 11 + a
         << " with lines lw 1 dt 3 lc rgb '#2ca02c' title 'constant velocity'\n";
    }
    gp << "unset multiplot\n";
  }
  const std::string cmd = "gnuplot '" + script + "'";
  if (std::system(cmd.c_str()) != 0)
    throw sim::Error("--plot: gnuplot failed (is gnuplot installed? the script is " + script + ")");
  std::remove(script.c_str());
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
  cmd->add_option("--context", a->context, "frames the model sees")->capture_default_str();
  cmd->add_option("--delays", a->delays, "delays d")->capture_default_str();
  cmd->add_option("--method", a->method,
                  "adaptive (the default: the robust DMDd clipped to the context's range and "
                  "held in proportion to stillness), robust (differences, forward-backward ridge, "
                  "clamp, bag of three embeddings), paper (DMDd as published), both (robust and "
                  "paper) or all (the three)")
      ->check(CLI::IsMember({"adaptive", "default", "robust", "paper", "dmdd", "both", "all"}))
      ->capture_default_str();
  cmd->add_option("--horizons", a->horizons, "horizons in frames")->capture_default_str();
  cmd->add_option("--stride", a->stride, "frames between forecast origins")->capture_default_str();
  cmd->add_flag("--realtime", a->realtime, "pace the log at its timestamps, as a live stream");
  cmd->add_option("--predictions", a->predictions, "write every scored forecast to this CSV");
  cmd->add_option("--plot", a->plot, "draw forecasts against the log for one site (PNG)");
  cmd->add_option("--plot-site", a->plot_site, "the site to plot; default: the first target");
  cmd->add_option("--format", a->format, "table, csv or json")
      ->check(CLI::IsMember({"table", "csv", "json"}))
      ->capture_default_str();
  cmd->callback([a] {
    sim::ReplayOptions o;
    if (!a->config.empty()) apply_config(a->config, o.sites, o.targets);
    if (!a->sites.empty()) o.sites = parse_sites(a->sites);
    if (!a->targets.empty()) o.targets = parse_sites(a->targets);
    o.context = a->context;
    o.delays = a->delays;
    o.horizons = parse_int_list(a->horizons, "--horizons");
    o.stride = a->stride;
    o.realtime = a->realtime;
    if (a->method == "both")
      o.methods = {sim::StreamMethod::robust, sim::StreamMethod::paper};
    else if (a->method == "all")
      o.methods = {sim::StreamMethod::adaptive, sim::StreamMethod::robust,
                   sim::StreamMethod::paper};
    else
      o.methods = {sim::parse_stream_method(a->method)};
    std::vector<std::string> methods;  // the labels of ReplayResult::methods, for the sink
    for (sim::StreamMethod m : o.methods) methods.push_back(sim::method_label(m));
    methods.push_back("zero");
    methods.push_back("cv");
    const int hmax = *std::max_element(o.horizons.begin(), o.horizons.end());
    const double rate_hz = sim::LogReader(a->logs.front()).header().rate_hz;

    std::ofstream predictions;
    if (!a->predictions.empty()) {
      predictions.open(a->predictions);
      if (!predictions) throw sim::Error(a->predictions + ": cannot write");
      predictions << "log,origin_frame,origin_t_s,method,site,axis,h,forecast,truth\n";
    }
    // Forecast rows are the target sites, resolved the way replay() resolves them.
    std::vector<std::string> targets = o.targets;
    if (targets.empty())
      targets = o.sites.empty() ? sim::LogReader(a->logs.front()).header().sites : o.sites;
    std::string plot_data;
    std::ofstream plot_out;
    int plot_target = -1;
    Eigen::Array3d plot_lo = Eigen::Array3d::Constant(1e300), plot_hi = -plot_lo;
    std::string plot_site;
    auto sink = [&](const sim::OriginForecast& f) {
      static const char* axes[] = {"ax", "ay", "az"};
      if (predictions.is_open()) {
        for (std::size_t k = 0; k < f.forecasts.size(); ++k)
          for (Eigen::Index r = 0; r < f.truth.rows(); ++r)
            for (Eigen::Index h = 0; h < f.truth.cols(); ++h)
              predictions << f.log << "," << f.frame << "," << fmt(f.t_s) << "," << methods[k]
                          << "," << targets[static_cast<std::size_t>(r / 3)] << "," << axes[r % 3]
                          << "," << h + 1 << "," << fmt(f.forecasts[k](r, h)) << ","
                          << fmt(f.truth(r, h)) << "\n";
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
    if (!a->plot.empty()) {
      plot_site = a->plot_site.empty() ? targets.front() : a->plot_site;
      auto it = std::find(targets.begin(), targets.end(), plot_site);
      if (it == targets.end())
        throw sim::Error("--plot-site '" + plot_site + "' is not a forecast site");
      plot_target = static_cast<int>(it - targets.begin());
      plot_data = a->plot + ".csv";
      plot_out.open(plot_data);
      if (!plot_out) throw sim::Error(a->plot + ": cannot write beside it");
    }
    const sim::ReplayResult r = sim::replay(a->logs, o, sink);
    for (const auto& note : r.notes) std::cerr << "takens: " << note << "\n";
    print(r, o.horizons, a->format, rate_hz);
    if (plot_out.is_open()) {
      plot_out.close();
      if (plot_lo(0) > plot_hi(0)) throw sim::Error("--plot: no scored forecast to draw");
      plot(a->plot, plot_data, plot_site, hmax, rate_hz, plot_lo, plot_hi, methods.front());
      std::remove(plot_data.c_str());
      std::cerr << "takens: wrote " << a->plot << "\n";
    }
  });
}

}  // namespace takens::cli
