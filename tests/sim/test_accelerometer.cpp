// SPDX-License-Identifier: Apache-2.0
// Accelerometer simulator: second differences of known trajectories, resampling, the imu model's
// gravity, frames, noise, bias, clipping, quantisation and drops, and the bundled CMU walk.
#include "takens/sim/accelerometer.hpp"

#include "takens/sim/h36m.hpp"

#include "data_path.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <string>

namespace {

using takens::sim::AccelerometerLog;
using takens::sim::BvhMotion;
using takens::sim::Failure;
using takens::sim::kStandardGravity;
using takens::sim::Motion;
using takens::sim::SensorModel;
using takens::sim::SensorModelKind;
using takens::sim::simulate;
using takens::sim::SimulateSettings;

constexpr double kPi = std::numbers::pi;

// One joint "P" following f(t) (metres unless `unit` says otherwise).
Motion trajectory(const std::function<Eigen::Vector3d(double)>& f, int frames, double rate,
                  const std::string& unit = "m") {
  Motion m;
  m.joint_names = {"P"};
  m.positions.resize(3, frames);
  for (int k = 0; k < frames; ++k) m.positions.col(k) = f(k / rate);
  m.rate_hz = rate;
  m.unit = unit;
  m.up_axis = "z";
  m.source = "test";
  return m;
}

SensorModel ideal() {
  return takens::sim::parse_sensor_model("ideal");
}

// An imu model without noise, bias or quantisation: the exact specific force in the sensor frame.
SensorModel exact_imu() {
  SensorModel m = takens::sim::parse_sensor_model("imu");
  m.imu.noise_density_ug = 0.0;
  m.imu.bias_mg = 0.0;
  m.imu.quantize = false;
  return m;
}

TEST(Accelerometer, ParabolaGivesItsConstantAcceleration) {
  const Eigen::Vector3d a(1.5, -2.0, 9.0), v(0.3, 0.1, -1.0);
  auto f = [&](double t) -> Eigen::Vector3d { return 0.5 * a * t * t + v * t; };
  const auto log = simulate(trajectory(f, 200, 100.0), {"P"}, ideal());
  ASSERT_EQ(log.samples(), 198);  // the first and last frames have no second difference
  EXPECT_DOUBLE_EQ(log.t_s(0), 0.01);
  EXPECT_DOUBLE_EQ(log.t_s(197), 1.98);
  EXPECT_EQ(log.header.rate_hz, 100.0);
  EXPECT_EQ(log.header.frame, "world");
  for (int k = 0; k < log.samples(); ++k)
    ASSERT_LT((log.accel.col(k) - a).norm(), 1e-8) << "sample " << k;
  // The same trajectory in millimetres gives the same m/s^2.
  auto f_mm = [&](double t) -> Eigen::Vector3d { return 1000.0 * f(t); };
  const auto mm = simulate(trajectory(f_mm, 200, 100.0, "mm"), {"P"}, ideal());
  EXPECT_LT((mm.accel - log.accel).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(Accelerometer, IdealIsThePapersSecondDifference) {
  // Any trajectory: row k is (x[k+1] - 2 x[k] + x[k-1]) * rate^2, bit for bit.
  auto f = [](double t) -> Eigen::Vector3d {
    return {std::sin(3 * t) + t * t * t, std::exp(-t), std::cos(7 * t)};
  };
  const Motion m = trajectory(f, 50, 50.0);
  const auto log = simulate(m, {"P"}, ideal());
  ASSERT_EQ(log.samples(), 48);
  for (int k = 1; k <= 48; ++k) {
    const Eigen::Vector3d d =
        (m.positions.col(k + 1) - 2.0 * m.positions.col(k) + m.positions.col(k - 1)) * 2500.0;
    EXPECT_EQ(log.accel.col(k - 1), d) << k;
  }
}

TEST(Accelerometer, CircleGivesCentripetalAcceleration) {
  const double r = 0.4, w = 2 * kPi * 1.5, rate = 120.0;
  auto f = [&](double t) -> Eigen::Vector3d {
    return {r * std::cos(w * t), r * std::sin(w * t), 1.0};
  };
  const auto log = simulate(trajectory(f, 360, rate), {"P"}, ideal());
  // The second difference of a circle points to the centre, of magnitude
  // r (2 - 2 cos(w dt)) / dt^2 = w^2 r (1 - (w dt)^2 / 12 + ...).
  const double dt = 1 / rate;
  const double expected = r * (2 - 2 * std::cos(w * dt)) / (dt * dt);
  EXPECT_NEAR(expected / (w * w * r), 1.0, 0.01);
  for (int k = 0; k < log.samples(); ++k) {
    const double t = log.t_s(k);
    const Eigen::Vector3d inward(-std::cos(w * t), -std::sin(w * t), 0.0);
    ASSERT_LT((log.accel.col(k) - expected * inward).norm(), 1e-9 * expected) << k;
  }
}

TEST(Accelerometer, ResamplingKeepsKnownAccelerations) {
  // A parabola stays exact through the cubic spline, up- and down-sampling.
  const Eigen::Vector3d a(0.5, 4.0, -9.81);
  auto parabola = [&](double t) -> Eigen::Vector3d { return 0.5 * a * t * t; };
  for (const auto& [from, to] : {std::pair{120.0, 100.0}, std::pair{50.0, 100.0}}) {
    SimulateSettings o;
    o.rate_hz = to;
    const auto log =
        simulate(trajectory(parabola, static_cast<int>(3 * from) + 1, from), {"P"}, ideal(), o);
    EXPECT_EQ(log.samples(), static_cast<int>(3 * to) - 1) << from << " -> " << to;
    EXPECT_EQ(log.header.rate_hz, to);
    EXPECT_DOUBLE_EQ(log.t_s(0), 1 / to);
    for (int k = 0; k < log.samples(); ++k)
      ASSERT_LT((log.accel.col(k) - a).norm(), 1e-6) << from << " -> " << to << " sample " << k;
  }
  // A circle at 120 Hz resampled to 100 Hz: centripetal w^2 r to the 100 Hz difference's order.
  const double r = 0.3, w = 2 * kPi;
  auto circle = [&](double t) -> Eigen::Vector3d {
    return {r * std::cos(w * t), r * std::sin(w * t), 0.0};
  };
  SimulateSettings o;
  o.rate_hz = 100.0;
  const auto log = simulate(trajectory(circle, 481, 120.0), {"P"}, ideal(), o);
  for (int k = 5; k < log.samples() - 5; ++k) {  // away from the spline's ends
    const double t = log.t_s(k);
    const Eigen::Vector3d expected = -w * w * Eigen::Vector3d(circle(t));
    ASSERT_LT((log.accel.col(k) - expected).norm(), 2e-3 * w * w * r) << k;
  }
}

TEST(Accelerometer, LowPassRemovesMarkerJitterAndKeepsTheMovement) {
  // A 1 Hz swing of 10 cm plus 0.5 mm of 40 Hz jitter, at 120 Hz.
  const double A = 0.1, w = 2 * kPi, J = 0.0005, wj = 2 * kPi * 40;
  auto f = [&](double t) -> Eigen::Vector3d {
    return {A * std::sin(w * t) + J * std::sin(wj * t + 0.3), 0.0, 0.0};
  };
  const Motion m = trajectory(f, 600, 120.0);
  const auto raw = simulate(m, {"P"}, ideal());
  SimulateSettings o;
  o.lowpass_hz = 10.0;
  const auto smooth = simulate(m, {"P"}, ideal(), o);
  EXPECT_EQ(smooth.header.get("lowpass_hz"), "10");
  double raw_err = 0, smooth_err = 0;
  for (int k = 60; k < raw.samples() - 60; ++k) {
    const double truth = -w * w * A * std::sin(w * raw.t_s(k));
    raw_err = std::max(raw_err, std::abs(raw.accel(0, k) - truth));
    smooth_err = std::max(smooth_err, std::abs(smooth.accel(0, k) - truth));
  }
  EXPECT_GT(raw_err, 10.0);     // 0.5 mm at 40 Hz: 3 * 120^2 * 0.5 mm = 21.6 m/s^2
  EXPECT_LT(smooth_err, 0.02);  // of a 3.9 m/s^2 swing
  // Up to its ends, a slow trajectory passes unchanged.
  auto slow = [&](double t) -> Eigen::Vector3d { return {0.3 * t * t + 0.1 * t, 0.0, 0.0}; };
  const auto ends = simulate(trajectory(slow, 240, 120.0), {"P"}, ideal(), o);
  EXPECT_LT((ends.accel.row(0).array() - 0.6).abs().maxCoeff(), 0.02);
  o.lowpass_hz = 60.0;  // at Nyquist: no filter
  EXPECT_THROW(simulate(m, {"P"}, ideal(), o), Failure);
}

TEST(Accelerometer, CubicResampleIsExactForCubics) {
  const int n = 30;
  Eigen::VectorXd y(n);
  auto c = [](double x) { return 0.1 * x * x * x - 2 * x * x + 3 * x - 1; };
  for (int i = 0; i < n; ++i) y(i) = c(i);
  Eigen::VectorXd u(5);
  u << 0.0, 0.37, 10.5, 28.99, 29.0;
  const Eigen::VectorXd s = takens::sim::cubic_resample(y, u);
  for (int k = 0; k < u.size(); ++k) EXPECT_NEAR(s(k), c(u(k)), 1e-9) << u(k);
  Eigen::VectorXd outside(1);
  outside << 29.5;
  EXPECT_THROW(takens::sim::cubic_resample(y, outside), Failure);
}

// A single-joint BVH: the root at rest (or translating), turned by its rotation channels.
BvhMotion rigid_body(const std::string& channels, const std::string& frame_line, int frames,
                     const std::string& up = "y") {
  std::string text =
      "HIERARCHY\nROOT Body\n{\n OFFSET 0 0 0\n CHANNELS 6 " + channels +
      "\n End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: " + std::to_string(frames) +
      "\nFrame Time: 0.01\n";
  for (int f = 0; f < frames; ++f) text += frame_line + "\n";
  takens::sim::BvhSettings o;
  o.scale = 1.0;
  o.up_axis = up;
  return takens::sim::parse_bvh(text, "body.bvh", o);
}

const std::string kChannels = "Xposition Yposition Zposition Zrotation Xrotation Yrotation";

TEST(AccelerometerImu, SensorAtRestReadsGravityUpward) {
  const auto level = simulate(rigid_body(kChannels, "0 0 0 0 0 0", 20), {"Root"}, exact_imu());
  EXPECT_EQ(level.header.frame, "sensor");
  EXPECT_EQ(level.header.model, "imu");
  for (int k = 0; k < level.samples(); ++k)
    ASSERT_LT((level.accel.col(k) - Eigen::Vector3d(0, kStandardGravity, 0)).norm(), 1e-12);
  // The ideal model of the same sensor reads nothing: no gravity in the paper's model.
  const auto paper = simulate(rigid_body(kChannels, "0 0 0 0 0 0", 20), {"Root"}, ideal());
  EXPECT_LT(paper.accel.cwiseAbs().maxCoeff(), 1e-12);
  // Z up: gravity along z.
  const auto z_up = simulate(rigid_body(kChannels, "0 0 0 0 0 0", 20, "z"), {"Root"}, exact_imu());
  EXPECT_LT((z_up.accel.col(3) - Eigen::Vector3d(0, 0, kStandardGravity)).norm(), 1e-12);
}

TEST(AccelerometerImu, GravityIsSeenInTheSegmentFrame) {
  // Turned 90 degrees about z (world-from-sensor Rz(90)): world up (0, 1, 0) is the sensor's
  // +x. Turned 90 degrees about x: world up is the sensor's -z.
  const auto about_z = simulate(rigid_body(kChannels, "0 0 0 90 0 0", 10), {"Root"}, exact_imu());
  EXPECT_LT((about_z.accel.col(0) - Eigen::Vector3d(kStandardGravity, 0, 0)).norm(), 1e-12);
  const auto about_x = simulate(rigid_body(kChannels, "0 0 0 0 90 0", 10), {"Root"}, exact_imu());
  EXPECT_LT((about_x.accel.col(0) - Eigen::Vector3d(0, 0, -kStandardGravity)).norm(), 1e-12);
  // Upside down (180 about x): -g on the sensor's y.
  const auto flipped = simulate(rigid_body(kChannels, "0 0 0 0 180 0", 10), {"Root"}, exact_imu());
  EXPECT_LT((flipped.accel.col(0) - Eigen::Vector3d(0, -kStandardGravity, 0)).norm(), 1e-9);
}

TEST(AccelerometerImu, AccelerationAndGravityRotateTogether) {
  // Accelerating along world x at 2 m/s^2, body turned 90 degrees about y (world-from-sensor
  // Ry(90): sensor x = world -z, sensor z = world x). Specific force (2, g, 0) in the world reads
  // R^T (2, g, 0) = (0, g, 2) in the sensor.
  const int frames = 30;
  std::string text =
      "HIERARCHY\nROOT Body\n{\n OFFSET 0 0 0\n CHANNELS 6 " + kChannels +
      "\n End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: " + std::to_string(frames) +
      "\nFrame Time: 0.01\n";
  for (int f = 0; f < frames; ++f) {
    const double t = f * 0.01;
    text += std::to_string(t * t) + " 0 0 0 0 90\n";  // x = 1/2 (2) t^2
  }
  takens::sim::BvhSettings o;
  o.scale = 1.0;
  const auto m = takens::sim::parse_bvh(text, "accel.bvh", o);
  const auto log = simulate(m, {"Root"}, exact_imu());
  for (int k = 0; k < log.samples(); ++k)
    ASSERT_LT((log.accel.col(k) - Eigen::Vector3d(0, kStandardGravity, 2.0)).norm(), 1e-6) << k;
}

// A standing Human3.6M-like skeleton (17 joints, mm, z up), arms hanging.
Motion standing_h36m(int frames) {
  const auto& names = takens::sim::h36m_joint_names();
  // Positions in docs/protocol.md's order (x right-to-left, y forward, z up).
  const double p[17][3] = {{0, 0, 900},      {-120, 0, 900}, {-120, 20, 480}, {-120, 0, 80},
                           {120, 0, 900},    {120, 20, 480}, {120, 0, 80},    {0, 0, 1150},
                           {0, 0, 1400},     {0, 0, 1500},   {0, 0, 1650},    {180, 0, 1400},
                           {190, -40, 1120}, {200, 30, 880}, {-180, 0, 1400}, {-190, -40, 1120},
                           {-200, 30, 880}};
  Motion m;
  m.joint_names = names;
  m.positions.resize(51, frames);
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < 17; ++j)
      for (int c = 0; c < 3; ++c) m.positions(3 * j + c, f) = p[j][c];
  m.rate_hz = 50.0;
  m.unit = "mm";
  m.up_axis = "z";
  m.source = "standing";
  return m;
}

TEST(AccelerometerImu, PositionOnlyFramesFromNeighbouringJoints) {
  const Motion m = standing_h36m(10);
  const auto log = simulate(m, takens::sim::site_names(takens::sim::SiteSet::kM17), exact_imu());
  ASSERT_EQ(log.sites(), 17);
  for (int s = 0; s < 17; ++s)  // at rest every sensor reads |g|, whatever its frame
    EXPECT_NEAR(log.accel.col(0).segment<3>(3 * s).norm(), kStandardGravity, 1e-9) << s;
  // Root: z to the spine (straight up) reads +g on z; x to the left hip is horizontal.
  EXPECT_LT((log.accel.col(0).segment<3>(3 * 0) - Eigen::Vector3d(0, 0, kStandardGravity)).norm(),
            1e-9);
  // Right hand: z along the forearm to the elbow; gravity's component on it is
  // g * (elbow - wrist).z / |elbow - wrist|.
  const Eigen::Vector3d forearm(10, -70, 240);
  const Eigen::Vector3d hand = log.accel.col(0).segment<3>(3 * 16);
  EXPECT_NEAR(hand.z(), kStandardGravity * forearm.z() / forearm.norm(), 1e-9);
  // Turn the whole body 90 degrees about the vertical: readings stay the same (frames move with
  // the body).
  Motion turned = m;
  for (int f = 0; f < m.frames(); ++f)
    for (int j = 0; j < 17; ++j) {
      const double x = m.positions(3 * j, f), y = m.positions(3 * j + 1, f);
      turned.positions(3 * j, f) = -y;
      turned.positions(3 * j + 1, f) = x;
    }
  const auto log2 =
      simulate(turned, takens::sim::site_names(takens::sim::SiteSet::kM17), exact_imu());
  EXPECT_LT((log2.accel - log.accel).cwiseAbs().maxCoeff(), 1e-9);
  // A joint with no known frame is an error, not a guess.
  Motion extra = m;
  extra.joint_names.push_back("Prop");
  extra.positions.conservativeResize(54, Eigen::NoChange);
  extra.positions.bottomRows(3).setZero();
  EXPECT_THROW(simulate(extra, {"Prop"}, exact_imu()), Failure);
  EXPECT_NO_THROW(simulate(extra, {"Prop"}, ideal()));
  // A selection of sites lacks the neighbouring joints: an error naming the missing joint.
  const Motion m5 = takens::sim::select(m, takens::sim::site_names(takens::sim::SiteSet::kM5));
  EXPECT_NO_THROW(simulate(m5, {"RightHand"}, ideal()));
  try {
    simulate(m5, {"RightHand"}, exact_imu());
    ADD_FAILURE() << "no error";
  } catch (const Failure& e) {
    EXPECT_NE(std::string(e.what()).find("needs joint 'RightElbow'"), std::string::npos)
        << e.what();
  }
}

TEST(AccelerometerImu, NoiseStatisticsWithAFixedSeed) {
  SensorModel model = exact_imu();
  model.imu.noise_density_ug = 180.0;
  SimulateSettings o;
  o.seed = 42;
  const int frames = 20002;
  const auto log = simulate(rigid_body(kChannels, "0 0 0 0 0 0", frames), {"Root"}, model, o);
  const double sigma = 180e-6 * kStandardGravity * std::sqrt(100.0 / 2);  // rate 100 Hz
  EXPECT_NEAR(model.imu.noise_stddev(100.0), sigma, 1e-15);
  EXPECT_NEAR(sigma, 0.01248, 1e-4);
  const Eigen::Vector3d truth(0, kStandardGravity, 0);
  const double n = log.samples();
  for (int c = 0; c < 3; ++c) {
    const Eigen::ArrayXd e = log.accel.row(c).array() - truth(c);
    const double mean = e.mean();
    const double sd = std::sqrt((e - mean).square().sum() / (n - 1));
    EXPECT_LT(std::abs(mean), 4 * sigma / std::sqrt(n)) << c;
    EXPECT_NEAR(sd / sigma, 1.0, 0.03) << c;  // the estimate's own spread is 0.5 %
  }
  // Independent axes: small correlation.
  const Eigen::ArrayXd ex = log.accel.row(0).array(), ez = log.accel.row(2).array();
  const double corr = ((ex - ex.mean()) * (ez - ez.mean())).sum() /
                      std::sqrt((ex - ex.mean()).square().sum() * (ez - ez.mean()).square().sum());
  EXPECT_LT(std::abs(corr), 4 / std::sqrt(n));
  // Repeatable: the same seed gives the same log, another seed another.
  const auto again = simulate(rigid_body(kChannels, "0 0 0 0 0 0", frames), {"Root"}, model, o);
  EXPECT_EQ(again.accel, log.accel);
  o.seed = 43;
  const auto other = simulate(rigid_body(kChannels, "0 0 0 0 0 0", frames), {"Root"}, model, o);
  EXPECT_GT((other.accel - log.accel).cwiseAbs().maxCoeff(), sigma);
}

TEST(AccelerometerImu, BiasIsConstantPerRunAndVariesBetweenSeeds) {
  SensorModel model = exact_imu();
  model.imu.bias_mg = 20.0;
  const double bias_sigma = 20e-3 * kStandardGravity;
  const auto body = rigid_body(kChannels, "0 0 0 0 0 0", 12);
  Eigen::ArrayXd first_axis(400);
  for (int seed = 0; seed < 400; ++seed) {
    SimulateSettings o;
    o.seed = static_cast<std::uint64_t>(seed);
    const auto log = simulate(body, {"Root"}, model, o);
    const Eigen::Vector3d b = log.accel.col(0) - Eigen::Vector3d(0, kStandardGravity, 0);
    for (int k = 1; k < log.samples(); ++k)
      ASSERT_LT((log.accel.col(k) - log.accel.col(0)).norm(), 1e-12);
    first_axis(seed) = b.x();
  }
  const double sd = std::sqrt((first_axis - first_axis.mean()).square().mean());
  EXPECT_NEAR(sd / bias_sigma, 1.0, 0.15);
  EXPECT_LT(std::abs(first_axis.mean()), 4 * bias_sigma / std::sqrt(400.0));
}

TEST(AccelerometerImu, SiteNoiseDoesNotDependOnTheOtherSites) {
  SensorModel model = takens::sim::parse_sensor_model("imu");
  const auto walk = takens::sim::read_bvh(
      (takens::test::source_dir() / "data/samples/cmu_02_01_walk.bvh").string());
  const auto one = simulate(walk, {"RightHand"}, model);
  const auto five = simulate(walk, takens::sim::site_names(takens::sim::SiteSet::kM5), model);
  EXPECT_EQ(one.accel.row(0), five.accel.row(0));
  EXPECT_NE(five.accel.row(0), five.accel.row(3));
}

TEST(AccelerometerImu, RangeClippingAndInt16Quantisation) {
  SensorModel model = takens::sim::parse_sensor_model("imu");
  model.imu.bias_mg = 0.0;
  const double lsb = model.imu.lsb();
  EXPECT_NEAR(lsb, 16 * kStandardGravity / 32768, 1e-15);
  // 30 g upward for a moment: clipped at +16 g (int16 max: 32767 counts).
  const Eigen::Vector3d a(0, 30 * kStandardGravity, 0);
  auto f = [&](double t) -> Eigen::Vector3d { return 0.5 * a * t * t; };
  Motion m = trajectory(f, 40, 100.0);
  m.up_axis = "y";
  // simulate() on a position-only motion needs a known joint for the imu frame: use a BVH body.
  std::string text =
      "HIERARCHY\nROOT Body\n{\n OFFSET 0 0 0\n CHANNELS 6 " + kChannels +
      "\n End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 40\nFrame Time: 0.01\n";
  for (int k = 0; k < 40; ++k) text += "0 " + std::to_string(m.positions(1, k)) + " 0 0 0 0\n";
  takens::sim::BvhSettings bo;
  bo.scale = 1.0;
  const auto log = simulate(takens::sim::parse_bvh(text, "fast.bvh", bo), {"Root"}, model);
  for (int k = 0; k < log.samples(); ++k) {
    EXPECT_DOUBLE_EQ(log.accel(1, k), 32767 * lsb) << k;  // clipped
    for (int c = 0; c < 3; ++c) {
      const double counts = log.accel(c, k) / lsb;
      ASSERT_NEAR(counts, std::round(counts), 1e-6) << "not on the int16 grid";
    }
  }
  // The noise on x and z is a few LSB: 180 ug/sqrt(Hz) * sqrt(50 Hz) = 2.6 LSB.
  EXPECT_GT(log.accel.row(0).cwiseAbs().maxCoeff(), lsb);
  EXPECT_LT(log.accel.row(0).cwiseAbs().maxCoeff(), 20 * lsb);
}

TEST(Accelerometer, DroppedSamplesAreMarkedNotFilled) {
  auto f = [](double t) -> Eigen::Vector3d { return {std::sin(t), 0, 0}; };
  SimulateSettings o;
  o.drop_probability = 0.1;
  o.seed = 7;
  const auto log = simulate(trajectory(f, 20002, 100.0), {"P"}, ideal(), o);
  const double fraction = static_cast<double>(log.dropped()) / log.samples();
  EXPECT_NEAR(fraction, 0.1, 0.01);
  for (int k = 0; k < log.samples(); ++k) {
    if (log.present(0, k))
      ASSERT_TRUE(log.accel.col(k).allFinite());
    else
      ASSERT_TRUE(log.accel.col(k).array().isNaN().all());
  }
  // The drops do not change the values kept.
  const auto full = simulate(trajectory(f, 20002, 100.0), {"P"}, ideal());
  for (int k = 0; k < log.samples(); ++k)
    if (log.present(0, k)) {
      ASSERT_EQ(log.accel.col(k), full.accel.col(k));
    }
}

TEST(Accelerometer, BadInputIsAnError) {
  auto f = [](double t) -> Eigen::Vector3d { return {t, 0, 0}; };
  EXPECT_THROW(simulate(trajectory(f, 2, 100.0), {"P"}, ideal()), Failure);
  EXPECT_THROW(simulate(trajectory(f, 10, 100.0), {"Q"}, ideal()), Failure);
  EXPECT_THROW(simulate(trajectory(f, 10, 100.0, "furlong"), {"P"}, ideal()), Failure);
  SimulateSettings o;
  o.drop_probability = 1.5;
  EXPECT_THROW(simulate(trajectory(f, 10, 100.0), {"P"}, ideal(), o), Failure);
  EXPECT_THROW(takens::sim::parse_sensor_model("perfect"), Failure);
  EXPECT_EQ(takens::sim::parse_sensor_model("IMU").kind, SensorModelKind::kImu);
}

TEST(AccelerometerCmu, BundledWalk) {
  const auto walk = takens::sim::read_bvh(
      (takens::test::source_dir() / "data/samples/cmu_02_01_walk.bvh").string());
  const auto& m5 = takens::sim::site_names(takens::sim::SiteSet::kM5);
  const auto paper = simulate(walk, m5, ideal());
  ASSERT_EQ(paper.samples(), 341);
  // RMS acceleration per site. CMU's 120 Hz markers jitter by a fraction of a millimetre, which
  // the second difference multiplies by 6^0.5 * 120^2: the RMS is dominated by that noise (about
  // 16 m/s^2 at the root), the feet still move hardest.
  Eigen::VectorXd rms(5);
  for (int s = 0; s < 5; ++s)
    rms(s) = std::sqrt(paper.accel.middleRows(3 * s, 3).colwise().squaredNorm().mean());
  std::cout << "ideal RMS |a| (m/s^2) RightHand " << rms(0) << " LeftHand " << rms(1)
            << " RightFoot " << rms(2) << " LeftFoot " << rms(3) << " Root " << rms(4) << "\n";
  EXPECT_GT(rms(2), rms(4));
  EXPECT_GT(rms(3), rms(4));
  for (int s = 0; s < 5; ++s) EXPECT_LT(rms(s), 60.0) << m5[s];
  // The mean of second differences telescopes to the change of velocity over the take: the root
  // walks at a nearly constant speed, so its mean acceleration is small despite the jitter.
  const Eigen::Vector3d mean_root = paper.accel.middleRows(12, 3).rowwise().mean();
  const Eigen::Vector3d v0 = (walk.motion.positions.col(1) - walk.motion.positions.col(0))
                                 .segment<3>(3 * walk.site_index("Root")) *
                             120.0;
  const Eigen::Vector3d v1 = (walk.motion.positions.col(342) - walk.motion.positions.col(341))
                                 .segment<3>(3 * walk.site_index("Root")) *
                             120.0;
  EXPECT_LT((mean_root - (v1 - v0) / (341 / 120.0)).norm(), 1e-9);
  EXPECT_LT(mean_root.norm(), 0.5);
  // Low-passed at 12 Hz the jitter is gone: a walking pelvis moves at 1-3 m/s^2 RMS.
  SimulateSettings smooth;
  smooth.lowpass_hz = 12.0;
  const auto filtered = simulate(walk, m5, ideal(), smooth);
  Eigen::VectorXd rms_f(5);
  for (int s = 0; s < 5; ++s)
    rms_f(s) = std::sqrt(filtered.accel.middleRows(3 * s, 3).colwise().squaredNorm().mean());
  std::cout << "ideal, 12 Hz low-pass, RMS |a| (m/s^2) RightHand " << rms_f(0) << " LeftHand "
            << rms_f(1) << " RightFoot " << rms_f(2) << " LeftFoot " << rms_f(3) << " Root "
            << rms_f(4) << "\n";
  EXPECT_GT(rms_f(4), 0.5);
  EXPECT_LT(rms_f(4), 4.0);
  for (int s = 0; s < 5; ++s) EXPECT_LT(rms_f(s), rms(s)) << m5[s];
  EXPECT_GT(rms_f(2), 2 * rms_f(4));  // the feet swing and strike
  // The imu model at 100 Hz: the pelvis keeps its heading, so the mean reading in its frame is
  // gravity, about 1 g; every value is on the int16 grid.
  SimulateSettings o;
  o.rate_hz = 100.0;
  const auto imu = simulate(walk, m5, takens::sim::parse_sensor_model("imu"), o);
  EXPECT_EQ(imu.samples(), 284);  // 342 frame steps span 2.85 s: samples 1 .. 284 at 100 Hz
  EXPECT_EQ(imu.header.rate_hz, 100.0);
  const Eigen::Vector3d mean_f = imu.accel.middleRows(12, 3).rowwise().mean();
  std::cout << "imu 100 Hz root: mean reading " << mean_f.transpose() << " (|.| = " << mean_f.norm()
            << "), mean |f| " << imu.accel.middleRows(12, 3).colwise().norm().mean() << " m/s^2\n";
  EXPECT_NEAR(mean_f.norm(), kStandardGravity, 0.5);
  const double lsb = takens::sim::ImuSettings{}.lsb();
  for (int k = 0; k < imu.samples(); ++k)
    for (int r = 0; r < 15; ++r)
      ASSERT_NEAR(imu.accel(r, k) / lsb, std::round(imu.accel(r, k) / lsb), 1e-6);
}

TEST(AccelerometerH36m, WalkingSegmentFramesAreRotations) {
  TAKENS_REQUIRE_SHARED("h36m/S5/Walking 1.h5");
  const Motion m = takens::sim::read_h36m(takens::test::shared_data() / "h36m/S5/Walking 1.h5");
  const auto& m17 = takens::sim::site_names(takens::sim::SiteSet::kM17);
  const auto world = simulate(m, m17, ideal());
  const auto sensor = simulate(m, m17, exact_imu());
  ASSERT_EQ(world.samples(), m.frames() - 2);
  ASSERT_EQ(sensor.samples(), world.samples());
  // The sensor frame only rotates the specific force: |reading| = |a + g up| at every sample.
  for (int k = 0; k < world.samples(); ++k)
    for (int s = 0; s < 17; ++s) {
      Eigen::Vector3d f = world.accel.col(k).segment<3>(3 * s);
      f.z() += kStandardGravity;
      ASSERT_NEAR(sensor.accel.col(k).segment<3>(3 * s).norm(), f.norm(), 1e-9) << m17[s];
    }
  // The pelvis frame (z to the spine) stays near upright while walking: the mean reading is
  // about +1 g along its z.
  const Eigen::Vector3d mean_root = sensor.accel.topRows(3).rowwise().mean();
  std::cout << "H36M S5 Walking 1, imu root mean reading " << mean_root.transpose() << "\n";
  EXPECT_NEAR(mean_root.z(), kStandardGravity, 0.5);
  // 50 Hz to a 100 Hz sensor: the same mean reading; with noise, int16 and a bias of 20 mg per
  // axis (1 sigma), within the bias of it.
  SimulateSettings o;
  o.rate_hz = 100.0;
  const auto& m5 = takens::sim::site_names(takens::sim::SiteSet::kM5);
  const auto exact100 = simulate(m, m5, exact_imu(), o);
  EXPECT_EQ(exact100.samples(), 2 * (m.frames() - 1) - 1);
  EXPECT_LT((exact100.accel.middleRows(12, 3).rowwise().mean() - mean_root).norm(), 0.01);
  const auto imu100 = simulate(m, m5, takens::sim::parse_sensor_model("imu"), o);
  EXPECT_LT((imu100.accel - exact100.accel).rowwise().mean().cwiseAbs().maxCoeff(),
            4 * 20e-3 * kStandardGravity);
}

}  // namespace
