// SPDX-License-Identifier: Apache-2.0
// Status: the small, closed set of outcomes every core call reports instead of throwing.
//
// The core (lib/) is built without exceptions for firmware, so each call that can fail returns
// a Status. Anything but Status::kOk says why; to_string() gives a short English phrase.
// [[nodiscard]]: a call whose Status is dropped (an ignored failed push) is a compiler warning;
// where a status really does not matter, say so with a (void) cast.
#pragma once

namespace takens {

// clang-format 14 mangles an enum with an attribute: left as written.
// clang-format off
enum class [[nodiscard]] Status {
  kOk = 0,
  kBadArgument,       // a size or option outside what the call accepts (caller's bug)
  kWindowTooShort,   // fewer frames than the delays asked for need
  kNonFiniteInput,   // NaN or infinity in the input
  kCapacityExceeded,  // runtime size larger than the compile-time capacity
  kRankZero,          // the window holds no signal the model can use (all zero, ...)
  kNotReady,          // streaming: fewer frames held than the context
  kFallbackHold,      // forecast made by holding the last frame, the model being unusable
};
// clang-format on

constexpr const char* to_string(Status s) {
  switch (s) {
    case Status::kOk:
      return "ok";
    case Status::kBadArgument:
      return "bad argument";
    case Status::kWindowTooShort:
      return "window too short for the delays";
    case Status::kNonFiniteInput:
      return "NaN or infinity in the input";
    case Status::kCapacityExceeded:
      return "size exceeds the compile-time capacity";
    case Status::kRankZero:
      return "numerical rank is zero";
    case Status::kNotReady:
      return "not enough frames yet";
    case Status::kFallbackHold:
      return "model unusable: holding the last frame";
  }
  return "unknown status";
}

}  // namespace takens
