// SPDX-License-Identifier: Apache-2.0
// Anticipator: the fixed-memory streaming DMDd forecaster (the paper's method) a wearable runs
// at every frame.
//
// push(frame) takes the newest frame of the m context channels; once `context` (n) frames are
// held it refits, every `refit_period` frames, the exact-DMD model of the latest window with d
// delays; forecast(h, out) writes the next h frames of the F target channels. Capacity is fixed
// by the template parameters, sizes are checked by configure() (guards.hpp), nothing is
// allocated after construction (state = sizeof), no exceptions, no RTTI, no iostream.
//
// How (c = n - d delay vectors, p = c - 1): the model is never formed from the explicit
// (d+1)m x c delay matrix H. When X = H[:, 0..p-1] has full column rank, exact DMD with its
// amplitudes fitted on the newest column forecasts Y K^h e_p with K = X^+ Y, and K is the
// companion matrix [e_2 .. e_p, k] with k = G_XX^-1 X^T x_c (the shift structure makes
// X^+ y_i = e_{i+1}); so the newest frame h steps ahead is the AR(p) recurrence
// x_{n+h} = sum_i k_i x_{n+h-p-1+i} run on the target channels only. (The batch's
// second-column fit gives the same forecasts then: K^(p-1) e_1 = e_p.) The Gram G = H^T H is
// kept incrementally by delay_gram.hpp (the frame ring, the band of frame inner products, the
// delay-vector Gram rows as fresh exact sums: nothing drifts); the fit, the clamp and the
// recurrence are ar_model.hpp's. What is this file's own: the rank decision and the truncated
// form below, and the runaway guard's scale (the window's span).
//
// Precision: the Gram squares the condition number (uncentred Human3.6M windows reach
// sigma_min/sigma_max ~ 3e-5, so G_XX ratios ~ 1e-9, below float's 6e-8), so the inner
// products, the Gram and the solve run in `Accum` (double by default) whatever Scalar is. A
// product of two floats is exact in double, so float frames lose nothing there; frames are
// stored and the AR forecast run in Scalar. The alternatives tried (the Gram in float, a
// reference frame subtracted, a ridge) and what float frames cost: docs/library.md, "The streaming
// anticipator".
//
// Degenerate windows: when a Cholesky pivot of G_XX falls below rank_tolerance times its
// largest diagonal the model is the minimum-norm least-squares operator K = G_XX^+ G_XY, from a
// pivoted Cholesky of G_XX (rank r = the pivots above that threshold; p^2 r MACs, no iteration,
// so a rank-deficient window costs about what a full one does); when max_rank < p asks for
// fewer modes, from the leading eigenpairs (M, V) of G_XX by cyclic Jacobi (~9 p^3 flops a sweep,
// at most kJacobiSweeps sweeps): K = V_r M_r^-1 V_r^T G_XY. Either way K = V W is kept factored
// and forecast as Y K^h e_p; a constant window forecasts that constant. An all-zero window has
// rank 0: forecasts hold the last frame.
//
// Unstable modes (clamp_unstable, default on; defaults.hpp): the Schur-Cohn test on the AR
// polynomial says whether any eigenvalue has |lambda| >= 1; only then are the roots found and
// each root with |lambda| > 1 moved to lambda/|lambda| (ar_model.hpp): exactly what the batch's
// clamp does to Theta L^h b. A forecast that is not finite, or (runaway_factor > 0) moves
// further from the last frame than runaway_factor times the window's span, is replaced by
// holding the last frame.
//
// What it costs, per frame: push c m MACs + c (d+1) adds in Accum; refit p^3/6 + p^2 MACs
// (Cholesky and two solves) + ~p^2/2 for the stability test, and a few p^2 complex operations
// per Aberth sweep on the frames whose model has a root with |lambda| >= 1; forecast(h)
// F p h MACs in Scalar; on rank-deficient windows, ~p^2 r + 2 p r^2 for the fit and
// h (r^2 + F r) + F p r for the forecast (r the rank), in Accum. Memory
// (sizeof): c MaxChannels Scalars of frames, MaxContext MaxColumns + MaxColumns^2 Accums of
// band and Gram, 4 (MaxColumns - 1)^2 Accums of Cholesky and eigen workspace, the AR model
// (ar_model.hpp) and (MaxColumns - 1 + MaxHorizon) MaxTargets Scalars for the recurrence. On a
// Cortex-M4F Accum = double is soft-float. Measured times and sizes: docs/library.md ("The
// streaming anticipator"), docs/firmware.md and bench/bench_stream.cpp.
#pragma once

