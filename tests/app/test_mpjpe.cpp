// SPDX-License-Identifier: Apache-2.0
// The field's MPJPE benchmark: its window generator, the joint rebuild, the scoring, and the
// numbers on S5 against the independent numpy implementation (where ../shared is present).
#include "data_path.hpp"
#include "takens/app/mpjpe.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

namespace {

using namespace takens::app;
namespace mp = takens::app::mpjpe;

TEST(NumpyRandint, DrawsWhatNumpysRandomStateDraws) {
  // numpy 1.24: r = RandomState(1234567890); [r.randint(16, 1350) for _ in range(3)], then
  // [r.randint(0, 2**20) for _ in range(2)], [r.randint(-5, 3) for _ in range(4)], r.randint(0, 1)
  NumpyRandint r(1234567890);
  EXPECT_EQ(r.next(16, 1350), 1087);
  EXPECT_EQ(r.next(16, 1350), 1180);
  EXPECT_EQ(r.next(16, 1350), 1329);
  EXPECT_EQ(r.next(0, 1 << 20), 732075);
  EXPECT_EQ(r.next(0, 1 << 20), 205929);
  for (int v : {-1, 1, -4, -1}) EXPECT_EQ(r.next(-5, 3), v);
  EXPECT_EQ(r.next(0, 1), 0);
}

TEST(MpjpeWindows, TheFirstWalkingStartsAndTheirOrder) {
  // S5 Walking: take 1 has 1500 frames at 25 Hz, take 2 1261 (h36m-mpjpe-windows-S5.csv).
  const auto w = mpjpe_windows(1500, 1261);
  ASSERT_EQ(w.size(), 256u);
  EXPECT_EQ(w[0].take, 0);
  EXPECT_EQ(w[0].start, 1087);
  EXPECT_EQ(w[1].take, 1);
  EXPECT_EQ(w[1].start, 955);
  EXPECT_EQ(w[2].start, 1145);
  EXPECT_EQ(w[3].start, 332);
  for (const auto& x : w) {
    EXPECT_GE(x.start, mp::kStartLow);
    EXPECT_LT(x.start, (x.take == 0 ? 1500 : 1261) - mp::kStartMargin);
  }
  EXPECT_THROW(mpjpe_windows(1500, 166), takens::sim::Failure);
}

TEST(MpjpeWindows, ReproducesEveryStartOfTheReferenceTestVector) {
  const auto csv = takens::test::source_dir() / "../shared/reference/h36m-mpjpe-windows-S5.csv";
  if (!std::filesystem::exists(csv))
    GTEST_SKIP() << "needs " << csv << " (absent in this clone: test vector skipped)";
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);  // action,take_file,frames_50hz,frames_25hz,window,start_25hz
  struct Ref {
    std::map<int, int> frames;  // take index -> 25 Hz frames
    std::vector<int> starts;
  };
  std::map<std::string, Ref> ref;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream s(line);
    for (std::string c; std::getline(s, c, ',');) f.push_back(c);
    ASSERT_EQ(f.size(), 6u) << line;
    Ref& r = ref[f[0]];
    const int window = std::stoi(f[4]);
    r.frames[window % 2] = std::stoi(f[3]);
    ASSERT_EQ(static_cast<int>(r.starts.size()), window);
    r.starts.push_back(std::stoi(f[5]));
  }
  ASSERT_EQ(ref.size(), 14u);
  std::size_t checked = 0;
  for (const auto& [action, r] : ref) {
    const auto w = mpjpe_windows(r.frames.at(0), r.frames.at(1));
    ASSERT_EQ(w.size(), r.starts.size()) << action;
    for (std::size_t i = 0; i < w.size(); ++i, ++checked) {
      EXPECT_EQ(w[i].take, static_cast<int>(i % 2));
      EXPECT_EQ(w[i].start, r.starts[i]) << action << " window " << i;
    }
  }
  EXPECT_EQ(checked, 3584u);
}

