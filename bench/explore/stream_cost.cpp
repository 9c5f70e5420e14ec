// SPDX-License-Identifier: Apache-2.0
// Per-frame cost of the robust DMDd in streaming form against the paper's, same code.
//
// A prototype of what a fixed-memory streaming core does per frame, written the same way for
// both methods so that their ratio is meaningful (it is not the streaming core): frame inner
// products <x_t, x_{t-k}> into a ring, delay-vector inner products (sums of d + 1 of them) into
// a ring per model, the p x p normal equations assembled from the ring, Cholesky, solve, and
// the forecast. The paper: one model on frames (c = n - d columns), forecast by the AR
// recurrence on every channel (m p h). Robust: the frame differences, three models (c/2, c,
// 3c/2 columns), ridge, each model's recurrence on every channel (m p_j h), the velocities
// averaged and integrated. (Folding the models into one scalar filter, as robust_dmdd_filter()
// does, costs sum p_j^2 h + m L h instead: cheaper only when m > p.) The Schur-Cohn test and, rarely, the root
// clamp come on top for both (three times for the robust method). No allocation after set-up.
// Build and run (not part of the CMake build):
//   g++ -std=c++20 -O3 -DNDEBUG bench/explore/stream_cost.cpp -o /tmp/stream_cost
//   /tmp/stream_cost 51 100 80 20   (channels, context, delays, horizon: M17, Table 4)
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace {

struct Model {
  int c = 0, d = 0, p = 0;
  std::vector<double> g;   // ring of delay-vector products: g[(e % c) * c + k] = <h_e, h_{e-k}>
  std::vector<double> A, k, R;  // p x p normal matrix (Cholesky in place), AR column, response
};

struct Stream {
  int m, n, cmax, hmax;
  long t = -1;              // frames (or differences) pushed
  std::vector<double> x;    // ring of n frames, m each
  std::vector<double> band; // ring of n: band[(a % n) * cmax + k] = <x_a, x_{a-k}>
  std::vector<Model> models;

  Stream(int m_, int n_, int hmax_, const std::vector<int>& cols) : m(m_), n(n_), hmax(hmax_) {
    cmax = 0;
    for (int c : cols) cmax = std::max(cmax, c);
    x.assign(size_t(n) * m, 0.0);
    band.assign(size_t(n) * cmax, 0.0);
    for (int c : cols) {
      Model md;
      md.c = c;
      md.d = n - c;
      md.p = c - 1;
      md.g.assign(size_t(c) * c, 0.0);
      md.A.assign(size_t(md.p) * md.p, 0.0);
      md.k.assign(size_t(md.p), 0.0);
      md.R.assign(size_t(hmax) * md.p, 0.0);
      models.push_back(md);
    }
  }
  const double* frame(long a) const { return &x[size_t(a % n) * m]; }
  void push(const double* f) {
    ++t;
    for (int i = 0; i < m; ++i) x[size_t(t % n) * m + i] = f[i];
    for (int k = 0; k < cmax && k <= t; ++k) {
      const double* a = frame(t);
      const double* b = frame(t - k);
      double s = 0;
      for (int i = 0; i < m; ++i) s += a[i] * b[i];
      band[size_t(t % n) * cmax + k] = s;
    }
    for (Model& md : models) {  // newest delay vector e ends at frame t, starts at t - d
      const long e = t - md.d;
      if (e < 0) continue;
      for (int k = 0; k < md.c && k <= e; ++k) {
        double s = 0;
        for (int l = 0; l <= md.d; ++l) s += band[size_t((e + l) % n) * cmax + k];
        md.g[size_t(e % md.c) * md.c + k] = s;
      }
    }
  }
  double gram(const Model& md, long i, long j) const {  // <h_i, h_j> for i >= j (absolute)
    return md.g[size_t(i % md.c) * md.c + size_t(i - j)];
  }
  // Normal equations of the model over its last c delay vectors, Cholesky, solve.
  bool refit(Model& md, double ridge) {
    const long e = t - md.d, first = e - md.c + 1;
    const int p = md.p;
    double trace = 0;
    for (int i = 0; i < p; ++i)
      for (int j = 0; j <= i; ++j) {
        md.A[size_t(i) * p + j] = gram(md, first + i, first + j);
        if (i == j) trace += md.A[size_t(i) * p + j];
      }
    const double a = ridge * trace / p;
    for (int i = 0; i < p; ++i) {
      md.A[size_t(i) * p + i] += a;
      md.k[size_t(i)] = gram(md, e, first + i);
    }
    for (int j = 0; j < p; ++j) {  // Cholesky, lower, in place
      double s = md.A[size_t(j) * p + j];
      for (int q = 0; q < j; ++q) s -= md.A[size_t(j) * p + q] * md.A[size_t(j) * p + q];
      if (!(s > 0)) return false;
      const double r = std::sqrt(s);
      md.A[size_t(j) * p + j] = r;
      for (int i = j + 1; i < p; ++i) {
        double v = md.A[size_t(i) * p + j];
        for (int q = 0; q < j; ++q) v -= md.A[size_t(i) * p + q] * md.A[size_t(j) * p + q];
        md.A[size_t(i) * p + j] = v / r;
      }
    }
    for (int i = 0; i < p; ++i) {  // forward, then backward substitution
      double v = md.k[size_t(i)];
      for (int q = 0; q < i; ++q) v -= md.A[size_t(i) * p + q] * md.k[size_t(q)];
      md.k[size_t(i)] = v / md.A[size_t(i) * p + i];
    }
    for (int i = p - 1; i >= 0; --i) {
      double v = md.k[size_t(i)];
      for (int q = i + 1; q < p; ++q) v -= md.A[size_t(q) * p + i] * md.k[size_t(q)];
      md.k[size_t(i)] = v / md.A[size_t(i) * p + i];
    }
    return true;
  }
};

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

int main(int argc, char** argv) {
  const int m = argc > 1 ? std::atoi(argv[1]) : 51, n = argc > 2 ? std::atoi(argv[2]) : 100;
  const int d = argc > 3 ? std::atoi(argv[3]) : 80, H = argc > 4 ? std::atoi(argv[4]) : 20;
  const int c = n - d, frames = 20000;
  std::vector<double> data(size_t(frames + 1) * m);
  unsigned long long lcg = 12345;
  for (int t = 0; t <= frames; ++t)  // smooth motion plus offset and white noise (full rank)
    for (int i = 0; i < m; ++i) {
      lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
      const double noise = double(lcg >> 11) / double(1ULL << 53) - 0.5;
      data[size_t(t) * m + i] = 500.0 * (i % 3) + 100 * std::sin(0.07 * t + i) +
                                30 * std::sin(0.31 * t + 2.0 * i) + 5.0 * noise;
    }
  int failed_paper = 0, failed_robust = 0;
  double sink = 0;
  std::vector<double> out(size_t(m) * H), state(size_t(m) * size_t(n));

  // The paper: frames, one model, AR recurrence per channel.
  Stream paper(m, n, H, {c});
  double t0 = now();
  for (int t = 0; t < frames; ++t) {
    paper.push(&data[size_t(t) * m]);
    if (paper.t < n - 1) continue;
    Model& md = paper.models[0];
    if (!paper.refit(md, 0.0)) {
      ++failed_paper;
      continue;
    }
    const int p = md.p;
    for (int q = 0; q < p; ++q)
      for (int i = 0; i < m; ++i) state[size_t(q) * m + i] = paper.frame(paper.t - p + 1 + q)[i];
    for (int h = 0; h < H; ++h)
      for (int i = 0; i < m; ++i) {
        double s = 0;
        for (int q = 0; q < p; ++q) s += md.k[size_t(q)] * state[size_t((h + q) % p) * m + i];
        out[size_t(h) * m + i] = s;
        state[size_t(h % p) * m + i] = s;  // ring: the oldest slot takes the new frame
      }
    sink += out[0];
  }
  const double t_paper = (now() - t0) / (frames - n + 1);

  // Robust: differences, three models, scalar responses folded into one filter.
  const int cols[3] = {(c + 1) / 2, c, (3 * c + 1) / 2};
  Stream robust(m, n - 1, H, {cols[0], cols[1], cols[2]});
  std::vector<double> diff(static_cast<size_t>(m));
  t0 = now();
  for (int t = 1; t < frames; ++t) {
    for (int i = 0; i < m; ++i) diff[size_t(i)] = data[size_t(t) * m + i] - data[size_t(t - 1) * m + i];
    robust.push(diff.data());
    if (robust.t < n - 2) continue;
    std::fill(out.begin(), out.end(), 0.0);
    int used = 0;
    for (Model& md : robust.models) {
      if (!robust.refit(md, 1e-3)) {
        ++failed_robust;
        continue;
      }
      ++used;
      const int p = md.p;  // the recurrence on every channel's differences, summed into out
      for (int q = 0; q < p; ++q)
        for (int i = 0; i < m; ++i) state[size_t(q) * m + i] = robust.frame(robust.t - p + 1 + q)[i];
      for (int h = 0; h < H; ++h)
        for (int i = 0; i < m; ++i) {
          double v = 0;
          for (int q = 0; q < p; ++q) v += md.k[size_t(q)] * state[size_t((h + q) % p) * m + i];
          out[size_t(h) * m + i] += v;
          state[size_t(h % p) * m + i] = v;
        }
    }
    if (used == 0) continue;
    for (int i = 0; i < m; ++i) {  // mean velocity, integrated from the last frame
      double xi = data[size_t(t) * m + i];
      for (int h = 0; h < H; ++h) out[size_t(h) * m + i] = xi += out[size_t(h) * m + i] / used;
    }
    sink += out[0];
  }
  const double t_robust = (now() - t0) / (frames - n + 1);
  std::printf("m %d, context %d, delays %d, horizon %d: paper %.2f us/frame, robust %.2f us/frame, "
              "ratio %.2f; failed refits %d, %d (%g)\n", m, n, d, H, 1e6 * t_paper, 1e6 * t_robust,
              t_robust / t_paper, failed_paper, failed_robust, sink);
  return 0;
}
