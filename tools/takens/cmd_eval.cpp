// SPDX-License-Identifier: Apache-2.0
// takens eval: the paper's evaluation (docs/protocol.md) over every Human3.6M take in a folder,
// or the field's MPJPE benchmark (--protocol h36m-mpjpe).
#include "commands.hpp"
#include "output.hpp"
#include "print_mpjpe.hpp"

#include "takens/app/eval.hpp"
#include "takens/app/eval_check.hpp"
#include "takens/app/forecaster.hpp"
#include "takens/app/mpjpe.hpp"
#include "takens/app/prior.hpp"
#include "takens/sim/h36m.hpp"
#include "takens/sim/output_file.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <optional>

namespace takens::cli {
namespace {

// --context: a window of a million frames is hours of motion capture.
constexpr double kMaxEvalContext = 1000000;

struct EvalArgs {
  std::string dir;
  std::string protocol = "paper";
  int context = defaults::kContext;
  int delays = defaults::kDelays;
  int rate_hz = 50;
  bool published = false;
  std::string plot;
  std::string prior;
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

// The unit of eval's error figures, and what one is.
std::string eval_units(const app::EvalSettings& o) {
  if (o.metric == app::Metric::kPskl) return "1 (PSKL, dimensionless)";
  return o.signal == app::Signal::kAcceleration ? "(mm/frame^2)^2" : "mm^2";
}

std::string eval_error(const app::EvalSettings& o) {
  if (o.reconstruct)
    return "mean squared error of the model's reconstruction of the context window, over every "
           "target coordinate and frame, averaged over the chunks of each action";
  if (o.metric == app::Metric::kPskl)
    return "power-spectrum symmetric KL divergence of the forecasts, averaged over the chunks of "
           "each action; column h<N>: N frames ahead";
  return std::string("mean squared error of the ") +
         (o.signal == app::Signal::kAcceleration ? "second differences of positions"
                                                 : "positions") +
         " over every target coordinate and the N predicted frames, averaged over the chunks of "
         "each action; column h<N>: N frames ahead; worst_vs_zero: the largest ratio of a "
         "chunk's error to zero-order hold's";
}

OutputMeta eval_meta(const EvalArgs& a, const app::EvalSettings& o,
                     const std::vector<std::filesystem::path>& files) {
  OutputMeta m;
  m.command = "eval";
  for (const auto& f : files) m.inputs.push_back(f.string());
  m.rate_hz = sim::kH36mRateHz;
  if (!o.reconstruct) m.horizons_frames = o.horizons;
  m.units = eval_units(o);
  m.error = eval_error(o);
  m.settings = {{"protocol", "paper"},
                {"method", app::to_string(o.method)},
                {"context_frames", o.context},
                {"delays", o.delays},
                {"chunk_frames", o.context + o.chunk_extra},
                {"sites", o.sites},
                {"targets", o.targets.empty() ? o.sites : o.targets},
                {"metric", a.metric},
                {"signal", a.signal},
                {"reconstruct", o.reconstruct},
                {"solver", a.solver}};
  return m;
}

void print_results(const std::vector<app::ActionResult>& results,
                   const std::vector<std::string>& cols, const std::string& format,
                   const OutputMeta& meta) {
  if (format == "csv") {
    write_csv_metadata(std::cout, meta);
    std::cout << "action,windows";
    for (const auto& c : cols) std::cout << "," << c;
    std::cout << "\n";
    for (const auto& r : results) {
      std::cout << csv_field(r.action) << "," << r.windows;
      for (double e : r.errors) std::cout << "," << std::setprecision(6) << e;
      std::cout << "\n";
    }
  } else if (format == "json") {
    nlohmann::ordered_json rows = nlohmann::ordered_json::array();
    for (const auto& r : results) {
      nlohmann::ordered_json row = {{"action", r.action}, {"windows", r.windows}};
      for (std::size_t k = 0; k < cols.size(); ++k) row[cols[k]] = r.errors[k];
      row["failed_fits"] = r.failed_fits;
      if (!r.worst_vs_zero.empty()) row["worst_vs_zero"] = r.worst_vs_zero;
      rows.push_back(std::move(row));
    }
    nlohmann::ordered_json doc = json_document(meta);
    doc["rows"] = std::move(rows);
    print_json(std::cout, doc);
  } else {
    // The unit first: a table copied out of the terminal still says what its numbers are.
    const auto& set = meta.settings;
    std::cout << (set["metric"] == "pskl" ? "PSKL" : "mean squared error") << ", " << meta.units
              << ", per action: " << set["method"].get<std::string>() << ", context "
              << set["context_frames"].get<int>() << ", delays " << set["delays"].get<int>() << ", "
              << meta.rate_hz << " Hz"
              << (meta.horizons_frames.empty() ? " (reconstruction)" : "; h<N>: N frames ahead")
              << "\n";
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

// The methods of --method: one, or `all` (the baselines first, then the paper's and ours).
// With a prior, `all` lists it first after the baselines.
std::vector<app::Method> methods_of(const std::string& name, bool prior) {
  if (name == "all") {
    std::vector<app::Method> m = {app::Method::kZero, app::Method::kCv};
    if (prior) m.push_back(app::Method::kPrior);
    for (auto x : {app::Method::kDmdd, app::Method::kRobust, app::Method::kAdaptive})
      m.push_back(x);
    return m;
  }
  return {app::parse_method(name)};
}

void run_mpjpe(const EvalArgs& a, const CLI::App& cmd) {
  for (const char* paper_only :
       {"--horizons", "--sites", "--targets", "--metric", "--signal", "--reconstruct"})
    if (cmd.count(paper_only) > 0)
      throw UsageError(std::string(paper_only) +
                       " belongs to --protocol paper (h36m-mpjpe fixes its joints, horizons "
                       "and metric)");
  app::MpjpeSettings o;
  o.methods = methods_of(a.method, !a.prior.empty());
  std::optional<app::Prior> prior;
  if (!a.prior.empty())
    prior = app::read_prior(a.prior);
  else if (a.method == "prior")
    throw UsageError("--method prior needs --prior FILE");
  o.prior = prior ? &*prior : nullptr;
  o.rate_hz = a.rate_hz;
  // At 25 Hz the paper's 2 s of context and 80 delays are 50 frames and too many delays: the
  // same 2 s with the paper's Table 1 delays (30) serve there.
  o.context = cmd.count("--context") > 0 ? a.context : (a.rate_hz == 25 ? 50 : a.context);
  o.delays = cmd.count("--delays") > 0 ? a.delays : (a.rate_hz == 25 ? 30 : a.delays);
  const int max_context = app::mpjpe_max_context(o.rate_hz);
  if (o.context > max_context)
    throw UsageError("--context " + std::to_string(o.context) + " at " + std::to_string(o.rate_hz) +
                     " Hz: at most " + std::to_string(max_context) +
                     " (the earliest windows end that many frames into their take)");
  o.solver = app::parse_solver(a.solver);
  o.threads = a.threads;
  MpjpeReport report;
  report.folder = std::filesystem::path(a.dir).filename().string();
  if (report.folder.empty())
    report.folder = std::filesystem::path(a.dir).parent_path().filename().string();
  const auto actions = app::mpjpe_actions(a.dir, &report.missing);
  report.actions = actions.size();
  if (!a.plot.empty()) {
    std::vector<std::string> inputs;
    for (const auto& act : actions)
      for (const auto& t : act.takes) inputs.push_back(t.string());
    sim::refuse_inputs(a.plot, inputs);
  }
  report.rate_hz = o.rate_hz;
  report.context = o.context;
  report.delays = o.delays;
  report.published = a.published;
  report.meta.command = "eval";
  for (const auto& act : actions)
    for (const auto& t : act.takes) report.meta.inputs.push_back(t.string());
  report.meta.rate_hz = o.rate_hz;
  for (int ms : app::mpjpe::kHorizonsMs)
    report.meta.horizons_frames.push_back(ms * o.rate_hz / 1000);
  report.meta.units = "mm";
  report.meta.error =
      "MPJPE: the Euclidean distance between forecast and true joint positions, averaged over "
      "the 17 joints, then over the windows of each action (mean_mm) or their median "
      "(median_mm); worse_than_zero: the share of windows worse than zero-velocity";
  nlohmann::ordered_json method_names = nlohmann::ordered_json::array();
  for (auto m : o.methods) method_names.push_back(app::to_string(m));
  report.meta.settings = {
      {"protocol", "h36m-mpjpe"},
      {"methods", std::move(method_names)},
      {"context_frames", o.context},
      {"delays", o.delays},
      {"solver", a.solver},
      {"prior", a.prior.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(a.prior)},
      {"published", a.published}};
  for (const auto& m : report.missing)
    std::cerr << "takens: " << m << ": not in " << a.dir << " (averaged over " << actions.size()
              << " actions)\n";
  const auto t0 = std::chrono::steady_clock::now();
  if (show_progress()) {
    o.progress = [t0](std::size_t done, std::size_t total) {
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::fprintf(stderr, "\r%zu/%zu windows, %.0f windows/s ", done, total,
                   s > 0 ? double(done) / s : 0.0);
      if (done == total) std::fprintf(stderr, "\n");
    };
  }
  echo_settings(report.meta);
  o.on_file = [](const std::filesystem::path& take) { detail("reading " + take.string()); };
  const auto rows = app::evaluate_mpjpe(actions, o);
  if (a.timing)
    std::fprintf(stderr, "takens: %zu windows x %zu methods in %.4f s\n", rows.back().windows,
                 o.methods.size(),
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  print_mpjpe(rows, report, a.format);
  if (!a.plot.empty()) {
    plot_mpjpe(rows, report, a.plot);
    note("wrote " + a.plot);
  }
}

}  // namespace

void add_eval_command(CLI::App& app) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "Run the paper's protocol, or the field's MPJPE benchmark, over the *.h5 takes in DIR");
  cmd->add_option("DIR", args->dir, "folder of Human3.6M 3D_positions takes")->required();
  cmd->add_option("--protocol", args->protocol,
                  "paper (the paper's tables: chunks, MSE in mm^2) or h36m-mpjpe (the field's "
                  "benchmark: 256 seeded windows per action, MPJPE in mm at 80-1000 ms)")
      ->check(CLI::IsMember({"paper", "h36m-mpjpe"}))
      ->capture_default_str();
  cmd->add_option("--rate", args->rate_hz,
                  "h36m-mpjpe: the frames the methods see, 50 (the files) or 25 Hz (the trained "
                  "models'; then --context 50 --delays 30 unless given)")
      ->check(CLI::IsMember({25, 50}))
      ->capture_default_str();
  cmd->add_flag("--published", args->published,
                "h36m-mpjpe: add the published models' rows and every method's ratio to "
                "zero-velocity");
  cmd->add_option("--prior", args->prior,
                  "h36m-mpjpe: a prior (takens train --protocol h36m-mpjpe) for method prior; "
                  "with --method all it adds a prior row");
  cmd->add_option("--plot", args->plot,
                  "h36m-mpjpe: draw MPJPE against horizon, one line per method (PNG)");
  cmd->add_option("--context", args->context, "frames the model sees")
      ->check(number_in(3, kMaxEvalContext, "frames"))
      ->capture_default_str();
  cmd->add_option("--delays", args->delays,
                  "delays d of the embedding (0, plain DMD, with --reconstruct only)")
      ->check(number_in(0, kMaxEvalContext, "delays"))
      ->capture_default_str();
  cmd->add_option("--horizons", args->horizons,
                  "forecast horizons, frames (50 Hz: 20 frames = 0.4 s), comma-separated, each "
                  "1 to 50")
      ->capture_default_str();
  cmd->add_option(
         "--method", args->method,
         "dmdd (alias paper), adaptive (the default of replay, batch), robust (batch), zero, cv; "
         "h36m-mpjpe also prior (needs --prior) and all (every method)")
      ->check(CLI::IsMember(
          {"dmdd", "paper", "adaptive", "robust", "default", "prior", "zero", "cv", "all"}))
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
      ->check(number_in(0, app::kMaxEvalThreads, "threads"))
      ->capture_default_str();

  cmd->callback([args, cmd] {
    if (args->protocol == "h36m-mpjpe") return run_mpjpe(*args, *cmd);
    for (const char* only : {"--rate", "--published", "--plot", "--prior"})
      if (cmd->count(only) > 0)
        throw UsageError(std::string(only) + " belongs to --protocol h36m-mpjpe");
    if (args->method == "all") throw UsageError("--method all belongs to --protocol h36m-mpjpe");
    app::EvalSettings o;
    o.context = args->context;
    o.delays = args->delays;
    if (const std::string p = app::window_problem(o.context, o.delays); !p.empty())
      throw UsageError(p);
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
    if (show_progress()) {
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
    const OutputMeta meta = eval_meta(*args, o, files);
    echo_settings(meta);
    o.on_file = [](const std::filesystem::path& take) { detail("reading " + take.string()); };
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
    print_results(results, cols, args->format, meta);
  });
}

}  // namespace takens::cli
