// SPDX-License-Identifier: Apache-2.0
// GatedAnticipator: a trained prior (prior.hpp), the adaptive DMDd (adaptive_anticipator.hpp)
// and holding the last frame, mixed per target channel and horizon by how each has done on this
// stream so far: the default method wherever a prior is given.
//
// What it is. Every frame, once ready, the three experts forecast up to `gate_horizon` and their
// forecasts at a few scored horizons (1, 2, 4, ... and gate_horizon) are kept; when the frame
// each one aimed at arrives, its squared error per target goes into an exponentially weighted
// mean with a memory of `memory` frames (by default the context: the gate remembers as far back
// as the models do), and its logarithm into another. A forecast j frames ahead mixes the experts
// at the scored horizon nearest j (in ratio) with weights inversely proportional to the cube of
// their mean squared errors times their geometric mean squared error. Both are scale-free. The
// mean weighs each frame by the size of its errors, so it is right where errors are large (what
// the mean error over origins counts) and the cube is sharper than inverse-variance weighting,
// which averages the best expert away; the geometric mean gives every frame an equal vote, so
// when a person stops moving, the frames of stillness, where holding is nearly exact, turn the
// weights within a fraction of the memory, while the large errors of the motion before would
// hold the mean for a whole memory. The rules compared on held-out people are in
// docs/results.md ("The prior and its gate"). Before an
// expert's first error at a horizon, the three count equally. The adaptive method keeps its own
// guards (range clip, stillness, runaway); holding is in the mix, so an expert that fails on this
// person loses its weight within a memory's span; a mix that is not finite is replaced by
// holding (counted).
//
// What it costs. Per frame: the adaptive core's push and a forecast of gate_horizon frames (the
// gate scores every origin), the prior's features (c w) and forecast (features x c
// gate_horizon multiply-adds), and per scored horizon a pass over the targets. Per forecast:
// the experts' shares at each scored horizon it reaches, then 3 h targets multiply-adds. Memory:
// the adaptive core, a ring of `MaxContext` frames, the three experts' forecasts (3 MaxHorizon
// MaxTargets), their kept forecasts at the scored horizons (3 x at most 2 MaxHorizon + 1 slots x
// MaxTargets), the means and the shares (3 x scored x MaxTargets each). The prior's arrays are the
// caller's (a view: a const table in flash, or the host's file) and must outlive the core. Nothing
// is allocated after construction, no exceptions, no RTTI.
#pragma once

#include "takens/prior.hpp"
#include "takens/status.hpp"
#include "takens/stream/adaptive_anticipator.hpp"
#include "takens/stream/array.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

namespace takens {

template <typename Scalar, int MaxChannels, int MaxContext, int MaxColumns, int MaxHorizon,
          int MaxTargets = MaxChannels, typename Accum = double>
class GatedAnticipator {
 public:
  using Adaptive = AdaptiveAnticipator<Scalar, MaxChannels, MaxContext, MaxColumns, MaxHorizon,
                                       MaxTargets, Accum>;
  using scalar_type = Scalar;
  static constexpr int max_channels = MaxChannels;
  static constexpr int max_context = MaxContext;
  static constexpr int max_columns = MaxColumns;
  static constexpr int max_horizon = MaxHorizon;
  static constexpr int max_targets = MaxTargets;
  static constexpr int kExperts = 3;  // 0 the prior, 1 the adaptive DMDd, 2 holding
  static_assert(kExperts == 3, "forecast() mixes the three by name");
  // Scored horizons: 1, 2, 4, ... below gate_horizon, and gate_horizon.
  static constexpr int max_scored = [] {
    int n = 1;
    for (int h = 1; h < MaxHorizon; h *= 2) ++n;
    return n;
  }();

  struct Settings : Adaptive::Settings {
    PriorView<Scalar> prior;  // required: its channels are the stream's
    int gate_horizon = 0;     // the furthest forecast asked for (0: MaxHorizon or the prior's)
    int memory = 0;           // frames of the errors' mean (0: the context)
    bool mix_still_shrink = false;  // the stillness weight on the mix too (not only the DMDd's)
  };

  struct Stats : Adaptive::Stats {
    std::uint64_t gate_scored = 0;     // errors taken into the means
    std::uint64_t gate_held = 0;       // mixes replaced by holding (not finite)
    std::uint64_t prior_unusable = 0;  // frames whose prior features were not finite
  };

