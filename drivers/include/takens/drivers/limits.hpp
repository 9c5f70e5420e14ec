// SPDX-License-Identifier: Apache-2.0
// The drivers' shared capacity: sensors per session, per frame and per suit hub. One constant so
// that the frame assembler, the suit protocol and the session cannot disagree.
//
// Cost: none (a constant).
#pragma once

#include <cstddef>

namespace takens::drivers {

// The 17 joints of M17 with margin (the size of a Frame at this capacity: drivers/README.md).
inline constexpr std::size_t kMaxSensors = 32;

// The fastest frame rate a session assembles, Hz: 100 times a body's bandwidth.
inline constexpr double kMaxRateHz = 10000;

}  // namespace takens::drivers
