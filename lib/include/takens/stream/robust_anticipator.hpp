// SPDX-License-Identifier: Apache-2.0
// RobustAnticipator: the fixed-memory streaming form of the robust DMDd (robust_dmdd.hpp), the
// default forecaster of `takens replay` and `takens anticipate`.
//
// What it is. The same model as forecast_robust_dmdd() on the latest `context` frames, kept
// up to date frame by frame: AR/DMDd models of the frame differences u_t = x_t - x_{t-1}
// (n - 1 of them), with c/2, c and 3c/2 delay vectors (c = context - delays, the paper's
// count), each fitted by forward-backward ridge least squares and clamped to the unit circle;
// their velocity forecasts are averaged and integrated from the newest frame. Why each part is
// there, with the measurements: docs/beyond-the-paper.md. The paper's method, unchanged, is
// anticipator.hpp; this class composes the same pieces (see there for the AR/companion
// argument): the rings and the incremental Gram (delay_gram.hpp), the fit, stability test, clamp
// and recurrence (ar_model.hpp), the settings check and the forecast guard (guards.hpp). What is
// its own: the bag's layout, the forward-backward ridge normal matrix, the averaging and the
// integration from the newest frame, and the guard's scale (the path the target travelled).
//
// How (per model j: c_j columns, p_j = c_j - 1 AR coefficients, d_j = n - 1 - c_j delays):
//  - push: one difference into a ring of the newest max c_j; its inner products with the
//    max c_j - 1 before it (a band ring of the newest max d_j + 1 rows); then each model's
//    newest delay-vector Gram row <h_e, h_{e-k}>, k < c_j, as a fresh exact sum of d_j + 1
//    band rows (nothing accumulates by add/subtract, so nothing drifts). The three sums share
//    one pass over the band: the model with the fewest delays is a prefix of the others.
//  - refit: per model the normal matrix G_XX + J G_XX' J (J reverses the order: the same k
//    predicts the oldest vector from the p after it, time reversed) plus ridge * trace / p on
//    its diagonal, its Cholesky and two triangular solves; the Schur-Cohn test, and only when
//    it fails the roots and the clamp (ar_model.hpp).
//  - forecast: the bag's averaged velocity, summed up from the newest frame, is linear in the
//    newest max p_j differences: per step one row of coefficients (the models' impulse rows,
//    ArModel::next_row(), averaged and summed) times those differences, plus the clamped
//    modes' corrections.
// A window without motion (trace 0) gives a zero-velocity model: the forecast holds. A model
// whose solve fails is left out (counted); with none left the forecast holds.
//
// What it costs. Per frame: max c_j m MACs for the band, ~ sum_j c_j (d_j - d_{j+1}) adds for
// the Grams, in Accum (delay_gram.hpp); per refit sum_j (p_j^3 / 6 + 2 p_j^2) MACs (ar_model.hpp);
// per forecast of h steps h sum_j p_j MACs in Accum for the rows and F h max_j p_j in Scalar.
// Memory (sizeof): MaxColumns MaxChannels Scalars of differences, MaxContext MaxColumns Accums
// of band, (MaxColumns / 2)^2 + (MaxColumns - 1)^2 + MaxColumns^2 Accums for the three Gram
// rings (the largest layout the bag can take), one model's factor packed ((MaxColumns - 1)
// MaxColumns / 2 Accums), three AR models (ar_model.hpp) and (MaxColumns - 1) MaxTargets
// Scalars of the newest differences. MaxColumns must hold
// the largest model's columns, round(3c/2). Nothing is allocated after construction, no
// exceptions, no RTTI, no iostream. Measured times and sizes: docs/library.md ("The robust
// anticipator") and bench/bench_stream.cpp.
//
// Precision: the Gram of differences has no offset and the ridge bounds its condition number
// (about p / ridge), so unlike the paper's uncentred Gram it is also usable in float; Accum is
// double by default all the same (a product of floats is exact in double).
#pragma once

#include "takens/defaults.hpp"
#include "takens/status.hpp"
#include "takens/stream/ar_model.hpp"
#include "takens/stream/array.hpp"
#include "takens/stream/delay_gram.hpp"
#include "takens/stream/guards.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <type_traits>

