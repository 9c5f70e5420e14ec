// SPDX-License-Identifier: Apache-2.0
// takens train: a prior (docs/prior-format.md) from accelerometer logs or Human3.6M subjects.
#include "commands.hpp"

#include "takens/app/mpjpe.hpp"
#include "takens/app/prior.hpp"
#include "takens/sim/log.hpp"
#include "takens/sim/output_file.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace takens::cli {
namespace {

struct TrainArgs {
  std::vector<std::string> inputs;
  std::string out;
  std::string protocol = "logs";
  double window_s = 0;  // 0: the signal's default
  double horizon_s = app::kDefaultPriorHorizonS;
  int rate_hz = 25;  // h36m-mpjpe
  std::string levels = "auto";
  int max_rank = 0;  // 0: no cap
};

}  // namespace

void add_train_command(CLI::App& app) {
  auto a = std::make_shared<TrainArgs>();
  CLI::App* cmd = app.add_subcommand(
      "train", "Train a prior from other people's recordings (logs, or Human3.6M subjects)");
  cmd->add_option("INPUT", a->inputs,
                  "logs or folders of logs (a folder is one group: one person), or with "
                  "--protocol h36m-mpjpe Human3.6M subject folders")
      ->required();
  cmd->add_option("-o,--output", a->out, "the prior file to write")->required();
  cmd->add_option("--protocol", a->protocol,
                  "logs (accelerometer logs) or h36m-mpjpe (the benchmark's joints)")
      ->check(CLI::IsMember({"logs", "h36m-mpjpe"}))
      ->capture_default_str();
  char window_help[128];
  std::snprintf(window_help, sizeof window_help,
                "seconds of context the prior reads (default %g s for logs, %g s for h36m-mpjpe)",
                app::kDefaultPriorWindowS, app::kDefaultMpjpePriorWindowS);
  cmd->add_option("--window", a->window_s, window_help)->check(number_in(0, 10, "seconds"));
  cmd->add_option("--horizon", a->horizon_s, "seconds ahead it forecasts")
      ->check(number_in(0.001, 10, "seconds"))
      ->capture_default_str();
  cmd->add_option("--rate", a->rate_hz, "h36m-mpjpe: the prior's frames, 25 or 50 Hz")
      ->check(CLI::IsMember({25, 50}))
      ->capture_default_str();
  cmd->add_option("--max-rank", a->max_rank,
                  "at most this many target patterns (a device's budget: a forecast costs rank x "
                  "(features + targets) multiply-adds); 0: as the held-out groups choose")
      ->check(number_in(0, 100000, "patterns"))
      ->capture_default_str();
  cmd->add_option("--levels", a->levels,
                  "feature set: changes only (off), the newest frame too (on); auto: on for "
                  "positions, off for accelerations")
      ->check(CLI::IsMember({"auto", "on", "off"}))
      ->capture_default_str();
  cmd->callback([a, cmd] {
    const bool h36m = a->protocol == "h36m-mpjpe";
    if (!h36m && cmd->count("--rate") > 0)
      throw UsageError("--rate belongs to --protocol h36m-mpjpe (a log says its own rate)");
    const bool levels = a->levels == "auto" ? h36m : a->levels == "on";
    const double window_s =
        a->window_s > 0 ? a->window_s
                        : (h36m ? app::kDefaultMpjpePriorWindowS : app::kDefaultPriorWindowS);
    std::vector<std::string> every_input;
    std::vector<std::vector<std::string>> groups;  // logs per group
    if (h36m)
      for (const auto& in : a->inputs) groups.push_back({in});
    else
      groups = app::log_groups(a->inputs);
    for (const auto& g : groups)
      for (const auto& f : g) every_input.push_back(f);
    sim::refuse_inputs(a->out, every_input);
    app::PriorLayout layout;
    if (h36m) {
      layout = app::mpjpe_prior_layout(
          a->rate_hz, std::max(2, static_cast<int>(std::lround(window_s * a->rate_hz))),
          std::max(1, static_cast<int>(std::lround(a->horizon_s * a->rate_hz))), levels);
    } else {
      const sim::LogHeader first = sim::read_log(groups.front().front()).header;
      layout = app::log_prior_layout(first.sites, first.rate_hz, window_s, a->horizon_s);
      layout.levels = levels;
    }
    if (verbose()) {
      std::ostringstream s;
      s << "protocol: " << a->protocol << "; " << groups.size() << " groups, " << every_input.size()
        << " inputs; window " << layout.window << " frames, horizon " << layout.horizon
        << " frames at " << layout.rate_hz << " Hz; levels " << (levels ? "on" : "off");
      detail(s.str());
    }
    const bool tty = show_progress();
    std::vector<app::PriorStats> stats;
    std::size_t done = 0;
    for (std::size_t g = 0; g < groups.size(); ++g) {
      if (verbose())
        for (const auto& f : groups[g]) detail("reading " + f);
      stats.push_back(h36m ? app::mpjpe_prior_stats(groups[g].front(), layout)
                           : app::group_stats(layout, a->inputs[g], groups[g]));
      done += groups[g].size();
      if (tty) std::fprintf(stderr, "\rtakens: read %zu/%zu inputs ", done, every_input.size());
    }
    if (tty) std::fprintf(stderr, "\n");
    const app::Prior prior = app::fit_prior(
        stats,
        [tty](int d, int total) {
          if (tty) std::fprintf(stderr, "\rtakens: fitting, %d/%d steps ", d, total);
          if (tty && d == total) std::fprintf(stderr, "\n");
        },
        a->max_rank);
    app::write_prior(a->out, prior);
    if (quiet()) return;
    std::cerr << "takens: wrote " << a->out << ": " << layout.channels() << " channels ("
              << layout.sites.size() << " sites) at " << layout.rate_hz << " Hz, " << layout.window
              << " frames of context, " << layout.horizon << " ahead; "
              << static_cast<long long>(prior.origins) << " origins in " << stats.size()
              << " groups\n";
    std::cerr << "takens: held-out RMS error (" << layout.units << ") and ridge by horizon:";
    for (std::size_t h = 0; h < prior.heldout_rms.size(); ++h)
      if (std::isfinite(prior.heldout_rms[h]))
        std::cerr << " " << h + 1 << ":" << std::setprecision(3) << prior.heldout_rms[h] << "@"
                  << prior.ridge[h];
    std::cerr << "\n";
    if (prior.rank > 0 && !std::isfinite(prior.rank_relative_error))
      std::cerr << "takens: rank " << prior.rank << " of "
                << std::min(layout.features(), layout.targets())
                << " (--max-rank; one group: nothing to leave out)\n";
    else if (prior.rank > 0)
      std::cerr << "takens: rank " << prior.rank << " of "
                << std::min(layout.features(), layout.targets())
                << " (the worst held-out group's error " << std::setprecision(3)
                << prior.rank_relative_error << " of full rank's)\n";
    else
      std::cerr << "takens: full rank ("
                << (stats.size() < 2 ? "one group: nothing to leave out"
                                     : "no smaller rank served the held-out groups as well")
                << ")\n";
  });
}

}  // namespace takens::cli
