// SPDX-License-Identifier: Apache-2.0
// The streaming anticipator against the batch DMDd on every protocol window of Human3.6M S5
// (context 100, 80 delays, h = 20), where ../shared/data is present.
//
// Each take is streamed frame by frame through one anticipator (so the rings really slide);
// when a protocol window's 100 frames are in, its forecast(20) is compared with fit_dmd's on
// the same window. Double: within 1e-6 relative with clamping off (the paper's setting), and
// with clamping on against the batch's clamp. Float: the Table 4 d = 80 mean over actions
// within 5 % of double's. The same for the robust DMDd: its streaming core against
// forecast_robust_dmdd on every window, and its Table 4 mean no worse than the paper's DMDd80.
#include "data_path.hpp"
#include "takens/stream/anticipator.hpp"
#include "takens/batch/dmd.hpp"
#include "takens/stream/robust_anticipator.hpp"
#include "takens/batch/robust_dmdd.hpp"
#include "takens/sim/h36m.hpp"
#include "takens/app/eval.hpp"

#include <gtest/gtest.h>

#include <array>
#include <map>
#include <memory>

namespace {

constexpr int kContext = 100;
constexpr int kDelays = 80;
constexpr int kHorizon = 20;
constexpr int kChunk = kContext + 50;

template <typename Scalar>
using Stream = takens::Anticipator<Scalar, 51, kContext, kContext - kDelays, kHorizon>;

struct Take {
  std::string action;
  Eigen::MatrixXd x;  // 3 sites x frames
};

std::vector<Take> load(const std::vector<std::string>& sites) {
  std::vector<Take> out;
  for (const auto& f : takens::app::h5_files_in(takens::test::shared_data() / "h36m/S5"))
    out.push_back({takens::sim::h36m_action(f),
                   takens::sim::select(takens::sim::read_h36m(f), sites).positions});
  return out;
}

// Streams every take; calls on_window(take, start, forecast m x h) at each protocol window.
template <typename Scalar, typename F>
void stream_windows(const std::vector<Take>& takes, bool clamp, F&& on_window) {
  for (const Take& t : takes) {
    const int m = static_cast<int>(t.x.rows());
    typename Stream<Scalar>::Settings cfg;
    cfg.channels = m;
    cfg.context = kContext;
    cfg.delays = kDelays;
    cfg.clamp_unstable = clamp;
    cfg.runaway_factor = 0;  // the model's own forecast, however far it goes
    auto s = std::make_unique<Stream<Scalar>>();
    ASSERT_EQ(s->configure(cfg), takens::Status::kOk);
    const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> xs = t.x.cast<Scalar>();
    Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> f(m, kHorizon);
    for (Eigen::Index k = 0; k < xs.cols(); ++k) {
      ASSERT_NE(s->push(xs.col(k).data()), takens::Status::kNonFiniteInput)
          << t.action << " " << k;
      const Eigen::Index start = k + 1 - kContext;
      if (start >= 0 && start % kChunk == 0 && start + kChunk <= xs.cols()) {
        ASSERT_EQ(s->forecast(kHorizon, f.data()), takens::Status::kOk) << t.action << " " << start;
        on_window(t, start, f.template cast<double>().eval());
      }
    }
  }
}

Eigen::MatrixXd batch_forecast(const Take& t, Eigen::Index start, bool clamp) {
  takens::DmdSettings<double> o;  // the paper's: SVD, numerical rank, second-column amplitudes
  o.clamp_unstable = clamp;
  // Clamping acts on L^(j - anchor): only with the amplitudes fitted on the newest column does
  // it start from the last frame, as a streaming forecast must (unclamped the two fits agree).
  if (clamp) o.amplitudes = takens::AmplitudeFit::kNewestColumn;
  takens::DmdModel<double> model;
  EXPECT_EQ(takens::fit_dmd(t.x.middleCols(start, kContext), kDelays, o, model),
            takens::Status::kOk);
  return takens::forecast(model, kHorizon);
}

void expect_equal_to_batch(const std::vector<std::string>& sites, bool clamp, double tol) {
  const auto takes = load(sites);
  double worst = 0;
  std::size_t windows = 0;
  stream_windows<double>(takes, clamp,
                         [&](const Take& t, Eigen::Index start, const Eigen::MatrixXd& f) {
                           const Eigen::MatrixXd b = batch_forecast(t, start, clamp);
                           const double rel = (f - b).norm() / b.norm();
                           worst = std::max(worst, rel);
                           EXPECT_LT(rel, tol) << t.action << " window at frame " << start;
                           ++windows;
                         });
  EXPECT_EQ(windows, 565u);
  std::printf(
      "[ stream ] %zu sites, clamp %s: max relative difference to batch %.3g over %zu windows\n",
      sites.size(), clamp ? "on" : "off", worst, windows);
}

TEST(StreamEquivalence, DoubleEqualsBatchOnEveryWindowM17) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  expect_equal_to_batch(takens::sim::site_names(takens::sim::SiteSet::kM17), false, 1e-6);
}