namespace takens {

template <typename Scalar, int MaxChannels, int MaxContext, int MaxColumns, int MaxHorizon,
          int MaxTargets = MaxChannels, typename Accum = double>
class RobustAnticipator {
  static_assert(MaxChannels >= 1 && MaxTargets >= 1 && MaxHorizon >= 1, "capacities >= 1");
  static_assert(MaxColumns >= 3 && MaxContext >= MaxColumns,
                "MaxColumns (the largest model's columns) needs >= 3 and <= MaxContext");
  static constexpr int kMaxP = MaxColumns - 1;
  static constexpr int kMaxModels = 3;
  // The bag's Gram rings together: its largest legal layout is c/2, c, 3c/2 clamped to
  // MaxColumns with c = MaxColumns - 1 (the middle model at most MaxColumns - 1 columns, the
  // smallest half of it), i.e. (MaxColumns / 2)^2 + (MaxColumns - 1)^2 + MaxColumns^2 Accums,
  // not 3 MaxColumns^2.
  static constexpr int kGramEntries = (MaxColumns / 2) * (MaxColumns / 2) +
                                      (MaxColumns - 1) * (MaxColumns - 1) + MaxColumns * MaxColumns;
  static constexpr int kNarrowLanes = 16;  // up to M5F5's 15 targets, and a wearable's
  static constexpr int kLaneBlock = 8;

 public:
  using scalar_type = Scalar;
  using accum_type = Accum;
  static constexpr int max_channels = MaxChannels;
  static constexpr int max_context = MaxContext;
  static constexpr int max_columns = MaxColumns;
  static constexpr int max_horizon = MaxHorizon;
  static constexpr int max_targets = MaxTargets;

  struct Settings {
    int channels = 0;  // m, values per frame
    int context = 0;   // n, frames in the model's window (n - 1 differences)
    int delays = 0;    // d, as the paper's: the middle model has c = n - d >= 3 columns
    // Channels forecast, indices into the frame; target_count < 0: every channel, in order.
    int target_count = -1;
    detail::Array<int, MaxTargets> targets{};
    int refit_period = 1;  // frames between refits (1: every frame)
    // Move |lambda| > 1 onto the unit circle. The defaults: defaults.hpp.
    bool clamp_unstable = defaults::kRobustClamp;
    bool bag = defaults::kBag;  // average the c/2, c, 3c/2 models (false: the c model only)
    bool forward_backward = defaults::kForwardBackward;
    Accum ridge = Accum(defaults::kRidge);  // Tikhonov weight relative to trace / p; 0: plain LS
    // A forecast moving further from the newest frame than this times the path the target
    // travelled in the largest model's window (plus 1e-6 of its magnitude) is replaced by
    // holding. 0: only NaN/inf are guarded.
    Scalar runaway_factor = Scalar(defaults::kRunawayFactor);
  };

  struct Stats {
    std::uint64_t frames = 0;              // frames accepted
    std::uint64_t rejected_frames = 0;     // frames refused (NaN/inf), state unchanged
    std::uint64_t refits = 0;              // refits (each fits every model)
    std::uint64_t still_models = 0;        // models of a window without motion (zero velocity)
    std::uint64_t failed_models = 0;       // models left out: the solve failed or was not finite
    std::uint64_t clamped_models = 0;      // models with at least one eigenvalue clamped
    std::uint64_t root_failures = 0;       // root finder did not converge: model left out
    std::uint64_t root_sweeps = 0;         // Aberth sweeps
    std::uint64_t forecasts = 0;           // forecast() calls with valid arguments
    std::uint64_t fallback_forecasts = 0;  // held: not ready, or no usable model
    std::uint64_t guarded_forecasts = 0;   // held: the forecast ran away or was not finite
  };

  RobustAnticipator() = default;
  explicit RobustAnticipator(const Settings& config) {
    (void)configure(config);
  }  // see config_status()