// A skeleton posed by forward kinematics: random joint rotations, the subject's own bone
// lengths (the standard ones scaled per bone), a global rotation and translation.
std::vector<double> posed_rows(int frames, std::uint32_t seed, const Eigen::Matrix3d& global,
                               const Eigen::Vector3d& shift) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<double> rows(96 * static_cast<std::size_t>(frames));
  for (int k = 0; k < frames; ++k) {
    std::array<Eigen::Matrix3d, 32> rot;
    std::array<Eigen::Vector3d, 32> pos;
    for (int j = 0; j < 32; ++j) {
      const Eigen::Matrix3d local =
          Eigen::AngleAxisd(0.6 * u(gen), Eigen::Vector3d(u(gen), u(gen), u(gen)).normalized())
              .toRotationMatrix();
      const int p = mp::kParents[j];
      // A standard-like offset direction per joint (fixed), and a subject length 0.8-1.2 x.
      const Eigen::Vector3d dir =
          Eigen::Vector3d(std::sin(j + 1.0), std::cos(3.0 * j), 0.7).normalized();
      const double length = mp::kBoneLengthsMm[j] * (1.0 + 0.2 * std::sin(7.0 * j));
      if (p < 0) {
        rot[j] = global * local;
        pos[j] = shift + Eigen::Vector3d(10.0 * k, 0, 900);
      } else {
        rot[j] = rot[p] * local;
        pos[j] = pos[p] + rot[p] * (length * dir);
      }
      for (int c = 0; c < 3; ++c)
        rows[static_cast<std::size_t>(3 * j + c) * frames + k] = pos[j](c);
    }
  }
  return rows;
}

