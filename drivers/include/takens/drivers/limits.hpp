// The drivers' shared capacity: sensors per session, per frame and per suit hub. One constant so
// that the frame assembler, the suit protocol and the session cannot disagree.
//
// Cost: none (a constant).
#pragma once

#include <cstddef>

namespace takens::drivers {

// The 17 joints of M17 with margin (a Frame is about 1 KB at this capacity).
inline constexpr std::size_t kMaxSensors = 32;

}  // namespace takens::drivers