  // Checks `config` against the capacities and resets the state. On failure the object stays
  // unconfigured (push/forecast return kBadArgument) and the reason is returned.
  Status configure(const Settings& config) {
    configured_ = false;
    config_status_ = check(config);
    if (config_status_ != Status::kOk) return config_status_;
    cfg_ = config;
    detail::resolve_targets(cfg_);
    m_ = cfg_.channels;
    n_ = cfg_.context;
    mt_ = cfg_.target_count;
    layout(cfg_, columns_, models_);
    std::array<int, kMaxModels> delays{};  // of the differences: n - 1 - c_j, descending
    for (int j = 0; j < models_; ++j) delays[idx(j)] = (n_ - 1) - columns_[idx(j)];
    rings_.configure(m_, models_, columns_.data(), delays.data());
    cmax_ = rings_.max_columns();
    z_.fill(Scalar(0));
    configured_ = true;
    reset();
    return Status::kOk;
  }

  // Forgets every frame and the models; keeps the configuration. Statistics restart.
  void reset() {
    held_ = 0;
    rings_.reset();
    for (int j = 0; j < models_; ++j) {
      kind_[idx(j)] = Kind::none;
      ar_[idx(j)].reset();
    }
    since_refit_ = 0;
    fitted_ = false;
    stats_ = Stats{};
  }

  Status config_status() const { return config_status_; }
  const Settings& config() const { return cfg_; }
  const Stats& stats() const { return stats_; }
  int frames_held() const {
    return held_ < static_cast<std::uint64_t>(n_) ? static_cast<int>(held_) : n_;
  }
  bool ready() const { return configured_ && held_ >= static_cast<std::uint64_t>(n_); }
  // The bag: how many models, and the delay-vector columns of model j (ascending).
  int models() const { return models_; }
  int model_columns(int j) const { return columns_[idx(j)]; }
  // Models of the last refit that forecast (fitted, or still), and those with a clamped root.
  int usable_models() const {
    int k = 0;
    for (int j = 0; j < models_; ++j) k += kind_[idx(j)] != Kind::none ? 1 : 0;
    return k;
  }
  int clamped_modes() const {
    int k = 0;
    for (int j = 0; j < models_; ++j) k += ar_[idx(j)].unstable_count();
    return k;
  }
  // The AR coefficients of model j (p_j of them, oldest lag first), for inspection.
  const Accum* coefficients(int j) const { return ar_[idx(j)].coefficients(); }

  // The same with sizes checked: `frame` must hold exactly `channels` values, `out` at least
  // h x target_count (else kBadArgument, nothing changed). The raw-pointer forms stay for the
  // firmware's tables.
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

  // Takes the newest frame (`channels` values). NaN/inf anywhere: kNonFiniteInput, the frame
  // is dropped and the state left as it was (only the counter moves). Refits when one is due;
  // ok, or kNotReady while fewer than `context` frames are held.
  Status push(const Scalar* frame) {
    if (!configured_ || frame == nullptr) return Status::kBadArgument;
    if (!detail::finite_frame(frame, m_)) {
      ++stats_.rejected_frames;
      return Status::kNonFiniteInput;
    }
    ++stats_.frames;
    if (held_ == 0) {  // no difference yet
      for (int i = 0; i < m_; ++i) last_[idx(i)] = frame[i];
      ++held_;
      return ready() ? Status::kOk : Status::kNotReady;
    }
    // The difference, its band row, each model's newest Gram row (delay_gram.hpp).
    detail::Array<Scalar, MaxChannels> u{};
    for (int i = 0; i < m_; ++i) {
      u[idx(i)] = frame[i] - last_[idx(i)];
      last_[idx(i)] = frame[i];
    }
    rings_.push(u.data());
    ++held_;
    if (!ready()) return Status::kNotReady;
    // The refit's outcome shows in stats() and in forecast()'s status.
    if (!fitted_ || ++since_refit_ >= cfg_.refit_period) (void)refit();
    return Status::kOk;
  }

