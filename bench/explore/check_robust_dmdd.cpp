// SPDX-License-Identifier: Apache-2.0
// Cross-check of takens::forecast_robust_dmdd against the numpy exploration.
//
// Reads a file written by bench/explore/dump_windows.py (windows, truths, numpy forecasts),
// forecasts every window in C++ and prints the largest |C++ - numpy| relative to the forecast's
// distance from zero-order hold, the worst ratio of the forecast's error to zero-order hold's,
// and the time per window. Build and run (not part of the CMake build):
//   g++ -std=c++20 -O3 -DNDEBUG -Ilib/include -isystem /usr/include/eigen3
//       bench/explore/check_robust_dmdd.cpp -o /tmp/check && /tmp/check /tmp/h36m.bin
#include "takens/batch/robust_dmdd.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>

int main(int argc, char** argv) {
  if (argc != 2) return 1;
  FILE* f = std::fopen(argv[1], "rb");
  if (!f) return 1;
  int hdr[5];
  if (std::fread(hdr, sizeof(int), 5, f) != 5) return 1;
  const int windows = hdr[0], m = hdr[1], n = hdr[2], H = hdr[3], d = hdr[4];
  takens::RobustDmddSettings<double> o;
  o.delays = d;
  double maxrel = 0, worst = 0, secs = 0;
  for (int i = 0; i < windows; ++i) {
    Eigen::MatrixXd w(m, n), t(m, H), ref(m, H), out;
    const std::size_t mn = static_cast<std::size_t>(m * n), mh = static_cast<std::size_t>(m * H);
    if (std::fread(w.data(), 8, mn, f) != mn || std::fread(t.data(), 8, mh, f) != mh ||
        std::fread(ref.data(), 8, mh, f) != mh)
      return 1;
    const auto t0 = std::chrono::steady_clock::now();
    if (takens::forecast_robust_dmdd(w, H, o, out) != takens::Status::kOk) return 2;
    secs += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const Eigen::MatrixXd zoh = w.col(n - 1).replicate(1, H);
    maxrel = std::max(maxrel, (out - ref).norm() / std::max(1e-12, (ref - zoh).norm()));
    worst = std::max(worst, (out - t).squaredNorm() / (zoh - t).squaredNorm());
  }
  std::fclose(f);
  std::printf("%d windows: max |c++ - numpy| / |numpy - zoh| = %.3g, worst error / zoh error at h=%d: %.3g, "
              "%.1f us per window\n", windows, maxrel, H, worst, 1e6 * secs / windows);
  return 0;
}
