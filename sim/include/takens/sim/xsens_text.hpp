// SPDX-License-Identifier: Apache-2.0
// Xsens MT Manager text exports (MTw Awinda) into accelerometer logs.
//
// An export is one file per sensor: a line "Acquisition frequency: 100 Hz", a tab-separated
// column header (PacketCounter, Acc_X, Acc_Y, Acc_Z, Gyr_X..., Mag_X...; columns are found by
// name, others ignored, lines starting with "//" skipped), then one line per received packet.
// PacketCounter is written as a float ("12.0"), counts packets at the acquisition rate and wraps
// at 65536; a packet the radio lost leaves a gap in it. A packet may repeat the counter of the one
// before (a real MT Manager export repeats counter 308 with two different samples): the first
// sample of a counter is kept, later ones are dropped and counted (`repeated`), so the log holds
// one sample per counter value. Acc_* are m/s^2 in the sensor frame,
// gravity included (a sensor at rest reads +9.81 m/s^2 upward).
//
// convert_xsens_mtw() aligns the three sensors of the Xsens MTw gait recordings (lower back =
// Root, left foot = LeftFoot, right foot = RightFoot) by their unwrapped PacketCounter: one log
// row per counter value from the smallest first counter to the largest last one, timestamp
// (counter - first) / rate, and a sensor without that packet gets empty cells (a dropped sample,
// never interpolated). Cost: each file is read whole (3 doubles and one integer per packet;
// an hour at 100 Hz is about 10 MB per sensor); the log is written row by row.
// Bad input throws takens::sim::Failure "file:line: problem".
#pragma once

#include "takens/sim/log.hpp"
#include "takens/sim/motion.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace takens::sim {

struct XsensText {
  std::string path;
  double rate_hz = 0.0;               // from "Acquisition frequency: ..."
  std::vector<std::int64_t> counter;  // unwrapped PacketCounter of each packet, increasing
  Eigen::Matrix3Xd acc;               // Acc_X..Z of each packet, m/s^2
  std::int64_t gaps = 0;              // places where the counter skips values
  std::int64_t missing = 0;           // counter values skipped in all
  std::int64_t repeated = 0;          // packets dropped for repeating the counter before them
  int first_repeat_line = 0;          // 1-based line of the first of those, 0 when none
};

// Reads one MT Manager text export. Throws Failure on a missing file, a missing
// "Acquisition frequency" line or column, a bad number, or a counter that goes back (other than
// its wrap at 65536); a counter equal to the one before is a repeat (kept first, counted).
XsensText read_xsens_text(const std::string& path);

struct XsensConvertStats {
  std::int64_t rows = 0;               // log rows written (counter span of the three)
  std::vector<std::int64_t> present;   // per site: rows holding that sensor's sample
  std::vector<std::int64_t> dropped;   // per site: rows left empty
  std::vector<std::int64_t> repeated;  // per site: packets dropped for a repeated counter
};

// The three sensors aligned into a log in memory (sites Root, LeftFoot, RightFoot, model
// "xsens-mtw", frame "sensor"; header `repeated_packets` gives the repeats per site). Throws
// Failure when their rates differ.
AccelerometerLog xsens_mtw_to_log(const std::string& lower_back, const std::string& left_foot,
                                  const std::string& right_foot);
// The same written to `out_path` (a takens log, see log.hpp); returns what it wrote.
XsensConvertStats convert_xsens_mtw(const std::string& lower_back, const std::string& left_foot,
                                    const std::string& right_foot, const std::string& out_path,
                                    const LogWriterSettings& options = {});

}  // namespace takens::sim
