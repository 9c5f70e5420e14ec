// SPDX-License-Identifier: Apache-2.0
// Where tests find data: the project's bundled samples, and ../shared/data when present.
#pragma once
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace takens::test {

// Defined in the build's test_paths.cpp (from tests/test_paths.cpp.in).
extern const char* const kSourceDir;
extern const char* const kSharedData;

inline std::filesystem::path source_dir() { return kSourceDir; }

// The shared data folder, or an empty path when this clone has none.
inline std::filesystem::path shared_data() {
  std::filesystem::path p = kSharedData;
  return std::filesystem::is_directory(p) ? p : std::filesystem::path{};
}

}  // namespace takens::test

// Skips the current test, saying why, when ../shared/data/<sub> is not there.
#define TAKENS_REQUIRE_SHARED(sub)                                                        \
  do {                                                                                    \
    if (takens::test::shared_data().empty() ||                                            \
        !std::filesystem::exists(takens::test::shared_data() / (sub)))                    \
      GTEST_SKIP() << "needs ../shared/data/" << (sub)                                    \
                   << " (absent in this clone: real-data test skipped)";                  \
  } while (0)
