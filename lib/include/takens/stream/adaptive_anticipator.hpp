// SPDX-License-Identifier: Apache-2.0
// AdaptiveAnticipator: the fixed-memory streaming form of the adaptive DMDd (adaptive_dmdd.hpp),
// the default forecaster of `takens replay` and `takens anticipate`.
//
// What it is. A RobustAnticipator (robust_anticipator.hpp) whose every forecast goes through
// the two decisions of adaptive_dmdd.hpp, made from the frames that have arrived only: each
// target channel clipped to the range it took over the latest `context` frames (its highest and
// lowest tenth left out, the last frame taken in), and the
// displacement from the last frame scaled by the stillness weight phi = 1 - s_1 / s_J of the
// newest L frames (all channels), so a still pose holds and predictable motion keeps the
// model. Equal to forecast_adaptive_dmdd() on the same window to rounding (tests/core).
//
// How. Besides the robust core it keeps a ring of the newest `context` frames, each target
// channel's frames in the order of its values (ring slots, one byte each up to 256 frames: the
// values stay in the ring; the frame that leaves is taken out and the new one put in by two
// binary searches and one move of the slots between), and per frame the two norms
// |x_t - x_{t-1}| and |x_t - x_{t-J}| (computed once, when the frame arrives); a forecast reads
// each range off its ordered slots and sums the L newest norms afresh in Accum (nothing
// accumulates by add/subtract, so nothing drifts).
//
// What it costs. On top of the robust core: per frame 2 m subtractions and squares into Accum
// and, per target, two binary searches and a move of up to `context` slots; per forecast 2 L
// adds and h x targets clips and multiply-adds. Memory: the robust core plus context x channels
// Scalars, context x targets slots and 2 context Accums (sizeof; docs/speed.md).
// Nothing is allocated after construction, no exceptions, no RTTI, no iostream.
#pragma once

#include "takens/adaptive_rules.hpp"
#include "takens/defaults.hpp"
#include "takens/status.hpp"
#include "takens/stream/array.hpp"
#include "takens/stream/robust_anticipator.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>

namespace takens {

template <typename Scalar, int MaxChannels, int MaxContext, int MaxColumns, int MaxHorizon,
          int MaxTargets = MaxChannels, typename Accum = double>
class AdaptiveAnticipator {
 public:
  using Robust =
      RobustAnticipator<Scalar, MaxChannels, MaxContext, MaxColumns, MaxHorizon, MaxTargets, Accum>;
  using scalar_type = Scalar;
  using accum_type = Accum;
  static constexpr int max_channels = MaxChannels;
  static constexpr int max_context = MaxContext;
  static constexpr int max_columns = MaxColumns;
  static constexpr int max_horizon = MaxHorizon;
  static constexpr int max_targets = MaxTargets;

  // The robust core's settings, and the two decisions (both on: the default).
  struct Settings : Robust::Settings {
    // Clip each target to its range over the context (off: positions); defaults.hpp.
    bool range_clip = defaults::kRangeClip;
    bool still_shrink = defaults::kStillShrink;  // scale the displacement by the stillness weight
  };

  struct Stats : Robust::Stats {
    std::uint64_t adapted_forecasts = 0;  // forecasts the two decisions were applied to
    std::uint64_t still_forecasts = 0;    // of those, held whole (phi = 0: a still pose)
    std::uint64_t shrunk_forecasts = 0;   // of those, displacement scaled (0 < phi < 1)
    std::uint64_t clipped_values = 0;     // forecast values clipped to their channel's range
  };

  AdaptiveAnticipator() = default;
  explicit AdaptiveAnticipator(const Settings& config) { (void)configure(config); }

  // As RobustAnticipator::configure().
  Status configure(const Settings& config) {
    configured_ = false;
    const Status st = robust_.configure(config);
    if (st != Status::kOk) return st;
    cfg_ = config;
    cfg_.target_count = robust_.config().target_count;
    cfg_.targets = robust_.config().targets;
    span_ = stillness_span(cfg_.context, cfg_.delays);
    configured_ = true;
    reset();
    return Status::kOk;
  }

  // Forgets every frame and the models; keeps the configuration. Statistics restart.
  void reset() {
    robust_.reset();
    held_ = 0;
    head_ = -1;
    stats_ = Stats{};
  }