  // Fits every model of the current window now. ok; kNotReady before `context` frames;
  // kRankZero when no model could be fitted (forecasts then hold the last frame).
  Status refit() {
    if (!configured_) return Status::kBadArgument;
    if (!ready()) return Status::kNotReady;
    since_refit_ = 0;
    ++stats_.refits;
    for (int j = 0; j < models_; ++j) fit(j);
    fitted_ = usable_models() > 0;
    return fitted_ ? Status::kOk : Status::kRankZero;
  }

  // Writes frames n+1..n+h of the target channels into out (target_count x h, column-major:
  // out[j * target_count + t] is target t at step j+1). 1 <= h <= MaxHorizon, else kBadArgument
  // and out untouched. Never writes NaN/inf: without a usable model, or when the forecast runs
  // away, it holds the last frame and returns kFallbackHold (kNotReady and zeros when no frame
  // was ever pushed).
  Status forecast(int h, Scalar* out) {
    if (!configured_ || out == nullptr || h < 1 || h > MaxHorizon) return Status::kBadArgument;
    ++stats_.forecasts;
    if (held_ == 0) {
      for (int j = 0; j < h * mt_; ++j) out[j] = Scalar(0);
      ++stats_.fallback_forecasts;
      return Status::kNotReady;
    }
    if (!ready() || !fitted_) {
      hold(h, out);
      ++stats_.fallback_forecasts;
      return Status::kFallbackHold;
    }
    // The bag's average velocity at step j is linear in the newest P differences (P: those the
    // largest model reads), and so is its sum from the newest frame: out_j = last + W_j z with
    // W_j = (1 / count) sum_{l <= j} sum_m r^m_{l+1} (model m's impulse rows, ArModel::
    // next_row(), on its newest p_m of the P; the rows start scaled by 1 / count). One h x P x
    // targets product in Scalar instead of each model's recurrence (h x sum_m p_m x targets), and
    // the rows cost h sum_m p_m in Accum.
    const int mt = mt_;
    const int P = cmax_ - 1;
    int count = 0;
    for (int m = 0; m < models_; ++m) count += kind_[idx(m)] != Kind::none ? 1 : 0;
    rings_.load_recent(P, mt, cfg_.targets, z_.data(), MaxTargets);
    const Accum inv = Accum(1) / static_cast<Accum>(count);
    detail::Array<detail::Array<Accum, kMaxP>, kMaxModels> rows;
    detail::Array<Accum, kMaxP> sum{};
    detail::Array<Scalar, MaxTargets> base;
    for (int t = 0; t < mt; ++t) base[idx(t)] = last_[idx(cfg_.targets[idx(t)])];
    for (int j = 0; j < h; ++j) {
      for (int m = 0; m < models_; ++m) {
        if (kind_[idx(m)] != Kind::fitted) continue;  // a still model adds nothing
        const Model& md = ar_[idx(m)];
        Accum* r = rows[idx(m)].data();
        Accum* s = &sum[idx(P - (columns_[idx(m)] - 1))];
        if (j == 0)
          md.start_row(r, inv, s);
        else
          md.next_row(r, s);
      }
      if constexpr (std::is_same_v<Accum, Scalar>) {
        position_step(j, sum.data(), P, base.data(), out);
      } else {
        detail::Array<Scalar, kMaxP> w;
        for (int q = 0; q < P; ++q) w[idx(q)] = static_cast<Scalar>(sum[idx(q)]);
        position_step(j, w.data(), P, base.data(), out);
      }
    }
    for (int m = 0; m < models_; ++m) {
      if (kind_[idx(m)] != Kind::fitted || ar_[idx(m)].unstable_count() == 0) continue;
      const int off = P - (columns_[idx(m)] - 1);
      const Scalar* z = z_.data();
      ar_[idx(m)].correct_integrated(
          h, mt, [z, off](int i, int t) { return z[idx((off + i) * MaxTargets + t)]; }, inv, out);
    }
    if (!plausible(h, out)) {
      hold(h, out);
      ++stats_.guarded_forecasts;
      return Status::kFallbackHold;
    }
    return Status::kOk;
  }

 private:
  enum class Kind : unsigned char { none, fitted, still };
  using Model = detail::ArModel<Scalar, Accum, kMaxP>;

