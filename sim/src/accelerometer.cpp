// SPDX-License-Identifier: Apache-2.0
// Accelerometer simulator: see accelerometer.hpp.
#include "takens/sim/accelerometer.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

namespace takens::sim {

double ImuSettings::noise_stddev(double rate_hz) const {
  const double bandwidth = bandwidth_hz > 0.0 ? bandwidth_hz : rate_hz / 2.0;
  return noise_density_ug * 1e-6 * gravity * std::sqrt(bandwidth);
}

SensorModel parse_sensor_model(const std::string& name) {
  std::string lower;
  for (char c : name) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  SensorModel model;
  if (lower == "ideal") {
    model.kind = SensorModelKind::kIdeal;
  } else if (lower == "imu") {
    model.kind = SensorModelKind::kImu;
  } else {
    throw Failure("unknown sensor model '" + name + "' (expected ideal or imu)");
  }
  return model;
}

const char* to_string(SensorModelKind kind) {
  return kind == SensorModelKind::kIdeal ? "ideal" : "imu";
}

Eigen::VectorXd cubic_resample(const Eigen::Ref<const Eigen::VectorXd>& y,
                               const Eigen::Ref<const Eigen::VectorXd>& u) {
  const Eigen::Index n = y.size();
  if (n == 0) throw Failure("cubic_resample: no samples");
  Eigen::VectorXd out(u.size());
  auto check = [&](double x) {
    if (!(x >= 0.0 && x <= static_cast<double>(n - 1)))
      throw Failure("cubic_resample: position " + std::to_string(x) + " outside [0, " +
                  std::to_string(n - 1) + "]");
  };
  if (n < 4) {
    for (Eigen::Index k = 0; k < u.size(); ++k) {
      const double x = u(k);
      check(x);
      if (n == 1) out(k) = y(0);
      if (n == 2) out(k) = y(0) + x * (y(1) - y(0));
      if (n == 3)
        out(k) = y(0) + x * (y(1) - y(0)) + 0.5 * x * (x - 1.0) * (y(2) - 2 * y(1) + y(0));
    }
    return out;
  }
  // Second derivatives M (unit spacing). Interior rows M[i-1] + 4 M[i] + M[i+1] = r[i] with
  // r[i] = 6 (y[i+1] - 2 y[i] + y[i-1]); not-a-knot (M[0] = 2 M[1] - M[2], and the mirror at the
  // end) turns the first and last rows into 6 M[1] = r[1] and 6 M[n-2] = r[n-2].
  const Eigen::Index m = n - 2;  // unknowns M[1..n-2]
  Eigen::VectorXd a(m), b(m), c(m), r(m);
  for (Eigen::Index i = 0; i < m; ++i) {
    r(i) = 6.0 * (y(i + 2) - 2.0 * y(i + 1) + y(i));
    a(i) = 1.0;
    b(i) = 4.0;
    c(i) = 1.0;
  }
  a(0) = 0.0;
  b(0) = 6.0;
  c(0) = 0.0;
  a(m - 1) = 0.0;
  b(m - 1) = 6.0;
  c(m - 1) = 0.0;
  // Thomas algorithm (diagonally dominant: stable without pivoting).
  for (Eigen::Index i = 1; i < m; ++i) {
    const double w = a(i) / b(i - 1);
    b(i) -= w * c(i - 1);
    r(i) -= w * r(i - 1);
  }
  Eigen::VectorXd M(n);
  M(m) = r(m - 1) / b(m - 1);
  for (Eigen::Index i = m - 2; i >= 0; --i) M(i + 1) = (r(i) - c(i) * M(i + 2)) / b(i);
  M(0) = 2.0 * M(1) - M(2);
  M(n - 1) = 2.0 * M(n - 2) - M(n - 3);
  for (Eigen::Index k = 0; k < u.size(); ++k) {
    const double x = u(k);
    check(x);
    const Eigen::Index i = std::min<Eigen::Index>(static_cast<Eigen::Index>(x), n - 2);
    const double t = x - static_cast<double>(i);
    const double s = 1.0 - t;
    out(k) = s * y(i) + t * y(i + 1) + ((s * s * s - s) * M(i) + (t * t * t - t) * M(i + 1)) / 6.0;
  }
  return out;
}

namespace {

double metres_per_unit(const Motion& motion) {
  if (motion.unit == "m") return 1.0;
  if (motion.unit == "mm") return 1e-3;
  if (motion.unit == "cm") return 1e-2;
  throw Failure(motion.source + ": unknown length unit '" + motion.unit + "' (expected m or mm)");
}

int up_index(const Motion& motion) {
  if (motion.up_axis == "x") return 0;
  if (motion.up_axis == "y") return 1;
  if (motion.up_axis == "z") return 2;
  throw Failure(motion.source + ": unknown up axis '" + motion.up_axis + "' (expected x, y or z)");
}

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

std::string number_text(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

// Zero-phase 2nd-order Butterworth low-pass (forwards and backwards), cut-off fc at rate fs. The
// ends are padded with the least-squares parabola of the first and last fs/fc samples (so a
// trajectory keeps its velocity and acceleration at the ends, which an odd reflection would
// flip), and the filter starts in its steady state.
Eigen::VectorXd lowpass_zero_phase(const Eigen::VectorXd& x, double fc, double fs) {
  const Eigen::Index n = x.size();
  if (n < 3) return x;
  const double K = std::tan(std::numbers::pi * fc / fs);
  const double norm = 1.0 / (1.0 + std::numbers::sqrt2 * K + K * K);
  const double b0 = K * K * norm, b1 = 2.0 * b0, b2 = b0;
  const double a1 = 2.0 * (K * K - 1.0) * norm, a2 = (1.0 - std::numbers::sqrt2 * K + K * K) * norm;
  const auto span = static_cast<Eigen::Index>(std::ceil(fs / fc));
  const Eigen::Index pad = 3 * span;
  const Eigen::Index fit = std::clamp<Eigen::Index>(span, 3, n);
  // Parabola through the first (last) `fit` samples, in sample units from the end point.
  auto parabola = [&](const Eigen::VectorXd& y) {
    Eigen::MatrixXd A(fit, 3);
    for (Eigen::Index i = 0; i < fit; ++i) {
      const auto t = static_cast<double>(i);
      A.row(i) << 1.0, t, t * t;
    }
    return Eigen::Vector3d(A.colPivHouseholderQr().solve(y));
  };
  const Eigen::Vector3d head = parabola(x.head(fit));
  const Eigen::Vector3d tail = parabola(x.tail(fit).reverse());
  Eigen::VectorXd e(n + 2 * pad);
  for (Eigen::Index i = 1; i <= pad; ++i) {
    const auto t = -static_cast<double>(i);
    e(pad - i) = head(0) + head(1) * t + head(2) * t * t;
    e(n + pad - 1 + i) = tail(0) + tail(1) * t + tail(2) * t * t;
  }
  e.segment(pad, n) = x;
  auto run = [&](Eigen::VectorXd& v) {  // direct form II transposed, steady state at v(0)
    double z2 = (b2 - a2) * v(0);
    double z1 = (b1 - a1) * v(0) + z2;
    for (Eigen::Index i = 0; i < v.size(); ++i) {
      const double in = v(i);
      const double out = b0 * in + z1;
      z1 = b1 * in - a1 * out + z2;
      z2 = b2 * in - a2 * out;
      v(i) = out;
    }
  };
  run(e);
  e.reverseInPlace();
  run(e);
  e.reverseInPlace();
  return e.segment(pad, n);
}

// World-from-sensor rotation of every frame, one vector per site (empty for the ideal model).
using SiteRotations = std::vector<std::vector<Eigen::Quaterniond>>;

// The common pipeline. `joints` are the motion's joint indices of the sites.
AccelerometerLog run(const Motion& motion, const std::vector<int>& joints,
                     const std::vector<std::string>& sites, const SiteRotations& rotations,
                     const SensorModel& model, const SimulateSettings& options) {
  const double unit = metres_per_unit(motion);
  const int up = up_index(motion);
  const int N = motion.frames();
  const double rate_m = motion.rate_hz;
  if (!(rate_m > 0.0) || !std::isfinite(rate_m))
    throw Failure(motion.source + ": bad frame rate " + std::to_string(rate_m) + " Hz");
  if (!(options.rate_hz >= 0.0) || !std::isfinite(options.rate_hz))
    throw Failure("bad sensor rate " + std::to_string(options.rate_hz) + " Hz");
  if (!(options.drop_probability >= 0.0 && options.drop_probability <= 1.0))
    throw Failure("bad drop probability " + std::to_string(options.drop_probability) +
                " (expected 0..1)");
  if (sites.empty()) throw Failure("no sites to simulate");
  if (!(options.lowpass_hz >= 0.0 && options.lowpass_hz < rate_m / 2.0))
    throw Failure("bad low-pass cut-off " + std::to_string(options.lowpass_hz) +
                " Hz (0, or below half the motion's " + std::to_string(rate_m) + " Hz)");
  const bool imu = model.kind == SensorModelKind::kImu;
  const ImuSettings& p = model.imu;
  if (imu && (!(p.range_g > 0.0) || !(p.noise_density_ug >= 0.0) || !(p.bias_mg >= 0.0) ||
              !(p.bandwidth_hz >= 0.0) || !(p.gravity >= 0.0)))
    throw Failure("bad IMU parameters (range, noise, bias, bandwidth and gravity must be >= 0)");

  const double rate = options.rate_hz > 0.0 ? options.rate_hz : rate_m;
  const bool resample = rate != rate_m;
  // Sensor samples k = 0 .. K-1 at t = k / rate within the motion's span.
  const double span_frames = static_cast<double>(N - 1);
  const auto K = resample
                     ? static_cast<Eigen::Index>(std::floor(span_frames * rate / rate_m + 1e-9)) + 1
                     : static_cast<Eigen::Index>(N);
  if (N < 3 || K < 3)
    throw Failure(motion.source + ": " + std::to_string(N) + " frames at " + number_text(rate_m) +
                " Hz give no acceleration at " + number_text(rate) +
                " Hz (needs at least 3 samples)");
  Eigen::VectorXd u(K);  // fractional frame index of each sensor sample
  for (Eigen::Index k = 0; k < K; ++k)
    u(k) = std::min(static_cast<double>(k) * rate_m / rate, span_frames);

  const auto S = static_cast<Eigen::Index>(sites.size());
  AccelerometerLog log;
  LogHeader& h = log.header;
  h.sites = sites;
  h.rate_hz = rate;
  h.model = to_string(model.kind);
  h.frame = imu ? "sensor" : "world";
  h.source = motion.source;
  h.extra = {{"motion_rate_hz", number_text(rate_m)},
             {"up_axis", motion.up_axis},
             {"seed", std::to_string(options.seed)},
             {"drop_probability", number_text(options.drop_probability)},
             {"lowpass_hz", number_text(options.lowpass_hz)}};
  if (imu) {
    h.extra.insert(h.extra.end(), {{"range_g", number_text(p.range_g)},
                                   {"noise_density_ug", number_text(p.noise_density_ug)},
                                   {"noise_bandwidth_hz",
                                    number_text(p.bandwidth_hz > 0 ? p.bandwidth_hz : rate / 2.0)},
                                   {"bias_mg", number_text(p.bias_mg)},
                                   {"quantize", p.quantize ? "int16" : "none"},
                                   {"gravity", number_text(p.gravity)}});
  }
  const Eigen::Index T = K - 2;
  log.t_s.resize(T);
  for (Eigen::Index k = 1; k <= T; ++k) log.t_s(k - 1) = static_cast<double>(k) / rate;
  log.accel.resize(3 * S, T);
  log.present.setConstant(S, T, true);

  const double rate2 = rate * rate;
  const double g = imu ? p.gravity : 0.0;
  const double sigma = imu ? p.noise_stddev(rate) : 0.0;
  const double bias_sigma = imu ? p.bias_mg * 1e-3 * p.gravity : 0.0;
  const double range = imu ? p.range_g * p.gravity : 0.0;
  const double lsb = imu ? p.lsb() : 0.0;
  const double nan = std::numeric_limits<double>::quiet_NaN();

  Eigen::Matrix3Xd x(3, K);
  std::vector<Eigen::Quaterniond> q;
  for (Eigen::Index s = 0; s < S; ++s) {
    const int j = joints[s];
    // Positions at the sensor's sample times, metres.
    for (int c = 0; c < 3; ++c) {
      Eigen::VectorXd row = motion.positions.row(3 * j + c).transpose() * unit;
      if (!row.allFinite())
        throw Failure(motion.source + ": non-finite position of joint " + motion.joint_names[j]);
      if (options.lowpass_hz > 0.0) row = lowpass_zero_phase(row, options.lowpass_hz, rate_m);
      if (resample)
        x.row(c) = cubic_resample(row, u).transpose();
      else
        x.row(c) = row.transpose();
    }
    if (imu) {
      const auto& rot = rotations[s];
      q.resize(K);
      for (Eigen::Index k = 0; k < K; ++k) {
        const auto i = std::min<Eigen::Index>(static_cast<Eigen::Index>(u(k)), N - 1);
        const double t = u(k) - static_cast<double>(i);
        q[k] = (t > 0.0 && i + 1 < N) ? rot[i].slerp(t, rot[i + 1]) : rot[i];
      }
    }
    // Per-site random streams, independent of the other sites chosen.
    const std::uint64_t hs = fnv1a(sites[s]);
    std::seed_seq noise_seed{
        static_cast<std::uint32_t>(options.seed), static_cast<std::uint32_t>(options.seed >> 32),
        static_cast<std::uint32_t>(hs), static_cast<std::uint32_t>(hs >> 32), 0x6e6f6973u};
    std::seed_seq drop_seed{
        static_cast<std::uint32_t>(options.seed), static_cast<std::uint32_t>(options.seed >> 32),
        static_cast<std::uint32_t>(hs), static_cast<std::uint32_t>(hs >> 32), 0x64726f70u};
    std::mt19937_64 noise_rng(noise_seed), drop_rng(drop_seed);
    std::normal_distribution<double> normal(0.0, 1.0);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    Eigen::Vector3d bias = Eigen::Vector3d::Zero();
    if (imu)
      for (int c = 0; c < 3; ++c) bias(c) = bias_sigma * normal(noise_rng);

    for (Eigen::Index k = 1; k <= T; ++k) {
      Eigen::Vector3d a = (x.col(k + 1) - 2.0 * x.col(k) + x.col(k - 1)) * rate2;
      if (imu) {
        a(up) += g;  // specific force: a - g, g = -gravity along up
        a = q[k].conjugate() * a;
        for (int c = 0; c < 3; ++c) {
          double v = a(c) + bias(c) + sigma * normal(noise_rng);
          v = std::clamp(v, -range, range);
          if (p.quantize) v = std::clamp(std::round(v / lsb), -32768.0, 32767.0) * lsb;
          a(c) = v;
        }
      }
      const bool dropped =
          options.drop_probability > 0.0 && uniform(drop_rng) < options.drop_probability;
      if (dropped) {
        log.present(s, k - 1) = false;
        a.setConstant(nan);
      }
      log.accel.block<3, 1>(3 * s, k - 1) = a;
    }
  }
  return log;
}

// Human3.6M segment frames, by position in h36m_joint_names() (docs/protocol.md's order: 0 root,
// 1-3 right hip/knee/foot, 4-6 left hip/knee/foot, 7 spine, 8 thorax, 9 neck, 10 head, 11-13 left
// shoulder/elbow/hand, 14-16 right shoulder/elbow/hand): {origin, along, plane}.
constexpr std::array<std::array<int, 3>, 17> kH36mSegments{{
    {0, 7, 4},     // root: z to the spine, x to the left hip
    {1, 0, 7},     // right hip: pelvis segment
    {2, 1, 0},     // right knee: thigh, plane through the pelvis
    {3, 2, 1},     // right foot: shank, knee flexion plane
    {4, 0, 7},     // left hip
    {5, 4, 0},     // left knee
    {6, 5, 4},     // left foot
    {7, 0, 4},     // spine
    {8, 7, 11},    // thorax
    {9, 8, 11},    // neck
    {10, 9, 11},   // head
    {11, 8, 9},    // left shoulder
    {12, 11, 7},   // left elbow: upper arm, plane through the spine
    {13, 12, 11},  // left hand: forearm, elbow flexion plane
    {14, 8, 9},    // right shoulder
    {15, 14, 7},   // right elbow
    {16, 15, 14},  // right hand
}};

std::vector<Eigen::Quaterniond> segment_frames(const Motion& motion, int o, int a, int pl) {
  const int N = motion.frames();
  std::vector<Eigen::Quaterniond> out(static_cast<std::size_t>(N));
  const double min_sin = std::sin(3.0 * std::numbers::pi / 180.0);
  Eigen::Vector3d prev_x = Eigen::Vector3d::Zero();
  Eigen::Matrix3d prev_R = Eigen::Matrix3d::Identity();
  for (int f = 0; f < N; ++f) {
    const Eigen::Vector3d po = motion.positions.block<3, 1>(3 * o, f);
    Eigen::Vector3d z = motion.positions.block<3, 1>(3 * a, f) - po;
    const Eigen::Vector3d v = motion.positions.block<3, 1>(3 * pl, f) - po;
    if (!(z.norm() > 1e-12)) {  // coincident joints: keep the previous frame
      out[f] = Eigen::Quaterniond(prev_R);
      continue;
    }
    z.normalize();
    Eigen::Vector3d x = v - v.dot(z) * z;
    if (!(x.norm() > min_sin * v.norm()) || !(x.norm() > 1e-12)) {
      x = prev_x - prev_x.dot(z) * z;
      if (!(x.norm() > 1e-6)) {  // first frame degenerate: the world axis least along z
        Eigen::Index axis = 0;
        z.cwiseAbs().minCoeff(&axis);
        const Eigen::Vector3d e = Eigen::Vector3d::Unit(axis);
        x = e - e.dot(z) * z;
      }
    }
    x.normalize();
    Eigen::Matrix3d R;
    R.col(0) = x;
    R.col(1) = z.cross(x);
    R.col(2) = z;
    out[f] = Eigen::Quaterniond(R).normalized();
    prev_x = x;
    prev_R = R;
  }
  return out;
}

}  // namespace

AccelerometerLog simulate(const Motion& motion, const std::vector<std::string>& sites,
                          const SensorModel& model, const SimulateSettings& options) {
  std::vector<int> joints;
  for (const auto& s : sites) joints.push_back(motion.joint_index(s));
  SiteRotations rotations;
  if (model.kind == SensorModelKind::kImu) {
    const auto& names = h36m_joint_names();
    for (const auto& s : sites) {
      const auto it = std::find(names.begin(), names.end(), s);
      if (it == names.end() || names.size() != kH36mSegments.size())
        throw Failure("imu model: no sensor frame for joint '" + s +
                    "' of the position-only motion " + motion.source +
                    " (frames are known for the 17 Human3.6M joints)");
      const auto& seg = kH36mSegments[static_cast<std::size_t>(it - names.begin())];
      std::array<int, 3> j{};
      for (int k = 0; k < 3; ++k) {
        const auto& name = names[static_cast<std::size_t>(seg[k])];
        const auto found = std::find(motion.joint_names.begin(), motion.joint_names.end(), name);
        if (found == motion.joint_names.end())
          throw Failure("imu model: the sensor frame of '" + s + "' needs joint '" + name +
                      "', which " + motion.source +
                      " lacks (simulate from the full 17-joint motion, not a selection)");
        j[k] = static_cast<int>(found - motion.joint_names.begin());
      }
      rotations.push_back(segment_frames(motion, j[0], j[1], j[2]));
    }
  }
  return run(motion, joints, sites, rotations, model, options);
}

AccelerometerLog simulate(const BvhMotion& motion, const std::vector<std::string>& sites,
                          const SensorModel& model, const SimulateSettings& options) {
  std::vector<int> joints;
  for (const auto& s : sites) joints.push_back(motion.site_index(s));
  SiteRotations rotations;
  if (model.kind == SensorModelKind::kImu) {
    if (motion.rotations.rows() != 4 * motion.motion.joints() ||
        motion.rotations.cols() != motion.motion.frames())
      throw Failure(motion.motion.source + ": BVH rotations do not match its motion");
    for (int j : joints) {
      std::vector<Eigen::Quaterniond> r(static_cast<std::size_t>(motion.motion.frames()));
      for (int f = 0; f < motion.motion.frames(); ++f) r[f] = motion.rotation(j, f);
      rotations.push_back(std::move(r));
    }
  }
  return run(motion.motion, joints, sites, rotations, model, options);
}

}  // namespace takens::sim
