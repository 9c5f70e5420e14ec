// SPDX-License-Identifier: Apache-2.0
// The trained prior: its statistics merge exactly, its fit against a plain least-squares
// reference, its file (round trip, corruption, truncation), the layout checks, and on Human3.6M
// the benchmark's bars (trained on S1, S6, S8; tested on S5) where ../shared is present.
#include "data_path.hpp"
#include "takens/app/mpjpe.hpp"
#include "takens/app/prior.hpp"

#include <gtest/gtest.h>

#include <zlib.h>
#include <Eigen/Dense>

#include <cmath>
#include <fstream>
#include <random>

namespace {

using namespace takens::app;

PriorLayout small_layout(bool levels = false) {
  PriorLayout l;
  l.signal = "acceleration";
  l.units = "m/s^2";
  l.sites = {"A", "B"};
  l.rate_hz = 100;
  l.window = 4;
  l.horizon = 3;
  l.levels = levels;
  return l;
}

// A damped two-tone motion per channel with noise; NaN dropped samples now and then.
Eigen::MatrixXd recording(int frames, std::uint32_t seed, bool drops = true) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> noise(0, 0.05);
  Eigen::MatrixXd x(6, frames);
  for (int k = 0; k < frames; ++k)
    for (int c = 0; c < 6; ++c)
      x(c, k) = std::sin(0.07 * k * (c + 1) + seed) + 0.3 * std::cos(0.19 * k + c) + noise(gen);
  if (drops)
    for (int k = 50; k < frames; k += 97) x(k % 6, k) = std::numeric_limits<double>::quiet_NaN();
  return x;
}

