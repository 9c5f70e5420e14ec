// SPDX-License-Identifier: Apache-2.0
// GatedAnticipator: against a plain reference written from its header's description (the three
// experts run separately, every forecast kept, the errors' means and the mix recomputed), in
// double and float; and its refusals.
#include "takens/stream/gated_anticipator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <vector>

namespace {

constexpr int kC = 3, kCtx = 60, kCols = 50, kH = 12;
template <typename S>
using Core = takens::GatedAnticipator<S, kC, kCtx, kCols, kH>;
template <typename S>
using Adaptive = takens::AdaptiveAnticipator<S, kC, kCtx, kCols, kH>;

// A prior of window 4 whose weights are fixed numbers (its training is app's; here the core
// only reads it): a damped version of constant velocity plus a little cross-talk.
template <typename S>
struct TestPrior {
  int window = 4, horizon = kH;
  std::vector<S> fmean, tmean, w;
  TestPrior() {
    const int p = kC * (window - 1), q = kC * horizon;
    fmean.assign(static_cast<std::size_t>(p), S(0.01));
    tmean.assign(static_cast<std::size_t>(q), S(0));
    w.assign(static_cast<std::size_t>(p * q), S(0));
    for (int h = 1; h <= horizon; ++h)
      for (int c = 0; c < kC; ++c) {
        w[static_cast<std::size_t>(c * q + (h - 1) * kC + c)] = S(0.8 * h);  // newest change
        w[static_cast<std::size_t>(((c + 1) % kC) * q + (h - 1) * kC + c)] = S(0.05);
      }
  }
  takens::PriorView<S> view() const {
    return {kC, window, horizon, false, fmean.data(), tmean.data(), w.data()};
  }
};

std::vector<std::array<double, kC>> motion(int frames, std::uint32_t seed) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> noise(0, 0.05);
  std::vector<std::array<double, kC>> x(static_cast<std::size_t>(frames));
  for (int k = 0; k < frames; ++k)
    for (int c = 0; c < kC; ++c)
      x[static_cast<std::size_t>(k)][static_cast<std::size_t>(c)] =
          std::sin(0.11 * k * (c + 1)) + 0.5 * std::sin(0.031 * k + c) + noise(gen);
  return x;
}

