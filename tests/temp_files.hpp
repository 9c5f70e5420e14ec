// SPDX-License-Identifier: Apache-2.0
// A test binary's temporary files: named by a prefix of its own and the process id (CTest runs
// the tests of one binary in parallel processes), and removed at the end of a run in which every
// test passed; after a failure they are kept to be looked at.
#pragma once

#include <gtest/gtest.h>

#include <unistd.h>
#include <filesystem>
#include <string>
#include <system_error>

namespace takens::test {

// "KIND_PID_": the start of every temporary name of this process.
inline std::string temp_prefix(const std::string& kind) {
  return kind + "_" + std::to_string(getpid()) + "_";
}

// Registered once per binary: testing::AddGlobalTestEnvironment(new RemoveTemporariesOnSuccess(p)).
class RemoveTemporariesOnSuccess : public testing::Environment {
 public:
  explicit RemoveTemporariesOnSuccess(std::string prefix) : prefix_(std::move(prefix)) {}
  void TearDown() override {
    if (!testing::UnitTest::GetInstance()->Passed()) return;
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(testing::TempDir(), ec))
      if (e.path().filename().string().rfind(prefix_, 0) == 0)
        std::filesystem::remove_all(e.path(), ec);
  }

 private:
  std::string prefix_;
};

}  // namespace takens::test