TEST(StreamEquivalence, DoubleEqualsBatchOnEveryWindowM5) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  expect_equal_to_batch(takens::sim::site_names(takens::sim::SiteSet::kM5), false, 1e-6);
}

TEST(StreamEquivalence, DoubleEqualsBatchOnEveryWindowM1) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  expect_equal_to_batch(takens::sim::site_names(takens::sim::SiteSet::kM1), false, 1e-6);
}

TEST(StreamEquivalence, ClampedDoubleEqualsClampedBatchM5) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  expect_equal_to_batch(takens::sim::site_names(takens::sim::SiteSet::kM5), true, 1e-6);
}

TEST(StreamEquivalence, ClampedDoubleEqualsClampedBatchM1AndM17) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  // M1 has the most unstable roots (|lambda| up to ~2 at 80 delays).
  expect_equal_to_batch(takens::sim::site_names(takens::sim::SiteSet::kM1), true, 1e-6);
  expect_equal_to_batch(takens::sim::site_names(takens::sim::SiteSet::kM17), true, 1e-6);
}

// Table 4's d = 80 column (M17, h = 20): mean over actions of each action's mean window MSE.
// Keeps every window's forecast in `forecasts`.
template <typename Scalar>
double table4_mean(const std::vector<Take>& takes, std::vector<Eigen::MatrixXd>& forecasts) {
  std::map<std::string, std::pair<double, int>> acc;
  stream_windows<Scalar>(takes, false,
                         [&](const Take& t, Eigen::Index start, const Eigen::MatrixXd& f) {
                           forecasts.push_back(f);
                           const Eigen::MatrixXd truth = t.x.middleCols(start + kContext, kHorizon);
                           auto& a = acc[t.action];
                           a.first += (f - truth).squaredNorm() / double(truth.size());
                           ++a.second;
                         });
  double mean = 0;
  for (const auto& [action, a] : acc) mean += a.first / a.second;
  return mean / double(acc.size());
}

TEST(StreamEquivalence, FloatTable4MeanWithinFivePercentOfDouble) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  const auto takes = load(takens::sim::site_names(takens::sim::SiteSet::kM17));
  std::vector<Eigen::MatrixXd> fd, ff;
  const double d = table4_mean<double>(takes, fd);
  const double f = table4_mean<float>(takes, ff);
  ASSERT_EQ(fd.size(), ff.size());
  double worst = 0;
  for (std::size_t i = 0; i < fd.size(); ++i)
    worst = std::max(worst, (ff[i] - fd[i]).norm() / fd[i].norm());
  std::printf(
      "[ stream ] Table 4 d=80 mean over actions: double %.2f, float %.2f (%+.3f %%); "
      "float vs double forecasts: max relative difference %.3g\n",
      d, f, 100.0 * (f / d - 1.0), worst);
  EXPECT_LT(worst, 1e-3);
  EXPECT_NEAR(d, 1338.1, 1.0);  // the batch's (takens eval ... --delays 80)
  EXPECT_LT(std::abs(f / d - 1.0), 0.05);
}

// The robust core: M17 x 3 = 51 channels, its largest model 3c/2 = 30 columns.
template <typename Scalar>
using RobustStream = takens::RobustAnticipator<Scalar, 51, kContext, 30, kHorizon>;