  Status configure(const Settings& s) {
    settings_ = s;
    status_ = Status::kBadArgument;
    if (const Status st = adaptive_.configure(s); st != Status::kOk) return status_ = st;
    const PriorView<Scalar>& p = s.prior;
    if (!p.valid() || p.channels != s.channels) return status_;
    if (p.window > MaxContext) return status_ = Status::kCapacityExceeded;
    horizon_ =
        s.gate_horizon > 0 ? s.gate_horizon : (p.horizon < MaxHorizon ? p.horizon : MaxHorizon);
    if (horizon_ > MaxHorizon) return status_ = Status::kCapacityExceeded;
    if (horizon_ > p.horizon) return status_;
    if (p.features() > MaxFeatures) return status_ = Status::kCapacityExceeded;
    targets_ = s.target_count < 0 ? s.channels : s.target_count;
    for (int t = 0; t < targets_; ++t)
      target_channel_[idx(t)] = s.target_count < 0 ? t : s.targets[idx(t)];
    settings_.target_count = targets_;
    scored_ = 0;
    int offset = 0;
    for (int h = 1;; h *= 2) {
      const int hb = h < horizon_ ? h : horizon_;
      scored_h_[idx(scored_)] = hb;
      slot_offset_[idx(scored_)] = offset;
      offset += hb;
      ++scored_;
      if (hb == horizon_) break;
    }
    for (int j = 1; j <= horizon_; ++j) nearest_[idx(j - 1)] = nearest_scored(j);
    const int memory = s.memory > 0 ? s.memory : s.context;
    keep_ = Accum(1) - Accum(1) / Accum(memory);
    status_ = Status::kOk;
    reset();
    return status_;
  }
  Status config_status() const { return status_; }
  // The settings as configured, target_count resolved (every channel: the channel count).
  const Settings& config() const { return settings_; }
  bool ready() const { return ready_; }
  const Stats& stats() const {
    static_cast<typename Adaptive::Stats&>(stats_) = adaptive_.stats();
    return stats_;
  }
  int max_forecast() const { return horizon_; }

  void reset() {
    adaptive_.reset();
    frames_ = 0;
    ready_ = false;
    stats_ = Stats{};
    for (auto& e : mse_) e.fill(Accum(0));
    for (auto& e : log_mse_) e.fill(Accum(0));
    for (auto& e : scored_count_) e.fill(0);
    made_.fill(0);
  }

  Status push(std::span<const Scalar> frame) {
    if (status_ != Status::kOk) return status_;
    if (static_cast<int>(frame.size()) != settings_.channels) return Status::kBadArgument;
    return push(frame.data());
  }
  Status forecast(int h, std::span<Scalar> out) {
    if (status_ != Status::kOk) return status_;
    if (h < 1 || static_cast<int>(out.size()) < h * targets_) return Status::kBadArgument;
    return forecast(h, out.data());
  }

  Status push(const Scalar* frame) {
    if (status_ != Status::kOk) return status_;
    const Status st = adaptive_.push(frame);
    if (st != Status::kOk && st != Status::kNotReady) return st;  // nothing taken
    const int c = settings_.channels;
    // The frame that leaves the context with this one (read before the ring may reuse its slot).
    const bool leaving = frames_ >= static_cast<std::uint64_t>(settings_.context);
    const Scalar* oldest = leaving ? frame_back(settings_.context - 1) : nullptr;
    for (int t = 0; t < targets_; ++t)
      leaving_[idx(t)] = leaving ? oldest[target_channel_[idx(t)]] : 0;
    newest_ = frames_ == 0 ? 0 : (newest_ + 1 == MaxContext ? 0 : newest_ + 1);
    Scalar* slot = ring_.data() + idx(newest_) * MaxChannels;
    for (int k = 0; k < c; ++k) slot[k] = frame[k];
    ++frames_;
    update_range(leaving);
    score(frame);
    ready_ = st == Status::kOk && frames_ >= static_cast<std::uint64_t>(settings_.prior.window);
    if (ready_) forecast_experts();
    return st == Status::kOk && !ready_ ? Status::kNotReady : st;
  }

