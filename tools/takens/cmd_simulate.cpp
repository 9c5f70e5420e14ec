// SPDX-License-Identifier: Apache-2.0
// takens simulate: accelerometer readings from motion capture (BVH or Human3.6M HDF5).
#include "commands.hpp"
#include "sites.hpp"

#include "takens/sim/accelerometer.hpp"
#include "takens/sim/bvh.hpp"
#include "takens/sim/h36m.hpp"
#include "takens/sim/output_file.hpp"
#include "takens/sim/xsens_text.hpp"

#include <cstdio>
#include <filesystem>

namespace takens::cli {
namespace {

// --lowpass: far above any rate a log is simulated at (--rate's 10 kHz), so never a limit that
// matters; --scale: a file unit of a kilometre.
constexpr double kMaxLowpassHz = 1e6;
constexpr double kMaxBvhScale = 1000;

struct SimulateArgs {
  std::string motion;
  std::string sites = "M5";
  std::string model = "ideal";
  double rate_hz = 0;
  std::uint64_t seed = 1;
  double drop = 0;
  double lowpass_hz = 0;
  double scale = 0;
  std::string out;
};

}  // namespace

void add_simulate_command(CLI::App& app) {
  auto a = std::make_shared<SimulateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "simulate", "Simulate body-worn accelerometers from motion capture, into a log");
  cmd->add_option("MOTION", a->motion, "a BVH file or a Human3.6M 3D_positions .h5 file")
      ->required();
  cmd->add_option("--sites", a->sites, "M1, M5, M17 or comma-separated joint names")
      ->capture_default_str();
  cmd->add_option("--model", a->model, "ideal (the paper: second difference, world frame) or imu")
      ->check(CLI::IsMember({"ideal", "imu"}))
      ->capture_default_str();
  // Bounded as record's --rate is: a log of 10 kHz is already 100 times a body's bandwidth.
  cmd->add_option("--rate", a->rate_hz, "sensor rate in Hz, up to 10000 (0: the motion's own)")
      ->check(number_in(0, 10000, "Hz"))
      ->capture_default_str();
  cmd->add_option("--seed", a->seed,
                  "seed of noise, bias and drops: a whole number, 0 to 18446744073709551615")
      ->capture_default_str();
  cmd->add_option("--drop", a->drop, "probability that a sample is dropped")
      ->check(number_in(0, 1, "a probability"))
      ->capture_default_str();
  cmd->add_option("--lowpass", a->lowpass_hz,
                  "zero-phase low-pass of the positions first, Hz (0: none, the paper's model)")
      ->check(number_in(0, kMaxLowpassHz, "Hz"))
      ->capture_default_str();
  cmd->add_option("--scale", a->scale, "BVH: metres per file unit (0: inferred)")
      ->check(number_in(0, kMaxBvhScale, "metres per unit"));
  cmd->add_option("-o,--output", a->out, "the log to write (- for standard output)")->required();
  cmd->callback([a] {
    sim::refuse_inputs(a->out, {a->motion});
    const sim::SensorModel model = sim::parse_sensor_model(a->model);
    sim::SimulateSettings so;
    so.rate_hz = a->rate_hz;
    so.seed = a->seed;
    so.drop_probability = a->drop;
    so.lowpass_hz = a->lowpass_hz;
    const std::vector<std::string> sites = parse_sites(a->sites);
    if (sites.empty()) throw sim::Failure("--sites: no site given");
    if (verbose())
      detail("reading " + a->motion + "; sites " + a->sites + ", " + a->model + " model, rate " +
             (a->rate_hz > 0 ? std::to_string(a->rate_hz) + " Hz" : "the motion's") + ", seed " +
             std::to_string(a->seed) + ", drop " + std::to_string(a->drop) + ", low-pass " +
             std::to_string(a->lowpass_hz) + " Hz");
    const std::string ext = std::filesystem::path(a->motion).extension().string();
    sim::AccelerometerLog log;
    if (ext == ".h5" || ext == ".hdf5") {
      log = sim::simulate(sim::read_h36m(a->motion), sites, model, so);
    } else {
      sim::BvhSettings bo;
      bo.scale = a->scale;
      log = sim::simulate(sim::read_bvh(a->motion, bo), sites, model, so);
    }
    sim::write_log(a->out, log);
    if (a->out != "-" && !quiet())
      std::fprintf(stderr,
                   "takens: wrote %s: %d samples of %d sites at %g Hz (%s model, %lld dropped)\n",
                   a->out.c_str(), log.samples(), log.sites(), log.header.rate_hz, a->model.c_str(),
                   static_cast<long long>(log.dropped()));
  });
}

void add_convert_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("convert", "Convert other recordings into a Takens log");
  cmd->require_subcommand(1);
  auto files = std::make_shared<std::vector<std::string>>();
  auto out = std::make_shared<std::string>();
  CLI::App* mtw = cmd->add_subcommand(
      "xsens-mtw", "Xsens MT Manager text exports of three MTw: lower back, left foot, right foot");
  mtw->add_option("FILES", *files, "LB LF RF: the three exports")->required()->expected(3);
  mtw->add_option("-o,--output", *out, "the log to write")->required();
  mtw->callback([files, out] {
    sim::refuse_inputs(*out, *files);
    for (const auto& f : *files) detail("reading " + f);
    const auto stats = sim::convert_xsens_mtw((*files)[0], (*files)[1], (*files)[2], *out);
    if (!quiet())
      std::fprintf(
          stderr,
          "takens: wrote %s: %lld rows; dropped (Root, LeftFoot, RightFoot): %lld, %lld, %lld\n",
          out->c_str(), static_cast<long long>(stats.rows),
          static_cast<long long>(stats.dropped.at(0)), static_cast<long long>(stats.dropped.at(1)),
          static_cast<long long>(stats.dropped.at(2)));
    const auto& r = stats.repeated;
    if (r.at(0) + r.at(1) + r.at(2) > 0)
      std::fprintf(stderr, "takens: repeated PacketCounter, first sample kept: %lld, %lld, %lld\n",
                   static_cast<long long>(r[0]), static_cast<long long>(r[1]),
                   static_cast<long long>(r[2]));
  });
}

}  // namespace takens::cli