// Streams every take through the robust core; at each protocol window compares with the batch
// (double) and returns the Table 4 style mean over actions at h = 5, 10, 20.
template <typename Scalar>
std::array<double, 3> robust_means(const std::vector<Take>& takes, double tol, double* worst_out) {
  std::map<std::string, std::array<double, 4>> acc;  // sums at h = 5, 10, 20, count
  double worst = 0;
  std::size_t windows = 0;
  takens::RobustDmddSettings<double> o;
  o.delays = kDelays;
  for (const Take& t : takes) {
    const int m = static_cast<int>(t.x.rows());
    typename RobustStream<Scalar>::Settings cfg;
    cfg.channels = m;
    cfg.context = kContext;
    cfg.delays = kDelays;
    cfg.runaway_factor = 0;
    auto s = std::make_unique<RobustStream<Scalar>>();
    EXPECT_EQ(s->configure(cfg), takens::Status::kOk);
    const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> xs = t.x.cast<Scalar>();
    Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> f(m, kHorizon);
    for (Eigen::Index k = 0; k < xs.cols(); ++k) {
      EXPECT_NE(s->push(xs.col(k).data()), takens::Status::kNonFiniteInput)
          << t.action << " " << k;
      const Eigen::Index start = k + 1 - kContext;
      if (start < 0 || start % kChunk != 0 || start + kChunk > xs.cols()) continue;
      EXPECT_EQ(s->forecast(kHorizon, f.data()), takens::Status::kOk) << t.action << " " << start;
      const Eigen::MatrixXd fd = f.template cast<double>();
      Eigen::MatrixXd b;
      EXPECT_EQ(takens::forecast_robust_dmdd(t.x.middleCols(start, kContext), kHorizon, o, b),
                takens::Status::kOk);
      // Relative to the motion over the horizon (the forecasts are absolute positions, ~1 m).
      const Eigen::MatrixXd truth = t.x.middleCols(start + kContext, kHorizon);
      const double scale = (b - truth).norm() + (truth.colwise() - truth.col(0)).norm() + 1e-9;
      const double rel = (fd - b).norm() / scale;
      worst = std::max(worst, rel);
      EXPECT_LT(rel, tol) << t.action << " window at frame " << start;
      auto& a = acc[t.action];
      const int hs[3] = {5, 10, 20};
      for (int i = 0; i < 3; ++i)
        a[static_cast<std::size_t>(i)] +=
            (fd.leftCols(hs[i]) - truth.leftCols(hs[i])).squaredNorm() / double(m * hs[i]);
      a[3] += 1;
      ++windows;
    }
  }
  EXPECT_EQ(windows, 565u);
  std::array<double, 3> mean{};
  for (const auto& [action, a] : acc)
    for (std::size_t i = 0; i < 3; ++i) mean[i] += a[i] / a[3] / double(acc.size());
  *worst_out = worst;
  return mean;
}

TEST(StreamEquivalence, RobustDoubleEqualsRobustBatchAndIsNoWorseThanDmdd80) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  const auto takes = load(takens::sim::site_names(takens::sim::SiteSet::kM17));
  double worst = 0;
  const auto mean = robust_means<double>(takes, 1e-6, &worst);
  std::printf(
      "[ stream ] robust, M17, double: max relative difference to batch %.3g; mean over "
      "actions %.2f / %.2f / %.2f mm^2 at 0.1 / 0.2 / 0.4 s\n",
      worst, mean[0], mean[1], mean[2]);
  // The paper's DMDd80 in our reproduction (takens eval --delays 80): 28.28 / 196.1 / 1338.1;
  // constant velocity at 0.1 s: 39.46 (docs/beyond-the-paper.md).
  EXPECT_LE(mean[0], 28.28);
  EXPECT_LE(mean[1], 196.1);
  EXPECT_LE(mean[2], 1338.1);
  EXPECT_LE(mean[0], 39.46);
}

TEST(StreamEquivalence, RobustFloatStaysCloseToTheDoubleBatch) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  const auto takes = load(takens::sim::site_names(takens::sim::SiteSet::kM17));
  double worst = 0;
  const auto mean = robust_means<float>(takes, 1e-3, &worst);
  std::printf(
      "[ stream ] robust, M17, float frames: max relative difference to the double batch %.3g; "
      "mean over actions %.2f / %.2f / %.2f mm^2\n",
      worst, mean[0], mean[1], mean[2]);
  EXPECT_LE(mean[2], 1338.1 * 1.01);
}

}  // namespace