TEST(MpjpeRebuild, StandardBoneLengthsRootAtZeroHipsOnX) {
  const int n = 7;
  const auto rows = posed_rows(n, 1, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  std::vector<double> out(96 * n);
  ASSERT_EQ(rebuild_standard_joints(rows.data(), n, out.data()), static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    const double* f = out.data() + 96 * k;
    auto joint = [&](int j) { return Eigen::Vector3d(f[3 * j], f[3 * j + 1], f[3 * j + 2]); };
    EXPECT_LT(joint(0).norm(), 1e-12);
    for (int j = 1; j < 32; ++j)
      EXPECT_NEAR((joint(j) - joint(mp::kParents[j])).norm(), mp::kBoneLengthsMm[j], 1e-9)
          << "joint " << j;
    const Eigen::Vector3d hips = joint(6) - joint(1);
    EXPECT_NEAR(hips.y(), 0, 1e-9);
    EXPECT_NEAR(hips.z(), 0, 1e-9);
    EXPECT_GT(hips.x(), 0);
    EXPECT_NEAR(joint(11).z(), 0, 1e-9);  // the spine in the x-y plane
    EXPECT_GT(joint(11).y(), 0);
  }
}

TEST(MpjpeRebuild, InvariantToTheGlobalRotationAndTranslation) {
  const int n = 5;
  const auto a = posed_rows(n, 2, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(2.1, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  const auto b = posed_rows(n, 2, turn, Eigen::Vector3d(-3000, 1234.5, 77));
  std::vector<double> ra(96 * n), rb(96 * n);
  rebuild_standard_joints(a.data(), n, ra.data());
  rebuild_standard_joints(b.data(), n, rb.data());
  for (std::size_t i = 0; i < ra.size(); ++i) EXPECT_NEAR(ra[i], rb[i], 1e-8) << i;
}

TEST(MpjpeRebuild, NonFiniteOrDegenerateFramesAreNamed) {
  const int n = 4;
  auto rows = posed_rows(n, 3, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  std::vector<double> out(96 * n);
  rows[static_cast<std::size_t>(3 * 5 + 1) * n + 2] = 1e308 * 10;  // frame 2, joint 5: inf
  EXPECT_EQ(rebuild_standard_joints(rows.data(), n, out.data()), 2u);
  rows = posed_rows(n, 3, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  for (int c = 0; c < 3; ++c)  // frame 1: both hips on the root, the hip line has no direction
    for (int j : {1, 6})
      rows[static_cast<std::size_t>(3 * j + c) * n + 1] = rows[static_cast<std::size_t>(c) * n + 1];
  EXPECT_EQ(rebuild_standard_joints(rows.data(), n, out.data()), 1u);
}

TEST(MpjpePublished, TheProjectsCsvOfPublishedRows) {
  const auto& p = published_mpjpe();
  ASSERT_GE(p.size(), 4u);
  EXPECT_EQ(p[0].model, "Zero-Vel");
  EXPECT_DOUBLE_EQ(p[0].mean_mm[0], 23.8);
  EXPECT_DOUBLE_EQ(p[0].mean_mm[7], 136.6);
  bool simlpe = false;
  for (const auto& r : p)
    if (r.model == "siMLPe") {
      simlpe = true;
      EXPECT_EQ(r.source, "Guo et al., WACV 2023, Table 1");  // a quoted field with a comma
      EXPECT_DOUBLE_EQ(r.mean_mm[3], 57.3);
      EXPECT_TRUE(std::isnan(r.mean_mm[4]));
    }
  EXPECT_TRUE(simlpe);
}

// The numpy reference rows of ../shared/reference/h36m-mpjpe-S5.csv: method -> average row.
std::map<std::string, std::array<double, 8>> reference_averages() {
  std::map<std::string, std::array<double, 8>> out;
  std::ifstream in(takens::test::source_dir() / "../shared/reference/h36m-mpjpe-S5.csv");
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    if (line.rfind("numpy reference", 0) != 0) continue;
    std::vector<std::string> f;
    std::stringstream s(line);
    for (std::string c; std::getline(s, c, ',');) f.push_back(c);
    if (f.size() != 11 || f[2] != "average") continue;
    std::array<double, 8> v{};
    for (int h = 0; h < 8; ++h)
      v[static_cast<std::size_t>(h)] = std::stod(f[3 + static_cast<std::size_t>(h)]);
    out[f[1]] = v;
  }
  return out;
}

TEST(MpjpeRealData, S5ZeroVelocityAndThePapersDmddAgreeWithTheNumpyReference) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  const auto ref = reference_averages();
  if (ref.count("zero") == 0 || ref.count("dmdd50_d80") == 0 || ref.count("dmdd25_d30") == 0)
    GTEST_SKIP() << "needs ../shared/reference/h36m-mpjpe-S5.csv";
  std::vector<std::string> missing;
  const auto actions = mpjpe_actions(takens::test::shared_data() / "h36m/S5", &missing);
  ASSERT_EQ(actions.size(), 14u);
  EXPECT_EQ(missing, std::vector<std::string>{"discussion"});
  MpjpeSettings o;
  o.methods = {Method::kZero, Method::kDmdd};
  const auto rows50 = evaluate_mpjpe(actions, o);
  o.methods = {Method::kDmdd, Method::kCv};
  o.rate_hz = 25;
  o.context = 50;
  o.delays = 30;
  const auto rows25 = evaluate_mpjpe(actions, o);
  auto average = [](const std::vector<MpjpeRow>& rows, const std::string& m) {
    for (const auto& r : rows)
      if (r.method == m && r.action == "average") return r;
    ADD_FAILURE() << "no average row for " << m;
    return MpjpeRow{};
  };
  const auto zero = average(rows50, "zero");
  EXPECT_EQ(zero.windows, 3584u);
  for (int h = 0; h < 8; ++h) {
    const auto i = static_cast<std::size_t>(h);
    EXPECT_NEAR(zero.mean_mm[i], ref.at("zero")[i], 0.005 * ref.at("zero")[i]) << h;
    if (h < 4) {  // 80-400 ms: past them the paper's DMDd is unstable on a few windows
      EXPECT_NEAR(average(rows50, "dmdd").mean_mm[i], ref.at("dmdd50_d80")[i],
                  0.01 * ref.at("dmdd50_d80")[i])
          << h;
      EXPECT_NEAR(average(rows25, "dmdd").mean_mm[i], ref.at("dmdd25_d30")[i],
                  0.01 * ref.at("dmdd25_d30")[i])
          << h;
    }
    if (ref.count("cvel")) {  // constant velocity on the models' 25 Hz frames
      EXPECT_NEAR(average(rows25, "cv").mean_mm[i], ref.at("cvel")[i], 0.005 * ref.at("cvel")[i]);
    }
    EXPECT_DOUBLE_EQ(zero.worse_than_zero[i], 0.0);
  }
  EXPECT_EQ(average(rows50, "dmdd").failed + average(rows50, "zero").failed, 0u);
}

TEST(MpjpeSettingsCheck, ContextRateAndDelaysOutsideTheirRangesAreRefused) {
  std::vector<MpjpeAction> none;
  MpjpeSettings o;
  o.rate_hz = 30;
  EXPECT_THROW(evaluate_mpjpe(none, o), takens::sim::Failure);
  o.rate_hz = 50;
  o.context = mpjpe_max_context(50) + 1;
  EXPECT_THROW(evaluate_mpjpe(none, o), takens::sim::Failure);
  o.context = 100;
  o.delays = 98;
  EXPECT_THROW(evaluate_mpjpe(none, o), takens::sim::Failure);
  EXPECT_EQ(mpjpe_max_context(50), 131);
  EXPECT_EQ(mpjpe_max_context(25), 66);
}

}  // namespace