  Status config_status() const { return robust_.config_status(); }
  const Settings& config() const { return cfg_; }
  const Stats& stats() const {
    static_cast<typename Robust::Stats&>(stats_) = robust_.stats();
    return stats_;
  }
  int frames_held() const { return robust_.frames_held(); }
  bool ready() const { return robust_.ready(); }
  const Robust& robust() const { return robust_; }
  // The stillness weight phi the next forecast applies (1 before L + J frames have arrived, and
  // with still_shrink off).
  double stillness_weight() const { return configured_ && cfg_.still_shrink ? phi() : 1.0; }

  // The same with sizes checked (as RobustAnticipator's span forms).
  Status push(std::span<const Scalar> frame) {
    if (!configured_ || frame.size() != static_cast<std::size_t>(cfg_.channels))
      return Status::kBadArgument;
    return push(frame.data());
  }
  Status forecast(int h, std::span<Scalar> out) {
    if (!configured_ || h < 1 ||
        out.size() < static_cast<std::size_t>(h) * static_cast<std::size_t>(cfg_.target_count))
      return Status::kBadArgument;
    return forecast(h, out.data());
  }

  // As RobustAnticipator::push(): a rejected frame (NaN/inf) leaves every state as it was.
  Status push(const Scalar* frame) {
    const Status st = robust_.push(frame);
    if (st != Status::kOk && st != Status::kNotReady) return st;
    head_ = head_ + 1 == cfg_.context ? 0 : head_ + 1;
    Scalar* dst = frame_back(0);  // the oldest frame, once the ring is full
    if (cfg_.range_clip) {
      const bool full = held_ >= static_cast<std::uint64_t>(cfg_.context);
      const int count = full ? cfg_.context : static_cast<int>(held_);
      // The new frame takes the slot the oldest leaves (head_); its values are still there
      // for the searches below.
      const auto slot = static_cast<Slot>(head_);
      for (int t = 0; t < cfg_.target_count; ++t) {
        const int ch = cfg_.targets[idx(t)];
        Slot* v = sorted(t);
        const Scalar in = frame[ch];
        const auto below = [this, ch](Slot a, Scalar x) { return value(a, ch) < x; };
        const auto above = [this, ch](Scalar x, Slot a) { return x < value(a, ch); };
        if (!full) {
          Slot* at = std::upper_bound(v, v + count, in, above);
          std::copy_backward(at, v + count, v + count + 1);
          *at = slot;
          continue;
        }
        // The leaving frame's entry out and the new one in after its equals, in one move of
        // the entries between the two places: the order of the values is that of taking one
        // out and putting the other in.
        int out = static_cast<int>(std::lower_bound(v, v + count, dst[ch], below) - v);
        while (v[out] != slot) ++out;  // among the entries of equal value
        int in_at = static_cast<int>(std::upper_bound(v, v + count, in, above) - v);
        if (out < in_at) {
          --in_at;  // the place among the entries left once the leaving one is out
          std::copy(v + out + 1, v + in_at + 1, v + out);
        } else {
          std::copy_backward(v + in_at, v + out, v + out + 1);
        }
        v[in_at] = slot;
      }
    }
    for (int i = 0; i < cfg_.channels; ++i) dst[i] = frame[i];
    ++held_;
    Accum n1 = 0, nj = 0;
    if (held_ > 1) n1 = distance(0, 1);
    if (held_ > static_cast<std::uint64_t>(span_.lag)) nj = distance(0, span_.lag);
    norm1_[idx(head_)] = n1;
    normj_[idx(head_)] = nj;
    return st;
  }

  // Fits the robust core's models now (RobustAnticipator::refit()).
  Status refit() { return robust_.refit(); }

