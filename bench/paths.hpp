// SPDX-License-Identifier: Apache-2.0
// Where the benchmarks find data: this clone and its ../shared/data. Defined in the build's
// bench_paths.cpp (from bench/paths.cpp.in), kept off the compile lines so that the benchmarks'
// compiles do not depend on where the clone is (ccache reuses them across clones).
#pragma once

namespace takens::bench {
extern const char* const kSourceDir;
extern const char* const kSharedData;
}  // namespace takens::bench
