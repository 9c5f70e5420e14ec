// Status: the small, closed set of outcomes every core call reports instead of throwing.
//
// The core (lib/) is built without exceptions for firmware, so each call that can fail returns
// a Status. Anything but Status::ok says why; to_string() gives a short English phrase.
// [[nodiscard]]: a call whose Status is dropped (an ignored failed push) is a compiler warning;
// where a status really does not matter, say so with a (void) cast.
#pragma once

namespace takens {

// clang-format 14 mangles an enum with an attribute: left as written.
// clang-format off
enum class [[nodiscard]] Status {
  ok = 0,
  bad_argument,       // a size or option outside what the call accepts (caller's bug)
  window_too_short,   // fewer frames than the delays asked for need
  non_finite_input,   // NaN or infinity in the input
  capacity_exceeded,  // runtime size larger than the compile-time capacity
  rank_zero,          // the window holds no signal the model can use (all zero, ...)
  not_ready,          // streaming: fewer frames held than the context
  fallback_hold,      // forecast made by holding the last frame, the model being unusable
};
// clang-format on

constexpr const char* to_string(Status s) {
  switch (s) {
    case Status::ok:
      return "ok";
    case Status::bad_argument:
      return "bad argument";
    case Status::window_too_short:
      return "window too short for the delays";
    case Status::non_finite_input:
      return "NaN or infinity in the input";
    case Status::capacity_exceeded:
      return "size exceeds the compile-time capacity";
    case Status::rank_zero:
      return "numerical rank is zero";
    case Status::not_ready:
      return "not enough frames yet";
    case Status::fallback_hold:
      return "model unusable: holding the last frame";
  }
  return "unknown status";
}

}  // namespace takens