  // As RobustAnticipator::forecast() (out: target_count x h, column-major), then the two
  // decisions whenever the robust core forecast from a model (ok); a held forecast stays held.
  Status forecast(int h, Scalar* out) {
    const Status st = robust_.forecast(h, out);
    if (st != Status::kOk) return st;
    const int mt = cfg_.target_count;
    ++stats_.adapted_forecasts;
    if (cfg_.range_clip) {
      for (int t = 0; t < mt; ++t) {
        const int ch = cfg_.targets[idx(t)];
        // sorted_range() (adaptive_rules.hpp) on the entries' values.
        const Slot* order = sorted(t);
        const int k = range_keep(cfg_.context);
        const Scalar last = frame_back(0)[ch];
        Scalar lo = value(order[k], ch), hi = value(order[cfg_.context - 1 - k], ch);
        lo = lo < last ? lo : last;
        hi = hi > last ? hi : last;
        for (int j = 0; j < h; ++j) {
          Scalar& v = out[j * mt + t];
          const Scalar c = v < lo ? lo : (v > hi ? hi : v);
          stats_.clipped_values += c != v ? 1 : 0;
          v = c;
        }
      }
    }
    if (cfg_.still_shrink) {
      const double w = phi();
      if (w <= 0.0)
        ++stats_.still_forecasts;
      else if (w < 1.0)
        ++stats_.shrunk_forecasts;
      const Scalar ws = static_cast<Scalar>(w);
      const Scalar* last = frame_back(0);
      for (int j = 0; j < h; ++j)
        for (int t = 0; t < mt; ++t) {
          const Scalar l = last[cfg_.targets[idx(t)]];
          out[j * mt + t] = l + ws * (out[j * mt + t] - l);
        }
    }
    return Status::kOk;
  }

 private:
  static constexpr std::size_t idx(int i) { return static_cast<std::size_t>(i); }
  // A ring slot of frames_; one byte while the context fits in 256 frames.
  using Slot = std::conditional_t<(MaxContext <= 256), std::uint8_t, std::uint16_t>;
  static_assert(MaxContext <= 65536, "a Slot indexes the context");
  // Target t's frames held (at most `context`) as ring slots, in ascending order of the
  // target's value: the order statistics without a second copy of the values.
  Slot* sorted(int t) { return &sorted_[idx(t) * MaxContext]; }
  const Slot* sorted(int t) const { return &sorted_[idx(t) * MaxContext]; }
  Scalar value(Slot slot, int ch) const { return frames_[idx(slot) * MaxChannels + idx(ch)]; }
  Scalar* frame_back(int k) {
    const int slot = head_ - k < 0 ? head_ - k + cfg_.context : head_ - k;
    return &frames_[idx(slot) * MaxChannels];
  }
  const Scalar* frame_back(int k) const {
    const int slot = head_ - k < 0 ? head_ - k + cfg_.context : head_ - k;
    return &frames_[idx(slot) * MaxChannels];
  }
  // |x_{t-a} - x_{t-b}| over all channels, the differences taken in Accum.
  Accum distance(int a, int b) const {
    const Scalar* x = frame_back(a);
    const Scalar* y = frame_back(b);
    Accum s = 0;
    for (int i = 0; i < cfg_.channels; ++i) {
      const Accum d = static_cast<Accum>(x[i]) - static_cast<Accum>(y[i]);
      s += d * d;
    }
    return std::sqrt(s);
  }
  // phi over the newest L frames; 1 until L + J frames are held (the core is not ready then).
  // In Accum, as the norms: a float core (the M4F's) does no double arithmetic, which its FPU
  // lacks.
  double phi() const {
    if (held_ < static_cast<std::uint64_t>(span_.frames + span_.lag)) return 1.0;
    Accum s1 = 0, sj = 0;
    for (int k = 0; k < span_.frames; ++k) {
      const int slot = head_ - k < 0 ? head_ - k + cfg_.context : head_ - k;
      s1 += norm1_[idx(slot)];
      sj += normj_[idx(slot)];
    }
    if (!(sj > 0)) return 0.0;
    const Accum w = Accum(1) - s1 / sj;
    return w < 0 ? 0.0 : (w > 1 ? 1.0 : static_cast<double>(w));
  }

  Robust robust_{};
  Settings cfg_{};
  bool configured_ = false;
  StillnessSpan span_{};
  std::uint64_t held_ = 0;  // frames accepted since reset
  int head_ = -1;           // ring slot of the newest frame
  mutable Stats stats_{};   // the robust core's counters are copied in by stats()
  std::array<Scalar, static_cast<std::size_t>(MaxContext) * MaxChannels> frames_{};
  detail::Array<Accum, MaxContext> norm1_{}, normj_{};
  std::array<Slot, static_cast<std::size_t>(MaxContext) * MaxTargets> sorted_{};
};

}  // namespace takens
