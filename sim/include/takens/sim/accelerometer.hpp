// SPDX-License-Identifier: Apache-2.0
// Simulated body-worn accelerometers: marker or joint positions in, accelerometer readings out.
//
// Two sensor models:
// - ideal (the paper, section 3.4): the second time difference of the site's position in the
//   world frame, a[k] = (x[k+1] - 2 x[k] + x[k-1]) * rate^2, in m/s^2 (positions in metres or
//   millimetres are converted to metres first). No gravity, no noise.
// - imu: what a body-worn MEMS accelerometer reports: specific force f = a - g (g points down
//   along the motion's up axis, so a sensor at rest reads +9.81 m/s^2 upward) rotated into a
//   sensor frame attached to the segment, plus a constant bias per run, white noise, range
//   clipping and int16 quantisation (ImuSettings, datasheet-style).
//
// Sensor frames: for a BVH motion, the site joint's world rotation (the segment that starts at the
// joint: the hand at RightHand, the foot at RightFoot, the pelvis at the root). For position-only
// data (Human3.6M's 17 joints) a frame built from the segment's neighbouring joints: z along the
// segment that ends at the site (pointing to its proximal joint: elbow for the hand, knee for the
// foot), x towards a third joint in the plane (shoulder for the hand, hip for the foot), y = z x x;
// the root's z points to the spine and its x to the left hip. When the three joints are nearly
// collinear (a straight elbow or knee, under 3 degrees) the previous frame's x is kept. Twist
// about a limb's long axis cannot be recovered from positions: this frame is an approximation.
//
// Sensor rate: when SimulateSettings::rate_hz differs from the motion's, each position channel is
// interpolated by a not-a-knot cubic spline (exact for cubic trajectories, C2) at the sensor's
// sample times k / rate_hz, and then differenced at the sensor's rate; rotations are slerped.
// A motion of N frames over (N - 1) / rate_m seconds gives samples k = 1 .. K - 2 with
// K = floor((N - 1) rate / rate_m) + 1, timestamped t_k = k / rate (seconds from the motion's
// first frame). At the motion's own rate, row k is the paper's a[k] exactly.
//
// Randomness (imu noise, bias, dropped samples) is seeded: site s draws from its own
// std::mt19937_64 seeded by (seed, the site's name), so a run is repeatable, and a site's noise
// does not change with the other sites chosen. (std::normal_distribution is the standard
// library's: the same binary gives the same numbers.)
//
// Cost: O(frames x sites) time; memory of the output log plus, when resampling, one spline of
// 3 x frames doubles per site.
#pragma once

#include "takens/sim/bvh.hpp"
#include "takens/sim/log.hpp"
#include "takens/sim/motion.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace takens::sim {

inline constexpr double kStandardGravity = 9.80665;  // m/s^2

// Datasheet-style parameters of a MEMS accelerometer. Defaults: a typical consumer IMU between
// the Bosch BMI160 (180 ug/sqrt(Hz), zero-g offset +-40 mg) and the TDK ICM-42688-P
// (70 ug/sqrt(Hz), +-20 mg), at its +-16 g range with a 16-bit output.
struct ImuSettings {
  double range_g = 16.0;              // full scale: readings are clipped to +-range_g g
  double noise_density_ug = 180.0;    // white noise density, ug/sqrt(Hz)
  double bandwidth_hz = 0.0;          // noise bandwidth; 0 = half the sensor rate (Nyquist)
  double bias_mg = 20.0;              // zero-g offset: 1-sigma per axis, drawn once per run/site
  bool quantize = true;               // int16 output: LSB = range_g g / 32768
  double gravity = kStandardGravity;  // m/s^2

  double lsb() const { return range_g * gravity / 32768.0; }  // m/s^2 per count
  // Standard deviation of one sample's noise at `rate_hz`, m/s^2.
  double noise_stddev(double rate_hz) const;
};

enum class SensorModelKind { kIdeal, kImu };

struct SensorModel {
  SensorModelKind kind = SensorModelKind::kIdeal;
  ImuSettings imu;  // used by the imu model only
};

// "ideal" or "imu" (case-insensitive) with default parameters; throws Failure otherwise.
SensorModel parse_sensor_model(const std::string& name);
const char* to_string(SensorModelKind kind);

struct SimulateSettings {
  double rate_hz = 0.0;           // sensor rate, Hz; 0 = the motion's rate (no resampling)
  double drop_probability = 0.0;  // chance that a site's sample is dropped (both models)
  std::uint64_t seed = 1;         // of the noise, the bias and the drops
  // Zero-phase low-pass of the positions before anything else, Hz: a 2nd-order Butterworth run
  // forwards and backwards at the motion's rate (4th-order roll-off, no delay; must be below
  // half the motion's rate). 0 (the default) leaves the positions as recorded: the paper's
  // model. Why: optical markers jitter by a fraction of a millimetre, and the second difference
  // multiplies that by sqrt(6) rate^2, so at 120 Hz (CMU) the jitter dominates the readings (the
  // bundled walk's root: RMS 16 m/s^2 raw); human movement lies below about 10 Hz.
  double lowpass_hz = 0.0;
};

// Simulates accelerometers at `sites` (joint names of the motion) of a position-only motion
// (Human3.6M). The imu model needs segment frames from neighbouring joints, known for the
// Human3.6M joints (motion.hpp's h36m_joint_names()); other joints throw Failure naming the site.
// Throws Failure on an unknown site, a motion of unknown unit or up axis, or too few frames.
AccelerometerLog simulate(const Motion& motion, const std::vector<std::string>& sites,
                          const SensorModel& model, const SimulateSettings& options = {});
// The same for a BVH motion: sites are canonical site names or joint names (BvhMotion::
// site_index), sensor frames come from the joints' rotations.
AccelerometerLog simulate(const BvhMotion& motion, const std::vector<std::string>& sites,
                          const SensorModel& model, const SimulateSettings& options = {});

// Uniform-grid not-a-knot cubic spline through y[0..n-1] (n >= 4; fewer points fall back to
// lower-order polynomials), evaluated at fractional sample positions u (0 <= u <= n-1).
// Exposed for tests.
Eigen::VectorXd cubic_resample(const Eigen::Ref<const Eigen::VectorXd>& y,
                               const Eigen::Ref<const Eigen::VectorXd>& u);

}  // namespace takens::sim