template <typename S>
void expect_equal_to_the_reference(double tol) {
  const TestPrior<S> prior;
  typename Core<S>::Settings s;
  s.channels = kC;
  s.context = kCtx;
  s.delays = kCtx - 30;
  s.prior = prior.view();
  s.gate_horizon = 10;
  auto core = std::make_unique<Core<S>>();
  ASSERT_EQ(core->configure(s), takens::Status::kOk);
  auto adaptive = std::make_unique<Adaptive<S>>();
  ASSERT_EQ(adaptive->configure(s), takens::Status::kOk);

  const int H = 10;
  const std::vector<int> scored = {1, 2, 4, 8, 10};
  const auto x = motion(400, 7);
  // The reference's state: every expert's forecast at every origin, the means.
  std::map<int, std::array<std::vector<double>, 3>> kept;  // origin -> expert -> H x C
  std::array<std::vector<double>, 3> mse, log_mse, count;
  for (auto& v : mse) v.assign(scored.size() * kC, 0.0);
  for (auto& v : log_mse) v.assign(scored.size() * kC, 0.0);
  for (auto& v : count) v.assign(scored.size() * kC, 0.0);
  const double keep = 1.0 - 1.0 / kCtx;
  int compared = 0;
  for (int n = 0; n < 400; ++n) {
    std::array<S, kC> f{};
    for (int c = 0; c < kC; ++c)
      f[static_cast<std::size_t>(c)] = static_cast<S>(x[std::size_t(n)][std::size_t(c)]);
    const takens::Status st = core->push(std::span<const S>(f));
    const takens::Status sa = adaptive->push(std::span<const S>(f));
    // Score the forecasts that aimed at frame n.
    for (std::size_t k = 0; k < scored.size(); ++k) {
      const int origin = n - scored[k];
      if (!kept.count(origin)) continue;
      for (int c = 0; c < kC; ++c) {
        // The log's floor: the means' before this frame's errors.
        double sum_m = 0;
        for (int e = 0; e < 3; ++e) sum_m += mse[std::size_t(e)][k * kC + std::size_t(c)];
        const double tiny = std::max(sum_m * 1e-6 / 3, std::numeric_limits<double>::min());
        for (int e = 0; e < 3; ++e) {
          const double d = kept[origin][std::size_t(e)][std::size_t((scored[k] - 1) * kC + c)] -
                           double(f[std::size_t(c)]);
          double& m = mse[std::size_t(e)][k * kC + std::size_t(c)];
          double& l = log_mse[std::size_t(e)][k * kC + std::size_t(c)];
          double& cnt = count[std::size_t(e)][k * kC + std::size_t(c)];
          m = cnt == 0 ? d * d : keep * m + (1 - keep) * d * d;
          l = cnt == 0 ? std::log(d * d + tiny) : keep * l + (1 - keep) * std::log(d * d + tiny);
          ++cnt;
        }
      }
    }
    if (sa != takens::Status::kOk) {
      EXPECT_EQ(st, takens::Status::kNotReady);
      continue;
    }
    ASSERT_EQ(st, takens::Status::kOk) << n;
    std::array<std::vector<double>, 3> ex;
    std::vector<S> a(static_cast<std::size_t>(H * kC));
    ASSERT_EQ(adaptive->forecast(H, std::span<S>(a)), takens::Status::kOk);
    ex[1].assign(a.begin(), a.end());
    std::vector<S> phi(static_cast<std::size_t>(prior.view().features())),
        p(static_cast<std::size_t>(H * kC));
    std::vector<std::array<S, kC>> back(4);
    for (int b = 0; b < 4; ++b)
      for (int c = 0; c < kC; ++c)
        back[std::size_t(b)][std::size_t(c)] =
            static_cast<S>(x[std::size_t(n - b)][std::size_t(c)]);
    takens::prior_features(
        prior.view(), [&](int b) { return back[std::size_t(b)].data(); }, phi.data());
    ASSERT_EQ(takens::prior_forecast<S>(prior.view(), phi, std::span<const S>(f), H, p),
              takens::Status::kOk);
    ex[0].assign(p.begin(), p.end());
    for (int j = 0; j < H; ++j)
      for (int c = 0; c < kC; ++c) ex[2].push_back(double(f[std::size_t(c)]));
    kept[n] = ex;
    // The mix, from the description.
    std::vector<S> got(static_cast<std::size_t>(H * kC));
    ASSERT_EQ(core->forecast(H, std::span<S>(got)), takens::Status::kOk);
    for (int j = 1; j <= H; ++j) {
      std::size_t k = 0;
      for (std::size_t i = 1; i < scored.size(); ++i)
        if (std::abs(std::log(double(scored[i]) / j)) < std::abs(std::log(double(scored[k]) / j)))
          k = i;
      for (int c = 0; c < kC; ++c) {
        bool known = true;
        double sum_m = 0;
        for (int e = 0; e < 3; ++e) {
          known = known && count[std::size_t(e)][k * kC + std::size_t(c)] > 0;
          sum_m += mse[std::size_t(e)][k * kC + std::size_t(c)];
        }
        const double tiny = std::max(sum_m * 1e-6 / 3, std::numeric_limits<double>::min());
        double w[3], sum = 0, v = 0;
        for (int e = 0; e < 3; ++e) {
          const double m = mse[std::size_t(e)][k * kC + std::size_t(c)] + tiny;
          // Over the cube of the mean squared error and the geometric mean squared error.
          const double g = std::exp(log_mse[std::size_t(e)][k * kC + std::size_t(c)]);
          sum += w[e] = known ? 1.0 / (m * m * m * g) : 1.0;
        }
        for (int e = 0; e < 3; ++e)
          v += w[e] / sum * ex[std::size_t(e)][std::size_t((j - 1) * kC + c)];
        double lo = 1e300, hi = -1e300;
        for (int b = 0; b < kCtx && n - b >= 0; ++b) {
          const double y = double(static_cast<S>(x[std::size_t(n - b)][std::size_t(c)]));
          lo = std::min(lo, y);
          hi = std::max(hi, y);
        }
        v = std::clamp(v, lo, hi);
        EXPECT_NEAR(double(got[std::size_t((j - 1) * kC + c)]), v, tol * (1 + std::abs(v)))
            << "frame " << n << " j " << j << " channel " << c;
        ++compared;
      }
    }
  }
  EXPECT_GT(compared, 300 * 10 * kC);
  EXPECT_GT(core->stats().gate_scored, 0u);
  // Trust is a distribution over the experts at each scored horizon.
  for (int k = 0; k < core->scored_horizons(); ++k)
    EXPECT_NEAR(core->trust(0, k) + core->trust(1, k) + core->trust(2, k), 1.0, 1e-9);
  // A range of targets (one site's axes) is the mean of its targets' shares; the mean over all
  // targets is trust(e, k).
  for (int k = 0; k < core->scored_horizons(); ++k)
    for (int e = 0; e < 3; ++e) {
      double sum = 0;
      for (int t = 0; t < kC; ++t) sum += double(core->trust(e, k, t, 1));
      EXPECT_NEAR(sum / kC, double(core->trust(e, k)), 1e-9);
      EXPECT_NEAR(double(core->trust(e, k, 0, 2)),
                  (double(core->trust(e, k, 0, 1)) + double(core->trust(e, k, 1, 1))) / 2, 1e-9);
    }
  EXPECT_EQ(core->trust(0, 0, kC - 1, 2), 0) << "a range past the targets";
}

TEST(GatedAnticipator, DoubleEqualsThePlainReference) {
  expect_equal_to_the_reference<double>(1e-9);
}
TEST(GatedAnticipator, FloatEqualsThePlainReference) {
  expect_equal_to_the_reference<float>(2e-3);
}

TEST(GatedAnticipator, RefusesAMissingOrUnfitPrior) {
  const TestPrior<double> prior;
  auto core = std::make_unique<Core<double>>();
  Core<double>::Settings s;
  s.channels = kC;
  s.context = kCtx;
  s.delays = kCtx - 30;
  EXPECT_EQ(core->configure(s), takens::Status::kBadArgument);  // no prior
  s.prior = prior.view();
  s.gate_horizon = kH + 1;
  EXPECT_EQ(core->configure(s), takens::Status::kCapacityExceeded);
  s.gate_horizon = 0;
  s.channels = 2;  // the prior has 3
  EXPECT_EQ(core->configure(s), takens::Status::kBadArgument);
  s.channels = kC;
  ASSERT_EQ(core->configure(s), takens::Status::kOk);
  std::array<double, kC> bad{1, std::numeric_limits<double>::quiet_NaN(), 0};
  EXPECT_EQ(core->push(std::span<const double>(bad)), takens::Status::kNonFiniteInput);
  std::vector<double> out(kC * kH);
  EXPECT_EQ(core->forecast(1, std::span<double>(out)), takens::Status::kNotReady);
  EXPECT_EQ(core->forecast(kH + 1, std::span<double>(out)), takens::Status::kBadArgument);
}

}  // namespace
