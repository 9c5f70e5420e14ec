// SPDX-License-Identifier: Apache-2.0
// Runs the `takens` program (TAKENS_BIN, set by CMake) as a user's shell would, for the CLI
// tests: its exit status, standard output and standard error.
#pragma once

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

namespace takens::test {

struct CliRun {
  int status = -1;
  std::string out;  // stdout (stderr goes to stderr_file)
  std::string err;
};

// Runs `ENV takens ARGS` with the shell, capturing stdout and stderr.
inline CliRun takens_env(const std::string& env, const std::string& args) {
  // One file per call and per test: CTest runs the tests of this binary in parallel processes.
  static int calls = 0;
  const auto* info = testing::UnitTest::GetInstance()->current_test_info();
  const std::string err_file =
      testing::TempDir() + "takens_cli_" + info->name() + "_" + std::to_string(++calls) + ".stderr";
  const std::string cmd = env + " '" + TAKENS_BIN + "' " + args + " 2>'" + err_file + "'";
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  std::ifstream e(err_file);
  std::stringstream ss;
  ss << e.rdbuf();
  r.err = ss.str();
  return r;
}

}  // namespace takens::test
