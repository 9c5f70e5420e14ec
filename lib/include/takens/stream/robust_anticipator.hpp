// RobustAnticipator: the fixed-memory streaming form of the robust DMDd (robust_dmdd.hpp), the
// default forecaster of `takens replay` and `takens anticipate` (issue 6).
//
// What it is. The same model as forecast_robust_dmdd() on the latest `context` frames, kept
// up to date frame by frame: AR/DMDd models of the frame differences u_t = x_t - x_{t-1}
// (n - 1 of them), with c/2, c and 3c/2 delay vectors (c = context - delays, the paper's
// count), each fitted by forward-backward ridge least squares and clamped to the unit circle;
// their velocity forecasts are averaged and integrated from the newest frame. Why each part is
// there, with the measurements: docs/beyond-the-paper.md. The paper's method, unchanged, is
// anticipator.hpp; this class shares its structure (see there for the AR/companion argument)
// and its stability test and clamp (ar_clamp.hpp).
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
//    it fails the roots and the clamp (ar_clamp.hpp).
//  - forecast: per model the AR recurrence on the target channels' differences (plus the
//    clamped modes' corrections), averaged, summed up from the newest frame.
// A window without motion (trace 0) gives a zero-velocity model: the forecast holds. A model
// whose solve fails is left out (counted); with none left the forecast holds.
//
// What it costs. Per frame: max c_j m MACs for the band, ~ sum_j c_j (d_j - d_{j+1}) adds for
// the Grams, in Accum; per refit sum_j (p_j^3 / 6 + 2 p_j^2) MACs; per forecast of h steps
// F h sum_j p_j MACs in Scalar. For M17 (m = F = 51), context 100, 80 delays (p = 9, 19, 29)
// that is about 3x the paper's streaming core (bench/bench_stream.cpp measures both: README,
// Speed). Memory: fixed by the template parameters (sizeof); MaxColumns must hold the
// largest model's columns, round(3c/2). Nothing is allocated after construction, no
// exceptions, no RTTI, no iostream.
//
// Precision: the Gram of differences has no offset and the ridge bounds its condition number
// (about p / ridge), so unlike the paper's uncentred Gram it is also usable in float; Accum is
// double by default all the same (a product of floats is exact in double).
#pragma once

#include "takens/stream/ar_clamp.hpp"
#include "takens/small_cholesky.hpp"
#include "takens/status.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>

namespace takens {

template <typename Scalar, int MaxChannels, int MaxContext, int MaxColumns, int MaxHorizon,
          int MaxTargets = MaxChannels, typename Accum = double>
class RobustAnticipator {
  static_assert(MaxChannels >= 1 && MaxTargets >= 1 && MaxHorizon >= 1, "capacities >= 1");
  static_assert(MaxColumns >= 3 && MaxContext >= MaxColumns,
                "MaxColumns (the largest model's columns) needs >= 3 and <= MaxContext");
  static constexpr int kMaxP = MaxColumns - 1;
  static constexpr int kMaxModels = 3;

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
    std::array<int, MaxTargets> targets{};
    int refit_period = 1;        // frames between refits (1: every frame)
    bool clamp_unstable = true;  // move |lambda| > 1 onto the unit circle
    bool bag = true;             // average the c/2, c, 3c/2 models (false: the c model only)
    bool forward_backward = true;
    Accum ridge = Accum(1e-3);  // Tikhonov weight relative to trace / p; 0: plain LS
    // A forecast moving further from the newest frame than this times the path the target
    // travelled in the largest model's window (plus 1e-6 of its magnitude) is replaced by
    // holding. 0: only NaN/inf are guarded.
    Scalar runaway_factor = Scalar(1000);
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
  // unconfigured (push/forecast return bad_argument) and the reason is returned.
  Status configure(const Settings& config) {
    configured_ = false;
    config_status_ = check(config);
    if (config_status_ != Status::kOk) return config_status_;
    cfg_ = config;
    if (cfg_.target_count < 0) {
      cfg_.target_count = cfg_.channels;
      for (int i = 0; i < cfg_.channels; ++i) cfg_.targets[idx(i)] = i;
    }
    m_ = cfg_.channels;
    n_ = cfg_.context;
    mt_ = cfg_.target_count;
    layout(cfg_, columns_, models_);
    const int big = models_ - 1;  // models_ ordered by columns, ascending
    cmax_ = columns_[idx(big)];
    dmax_ = (n_ - 1) - columns_[0];
    z_.fill(Scalar(0));
    configured_ = true;
    reset();
    return Status::kOk;
  }

