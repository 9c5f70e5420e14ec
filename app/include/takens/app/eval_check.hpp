// SPDX-License-Identifier: Apache-2.0
// The checks of EvalSettings that each caller of evaluate() makes before it: `takens eval` and
// the Python module's eval_h36m call this one function, so both refuse the same settings with
// the same words. Each message starts with the setting's name as the caller spells it without
// dashes ("delays 0: ..."); the CLI puts "--" before it. No cost beyond a pass over the horizons.
#pragma once

#include "takens/app/eval.hpp"

namespace takens::app {

// The most worker threads evaluate() is asked for (0 asks for every hardware thread).
inline constexpr int kMaxEvalThreads = 1024;

// Throws sim::Failure for a forecast with 0 delays (plain DMD is for reconstructions), a horizon
// given twice, or threads outside 0..kMaxEvalThreads. evaluate() checks the rest (context,
// each horizon's range, delays against the context, targets among the sites).
void check_eval_settings(const EvalSettings& o);

}  // namespace takens::app
