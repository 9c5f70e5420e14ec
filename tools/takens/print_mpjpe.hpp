// SPDX-License-Identifier: Apache-2.0
// What `takens eval --protocol h36m-mpjpe` prints and draws: the benchmark's table (means per
// action, medians, the share of windows worse than zero-velocity, ratios to it), the CSV of the
// field (`method,action,mpjpe_80ms,...,mpjpe_1000ms`), JSON with every figure, and the PNG of
// MPJPE against horizon with the published models dashed.
#pragma once

#include "output.hpp"

#include "takens/app/mpjpe.hpp"

#include <string>
#include <vector>

namespace takens::cli {

struct MpjpeReport {
  std::string folder;
  std::size_t actions = 0;
  std::vector<std::string> missing;  // the benchmark's actions absent from the folder
  int rate_hz = 50, context = 0, delays = 0;
  bool published = false;  // add the published rows and their ratios
  OutputMeta meta;         // what the CSV and JSON say of themselves
};

void print_mpjpe(const std::vector<app::MpjpeRow>& rows, const MpjpeReport& report,
                 const std::string& format);
void plot_mpjpe(const std::vector<app::MpjpeRow>& rows, const MpjpeReport& report,
                const std::string& png_path);

}  // namespace takens::cli