  // Forgets every frame and the models; keeps the configuration. Statistics restart.
  void reset() {
    held_ = 0;
    dhead_ = cmax_ - 1;  // the first difference lands in slot 0
    bhead_ = dmax_;
    for (int j = 0; j < models_; ++j) {
      model_[idx(j)] = ModelState{};
      model_[idx(j)].ghead = columns_[idx(j)] - 1;
      clamp_[idx(j)].reset();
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
    for (int j = 0; j < models_; ++j) k += model_[idx(j)].kind != Kind::none ? 1 : 0;
    return k;
  }
  int clamped_modes() const {
    int k = 0;
    for (int j = 0; j < models_; ++j) k += clamp_[idx(j)].unstable_count();
    return k;
  }
  // The AR coefficients of model j (p_j of them, oldest lag first), for inspection.
  const Accum* coefficients(int j) const { return model_[idx(j)].coef.data(); }

  // The same with sizes checked: `frame` must hold exactly `channels` values, `out` at least
  // h x target_count (else bad_argument, nothing changed). The raw-pointer forms stay for the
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

  // Takes the newest frame (`channels` values). NaN/inf anywhere: non_finite_input, the frame
  // is dropped and the state left as it was (only the counter moves). Refits when one is due;
  // ok, or not_ready while fewer than `context` frames are held.
  Status push(const Scalar* frame) {
    if (!configured_ || frame == nullptr) return Status::kBadArgument;
    for (int i = 0; i < m_; ++i)
      if (!std::isfinite(frame[i])) {
        ++stats_.rejected_frames;
        return Status::kNonFiniteInput;
      }
    ++stats_.frames;
    if (held_ == 0) {  // no difference yet
      for (int i = 0; i < m_; ++i) last_[idx(i)] = frame[i];
      ++held_;
      return ready() ? Status::kOk : Status::kNotReady;
    }
    const std::uint64_t a = held_ - 1;  // absolute index of this difference
    dhead_ = dhead_ + 1 == cmax_ ? 0 : dhead_ + 1;
    bhead_ = bhead_ + 1 == dmax_ + 1 ? 0 : bhead_ + 1;
    Scalar* u = diff_back(0);
    for (int i = 0; i < m_; ++i) {
      u[i] = frame[i] - last_[idx(i)];
      last_[idx(i)] = frame[i];
    }
    // Inner products with the cmax - 1 differences before it.
    Accum* brow = band_back(0);
    const int lags = a < static_cast<std::uint64_t>(cmax_) ? static_cast<int>(a) + 1 : cmax_;
    for (int k = 0; k < lags; ++k) {
      const Scalar* older = diff_back(k);
      Accum s = 0;
      for (int i = 0; i < m_; ++i) s += static_cast<Accum>(u[i]) * static_cast<Accum>(older[i]);
      brow[k] = s;
    }
    // Each model's newest delay-vector row, once its vector (d_j + 1 differences) exists; the
    // models from the fewest delays (most columns) up share one running sum over the band.
    std::array<Accum, MaxColumns> acc{};
    int l = 0;
    for (int j = models_ - 1; j >= 0; --j) {
      ModelState& md = model_[idx(j)];
      const int c = columns_[idx(j)];
      const int d = (n_ - 1) - c;
      if (a < static_cast<std::uint64_t>(d)) break;  // models with more delays are not ready either
      const std::uint64_t vectors = a - static_cast<std::uint64_t>(d) + 1;
      const int glags = vectors < static_cast<std::uint64_t>(c) ? static_cast<int>(vectors) : c;
      for (; l <= d; ++l) {
        const Accum* b = band_back(l);
        for (int k = 0; k < glags; ++k) acc[idx(k)] += b[k];
      }
      md.ghead = md.ghead + 1 == c ? 0 : md.ghead + 1;
      Accum* grow = gram_back(j, 0);
      for (int k = 0; k < glags; ++k) grow[k] = acc[idx(k)];
    }
    ++held_;
    if (!ready()) return Status::kNotReady;
    // The refit's outcome shows in stats() and in forecast()'s status.
    if (!fitted_ || ++since_refit_ >= cfg_.refit_period) (void)refit();
    return Status::kOk;
  }

  // Fits every model of the current window now. ok; not_ready before `context` frames;
  // rank_zero when no model could be fitted (forecasts then hold the last frame).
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
  // out[j * target_count + t] is target t at step j+1). 1 <= h <= MaxHorizon, else bad_argument
  // and out untouched. Never writes NaN/inf: without a usable model, or when the forecast runs
  // away, it holds the last frame and returns fallback_hold (not_ready and zeros when no frame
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
    const int mt = mt_;
    for (int j = 0; j < h * mt; ++j) vel_[idx(j)] = Scalar(0);
    int count = 0;
    for (int m = 0; m < models_; ++m) {
      const ModelState& md = model_[idx(m)];
      if (md.kind == Kind::none) continue;
      ++count;
      if (md.kind == Kind::still) continue;  // zero velocity
      const int p = columns_[idx(m)] - 1;
      load_recent(p);
      for (int j = 0; j < h; ++j) {
        // Local accumulator over all MaxTargets lanes (a compile-time trip count the compiler
        // unrolls and vectorises; lanes past target_count stay zero).
        std::array<Scalar, MaxTargets> s{};
        for (int i = 0; i < p; ++i) {
          const Scalar k = md.coef_s[idx(i)];
          const Scalar* src = &z_[idx((j + i) * MaxTargets)];
          for (std::size_t t = 0; t < MaxTargets; ++t) s[t] += k * src[t];
        }
        Scalar* dst = &z_[idx((p + j) * MaxTargets)];
        for (int t = 0; t < mt; ++t) dst[t] = step_[idx(j * mt + t)] = s[idx(t)];
      }
      clamp_[idx(m)].correct(
          p, h, mt, [this](int i, int t) { return recent(i, t); }, step_.data());
      for (int j = 0; j < h * mt; ++j) vel_[idx(j)] += step_[idx(j)];
    }
    const Scalar inv = Scalar(1) / static_cast<Scalar>(count);
    for (int t = 0; t < mt; ++t) {
      Scalar x = last_[idx(cfg_.targets[idx(t)])];
      for (int j = 0; j < h; ++j) {
        x += vel_[idx(j * mt + t)] * inv;
        out[j * mt + t] = x;
      }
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
  struct ModelState {
    Kind kind = Kind::none;
    int ghead = 0;  // newest slot of this model's Gram ring
    std::array<Accum, kMaxP> coef{};
    std::array<Scalar, kMaxP> coef_s{};
    std::array<Accum, static_cast<std::size_t>(MaxColumns) * MaxColumns> gram{};
  };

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

  Status check(const Settings& c) const {
    if (c.channels < 1 || c.context < 1 || c.delays < 1 || c.refit_period < 1)
      return Status::kBadArgument;
    if (!(c.runaway_factor >= Scalar(0)) || !std::isfinite(c.runaway_factor) ||
        !(c.ridge >= Accum(0)) || !std::isfinite(c.ridge))
      return Status::kBadArgument;
    if (c.channels > MaxChannels || c.context > MaxContext) return Status::kCapacityExceeded;
    if (c.context - c.delays < 3) return Status::kWindowTooShort;
    std::array<int, kMaxModels> cols{};
    int count = 0;
    layout(c, cols, count);
    if (cols[idx(count - 1)] > MaxColumns) return Status::kCapacityExceeded;
    if (c.target_count > MaxTargets || (c.target_count < 0 && c.channels > MaxTargets))
      return Status::kCapacityExceeded;
    if (c.target_count == 0) return Status::kBadArgument;
    for (int i = 0; i < c.target_count; ++i) {
      const int t = c.targets[idx(i)];
      if (t < 0 || t >= c.channels) return Status::kBadArgument;
    }
    return Status::kOk;
  }

  // --- rings ------------------------------------------------------------------------------
  static int back(int head, int j, int size) { return head - j < 0 ? head - j + size : head - j; }
  // The difference j back (0: the newest); the newest cmax are kept.
  Scalar* diff_back(int j) { return &diffs_[idx(back(dhead_, j, cmax_)) * MaxChannels]; }
  const Scalar* diff_back(int j) const {
    return &diffs_[idx(back(dhead_, j, cmax_)) * MaxChannels];
  }
  // Band row of the difference j back: <u_a, u_{a-k}>, k < cmax; the newest dmax + 1 kept.
  Accum* band_back(int j) { return &band_[idx(back(bhead_, j, dmax_ + 1)) * MaxColumns]; }
  // Model m's Gram row of the delay vector j back: <h_e, h_{e-k}>, k < c_m.
  Accum* gram_back(int m, int j) {
    ModelState& md = model_[idx(m)];
    return &md.gram[idx(back(md.ghead, j, columns_[idx(m)])) * MaxColumns];
  }
  // G(s, t), s <= t, of model m's delay vectors 0..c-1 (vector c-1 ends at the newest one).
  Accum gram(int m, int s, int t) { return gram_back(m, columns_[idx(m)] - 1 - t)[t - s]; }
  Accum& L(int i, int j) { return chol_[idx(i * kMaxP + j)]; }

  // The newest p differences of the targets into rows 0..p-1 of z_ (oldest first).
  void load_recent(int p) {
    for (int i = 0; i < p; ++i) {
      const Scalar* u = diff_back(p - 1 - i);
      Scalar* dst = &z_[idx(i * MaxTargets)];
      for (int t = 0; t < mt_; ++t) dst[t] = u[cfg_.targets[idx(t)]];
    }
  }
  Scalar recent(int i, int t) const { return z_[idx(i * MaxTargets + t)]; }

  // --- fit --------------------------------------------------------------------------------
  void fit(int m) {
    ModelState& md = model_[idx(m)];
    md.kind = Kind::none;
    clamp_[idx(m)].clear_unstable();
    const int c = columns_[idx(m)];
    const int p = c - 1;
    // Lower triangle of the forward-backward normal matrix and its right-hand side:
    // N(t, s) = G(s, t) + G(p - t, p - s), r(i) = G(i, p) + G(0, p - i).
    Accum trace = 0;
    for (int t = 0; t < p; ++t) {
      for (int s = 0; s <= t; ++s) {
        Accum v = gram(m, s, t);
        if (cfg_.forward_backward) v += gram(m, p - t, p - s);
        L(t, s) = v;
      }
      trace += L(t, t);
      Accum r = gram(m, t, p);
      if (cfg_.forward_backward) r += gram(m, 0, p - t);
      md.coef[idx(t)] = r;
    }
    if (!(trace > Accum(0))) {  // no motion in the window: zero velocity
      md.kind = Kind::still;
      ++stats_.still_models;
      return;
    }
    const Accum shift = cfg_.ridge * trace / static_cast<Accum>(p);
    for (int t = 0; t < p; ++t) L(t, t) += shift;
    // In-place Cholesky, then L L^T k = r (in coef; small_cholesky.hpp).
    if (!detail::cholesky_in_place(chol_.data(), p, kMaxP, Accum(0))) {
      ++stats_.failed_models;
      return;
    }
    detail::cholesky_solve(chol_.data(), p, kMaxP, md.coef.data());
    for (int i = 0; i < p; ++i) {
      if (!std::isfinite(md.coef[idx(i)])) {
        ++stats_.failed_models;
        return;
      }
      md.coef_s[idx(i)] = static_cast<Scalar>(md.coef[idx(i)]);
    }
    detail::ArClamp<Accum, kMaxP>& cl = clamp_[idx(m)];
    if (cfg_.clamp_unstable && !cl.stable(md.coef.data(), p)) {
      if (!cl.find_roots(p, stats_.root_sweeps)) {
        ++stats_.root_failures;
        return;
      }
      cl.collect_unstable(md.coef.data(), p);
      if (cl.unstable_count() > 0) ++stats_.clamped_models;
    }
    md.kind = Kind::fitted;
  }

  // --- forecasts --------------------------------------------------------------------------
  void hold(int h, Scalar* out) const {
    for (int j = 0; j < h; ++j)
      for (int t = 0; t < mt_; ++t) out[j * mt_ + t] = last_[idx(cfg_.targets[idx(t)])];
  }

  // Finite, and (runaway_factor > 0) within runaway_factor times the target's recent path.
  bool plausible(int h, const Scalar* out) const {
    const bool bounded = cfg_.runaway_factor > Scalar(0);
    const int span = cmax_ - 1;  // differences the largest model looks at
    for (int t = 0; t < mt_; ++t) {
      const int ch = cfg_.targets[idx(t)];
      const Scalar l = last_[idx(ch)];
      Scalar path = 0;
      for (int i = 0; bounded && i < span; ++i) path += std::abs(diff_back(i)[ch]);
      const Scalar limit = cfg_.runaway_factor * (path + Scalar(1e-6) * std::abs(l)) +
                           std::numeric_limits<Scalar>::min();
      for (int j = 0; j < h; ++j) {
        const Scalar v = out[j * mt_ + t];
        if (!std::isfinite(v)) return false;
        if (bounded && !(std::abs(v - l) <= limit)) return false;
      }
    }
    return true;
  }

  // --- state ------------------------------------------------------------------------------
  Settings cfg_{};
  Status config_status_ = Status::kBadArgument;  // not configured yet
  bool configured_ = false;
  int m_ = 0, n_ = 0, mt_ = 0;
  int models_ = 0, cmax_ = 3, dmax_ = 0;
  std::array<int, kMaxModels> columns_{};
  std::uint64_t held_ = 0;  // frames accepted since reset
  int dhead_ = 0, bhead_ = 0;
  int since_refit_ = 0;
  bool fitted_ = false;  // the last refit left at least one usable model
  Stats stats_{};

  std::array<Scalar, MaxChannels> last_{};  // the newest frame
  std::array<Scalar, static_cast<std::size_t>(MaxColumns) * MaxChannels> diffs_{};
  std::array<Accum, static_cast<std::size_t>(MaxContext) * MaxColumns> band_{};
  std::array<ModelState, kMaxModels> model_{};
  std::array<detail::ArClamp<Accum, kMaxP>, kMaxModels> clamp_{};
  std::array<Accum, static_cast<std::size_t>(kMaxP) * kMaxP> chol_{};  // one model's factor
  std::array<Scalar, static_cast<std::size_t>(kMaxP + MaxHorizon) * MaxTargets> z_{};
  std::array<Scalar, static_cast<std::size_t>(MaxHorizon) * MaxTargets> step_{}, vel_{};
};

}  // namespace takens