  static constexpr std::size_t idx(int i) { return static_cast<std::size_t>(i); }

  // The bag's columns, ascending, duplicates merged (short contexts): c/2, c, 3c/2 of the
  // paper's c = n - d, each within 2 (p >= 1) .. n - 1 (no delays).
  static void layout(const Settings& c, std::array<int, kMaxModels>& cols, int& count) {
    const int cc = c.context - c.delays;
    const int want[kMaxModels] = {(cc + 1) / 2, cc, (3 * cc + 1) / 2};
    count = 0;
    for (int i = 0; i < kMaxModels; ++i) {
      if (!c.bag && i != 1) continue;
      int v = want[i];
      v = v < 2 ? 2 : v;
      v = v > c.context - 1 ? c.context - 1 : v;
      if (count > 0 && cols[idx(count - 1)] == v) continue;
      cols[idx(count++)] = v;
    }
  }

  static Status check(const Settings& c) {
    return detail::check_settings<MaxChannels, MaxContext, MaxColumns, MaxTargets>(
        c, 1, c.ridge >= Accum(0) && std::isfinite(c.ridge), [&c] {
          std::array<int, kMaxModels> cols{};
          int count = 0;
          layout(c, cols, count);
          // A layout the Gram pool cannot hold (none the checks above let through) is refused.
          if (!decltype(rings_)::fits(count, cols.data())) return MaxColumns + 1;
          return cols[idx(count - 1)];
        });
  }

  // --- the window ------------------------------------------------------------------------
  // The factor of the model being fitted: its lower triangle packed (row i at i (i + 1) / 2),
  // compact whatever the capacity.
  Accum* factor_row(int i) { return &chol_[idx(detail::packed_row(i))]; }

  // --- fit --------------------------------------------------------------------------------
  void fit(int m) {
    Model& md = ar_[idx(m)];
    kind_[idx(m)] = Kind::none;
    md.clear_unstable();
    const int c = columns_[idx(m)];
    const int p = c - 1;
    // Lower triangle of the forward-backward normal matrix and its right-hand side:
    // N(t, s) = G(s, t) + G(p - t, p - s), r(i) = G(i, p) + G(0, p - i). With row[t] the Gram
    // row of vector t (G(s, t) = row[t][t - s]) the ring is located once per vector, not per
    // entry: N(t, s) = row[t][t - s] + row[p - s][t - s].
    detail::Array<const Accum*, kMaxP + 1> row;
    const auto& rings = rings_;
    for (int t = 0; t <= p; ++t) row[idx(t)] = rings.gram_back(m, p - t);
    Accum trace = 0;
    for (int t = 0; t < p; ++t) {
      const Accum* rt = row[idx(t)];
      Accum* lt = factor_row(t);
      if (cfg_.forward_backward)
        for (int s = 0; s <= t; ++s) lt[s] = rt[t - s] + row[idx(p - s)][t - s];
      else
        for (int s = 0; s <= t; ++s) lt[s] = rt[t - s];
      trace += lt[t];
      Accum r = row[idx(p)][p - t];
      if (cfg_.forward_backward) r += row[idx(p - t)][p - t];
      md.rhs()[t] = r;
    }
    if (!(trace > Accum(0))) {  // no motion in the window: zero velocity
      kind_[idx(m)] = Kind::still;
      ++stats_.still_models;
      return;
    }
    const Accum shift = cfg_.ridge * trace / static_cast<Accum>(p);
    for (int t = 0; t < p; ++t) factor_row(t)[t] += shift;
    // In-place Cholesky, then L L^T k = r, the stability test and the clamp (ar_model.hpp).
    const typename Model::Fit fit =
        md.solve_packed(chol_.data(), p, Accum(0), cfg_.clamp_unstable, stats_.root_sweeps);
    if (fit == Model::Fit::kRootFailure) {
      ++stats_.root_failures;
      return;
    }
    if (fit != Model::Fit::kOk) {
      ++stats_.failed_models;
      return;
    }
    if (md.unstable_count() > 0) ++stats_.clamped_models;
    kind_[idx(m)] = Kind::fitted;
  }

