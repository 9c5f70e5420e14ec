// SPDX-License-Identifier: Apache-2.0
// WitMotion's 0x50 time packet as a device clock: YY MM DD hh mm ss ms(LE) to microseconds and
// back. The sensors' real-time clock is used as a monotonic clock only (the host lines samples up
// by it; the calendar date means nothing here), so the month and year are ignored on decode and
// the day counts from 1 on encode (28 days: one month of any length).
//
// Cost: pure, a few integer operations.
#pragma once

#include "takens/drivers/proto/witmotion.hpp"

#include <cstdint>

namespace takens::drivers::witmotion {

// Microseconds since day 0 00:00:00.000 of the month: ((day * 24 + h) * 60 + m) * 60 + s, in ms.
std::uint64_t time_us(const Time& t);
// The 0x50 packet a fake device sends for device clock `us` (day 1 + days mod 28, year 26, month
// 1).
PacketBytes encode_time(std::uint64_t us);

}  // namespace takens::drivers::witmotion