  // out[(j - 1) targets + t]: target t, j frames ahead, as every core writes it.
  Status forecast(int h, Scalar* out) {
    if (status_ != Status::kOk) return status_;
    if (h < 1 || h > horizon_) return Status::kBadArgument;
    if (!ready_) return Status::kNotReady;
    bool finite = true;
    // The adaptive method's stillness weight on the mix's displacement (when asked for: it sums
    // the context's motion, in double): a still pose holds, whichever expert forecasts motion.
    const bool shrink = settings_.mix_still_shrink, clip = settings_.range_clip;
    const Accum still = shrink ? static_cast<Accum>(adaptive_.stillness_weight()) : Accum(1);
    // The shares once per scored horizon this forecast reaches (the nearest of frame h is the
    // furthest any frame before it uses), not for every frame ahead.
    for (int b = 0; b <= nearest_[idx(h - 1)]; ++b)
      for (int t = 0; t < targets_; ++t) mix_weights(b, t, share_[idx(b * MaxTargets + t)].data());
    const int T = targets_;
    for (int j = 1; j <= h; ++j) {
      const detail::Array<Accum, kExperts>* shares =
          &share_[idx(nearest_[idx(j - 1)] * MaxTargets)];
      const Scalar* prior = &forecasts_[0][idx((j - 1) * MaxTargets)];
      const Scalar* dmd = &forecasts_[1][idx((j - 1) * MaxTargets)];
      const Scalar* hold = &forecasts_[2][idx((j - 1) * MaxTargets)];
      Scalar* o = out + idx((j - 1) * T);
      for (int t = 0; t < T; ++t) {
        const Accum* w = shares[t].data();
        Accum v = w[0] * Accum(prior[t]);
        v += w[1] * Accum(dmd[t]);
        v += w[2] * Accum(hold[t]);
        const Accum now = Accum(hold[t]);
        if (shrink) v = now + still * (v - now);
        if (clip) {
          const Accum lo = lo_[idx(t)], hi = hi_[idx(t)];
          v = v < lo ? lo : v > hi ? hi : v;
        }
        o[t] = static_cast<Scalar>(v);
        finite &= std::isfinite(v);
      }
    }
    if (!finite) {
      ++stats_.gate_held;
      for (int j = 1; j <= h; ++j)
        for (int t = 0; t < targets_; ++t) out[idx((j - 1) * targets_ + t)] = expert(2, j, t);
    }
    return Status::kOk;
  }

  // The weight the gate gives expert e (0 prior, 1 adaptive, 2 hold) at scored horizon k,
  // averaged over the targets (or over `count` targets from `first`: one site's three axes):
  // what the live view shows as "which expert it trusts now".
  Accum trust(int e, int k) const { return trust(e, k, 0, targets_); }
  Accum trust(int e, int k, int first, int count) const {
    if (k < 0 || k >= scored_ || e < 0 || e >= kExperts || first < 0 || count < 1 ||
        first + count > targets_)
      return Accum(0);
    Accum total = 0;
    for (int t = first; t < first + count; ++t) {
      Accum w[kExperts];
      mix_weights(k, t, w);
      total += w[e];
    }
    return total / Accum(count);
  }
  int scored_horizons() const { return scored_; }
  int scored_horizon(int k) const { return scored_h_[idx(k)]; }

 private:
  static constexpr int MaxFeatures = MaxChannels * MaxContext;
  static constexpr int MaxSlots = 2 * MaxHorizon + 1;  // 1 + 2 + 4 + ... < H, and H
  static constexpr std::size_t idx(int i) { return static_cast<std::size_t>(i); }