#include "takens/defaults.hpp"
#include "takens/small_cholesky.hpp"
#include "takens/status.hpp"
#include "takens/stream/ar_model.hpp"
#include "takens/stream/array.hpp"
#include "takens/stream/delay_gram.hpp"
#include "takens/stream/guards.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>

namespace takens {

template <typename Scalar, int MaxChannels, int MaxContext, int MaxColumns, int MaxHorizon,
          int MaxTargets = MaxChannels, typename Accum = double>
class Anticipator {
  static_assert(MaxChannels >= 1 && MaxTargets >= 1 && MaxHorizon >= 1, "capacities >= 1");
  static_assert(MaxColumns >= 3 && MaxContext >= MaxColumns,
                "MaxColumns (context - delays) needs >= 3 and <= MaxContext");
  static constexpr int kMaxP = MaxColumns - 1;  // columns of X
  // Jacobi converges quadratically: a handful of sweeps at p ~ 20; the cap bounds a frame.
  static constexpr int kJacobiSweeps = 50;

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
    int context = 0;   // n, frames in the model's window
    int delays = 0;    // d; context - delays delay vectors (at most MaxColumns, at least 3)
    // Channels forecast, indices into the frame; target_count < 0: every channel, in order.
    int target_count = -1;
    detail::Array<int, MaxTargets> targets{};
    int refit_period = 1;  // frames between refits (1: every frame)
    // Move |lambda| > 1 onto the unit circle (off for the paper's reproduction; defaults.hpp).
    bool clamp_unstable = defaults::kPaperClampStream;
    int max_rank = 0;  // 0: the numerical rank; k > 0: at most k modes (truncated form)
    // Relative Cholesky-pivot / eigenvalue threshold on G_XX (sigma^2 ratio); negative: 1e4 eps
    // of Accum (2e-12 in double: sigma ratio ~1.5e-6, Human3.6M needs ~3e-5).
    Accum rank_tolerance = Accum(-1);
    // A forecast moving further than this times the window's span (plus 1e-6 of its magnitude)
    // from the last frame is replaced by holding it. 0: only NaN/inf are guarded.
    Scalar runaway_factor = Scalar(defaults::kRunawayFactor);
  };

  struct Stats {
    std::uint64_t frames = 0;              // frames accepted
    std::uint64_t rejected_frames = 0;     // frames refused (NaN/inf), state unchanged
    std::uint64_t refits = 0;              // models fitted (any outcome)
    std::uint64_t truncated_refits = 0;    // rank-deficient windows: truncated snapshots form
    std::uint64_t rank_zero_refits = 0;    // no usable signal: forecasts hold
    std::uint64_t clamped_refits = 0;      // at least one eigenvalue clamped
    std::uint64_t root_failures = 0;       // root finder did not converge: forecasts hold
    std::uint64_t root_sweeps = 0;         // Aberth sweeps (each ~p^2 complex operations)
    std::uint64_t forecasts = 0;           // forecast() calls with valid arguments
    std::uint64_t fallback_forecasts = 0;  // held because there was no valid model
    std::uint64_t guarded_forecasts = 0;   // held because the model's forecast ran away / NaN
  };