  // --- forecasts --------------------------------------------------------------------------
  // out[j * mt + t] = base[t] + sum_q w[q] z_(q, t), q < P: all MaxTargets lanes at once when
  // narrow (a compile-time trip count the compiler unrolls; lanes past mt are zero), else in
  // blocks of kLaneBlock lanes.
  void position_step(int j, const Scalar* w, int P, const Scalar* base, Scalar* out) const {
    const int mt = mt_;
    if constexpr (MaxTargets <= kNarrowLanes) {
      detail::Array<Scalar, MaxTargets> acc{};
      for (int q = 0; q < P; ++q) {
        const Scalar c = w[q];
        const Scalar* src = &z_[idx(q * MaxTargets)];
        for (std::size_t t = 0; t < static_cast<std::size_t>(MaxTargets); ++t) acc[t] += c * src[t];
      }
      for (int t = 0; t < mt; ++t) out[j * mt + t] = base[t] + acc[idx(t)];
    } else {
      for (int t0 = 0; t0 < mt; t0 += kLaneBlock) {
        detail::Array<Scalar, kLaneBlock> acc{};
        const int width = mt - t0 < kLaneBlock ? mt - t0 : kLaneBlock;
        for (int q = 0; q < P; ++q) {
          const Scalar c = w[q];
          const Scalar* src = &z_[idx(q * MaxTargets + t0)];
          if (t0 + kLaneBlock <= MaxTargets)
            for (std::size_t t = 0; t < static_cast<std::size_t>(kLaneBlock); ++t)
              acc[t] += c * src[t];
          else
            for (int t = 0; t < width; ++t) acc[idx(t)] += c * src[t];
        }
        for (int t = 0; t < width; ++t) out[j * mt + t0 + t] = base[t0 + t] + acc[idx(t)];
      }
    }
  }
  void hold(int h, Scalar* out) const { detail::hold(last_.data(), cfg_.targets, mt_, h, out); }

  // Finite, and (runaway_factor > 0) within runaway_factor times the target's recent path.
  // The path is read off z_, which forecast() filled with the same span of differences (its
  // row P - 1 - i is the difference i back), newest first as ever.
  bool plausible(int h, const Scalar* out) const {
    const bool bounded = cfg_.runaway_factor > Scalar(0);
    const int span = cmax_ - 1;  // differences the largest model looks at
    for (int t = 0; t < mt_; ++t) {
      const int ch = cfg_.targets[idx(t)];
      const Scalar l = last_[idx(ch)];
      Scalar path = 0;
      for (int i = 0; bounded && i < span; ++i)
        path += std::abs(z_[idx((span - 1 - i) * MaxTargets + t)]);
      if (!detail::plausible(out, h, mt_, t, l, path, cfg_.runaway_factor)) return false;
    }
    return true;
  }

  // --- state ------------------------------------------------------------------------------
  Settings cfg_{};
  Status config_status_ = Status::kBadArgument;  // not configured yet
  bool configured_ = false;
  int m_ = 0, n_ = 0, mt_ = 0;
  int models_ = 0, cmax_ = 3;
  std::array<int, kMaxModels> columns_{};
  std::uint64_t held_ = 0;  // frames accepted since reset
  int since_refit_ = 0;
  bool fitted_ = false;  // the last refit left at least one usable model
  Stats stats_{};

  detail::Array<Scalar, MaxChannels> last_{};  // the newest frame
  // The newest cmax differences, their band, each model's delay-vector Gram (delay_gram.hpp).
  detail::DelayGram<Scalar, Accum, MaxChannels, MaxContext, MaxColumns, kMaxModels, kGramEntries>
      rings_;
  std::array<Kind, kMaxModels> kind_{};
  std::array<Model, kMaxModels> ar_{};  // k, its clamp and recurrence (ar_model.hpp)
  std::array<Accum, static_cast<std::size_t>(kMaxP) * (kMaxP + 1) / 2> chol_{};  // one factor
  std::array<Scalar, static_cast<std::size_t>(kMaxP) * MaxTargets> z_{};  // newest differences
};

}  // namespace takens