  // k frames before the newest (k < MaxContext). The ring's slot in int arithmetic: a 64-bit
  // remainder is a library call on a 32-bit core, and the range and the features take ~c w.
  const Scalar* frame_back(int k) const {
    const int slot = newest_ - k;
    return ring_.data() + idx(slot < 0 ? slot + MaxContext : slot) * MaxChannels;
  }
  Scalar expert(int e, int j, int t) const {
    return forecasts_[idx(e)][idx((j - 1) * MaxTargets + t)];
  }
  // The experts' shares (summing to 1) for target t at scored horizon b: inversely proportional
  // to the cube of their mean squared errors times their geometric mean squared error; alike
  // before every error is known there; none for an expert without a forecast this frame (the
  // prior's features not finite).
  void mix_weights(int b, int t, Accum* w) const {
    const bool known = all_known(b, t);
    Accum lo = log_mse_[2][idx(b * MaxTargets + t)];  // over the usable experts (holding is)
    for (int e = 0; e < kExperts; ++e)
      if (usable_[idx(e)]) lo = std::min(lo, log_mse_[idx(e)][idx(b * MaxTargets + t)]);
    Accum sum = 0;
    const Accum floor = tiny(b, t);
    for (int e = 0; e < kExperts; ++e) {
      const Accum m = mse_[idx(e)][idx(b * MaxTargets + t)] + floor;
      // exp(-(L_e - L_lo)): the geometric mean's ratio to the best one's, so nothing overflows
      // (1 for the best: no exp).
      const Accum l = log_mse_[idx(e)][idx(b * MaxTargets + t)];
      const Accum g = !usable_[idx(e)] || !known ? Accum(1)
                      : l == lo                  ? Accum(1)
                                                 : std::exp(-(l - lo));
      w[e] = !usable_[idx(e)] ? Accum(0) : !known ? Accum(1) : g / (m * m * m);
      sum += w[e];
    }
    for (int e = 0; e < kExperts; ++e) w[e] /= sum;
  }
  bool all_known(int b, int t) const {
    for (int e = 0; e < kExperts; ++e)
      if (usable_[idx(e)] && scored_count_[idx(e)][idx(b * MaxTargets + t)] == 0) return false;
    return true;
  }
  // A floor under a mean squared error, so a perfect expert does not take a weight of 1/0: a
  // millionth of the experts' mean (scale-free), or the smallest normal number.
  Accum tiny(int b, int t) const {
    Accum s = 0;
    for (int e = 0; e < kExperts; ++e) s += mse_[idx(e)][idx(b * MaxTargets + t)];
    const Accum floor = s * Accum(1e-6) / kExperts;
    return floor > std::numeric_limits<Accum>::min() ? floor : std::numeric_limits<Accum>::min();
  }
  int nearest_scored(int j) const {  // configure's table nearest_ is filled from this
    int best = 0;
    for (int k = 1; k < scored_; ++k) {
      const double a = std::abs(std::log(double(scored_h_[idx(k)]) / j));
      const double b = std::abs(std::log(double(scored_h_[idx(best)]) / j));
      if (a < b) best = k;
    }
    return best;
  }

  // The range each target took over the context (lo_, hi_): the mix stays within what this
  // person has shown, as the adaptive method's forecast does (its range clip), whatever an
  // expert says. Kept as frames come: the newest widens it; only when the frame leaving held an
  // end is that target's range found again over the context (an end leaves once per swing of a
  // periodic motion, not every frame), so a frame costs O(targets), at worst O(targets context).
  void update_range(bool leaving) {
    const int held = static_cast<int>(frames_ < static_cast<std::uint64_t>(settings_.context)
                                          ? frames_
                                          : static_cast<std::uint64_t>(settings_.context));
    for (int t = 0; t < targets_; ++t) {
      const int ch = target_channel_[idx(t)];
      const Scalar v = frame_back(0)[ch];
      Scalar& lo = lo_[idx(t)];
      Scalar& hi = hi_[idx(t)];
      if (held == 1) {
        lo = hi = v;
      } else if (leaving && (leaving_[idx(t)] == lo || leaving_[idx(t)] == hi)) {
        lo = hi = v;
        for (int k = 1; k < held; ++k) {
          const Scalar x = frame_back(k)[ch];
          lo = x < lo ? x : lo;
          hi = x > hi ? x : hi;
        }
      } else {
        lo = v < lo ? v : lo;
        hi = v > hi ? v : hi;
      }
    }
  }

  // The errors of the forecasts that aimed at this frame (made h frames ago, h scored).
  void score(const Scalar* frame) {
    for (int k = 0; k < scored_; ++k) {
      const int h = scored_h_[idx(k)];
      if (frames_ <= static_cast<std::uint64_t>(h)) continue;
      const std::uint64_t origin = frames_ - 1 - static_cast<std::uint64_t>(h);
      const int slot =
          slot_offset_[idx(k)] + static_cast<int>(origin % static_cast<std::uint64_t>(h));
      if (made_[idx(slot)] != origin + 1) continue;  // no forecast was made at that origin
      // The logs' floor per target: from the means before this frame's errors (the same for
      // every expert).
      for (int t = 0; t < targets_; ++t) floor_[idx(t)] = tiny(k, t);
      for (int e = 0; e < kExperts; ++e) {
        if (!kept_usable_[idx(e)][idx(slot)]) continue;
        const Scalar* f = kept_[idx(e)].data() + idx(slot) * MaxTargets;
        for (int t = 0; t < targets_; ++t) {
          const Accum d = Accum(f[t]) - Accum(frame[target_channel_[idx(t)]]);
          if (!std::isfinite(d)) continue;
          const Accum ld = std::log(d * d + floor_[idx(t)]);
          Accum& l = log_mse_[idx(e)][idx(k * MaxTargets + t)];
          Accum& m = mse_[idx(e)][idx(k * MaxTargets + t)];
          std::uint32_t& n = scored_count_[idx(e)][idx(k * MaxTargets + t)];
          m = n == 0 ? d * d : keep_ * m + (Accum(1) - keep_) * d * d;
          l = n == 0 ? ld : keep_ * l + (Accum(1) - keep_) * ld;
          ++n;
        }
        ++stats_.gate_scored;
      }
    }
  }

