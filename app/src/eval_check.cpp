// SPDX-License-Identifier: Apache-2.0
#include "takens/app/eval_check.hpp"

#include <string>

namespace takens::app {

void check_eval_settings(const EvalSettings& o) {
  const bool dmdd_family =
      o.method == Method::kDmdd || o.method == Method::kRobust || o.method == Method::kAdaptive;
  if (o.delays == 0 && dmdd_family && !o.reconstruct)
    throw sim::Failure(
        "delays 0: DMD with delays forecasts with 1 delay or more (0, plain DMD, is for "
        "reconstructions)");
  for (std::size_t i = 0; i < o.horizons.size(); ++i)
    for (std::size_t k = 0; k < i; ++k)
      if (o.horizons[k] == o.horizons[i])
        throw sim::Failure("horizons: " + std::to_string(o.horizons[i]) + " is given twice");
  if (o.threads < 0 || o.threads > kMaxEvalThreads)
    throw sim::Failure("threads " + std::to_string(o.threads) + ": outside 0.." +
                       std::to_string(kMaxEvalThreads) + " (0: every hardware thread)");
}

}  // namespace takens::app