  Anticipator() = default;
  explicit Anticipator(const Settings& config) { (void)configure(config); }  // see config_status()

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
    d_ = cfg_.delays;
    c_ = n_ - d_;
    p_ = c_ - 1;
    mt_ = cfg_.target_count;
    tol_ = cfg_.rank_tolerance >= Accum(0) ? cfg_.rank_tolerance
                                           : defaults::stream_rank_tolerance<Accum>();
    z_.fill(Scalar(0));  // the recurrence runs over every MaxTargets lane
    rings_.configure(m_, 1, &c_, &d_);
    configured_ = true;
    reset();
    return Status::kOk;
  }

  // Forgets every frame and the model; keeps the configuration. Statistics restart.
  void reset() {
    rings_.reset();
    since_refit_ = 0;
    model_ = Model::none;
    rank_ = 0;
    ar_.reset();
    stats_ = Stats{};
  }

  Status config_status() const { return config_status_; }
  const Settings& config() const { return cfg_; }
  const Stats& stats() const { return stats_; }
  // Frames held, up to the context.
  int frames_held() const {
    return held() < static_cast<std::uint64_t>(n_) ? static_cast<int>(held()) : n_;
  }
  bool ready() const { return configured_ && held() >= static_cast<std::uint64_t>(n_); }
  // Modes of the current model (p when the companion form holds, 0 without a model).
  int rank() const { return rank_; }
  bool truncated() const { return model_ == Model::truncated; }
  // Eigenvalues clamped by the last refit.
  int clamped_modes() const { return ar_.unstable_count(); }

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

  // Takes the newest frame (`channels` values). NaN/inf anywhere: kNonFiniteInput, the
  // frame is dropped and the state left as it was (only the counter moves). Refits when one is
  // due (every refit_period frames; every frame while there is no valid model); returns kOk, or
  // kNotReady while fewer than `context` frames are held. Refit outcomes show in stats().
  Status push(const Scalar* frame) {
    if (!configured_ || frame == nullptr) return Status::kBadArgument;
    if (!detail::finite_frame(frame, m_)) {
      ++stats_.rejected_frames;
      return Status::kNonFiniteInput;
    }
    rings_.push(frame);  // the frame, its band row, the newest Gram row
    ++stats_.frames;
    if (!ready()) return Status::kNotReady;
    // The refit's outcome shows in stats() and in forecast()'s status.
    if (model_ == Model::none || ++since_refit_ >= cfg_.refit_period) (void)refit();
    return Status::kOk;
  }

  // Fits the model of the current window now. ok; kNotReady before `context` frames;
  // kRankZero when the window holds no usable signal (forecasts then hold the last frame).
  Status refit() {
    if (!configured_) return Status::kBadArgument;
    if (!ready()) return Status::kNotReady;
    since_refit_ = 0;
    ++stats_.refits;
    ar_.clear_unstable();
    const Status st = fit();
    if (st != Status::kOk) {
      model_ = Model::none;
      rank_ = 0;
      ++stats_.rank_zero_refits;
    }
    return st;
  }

  // Writes frames n+1..n+h of the target channels into out (target_count x h, column-major:
  // out[j * target_count + t] is target t at step j+1). 1 <= h <= MaxHorizon, else
  // kBadArgument and out untouched. Never writes NaN/inf: without a valid model, or when the
  // model's forecast runs away, it holds the last frame and returns kFallbackHold (kNotReady
  // and zeros when no frame was ever pushed).
  Status forecast(int h, Scalar* out) {
    if (!configured_ || out == nullptr || h < 1 || h > MaxHorizon) return Status::kBadArgument;
    ++stats_.forecasts;
    if (held() == 0) {
      for (int j = 0; j < h * mt_; ++j) out[j] = Scalar(0);
      ++stats_.fallback_forecasts;
      return Status::kNotReady;
    }
    if (model_ == Model::none) {
      hold(h, out);
      ++stats_.fallback_forecasts;
      return Status::kFallbackHold;
    }
    load_recent();
    if (model_ == Model::companion)
      forecast_companion(h, out);
    else
      forecast_truncated(h, out);
    if (!plausible(h, out)) {
      hold(h, out);
      ++stats_.guarded_forecasts;
      return Status::kFallbackHold;
    }
    return Status::kOk;
  }

 private:
  enum class Model : unsigned char { none, companion, truncated };

  static Status check(const Settings& c) {
    return detail::check_settings<MaxChannels, MaxContext, MaxColumns, MaxTargets>(
        c, 0, c.max_rank >= 0 && std::isfinite(c.rank_tolerance),
        [&c] { return c.context - c.delays; });
  }

  // --- the window ------------------------------------------------------------------------
  std::uint64_t held() const { return rings_.count(); }  // frames accepted since reset
  // The frame j back (0: the newest; j < c).
  const Scalar* frame_back(int j) const { return rings_.vector_back(j); }
  // Gram row of the delay vector j back: <h_e, h_{e-k}>, k < c.
  const Accum* gram_back(int j) const { return rings_.gram_back(0, j); }
  // G(s, t), s <= t, of the window's delay vectors 0..c-1 (vector c-1 ends at the newest frame).
  Accum gram(int s, int t) const { return rings_.gram(0, s, t); }
  Accum& A(detail::Array<Accum, kMaxP * kMaxP>& M, int i, int j) {
    return M[static_cast<std::size_t>(i * kMaxP + j)];
  }
  // Target t of the newest p frames into rows 0..p-1 of z_ (oldest first).
  void load_recent() { rings_.load_recent(p_, mt_, cfg_.targets, z_.data(), MaxTargets); }
  Scalar recent(int i, int t) const { return z_[static_cast<std::size_t>(i * MaxTargets + t)]; }

  // --- fit --------------------------------------------------------------------------------
  Status fit() {
    const int p = p_;
    Accum dmax = 0;
    for (int t = 0; t < p; ++t) {
      const Accum* row = gram_back(p - t);                    // <h_t, h_{t-k}>
      for (int s = 0; s <= t; ++s) A(L_, t, s) = row[t - s];  // lower triangle of G_XX
      dmax = dmax > A(L_, t, t) ? dmax : A(L_, t, t);
    }
    if (!(dmax > Accum(0))) return Status::kRankZero;
    const Accum floor = tol_ * dmax;
    bool full = cfg_.max_rank == 0 || cfg_.max_rank >= p;
    // In-place Cholesky G_XX = L L^T (small_cholesky.hpp); k = G_XX^-1 g, g = X^T x_c.
    full = full && detail::cholesky_in_place(L_.data(), p, kMaxP, floor);
    if (!full) return fit_truncated(floor);
    const Accum* newest = gram_back(0);  // g(i) = <h_i, h_p> = newest[p - i]
    Accum* k = ar_.rhs();
    for (int i = 0; i < p; ++i) k[i] = newest[p - i];
    using Fit = typename detail::ArModel<Scalar, Accum, kMaxP>::Fit;
    const Fit fit =
        ar_.solve_factored(L_.data(), p, kMaxP, cfg_.clamp_unstable, stats_.root_sweeps);
    if (fit == Fit::kRootFailure) ++stats_.root_failures;
    if (fit != Fit::kOk) return Status::kRankZero;
    model_ = Model::companion;
    rank_ = p;
    if (ar_.unstable_count() > 0) ++stats_.clamped_refits;
    return Status::kOk;
  }

  // Rank-deficient window: the minimum-norm least-squares operator K = X^+ Y = G_XX^+ G_XY.
  // With max_rank in (0, p) the user asked for the r leading POD modes: the eigenpairs of G_XX
  // (fit_modes). Otherwise the numerical rank decides, and a pivoted Cholesky G_XX = B B^T
  // (B p x r, pivots above the threshold) finds the same range in p^2 r MACs; with B = Q R
  // (Gram-Schmidt, reorthogonalised), G_XX^+ = Q R^-T R^-1 Q^T. Fixed work, no iteration.
  Status fit_truncated(Accum floor) {
    if (cfg_.max_rank > 0 && cfg_.max_rank < p_) return fit_modes(floor);
    const int p = p_;
    // Residual diagonal of the Schur complement; B's columns into V_ (p x r, original order).
    detail::Array<Accum, kMaxP> res{};
    detail::Array<bool, kMaxP> used{};
    for (int i = 0; i < p; ++i) res[static_cast<std::size_t>(i)] = gram(i, i);
    int r = 0;
    for (; r < p; ++r) {
      int q = -1;
      Accum best = floor;
      for (int i = 0; i < p; ++i)
        if (!used[static_cast<std::size_t>(i)] && res[static_cast<std::size_t>(i)] > best) {
          best = res[static_cast<std::size_t>(i)];
          q = i;
        }
      if (q < 0) break;
      used[static_cast<std::size_t>(q)] = true;
      const Accum root = std::sqrt(best);
      for (int i = 0; i < p; ++i) {
        if (used[static_cast<std::size_t>(i)] && i != q) {
          A(V_, i, r) = 0;  // an earlier pivot: its residual row is exactly zero
          continue;
        }
        Accum v = i <= q ? gram(i, q) : gram(q, i);
        for (int l = 0; l < r; ++l) v -= A(V_, i, l) * A(V_, q, l);
        A(V_, i, r) = i == q ? root : v / root;
      }
      for (int i = 0; i < p; ++i)
        if (!used[static_cast<std::size_t>(i)])
          res[static_cast<std::size_t>(i)] -= A(V_, i, r) * A(V_, i, r);
    }
    if (r == 0) return Status::kRankZero;
    // B = Q R in place (V_ becomes Q; R upper, r x r, into L_).
    for (int j = 0; j < r; ++j) {
      for (int i = 0; i < r; ++i) A(L_, i, j) = 0;
      for (int pass = 0; pass < 2; ++pass)
        for (int i = 0; i < j; ++i) {
          Accum dot = 0;
          for (int k = 0; k < p; ++k) dot += A(V_, k, i) * A(V_, k, j);
          for (int k = 0; k < p; ++k) A(V_, k, j) -= dot * A(V_, k, i);
          A(L_, i, j) += dot;
        }
      Accum nrm = 0;
      for (int k = 0; k < p; ++k) nrm += A(V_, k, j) * A(V_, k, j);
      nrm = std::sqrt(nrm);
      if (!(nrm > Accum(0))) return Status::kRankZero;
      A(L_, j, j) = nrm;
      for (int k = 0; k < p; ++k) A(V_, k, j) /= nrm;
    }
    // W = Q^T G_XY (r x p) into E_ (G_XY into K_ first), then W <- R^-T R^-1 W by columns.
    for (int s = 0; s < p; ++s)
      for (int t = 0; t < p; ++t) A(K_, s, t) = s <= t + 1 ? gram(s, t + 1) : gram(t + 1, s);
    for (int a = 0; a < r; ++a)
      for (int t = 0; t < p; ++t) {
        Accum v = 0;
        for (int s = 0; s < p; ++s) v += A(V_, s, a) * A(K_, s, t);
        A(E_, a, t) = v;
      }
    for (int t = 0; t < p; ++t) {
      for (int a = r - 1; a >= 0; --a) {  // R z = w
        Accum v = A(E_, a, t);
        for (int b = a + 1; b < r; ++b) v -= A(L_, a, b) * A(E_, b, t);
        A(E_, a, t) = v / A(L_, a, a);
      }
      for (int a = 0; a < r; ++a) {  // R^T y = z
        Accum v = A(E_, a, t);
        for (int b = 0; b < a; ++b) v -= A(L_, b, a) * A(E_, b, t);
        A(E_, a, t) = v / A(L_, a, a);
      }
    }
    return finish_truncated(r);
  }

  // K = V W (V_: p x r, W in E_: r x p) is kept factored: K^h e_p = V (W V)^(h-1) W e_p, so
  // the forecast iterates r values, not p. K_ <- W V (r x r), everything checked finite.
  Status finish_truncated(int r) {
    const int p = p_;
    for (int a = 0; a < r; ++a)
      for (int b = 0; b < r; ++b) {
        Accum v = 0;
        for (int i = 0; i < p; ++i) v += A(E_, a, i) * A(V_, i, b);
        A(K_, a, b) = v;
      }
    for (int a = 0; a < r; ++a)
      for (int i = 0; i < p; ++i)
        if (!std::isfinite(A(V_, i, a)) || !std::isfinite(A(E_, a, i))) return Status::kRankZero;
    for (int a = 0; a < r; ++a)
      for (int b = 0; b < r; ++b)
        if (!std::isfinite(A(K_, a, b))) return Status::kRankZero;
    model_ = Model::truncated;
    rank_ = r;
    ++stats_.truncated_refits;
    return Status::kOk;
  }

  // The r = max_rank leading eigenpairs of G_XX (cyclic Jacobi, at most kJacobiSweeps sweeps):
  // K = V_r M_r^-1 V_r^T G_XY.
  Status fit_modes(Accum floor) {
    const int p = p_;
    for (int s = 0; s < p; ++s)
      for (int t = s; t < p; ++t) A(E_, s, t) = A(E_, t, s) = gram(s, t);
    jacobi_eigen(E_, V_, p);
    // Eigenvalues on E_'s diagonal; order indices by decreasing value.
    detail::Array<int, kMaxP> order{};
    for (int i = 0; i < p; ++i) order[static_cast<std::size_t>(i)] = i;
    for (int i = 1; i < p; ++i)
      for (int j = i;
           j > 0 && A(E_, order[static_cast<std::size_t>(j)], order[static_cast<std::size_t>(j)]) >
                        A(E_, order[static_cast<std::size_t>(j - 1)],
                          order[static_cast<std::size_t>(j - 1)]);
           --j) {
        const int tmp = order[static_cast<std::size_t>(j)];
        order[static_cast<std::size_t>(j)] = order[static_cast<std::size_t>(j - 1)];
        order[static_cast<std::size_t>(j - 1)] = tmp;
      }
    const Accum top = A(E_, order[0], order[0]);
    if (!(top > Accum(0))) return Status::kRankZero;
    int r = 0;
    while (r < p && A(E_, order[static_cast<std::size_t>(r)], order[static_cast<std::size_t>(r)]) >
                        (floor > tol_ * top ? floor : tol_ * top))
      ++r;
    if (cfg_.max_rank > 0 && r > cfg_.max_rank) r = cfg_.max_rank;
    if (r == 0) return Status::kRankZero;
    // W = V_r^T G_XY (r x p) into E_ rows (E_ no longer needed beyond the eigenvalues).
    detail::Array<Accum, kMaxP> mu{};
    for (int a = 0; a < r; ++a)
      mu[static_cast<std::size_t>(a)] =
          A(E_, order[static_cast<std::size_t>(a)], order[static_cast<std::size_t>(a)]);
    for (int a = 0; a < r; ++a) {
      const int col = order[static_cast<std::size_t>(a)];
      for (int t = 0; t < p; ++t) {
        Accum v = 0;
        for (int s = 0; s < p; ++s) {
          const int yt = t + 1;  // G_XY(s, t) = G(s, t+1)
          const Accum g = s <= yt ? gram(s, yt) : gram(yt, s);
          v += A(V_, s, col) * g;
        }
        A(E_, a, t) = v / mu[static_cast<std::size_t>(a)];
      }
    }
    // V_'s leading r columns in decreasing order (K_ as scratch), then K = V_r W.
    for (int i = 0; i < p; ++i)
      for (int a = 0; a < r; ++a) A(K_, i, a) = A(V_, i, order[static_cast<std::size_t>(a)]);
    for (int i = 0; i < p; ++i)
      for (int a = 0; a < r; ++a) A(V_, i, a) = A(K_, i, a);
    return finish_truncated(r);
  }

  // Cyclic Jacobi: S (symmetric, n x n) -> diagonal eigenvalues, V eigenvectors (columns).
  static void jacobi_eigen(detail::Array<Accum, kMaxP * kMaxP>& S,
                           detail::Array<Accum, kMaxP * kMaxP>& V, int n) {
    auto at = [](detail::Array<Accum, kMaxP * kMaxP>& M, int i, int j) -> Accum& {
      return M[static_cast<std::size_t>(i * kMaxP + j)];
    };
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) at(V, i, j) = i == j ? Accum(1) : Accum(0);
    const Accum eps = std::numeric_limits<Accum>::epsilon();
    for (int sweep = 0; sweep < kJacobiSweeps; ++sweep) {
      Accum off = 0, diag = 0;
      for (int i = 0; i < n; ++i) {
        diag += at(S, i, i) * at(S, i, i);
        for (int j = i + 1; j < n; ++j) off += at(S, i, j) * at(S, i, j);
      }
      if (!(off > eps * eps * diag)) return;
      for (int i = 0; i < n - 1; ++i)
        for (int j = i + 1; j < n; ++j) {
          const Accum sij = at(S, i, j);
          if (sij == Accum(0)) continue;
          const Accum theta = (at(S, j, j) - at(S, i, i)) / (Accum(2) * sij);
          const Accum t = (theta >= 0 ? Accum(1) : Accum(-1)) /
                          (std::abs(theta) + std::sqrt(theta * theta + Accum(1)));
          const Accum cs = Accum(1) / std::sqrt(t * t + Accum(1));
          const Accum sn = t * cs;
          for (int k = 0; k < n; ++k) {  // S <- S J (columns i, j)
            const Accum a = at(S, k, i), b = at(S, k, j);
            at(S, k, i) = cs * a - sn * b;
            at(S, k, j) = sn * a + cs * b;
          }
          for (int k = 0; k < n; ++k) {  // S <- J^T S (rows i, j)
            const Accum a = at(S, i, k), b = at(S, j, k);
            at(S, i, k) = cs * a - sn * b;
            at(S, j, k) = sn * a + cs * b;
          }
          for (int k = 0; k < n; ++k) {
            const Accum a = at(V, k, i), b = at(V, k, j);
            at(V, k, i) = cs * a - sn * b;
            at(V, k, j) = sn * a + cs * b;
          }
        }
    }
  }

  // --- forecasts --------------------------------------------------------------------------
  void hold(int h, Scalar* out) const { detail::hold(frame_back(0), cfg_.targets, mt_, h, out); }

  // AR(p) recurrence on the target channels, in Scalar; then the clamped modes' corrections.
  void forecast_companion(int h, Scalar* out) {
    ar_.template forecast<MaxTargets>(h, mt_, z_.data(), out);
  }

  // Y K^h e_p with the truncated K = V W, in Accum: C = Y_recent V (mt x r) once, then
  // u_1 = W e_p, u_{j+1} = (W V) u_j and frame j = C u_j.
  void forecast_truncated(int h, Scalar* out) {
    const int p = p_, mt = mt_, r = rank_;
    std::array<Accum, static_cast<std::size_t>(MaxTargets) * kMaxP> C{};
    for (int t = 0; t < mt; ++t)
      for (int a = 0; a < r; ++a) {
        Accum s = 0;
        for (int i = 0; i < p; ++i) s += static_cast<Accum>(recent(i, t)) * A(V_, i, a);
        C[static_cast<std::size_t>(t * kMaxP + a)] = s;
      }
    detail::Array<Accum, kMaxP> u{}, nu{};
    for (int a = 0; a < r; ++a) u[static_cast<std::size_t>(a)] = A(E_, a, p - 1);
    for (int j = 0; j < h; ++j) {
      if (j > 0) {
        for (int a = 0; a < r; ++a) {
          Accum s = 0;
          for (int b = 0; b < r; ++b) s += A(K_, a, b) * u[static_cast<std::size_t>(b)];
          nu[static_cast<std::size_t>(a)] = s;
        }
        u = nu;
      }
      for (int t = 0; t < mt; ++t) {
        Accum s = 0;
        for (int a = 0; a < r; ++a)
          s += C[static_cast<std::size_t>(t * kMaxP + a)] * u[static_cast<std::size_t>(a)];
        out[j * mt + t] = static_cast<Scalar>(s);
      }
    }
  }

  // Finite, and (runaway_factor > 0) within runaway_factor spans of the last frame.
  bool plausible(int h, const Scalar* out) const {
    const int p = p_, mt = mt_;
    for (int t = 0; t < mt; ++t) {
      const Scalar l = recent(p - 1, t);
      Scalar lo = l, hi = l;
      for (int i = 0; i < p; ++i) {
        const Scalar v = recent(i, t);
        lo = v < lo ? v : lo;
        hi = v > hi ? v : hi;
      }
      if (!detail::plausible(out, h, mt, t, l, hi - lo, cfg_.runaway_factor)) return false;
    }
    return true;
  }

  // --- state ------------------------------------------------------------------------------
  Settings cfg_{};
  Status config_status_ = Status::kBadArgument;  // not configured yet
  bool configured_ = false;
  int m_ = 0, n_ = 0, d_ = 0, c_ = 0, p_ = 0, mt_ = 0;
  Accum tol_ = 0;
  int since_refit_ = 0;
  Model model_ = Model::none;
  int rank_ = 0;
  Stats stats_{};

  // The newest c frames, their band of inner products, the delay-vector Gram (delay_gram.hpp).
  detail::DelayGram<Scalar, Accum, MaxChannels, MaxContext, MaxColumns, 1> rings_;
  detail::Array<Accum, kMaxP * kMaxP> L_{};   // Cholesky factor of G_XX (lower)
  detail::ArModel<Scalar, Accum, kMaxP> ar_;  // k, its clamp and recurrence (ar_model.hpp)
  // Truncated form K = X^+ Y = V W: W (r x p) in E_ (also the eigen workspace), V (p x r) in
  // V_, the reduced operator W V (r x r) in K_.
  detail::Array<Accum, kMaxP * kMaxP> E_{}, V_{}, K_{};
  std::array<Scalar, static_cast<std::size_t>(kMaxP + MaxHorizon) * MaxTargets> z_{};
};

}  // namespace takens