TEST(PriorStats, MergedStatisticsEqualOnePassToRoundOff) {
  const auto a = recording(600, 1), b = recording(500, 2);
  PriorStats one(small_layout(), "all");
  one.add(a);
  one.add(b);
  PriorStats sa(small_layout(), "a"), sb(small_layout(), "b");
  sa.add(a);
  sb.add(b);
  sa.merge(sb);
  EXPECT_EQ(sa.origins, one.origins);
  EXPECT_LT((sa.feature_gram - one.feature_gram).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((sa.cross - one.cross).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((sa.target_squares - one.target_squares).cwiseAbs().maxCoeff(), 1e-9);
  // Origins touching a dropped sample are left out: fewer than the frames allow.
  EXPECT_LT(one.origins, (600 - 6) + (500 - 6));
  PriorStats other(small_layout(true), "levels");
  EXPECT_THROW(sa.merge(other), takens::sim::Failure);
}

TEST(PriorFit, OneGroupIsRidgeAtTheDefaultStrengthOnStandardisedFeatures) {
  const PriorLayout L = small_layout();
  const auto x = recording(800, 3, false);
  PriorStats s(L, "one");
  s.add(x);
  const Prior p = fit_prior({s});
  // The plain reference: every origin's features and targets as matrices, centred,
  // standardised, (F^T F / n + lambda I)^-1 F^T Y / n.
  const int n = static_cast<int>(s.origins), pf = L.features(), q = L.targets();
  Eigen::MatrixXd F(n, pf), Y(n, q);
  const takens::PriorView<double> v{L.channels(), L.window, L.horizon, L.levels,
                                    nullptr,      nullptr,  nullptr};
  for (int t = L.window - 1, i = 0; t + L.horizon < x.cols(); ++t, ++i) {
    Eigen::VectorXd phi(pf);
    takens::prior_features(
        v, [&](int back) { return x.col(t - back).data(); }, phi.data());
    F.row(i) = phi.transpose();
    for (int h = 1; h <= L.horizon; ++h)
      Y.row(i).segment((h - 1) * L.channels(), L.channels()) =
          (x.col(t + h) - x.col(t)).transpose();
  }
  const Eigen::RowVectorXd fm = F.colwise().mean(), ym = Y.colwise().mean();
  const Eigen::MatrixXd Fc = F.rowwise() - fm, Yc = Y.rowwise() - ym;
  const Eigen::VectorXd sd = (Fc.colwise().squaredNorm() / n).cwiseSqrt().transpose();
  const Eigen::MatrixXd Fs = Fc * sd.cwiseInverse().asDiagonal();
  const Eigen::MatrixXd Ws =
      (Fs.transpose() * Fs / n + kDefaultRidge * Eigen::MatrixXd::Identity(pf, pf))
          .ldlt()
          .solve(Fs.transpose() * Yc / n);
  const Eigen::MatrixXd W = sd.cwiseInverse().asDiagonal() * Ws;
  EXPECT_LT((p.weights - W).cwiseAbs().maxCoeff(), 1e-8 * W.cwiseAbs().maxCoeff());
  EXPECT_LT((p.feature_mean - fm.transpose()).norm(), 1e-12);
  for (double r : p.ridge) EXPECT_EQ(r, kDefaultRidge);
  for (double r : p.heldout_rms) EXPECT_TRUE(std::isnan(r));  // nothing to leave out
}

TEST(PriorFit, LeaveOneGroupOutChoosesAStrengthAndReportsItsError) {
  std::vector<PriorStats> groups;
  for (std::uint32_t g = 0; g < 3; ++g) {
    groups.emplace_back(small_layout(), "g" + std::to_string(g));
    groups.back().add(recording(700, 10 + g));
  }
  const Prior p = fit_prior(groups);
  ASSERT_EQ(p.ridge.size(), 3u);
  for (double r : p.ridge)
    EXPECT_NE(std::find(kRidgeGrid.begin(), kRidgeGrid.end(), r), kRidgeGrid.end());
  for (double e : p.heldout_rms) {
    EXPECT_TRUE(std::isfinite(e));
    EXPECT_GT(e, 0);
  }
  // A forecast through lib's view: finite, and closer to the truth than holding on average.
  const auto x = recording(400, 99, false);
  const auto v = p.view();
  double err = 0, hold = 0;
  for (int t = 10; t + 3 < 400; ++t) {
    Eigen::VectorXd phi(v.features()), out(v.targets());
    takens::prior_features(
        v, [&](int back) { return x.col(t - back).data(); }, phi.data());
    const Eigen::VectorXd now = x.col(t);
    ASSERT_EQ(takens::prior_forecast<double>(
                  v, std::span<const double>(phi.data(), std::size_t(phi.size())),
                  std::span<const double>(now.data(), 6), 3,
                  std::span<double>(out.data(), std::size_t(out.size()))),
              takens::Status::kOk);
    err += (out.segment(12, 6) - x.col(t + 3)).squaredNorm();
    hold += (now - x.col(t + 3)).squaredNorm();
  }
  EXPECT_LT(err, 0.5 * hold);
}

// Six channels that are mixtures of two tones (a state of four dimensions) and a little noise:
// every horizon's targets move along a few patterns, so a rank below full serves held-out groups.
Eigen::MatrixXd low_rank_recording(int frames, std::uint32_t seed) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> noise(0, 0.02);
  Eigen::MatrixXd x(6, frames);
  for (int k = 0; k < frames; ++k)
    for (int c = 0; c < 6; ++c)
      x(c, k) = (1 + 0.2 * c) * std::sin(0.07 * k + seed) + (0.5 - 0.1 * c) * std::cos(0.19 * k) +
                noise(gen);
  return x;
}

PriorLayout long_layout() {
  PriorLayout l = small_layout();
  l.window = 5;
  l.horizon = 12;
  return l;
}

TEST(PriorFit, TheRankIsReducedRankRidgeOfTheFittedValues) {
  std::vector<PriorStats> groups;
  std::vector<Eigen::MatrixXd> xs;
  for (std::uint32_t g = 0; g < 4; ++g) {
    xs.push_back(low_rank_recording(900, 30 + g));
    groups.emplace_back(long_layout(), "g" + std::to_string(g));
    groups.back().add(xs.back());
  }
  const Prior p = fit_prior(groups);
  const PriorLayout L = long_layout();
  const int pf = L.features(), q = L.targets(), c = L.channels();
  ASSERT_GT(p.rank, 0);
  ASSERT_LT(p.rank, std::min(pf, q));
  EXPECT_TRUE(std::isfinite(p.rank_relative_error));
  EXPECT_EQ(p.weights.rows(), pf);
  EXPECT_EQ(p.weights.cols(), p.rank);
  EXPECT_EQ(p.basis.rows(), p.rank);
  EXPECT_EQ(p.basis.cols(), q);
  // The plain reference: every origin of every group stacked, centred and standardised; ridge
  // per horizon at the prior's strengths; the fitted values, each horizon's divided by the RMS
  // spread of its targets (D), and their r strongest right singular vectors V_r; the weights
  // W D^-1 V_r V_r^T D.
  std::vector<Eigen::VectorXd> fs, ys;
  const takens::PriorView<double> v{c, L.window, L.horizon, L.levels, nullptr, nullptr, nullptr};
  for (const auto& x : xs)
    for (int t = L.window - 1; t + L.horizon < x.cols(); ++t) {
      Eigen::VectorXd phi(pf), y(q);
      takens::prior_features(
          v, [&](int back) { return x.col(t - back).data(); }, phi.data());
      for (int h = 1; h <= L.horizon; ++h) y.segment((h - 1) * c, c) = x.col(t + h) - x.col(t);
      fs.push_back(phi);
      ys.push_back(y);
    }
  const int n = static_cast<int>(fs.size());
  ASSERT_EQ(n, static_cast<int>(p.origins));
  Eigen::MatrixXd F(n, pf), Y(n, q);
  for (int i = 0; i < n; ++i) {
    F.row(i) = fs[static_cast<std::size_t>(i)].transpose();
    Y.row(i) = ys[static_cast<std::size_t>(i)].transpose();
  }
  const Eigen::MatrixXd Fc = F.rowwise() - F.colwise().mean();
  const Eigen::MatrixXd Yc = Y.rowwise() - Y.colwise().mean();
  const Eigen::VectorXd sd = (Fc.colwise().squaredNorm() / n).cwiseSqrt().transpose();
  const Eigen::MatrixXd Fs = Fc * sd.cwiseInverse().asDiagonal();
  Eigen::MatrixXd Ws(pf, q);
  for (int h = 1; h <= L.horizon; ++h)
    Ws.middleCols((h - 1) * c, c) =
        (Fs.transpose() * Fs / n + p.ridge[std::size_t(h - 1)] * Eigen::MatrixXd::Identity(pf, pf))
            .ldlt()
            .solve(Fs.transpose() * Yc.middleCols((h - 1) * c, c) / n);
  Eigen::VectorXd spread(q);
  for (int h = 0; h < L.horizon; ++h)
    spread.segment(h * c, c).setConstant(
        std::sqrt(Yc.middleCols(h * c, c).squaredNorm() / (double(n) * c)));
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(Fs * Ws * spread.cwiseInverse().asDiagonal(),
                                        Eigen::ComputeThinV);
  const Eigen::MatrixXd Vr = svd.matrixV().leftCols(p.rank);
  const Eigen::MatrixXd W = sd.cwiseInverse().asDiagonal() * Ws *
                            spread.cwiseInverse().asDiagonal() * Vr * Vr.transpose() *
                            spread.asDiagonal();
  EXPECT_LT((p.full_weights() - W).cwiseAbs().maxCoeff(), 1e-7 * W.cwiseAbs().maxCoeff());
  // The factored forecast through lib's view is the product's.
  const auto fv = p.view();
  ASSERT_EQ(fv.rank, p.rank);
  const Eigen::MatrixXd full = p.full_weights();
  takens::PriorView<double> pv = fv;
  pv.rank = 0;
  pv.basis = nullptr;
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> full_rows = full;
  pv.weights = full_rows.data();
  const Eigen::VectorXd phi = fs[100], now = xs[0].col(100 + L.window - 1);
  std::vector<double> a(static_cast<std::size_t>(q)), b(static_cast<std::size_t>(q));
  const std::span<const double> phis(phi.data(), std::size_t(pf)), nows(now.data(), 6);
  ASSERT_EQ(takens::prior_forecast<double>(fv, phis, nows, L.horizon, a), takens::Status::kOk);
  ASSERT_EQ(takens::prior_forecast<double>(pv, phis, nows, L.horizon, b), takens::Status::kOk);
  for (int j = 0; j < q; ++j) EXPECT_NEAR(a[std::size_t(j)], b[std::size_t(j)], 1e-12) << j;
  // Fewer forecast frames read the first c h targets of each pattern alone.
  std::vector<double> few(static_cast<std::size_t>(3 * c));
  ASSERT_EQ(takens::prior_forecast<double>(fv, phis, nows, 3, few), takens::Status::kOk);
  for (int j = 0; j < 3 * c; ++j) EXPECT_NEAR(few[std::size_t(j)], a[std::size_t(j)], 1e-12);
}

TEST(PriorForecast, RefusesSizesAndNonFiniteInput) {
  PriorStats s(small_layout(), "one");
  s.add(recording(300, 4, false));
  const Prior p = fit_prior({s});
  const auto v = p.view();
  std::vector<double> phi(static_cast<std::size_t>(v.features()), 0.1), now(6, 1.0),
      out(static_cast<std::size_t>(v.targets()));
  using takens::Status;
  EXPECT_EQ(takens::prior_forecast<double>(v, phi, now, 4, out), Status::kBadArgument);
  EXPECT_EQ(takens::prior_forecast<double>(v, phi, now, 0, out), Status::kBadArgument);
  phi[3] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(takens::prior_forecast<double>(v, phi, now, 3, out), Status::kNonFiniteInput);
}

// A factored forecast equals the product of its arrays for ranks that fill the core's blocks
// of patterns and leave remainders (whole blocks of 16, passes of four, single patterns).
TEST(PriorForecast, AFactoredForecastIsTheProductForEveryRankShape) {
  std::mt19937 gen(7);
  std::normal_distribution<double> n01(0, 1);
  const int c = 3, window = 9, horizon = 5;
  for (int rank : {1, 3, 4, 7, 16, 17, 21, 36}) {
    takens::PriorView<double> v{c,       window,  horizon, false,  nullptr,
                                nullptr, nullptr, rank,    nullptr};
    const int f = v.features(), q = v.targets();
    const auto sized = [](int n) { return std::vector<double>(static_cast<std::size_t>(n)); };
    std::vector<double> fm = sized(f), tm = sized(q), w = sized(f * rank), b = sized(rank * q),
                        phi = sized(f), now = sized(c);
    for (auto* a : {&fm, &tm, &w, &b, &phi, &now})
      for (double& x : *a) x = n01(gen);
    v.feature_mean = fm.data();
    v.target_mean = tm.data();
    v.weights = w.data();
    v.basis = b.data();
    std::vector<double> out = sized(q);
    ASSERT_EQ(takens::prior_forecast<double>(v, phi, now, horizon, out), takens::Status::kOk);
    for (int j = 0; j < q; ++j) {
      double want = tm[std::size_t(j)] + now[std::size_t(j % c)];
      for (int r = 0; r < rank; ++r) {
        double z = 0;
        for (int i = 0; i < f; ++i)
          z += (phi[std::size_t(i)] - fm[std::size_t(i)]) * w[std::size_t(i * rank + r)];
        want += z * b[std::size_t(r * q + j)];
      }
      EXPECT_NEAR(out[std::size_t(j)], want, 1e-12 * (1 + std::abs(want))) << rank << " " << j;
    }
  }
}

// A cap on the rank (a device's budget) is kept, chosen by the same held-out rule among the
// ranks up to it; with one group there is nothing to leave out and the cap is the rank.
TEST(PriorFit, AMaxRankCapsTheRank) {
  std::vector<PriorStats> groups;
  for (std::uint32_t g = 0; g < 3; ++g) {
    groups.emplace_back(small_layout(), "g" + std::to_string(g));
    groups.back().add(recording(700, 10 + g));
  }
  for (int cap : {1, 2, 5}) {
    const Prior p = fit_prior(groups, {}, cap);
    EXPECT_GE(p.rank, 1) << cap;
    EXPECT_LE(p.rank, cap);
    EXPECT_TRUE(std::isfinite(p.rank_relative_error));
    EXPECT_EQ(p.weights.cols(), p.rank);
    EXPECT_EQ(p.basis.rows(), p.rank);
  }
  const Prior one = fit_prior({groups[0]}, {}, 2);
  EXPECT_EQ(one.rank, 2);
  EXPECT_TRUE(std::isnan(one.rank_relative_error));
  // A cap at or above full rank changes nothing.
  const Prior uncapped = fit_prior(groups);
  const Prior loose = fit_prior(groups, {}, 1000);
  EXPECT_EQ(loose.rank, uncapped.rank);
  EXPECT_EQ((loose.full_weights() - uncapped.full_weights()).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_THROW(fit_prior(groups, {}, -1), takens::sim::Failure);
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void spit(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}
std::string error_reading(const std::string& path) {
  try {
    read_prior(path);
  } catch (const takens::sim::Failure& e) {
    return e.what();
  }
  return "";
}

TEST(PriorFile, RoundTripsExactlyAndRefusesCorruptTruncatedOrForeignFiles) {
  std::vector<PriorStats> groups;
  for (std::uint32_t g = 0; g < 2; ++g) {
    groups.emplace_back(small_layout(true), "g" + std::to_string(g));
    groups.back().add(recording(500, 20 + g));
  }
  const Prior p = fit_prior(groups);
  const std::string path = testing::TempDir() + "takens_test.prior";
  write_prior(path, p);
  const Prior r = read_prior(path);
  EXPECT_EQ(r.layout.sites, p.layout.sites);
  EXPECT_EQ(r.layout.levels, true);
  EXPECT_EQ(r.weights, p.weights);  // bit for bit
  EXPECT_EQ(r.rank, p.rank);
  EXPECT_EQ(r.basis, p.basis);
  EXPECT_EQ(r.target_mean, p.target_mean);
  EXPECT_EQ(r.groups, p.groups);
  const std::string good = slurp(path);
  std::string bad = good;
  bad[bad.size() / 2] ^= 0x10;
  spit(path, bad);
  EXPECT_NE(error_reading(path).find("checksum mismatch"), std::string::npos);
  spit(path, good.substr(0, good.size() - 100));
  EXPECT_NE(error_reading(path).find("checksum"), std::string::npos) << error_reading(path);
  spit(path, good.substr(0, 10));
  EXPECT_NE(error_reading(path).find("not a Takens prior"), std::string::npos);
  spit(path, "x,y\n1,2\n");
  EXPECT_NE(error_reading(path).find("not a Takens prior"), std::string::npos);
  bad = good;
  bad[8] = 9;  // version 9
  spit(path, bad);
  EXPECT_NE(error_reading(path).find("version 9"), std::string::npos) << error_reading(path);
  EXPECT_NE(error_reading(path + ".absent").find("cannot open"), std::string::npos);
}

// A version-1 file (full weights, no rank in its header) reads as a prior of rank 0.
TEST(PriorFile, ReadsVersionOneFiles) {
  PriorStats s(small_layout(), "one");
  s.add(recording(400, 5, false));
  const Prior p = fit_prior({s});
  ASSERT_EQ(p.rank, 0);
  const std::string path = testing::TempDir() + "takens_test_v1.prior";
  write_prior(path, p);
  std::string bytes = slurp(path);
  const std::uint32_t header_bytes = std::uint8_t(bytes[12]) | std::uint8_t(bytes[13]) << 8 |
                                     std::uint8_t(bytes[14]) << 16 |
                                     std::uint32_t(std::uint8_t(bytes[15])) << 24;
  std::string header = bytes.substr(16, header_bytes);
  const auto at = header.find("\"rank\":0,");
  ASSERT_NE(at, std::string::npos) << header;
  header.erase(at, 9);
  const auto at2 = header.find("\"rank_heldout_relative_error\":null,");
  ASSERT_NE(at2, std::string::npos) << header;
  header.erase(at2, 35);
  std::string v1 = bytes.substr(0, 8);
  auto put = [&](std::uint32_t v) {
    for (int i = 0; i < 4; ++i) v1 += static_cast<char>((v >> (8 * i)) & 0xFF);
  };
  put(1);
  put(static_cast<std::uint32_t>(header.size()));
  v1 += header;
  v1 += bytes.substr(16 + header_bytes, bytes.size() - 16 - header_bytes - 4);
  put(static_cast<std::uint32_t>(
      crc32(0L, reinterpret_cast<const Bytef*>(v1.data()), static_cast<uInt>(v1.size()))));
  spit(path, v1);
  const Prior r = read_prior(path);
  EXPECT_EQ(r.rank, 0);
  EXPECT_EQ(r.weights, p.weights);
  EXPECT_TRUE(std::isnan(r.rank_relative_error));
}

TEST(PriorLayoutCheck, ThePriorSaysWhatDiffers) {
  const PriorLayout p = small_layout();
  PriorLayout s = p;
  EXPECT_EQ(p.mismatch(s), "");
  s.rate_hz = 200;
  EXPECT_EQ(p.mismatch(s), "");  // every other frame
  s.rate_hz = 150;
  EXPECT_NE(p.mismatch(s).find("100 Hz"), std::string::npos);
  s = p;
  s.sites = {"A", "C"};
  EXPECT_NE(p.mismatch(s).find("sites A,B"), std::string::npos) << p.mismatch(s);
  s = p;
  s.signal = "position";
  EXPECT_NE(p.mismatch(s).find("acceleration"), std::string::npos);
}

TEST(PriorRealData, TrainedOnS1S6S8ItMeetsTheBenchmarksBarsOnS5) {
  TAKENS_REQUIRE_SHARED("h36m/S8");
  const auto h36m = takens::test::shared_data() / "h36m";
  const PriorLayout L = mpjpe_prior_layout(25, 10, 25, true);
  std::vector<PriorStats> groups;
  for (const char* s : {"S1", "S6", "S8"}) groups.push_back(mpjpe_prior_stats(h36m / s, L));
  const Prior prior = fit_prior(groups);
  MpjpeSettings o;
  o.methods = {Method::kZero, Method::kPrior};
  o.prior = &prior;
  const auto rows = evaluate_mpjpe(mpjpe_actions(h36m / "S5"), o);
  const MpjpeRow* zero = nullptr;
  const MpjpeRow* gated = nullptr;
  for (const auto& r : rows)
    if (r.action == "average") (r.method == "zero" ? zero : gated) = &r;
  ASSERT_TRUE(zero && gated);
  const std::array<double, 4> bars = {11.5, 27.5, 60, 73};
  for (std::size_t h = 0; h < 4; ++h) EXPECT_LE(gated->mean_mm[h], bars[h]) << h;
  for (std::size_t h = 0; h < 8; ++h) {
    EXPECT_TRUE(std::isfinite(gated->mean_mm[h]));
    EXPECT_LT(gated->mean_mm[h], zero->mean_mm[h]) << h;
  }
  EXPECT_EQ(gated->failed, 0u);
}

}  // namespace