  // The three experts' forecasts up to horizon_, and those at the scored horizons kept.
  void forecast_experts() {
    const int c = settings_.channels, T = targets_;
    usable_[1] = adaptive_.forecast(horizon_, adaptive_out_.data()) == Status::kOk;
    for (int j = 1; j <= horizon_; ++j)
      for (int t = 0; t < T; ++t)
        forecasts_[1][idx((j - 1) * MaxTargets + t)] = adaptive_out_[idx((j - 1) * T + t)];
    const PriorView<Scalar>& p = settings_.prior;
    prior_features(
        p, [&](int back) { return frame_back(back); }, phi_.data());
    const std::span<const Scalar> phi(phi_.data(), idx(p.features()));
    const std::span<const Scalar> newest(frame_back(0), idx(c));
    usable_[0] = prior_forecast<Scalar>(p, phi, newest, horizon_,
                                        std::span<Scalar>(prior_out_.data(), idx(horizon_ * c))) ==
                 Status::kOk;
    if (!usable_[0]) ++stats_.prior_unusable;
    usable_[2] = true;
    for (int j = 1; j <= horizon_; ++j)
      for (int t = 0; t < T; ++t) {
        const int ch = target_channel_[idx(t)];
        forecasts_[0][idx((j - 1) * MaxTargets + t)] = prior_out_[idx((j - 1) * c + ch)];
        forecasts_[2][idx((j - 1) * MaxTargets + t)] = newest[idx(ch)];
      }
    const std::uint64_t origin = frames_ - 1;
    for (int k = 0; k < scored_; ++k) {
      const int h = scored_h_[idx(k)];
      const int slot =
          slot_offset_[idx(k)] + static_cast<int>(origin % static_cast<std::uint64_t>(h));
      made_[idx(slot)] = origin + 1;
      for (int e = 0; e < kExperts; ++e) {
        kept_usable_[idx(e)][idx(slot)] = usable_[idx(e)];
        for (int t = 0; t < T; ++t)
          kept_[idx(e)][idx(slot) * MaxTargets + idx(t)] =
              forecasts_[idx(e)][idx((h - 1) * MaxTargets + t)];
      }
    }
  }

  Adaptive adaptive_;
  Settings settings_{};
  Status status_ = Status::kBadArgument;
  int targets_ = 0, horizon_ = 0, scored_ = 0;
  detail::Array<int, MaxTargets> target_channel_{};
  detail::Array<int, max_scored> scored_h_{}, slot_offset_{};
  detail::Array<int, MaxHorizon> nearest_{};  // the scored horizon nearest j (in ratio), j - 1
  detail::Array<detail::Array<Accum, kExperts>, max_scored * MaxTargets> share_{};  // forecast's
  Accum keep_ = 0;
  std::uint64_t frames_ = 0;
  int newest_ = 0;  // the ring's slot of the newest frame
  bool ready_ = false;
  detail::Array<Scalar, MaxContext * MaxChannels> ring_{};
  detail::Array<Scalar, MaxFeatures> phi_{};
  detail::Array<Scalar, MaxHorizon * MaxChannels> prior_out_{};
  detail::Array<Scalar, MaxHorizon * MaxTargets> adaptive_out_{};
  detail::Array<detail::Array<Scalar, MaxHorizon * MaxTargets>, kExperts> forecasts_{};
  std::array<bool, kExperts> usable_{};
  detail::Array<Scalar, MaxTargets> lo_{}, hi_{}, leaving_{};
  detail::Array<Accum, MaxTargets> floor_{};
  detail::Array<detail::Array<Scalar, MaxSlots * MaxTargets>, kExperts> kept_{};
  detail::Array<detail::Array<bool, MaxSlots>, kExperts> kept_usable_{};
  detail::Array<std::uint64_t, MaxSlots> made_{};  // origin + 1 of the forecast in each slot
  detail::Array<detail::Array<Accum, max_scored * MaxTargets>, kExperts> mse_{};
  detail::Array<detail::Array<Accum, max_scored * MaxTargets>, kExperts>
      log_mse_{};  // of d^2 + tiny
  detail::Array<detail::Array<std::uint32_t, max_scored * MaxTargets>, kExperts> scored_count_{};
  mutable Stats stats_{};
};

}  // namespace takens
