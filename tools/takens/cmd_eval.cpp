// takens eval: PROTOCOL.md's evaluation over every Human3.6M take in a folder.
#include "commands.hpp"
#include "output.hpp"

#include "takens/app/eval.hpp"
#include "takens/app/eval_check.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <iomanip>
#include <iostream>

namespace takens::cli {
namespace {

struct EvalArgs {
  std::string dir;
  int context = 100;
  int delays = 80;
  std::string horizons = "5,10,20";
  std::string method = "dmdd";
  std::string sites = "M17";
  std::string targets;
  std::string metric = "mse";
  std::string signal = "position";
  std::string format = "table";
  bool reconstruct = false;
  int threads = 0;
  std::string solver = "auto";
  bool timing = false;
};

void print_results(const std::vector<app::ActionResult>& results,
                   const std::vector<std::string>& cols, const std::string& format) {
  if (format == "csv") {
    std::cout << "action,windows";
    for (const auto& c : cols) std::cout << "," << c;
    std::cout << "\n";
    for (const auto& r : results) {
      std::cout << csv_field(r.action) << "," << r.windows;
      for (double e : r.errors) std::cout << "," << std::setprecision(6) << e;
      std::cout << "\n";
    }
  } else if (format == "json") {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& r : results) {
      nlohmann::json row = {{"action", r.action}, {"windows", r.windows}};
      for (std::size_t k = 0; k < cols.size(); ++k) row[cols[k]] = r.errors[k];
      row["failed_fits"] = r.failed_fits;
      if (!r.worst_vs_zero.empty()) row["worst_vs_zero"] = r.worst_vs_zero;
      out.push_back(std::move(row));
    }
    print_json(std::cout, out);
  } else {
    std::cout << std::left << std::setw(14) << "action" << std::right << std::setw(8) << "windows";
    for (const auto& c : cols) std::cout << std::setw(14) << c;
    std::cout << "\n";
    std::vector<double> mean(cols.size(), 0.0);
    for (const auto& r : results) {
      std::cout << std::left << std::setw(14) << r.action << std::right << std::setw(8)
                << r.windows;
      for (std::size_t k = 0; k < r.errors.size(); ++k) {
        std::cout << std::setw(14) << std::setprecision(5) << r.errors[k];
        mean[k] += r.errors[k] / double(results.size());
      }
      std::cout << "\n";
    }
    std::cout << std::left << std::setw(22) << "mean over actions" << std::right;
    for (double m : mean) std::cout << std::setw(14) << std::setprecision(5) << m;
    std::cout << "\n";
    // How badly the method can fail: its worst window against holding the last frame.
    std::vector<double> worst;
    for (const auto& r : results) {
      if (worst.size() < r.worst_vs_zero.size()) worst.resize(r.worst_vs_zero.size(), 0.0);
      for (std::size_t k = 0; k < r.worst_vs_zero.size(); ++k)
        worst[k] = std::max(worst[k], r.worst_vs_zero[k]);
    }
    if (!worst.empty()) {
      std::cout << std::left << std::setw(22) << "worst / zero-order hold" << std::right;
      for (double w : worst) std::cout << std::setw(14) << std::setprecision(3) << w;
      std::cout << "\n";
    }
  }
}

}  // namespace

