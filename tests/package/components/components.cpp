// SPDX-License-Identifier: Apache-2.0
// Links Takens::app (and so Takens::sim) and Takens::drivers from an installed prefix: writes a two-row log and reads
// it back (sim), and pops a frame from an empty assembler (drivers), so both libraries' code is
// linked in.
#include <takens/drivers/frame_assembler.hpp>
#include <takens/sim/log.hpp>

#include <cstdio>
#include <filesystem>

int main() {
  takens::sim::AccelerometerLog log;
  log.header.sites = {"RightHand"};
  log.header.rate_hz = 100;
  log.header.model = "ideal";
  log.header.frame = "world";
  log.header.source = "components.cpp";
  log.t_s = Eigen::Vector2d(0.0, 0.01);
  log.accel = Eigen::MatrixXd::Constant(3, 2, 9.81);
  log.present = Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic>::Constant(1, 2, true);
  const auto path = (std::filesystem::temp_directory_path() / "takens-components.csv").string();
  takens::sim::write_log(path, log);
  const auto back = takens::sim::read_log(path);
  std::filesystem::remove(path);
  takens::drivers::AssemblerSettings settings;
  takens::drivers::FrameAssembler assembler(settings);
  const bool nothing = !assembler.pop(0).has_value();  // no sample pushed: no frame
  std::printf("%d samples read back, assembler empty: %d\n", back.samples(), nothing ? 1 : 0);
  return back.samples() == 2 && nothing ? 0 : 1;
}