void add_eval_command(CLI::App& app) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = app.add_subcommand(
      "eval", "Run the paper's protocol (PROTOCOL.md) over every *.h5 take in DIR");
  cmd->add_option("DIR", args->dir, "folder of Human3.6M 3D_positions takes")->required();
  cmd->add_option("--context", args->context, "frames the model sees")
      ->check(CLI::Range(3, 1000000))
      ->capture_default_str();
  cmd->add_option("--delays", args->delays,
                  "delays d of the embedding (0, plain DMD, with --reconstruct only)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--horizons", args->horizons, "forecast horizons in frames, comma-separated")
      ->capture_default_str();
  cmd->add_option(
         "--method", args->method,
         "dmdd (alias paper), adaptive (the default of replay, batch), robust (the issue-6 "
         "method, batch), zero or cv")
      ->check(CLI::IsMember({"dmdd", "paper", "adaptive", "robust", "default", "zero", "cv"}))
      ->capture_default_str();
  cmd->add_option("--sites", args->sites, "context site set: M17, M5 or M1")
      ->check(CLI::IsMember({"M17", "M5", "M1"}, CLI::ignore_case))
      ->capture_default_str();
  cmd->add_option(
      "--targets", args->targets,
      "sites scored (comma-separated names, e.g. RightHand); default: all context sites");
  cmd->add_option("--metric", args->metric, "mse (mm^2) or pskl")
      ->check(CLI::IsMember({"mse", "pskl"}))
      ->capture_default_str();
  cmd->add_option("--signal", args->signal, "position, or acceleration (second difference)")
      ->check(CLI::IsMember({"position", "acceleration"}))
      ->capture_default_str();
  cmd->add_flag("--reconstruct", args->reconstruct,
                "Table 3: reconstruction error of the context window instead of forecasts");
  cmd->add_option("--format", args->format, "table, csv or json")
      ->check(CLI::IsMember({"table", "csv", "json"}))
      ->capture_default_str();
  cmd->add_option("--solver", args->solver,
                  "auto (snapshots unless ill-conditioned), snapshots (Gram form, fast) or svd "
                  "(explicit delay matrix, the reference)")
      ->check(CLI::IsMember({"auto", "snapshots", "svd"}))
      ->capture_default_str();
  cmd->add_flag("--timing", args->timing,
                "print the time of the evaluation loop (files already read) to stderr");
  cmd->add_option("--threads", args->threads, "worker threads (0: all cores)")
      ->capture_default_str();

  cmd->callback([args] {
    app::EvalSettings o;
    o.context = args->context;
    o.delays = args->delays;
    o.horizons = parse_horizons(args->horizons, o.chunk_extra);
    o.method = app::parse_method(args->method);
    o.metric = app::parse_metric(args->metric);
    o.signal = app::parse_signal(args->signal);
    o.sites = sim::site_names(sim::parse_site_set(args->sites));
    if (!args->targets.empty()) {
      std::stringstream in(args->targets);
      for (std::string t; std::getline(in, t, ',');) o.targets.push_back(t);
    }
    o.reconstruct = args->reconstruct;
    o.threads = args->threads;
    o.solver = app::parse_solver(args->solver);
    try {
      app::check_eval_settings(o);  // the same checks as the Python module's eval_h36m
    } catch (const sim::Failure& e) {
      throw UsageError(std::string("--") + e.what());  // "delays 0: ..." -> "--delays 0: ..."
    }
    const auto files = app::h5_files_in(args->dir);
    const auto t0 = std::chrono::steady_clock::now();
    if (stderr_is_terminal()) {
      o.progress = [t0](std::size_t done, std::size_t total) {
        const double s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::fprintf(stderr, "\r%zu/%zu windows, %.0f windows/s ", done, total,
                     s > 0 ? double(done) / s : 0.0);
        if (done == total) std::fprintf(stderr, "\n");
      };
    }
    double loop_s = 0;
    o.loop_seconds = &loop_s;
    const auto results = app::evaluate(files, o);
    if (args->timing) {
      std::size_t windows = 0;
      for (const auto& r : results) windows += r.windows;
      std::fprintf(stderr, "takens: %zu windows in %.4f s (%.0f windows/s)\n", windows, loop_s,
                   double(windows) / loop_s);
    }
    std::vector<std::string> cols;
    if (o.reconstruct) {
      cols = {"mse"};
    } else {
      for (int h : o.horizons) cols.push_back("h" + std::to_string(h));
    }
    print_results(results, cols, args->format);
  });
}

}  // namespace takens::cli
