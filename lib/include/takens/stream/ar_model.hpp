// SPDX-License-Identifier: Apache-2.0
// ArModel: one AR(p) / companion-form model of a streaming DMDd core: its fit from a normal
// matrix, its stability test and unit-circle clamp, and its forecast recurrence.
//
// A DMDd model with its amplitudes on the newest delay vector is the recurrence
// x_{n+1} = sum_i k_i x_{n+1-p-1+i}, i = 1..p (anticipator.hpp); its eigenvalues are the roots
// of z^p - sum_i k_i z^(i-1). ArModel::solve() takes the p x p normal matrix and right-hand side
// the core built from its Gram (delay_gram.hpp), factors it (Cholesky, small_cholesky.hpp),
// solves for k and, when asked, clamps: ArClamp::stable() runs the Schur-Cohn step-down test;
// only when it fails, find_roots() finds the roots (Aberth-Ehrlich, warm-started from the
// previous model's roots) and collect_unstable() keeps, for each root with |lambda| > 1, its
// eigenvector scaled by its amplitude (from the companion's closed-form eigenvectors; left:
// [1, lambda, .., lambda^(p-1)]). ArModel::forecast() runs the recurrence on the target
// channels and ArClamp::correct() adds (lambda'^h - lambda^h) times each such mode,
// lambda' = lambda / |lambda|: exactly what a batch clamp of Theta L^h b does. Composed by the
// paper's streaming core (anticipator.hpp) and the robust one (robust_anticipator.hpp).
//
// What it costs. solve(): p^3 / 6 + p^2 MACs (factor and two triangular solves) and ~p^2 / 2
// for the stability test, in Accum; when that fails, a few p^2 complex operations per Aberth
// sweep. forecast(h): h p MaxTargets MACs in Scalar, plus per clamped mode p complex steps (its
// eigenvector) and (p + h) complex MACs per target.
// Memory (fixed): 2 MaxP Accums + MaxP Scalars for k, MaxP + 1 Accums for the polynomial,
// 3 MaxP complex values for the roots and the unstable modes' eigenvalues and amplitudes (their
// eigenvectors are recomputed from k when a forecast needs them); no allocation, no
// exceptions.
#pragma once

#include "takens/small_cholesky.hpp"
#include "takens/small_complex.hpp"
#include "takens/stream/array.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace takens::detail {

template <typename Accum, int MaxP>
class ArClamp {
 public:
  using Complex = SmallComplex<Accum>;

  // Forgets the warm start and the unstable modes (a new stream).
  void reset() {
    roots_valid_ = false;
    unstable_count_ = 0;
  }
  // Forgets the unstable modes of the previous fit (keeps the warm start).
  void clear_unstable() { unstable_count_ = 0; }
  int unstable_count() const { return unstable_count_; }

  // All roots of z^p - sum_i coef[i-1] z^(i-1) strictly inside the unit circle? Step-down
  // (Schur-Cohn / Levinson) recursion: stable iff every reflection coefficient has |r| < 1.
  // Also sets the polynomial find_roots() works on.
  bool stable(const Accum* coef, int p) {
    // a[j], j = 0..p: coefficient of z^(p-j); a[0] = 1.
    detail::Array<Accum, MaxP + 1>& a = poly_;
    a[0] = 1;
    for (int j = 1; j <= p; ++j) a[idx(j)] = -coef[p - j];
    detail::Array<Accum, MaxP + 1> w = a;
    for (int i = p; i >= 1; --i) {
      const Accum r = w[idx(i)];
      if (!(std::abs(r) < Accum(1))) return false;
      // One division per stage, not one per coefficient (the test only compares |r| with 1);
      // w_j and w_{i-j} are updated from each other, so in place by pairs.
      const Accum inv = Accum(1) / (Accum(1) - r * r);
      for (int j = 1, l = i - 1; j <= l; ++j, --l) {
        const Accum wj = w[idx(j)], wl = w[idx(l)];
        w[idx(j)] = (wj - r * wl) * inv;
        if (j != l) w[idx(l)] = (wl - r * wj) * inv;
      }
    }
    return true;
  }

  // Aberth-Ehrlich iteration for every root of the polynomial stable() set (monic, degree p),
  // warm-started from the previous roots when there are any (the model moves little between
  // frames). Adds the sweeps made to `sweeps`; false when it did not converge in 200 sweeps.
  bool find_roots(int p, std::uint64_t& sweeps) {
    // A warm start that fails (in float a root thrown far out overflows the degree-p Horner
    // evaluation) gets one cold start.
    if (roots_valid_ && aberth(p, sweeps)) return true;
    roots_valid_ = false;
    return aberth(p, sweeps);
  }

 private:
  bool aberth(int p, std::uint64_t& sweeps) {
    if (!roots_valid_) {
      // Cold start: a circle of radius 1 (AR roots of smooth motion lie near it), turned off
      // the real axis so that the iteration can leave it.
      for (int i = 0; i < p; ++i)
        roots_[idx(i)] = takens::polar(
            Accum(1), Accum(6.283185307179586) * (Accum(i) + Accum(0.25)) / Accum(p) + Accum(0.4));
    } else {
      // Warm start, turned slightly so that real roots may become complex pairs.
      const Complex turn = takens::polar(Accum(1), Accum(1e-3));
      for (int i = 0; i < p; ++i) roots_[idx(i)] *= turn;
    }
    const Accum eps = std::numeric_limits<Accum>::epsilon();
    // Convergence is cubic: once every step is below sqrt(eps) the roots are at rounding level.
    const Accum done = std::sqrt(eps);
    for (int sweep = 0; sweep < 200; ++sweep) {
      ++sweeps;
      Accum worst = 0;
      for (int i = 0; i < p; ++i) {
        Complex& z = roots_[idx(i)];
        Complex f(1), df(0);
        Accum bound = 1;  // sum |a_j| |z|^(p-j): Horner's rounding scale
        const Accum az = takens::abs(z);
        for (int j = 1; j <= p; ++j) {
          df = df * z + f;
          f = f * z + poly_[idx(j)];
          bound = bound * az + std::abs(poly_[idx(j)]);
        }
        // At the rounding level of the evaluation the root is as good as it gets.
        if (takens::abs(f) <= Accum(4 * p) * eps * bound) continue;
        const Complex ratio = f / df;
        Complex sum(0);
        for (int j = 0; j < p; ++j) {
          if (j == i) continue;
          const Complex w = z - roots_[idx(j)];  // 1/w = conj(w)/|w|^2
          const Accum inv = Accum(1) / (w.re * w.re + w.im * w.im);
          sum += Complex(w.re * inv, -w.im * inv);
        }
        const Complex step = ratio / (Complex(1) - ratio * sum);
        if (!takens::isfinite(step)) {
          roots_valid_ = false;
          return false;
        }
        z -= step;
        const Accum rel = takens::abs(step) / (Accum(1) + takens::abs(z));
        worst = worst > rel ? worst : rel;
      }
      if (worst < done) {
        roots_valid_ = true;
        return true;
      }
    }
    roots_valid_ = false;
    return false;
  }

 public:
  // Roots with |lambda| > 1 and their amplitudes, for correct().
  void collect_unstable(const Accum* coef, int p) {
    unstable_count_ = 0;
    for (int r = 0; r < p; ++r) {
      const Complex lam = roots_[idx(r)];
      if (!(takens::abs(lam) > Accum(1))) continue;
      // Left eigenvector w = (1, lambda, .., lambda^(p-1)). The mode of the newest frames is
      // Y q, its amplitude w^T e_p / w^T q = lambda^(p-1) / w^T q.
      Complex prev(0), wq(0), lp(1);
      for (int i = 0; i < p; ++i) {
        const Complex qi = eigen_step(coef, p, lam, i, prev);
        wq += lp * qi;
        if (i < p - 1) lp *= lam;
        prev = qi;
      }
      const Complex amp = lp / wq;
      if (!takens::isfinite(amp)) continue;
      unstable_lambda_[idx(unstable_count_)] = lam;
      unstable_amp_[idx(unstable_count_)] = amp;
      ++unstable_count_;
    }
  }

  // Moves the unstable modes of a forecast made by the plain recurrence onto the unit circle:
  // out[j * mt + t] (steps j < h, targets t < mt) += Re(mode_t (lambda'^(j+1) - lambda^(j+1))),
  // mode_t = sum_i amp q_i recent(i, t) over the p newest values (oldest first). q is recomputed
  // from k (p complex steps per mode) rather than kept: p complex values per mode and model.
  template <typename Scalar, typename Recent>
  void correct(const Accum* coef, int p, int h, int mt, const Recent& recent, Scalar* out) const {
    for (int u = 0; u < unstable_count_; ++u) {
      detail::Array<Complex, MaxP> q;
      const Complex lam = unstable_lambda_[idx(u)];
      const Complex amp = unstable_amp_[idx(u)];
      Complex prev(0);
      for (int i = 0; i < p; ++i) {
        const Complex qi = eigen_step(coef, p, lam, i, prev);
        q[idx(i)] = qi * amp;
        prev = qi;
      }
      const Complex lam_c = lam / takens::abs(lam);
      for (int t = 0; t < mt; ++t) {
        Complex mode(0);  // Y q (q already carries the amplitude)
        for (int i = 0; i < p; ++i) mode += q[idx(i)] * static_cast<Accum>(recent(i, t));
        Complex pw(1), pwc(1);
        for (int j = 0; j < h; ++j) {
          pw *= lam;
          pwc *= lam_c;
          const Accum delta = (mode * (pwc - pw)).real();
          out[j * mt + t] = static_cast<Scalar>(static_cast<Accum>(out[j * mt + t]) + delta);
        }
      }
    }
  }

  // The same correction for a forecast of positions: out[j * mt + t] += scale Re(mode_t
  // sum_{l <= j} (lambda'^(l+1) - lambda^(l+1))), i.e. the velocity correction above summed up
  // from the newest frame and scaled (the bag's average).
  template <typename Scalar, typename Recent>
  void correct_integrated(const Accum* coef, int p, int h, int mt, const Recent& recent,
                          Accum scale, Scalar* out) const {
    for (int u = 0; u < unstable_count_; ++u) {
      detail::Array<Complex, MaxP> q;
      const Complex lam = unstable_lambda_[idx(u)];
      const Complex amp = unstable_amp_[idx(u)];
      Complex prev(0);
      for (int i = 0; i < p; ++i) {
        const Complex qi = eigen_step(coef, p, lam, i, prev);
        q[idx(i)] = qi * amp;
        prev = qi;
      }
      const Complex lam_c = lam / takens::abs(lam);
      for (int t = 0; t < mt; ++t) {
        Complex mode(0);
        for (int i = 0; i < p; ++i) mode += q[idx(i)] * static_cast<Accum>(recent(i, t));
        mode = mode * Complex(scale);
        Complex pw(1), pwc(1), sum(0);
        for (int j = 0; j < h; ++j) {
          pw *= lam;
          pwc *= lam_c;
          sum += pwc - pw;
          const Accum delta = (mode * sum).real();
          out[j * mt + t] = static_cast<Scalar>(static_cast<Accum>(out[j * mt + t]) + delta);
        }
      }
    }
  }

 private:
  static constexpr std::size_t idx(int i) { return static_cast<std::size_t>(i); }
  // Entry i of the right eigenvector q of root lam (q_p = 1): q_1 = k_1 / lambda,
  // q_i = (q_{i-1} + k_i) / lambda; prev = q_{i-1}.
  static Complex eigen_step(const Accum* coef, int p, Complex lam, int i, Complex prev) {
    return i == p - 1 ? Complex(1) : (prev + coef[i]) / lam;
  }

  detail::Array<Accum, MaxP + 1> poly_{};  // monic characteristic polynomial
  detail::Array<Complex, MaxP> roots_{};
  bool roots_valid_ = false;
  int unstable_count_ = 0;
  detail::Array<Complex, MaxP> unstable_lambda_{};
  detail::Array<Complex, MaxP> unstable_amp_{};  // their amplitudes w^T e_p / w^T q
};

// The coefficients k of one AR(p) model, their fit and their forecast.
template <typename Scalar, typename Accum, int MaxP>
class ArModel {
 public:
  // Why solve() gave no model.
  enum class Fit : unsigned char { kOk, kFactorFailed, kNotFinite, kRootFailure };

  // Forgets the model, the warm start and the unstable modes (a new stream).
  void reset() {
    clamp_.reset();
    p_ = 0;
  }
  // Forgets the unstable modes of the previous fit (keeps the warm start).
  void clear_unstable() { clamp_.clear_unstable(); }
  int unstable_count() const { return clamp_.unstable_count(); }
  int order() const { return p_; }
  // k (p values, oldest lag first) after solve(); the right-hand side before it.
  Accum* rhs() { return coef_.data(); }
  const Accum* coefficients() const { return coef_.data(); }

  // Factors `normal` (p x p lower triangle, row stride `stride` >= p, overwritten by its
  // Cholesky factor; pivots <= floor fail), solves normal k = rhs() in place, and with
  // `clamp_unstable` tests k's stability and prepares the clamp. Adds the Aberth sweeps to
  // `sweeps`. Factor only (solve_factored() for the rest) when the caller needs to know first.
  // A stride of p keeps a host-sized core's factor as compact as a small one's (MaxP = 240
  // spreads a 30 x 30 factor over 57 KB, more than L1).
  Fit solve(Accum* normal, int p, int stride, Accum floor, bool clamp_unstable,
            std::uint64_t& sweeps) {
    if (!cholesky_in_place(normal, p, stride, floor)) return Fit::kFactorFailed;
    return solve_factored(normal, p, stride, clamp_unstable, sweeps);
  }
  Fit solve_factored(const Accum* factor, int p, int stride, bool clamp_unstable,
                     std::uint64_t& sweeps) {
    cholesky_solve(factor, p, stride, coef_.data());
    return finish(p, clamp_unstable, sweeps);
  }
  // The same with `normal` packed (row i at i (i + 1) / 2, small_cholesky.hpp): half the
  // memory, the same sums, divisions by the pivots made multiplications by their reciprocals.
  Fit solve_packed(Accum* normal, int p, Accum floor, bool clamp_unstable, std::uint64_t& sweeps) {
    if (!cholesky_packed_in_place(normal, p, floor)) return Fit::kFactorFailed;
    cholesky_packed_solve(normal, p, coef_.data());
    return finish(p, clamp_unstable, sweeps);
  }

 private:
  Fit finish(int p, bool clamp_unstable, std::uint64_t& sweeps) {
    for (int i = 0; i < p; ++i) {
      if (!std::isfinite(coef_[idx(i)])) return Fit::kNotFinite;
      coef_s_[idx(i)] = static_cast<Scalar>(coef_[idx(i)]);
    }
    p_ = p;
    if (clamp_unstable && !clamp_.stable(coef_.data(), p)) {
      if (!clamp_.find_roots(p, sweeps)) return Fit::kRootFailure;
      clamp_.collect_unstable(coef_.data(), p);
    }
    return Fit::kOk;
  }

 public:
  // The forecast as a linear map of the newest p values: row r_h with x_{n+h} = r_h . z
  // (z oldest first) is e^T K^h for the companion K of k, so r_1 = k and r_{h+1} = r_h K:
  // (r K)_0 = r_{p-1} k_0, (r K)_i = r_{i-1} + r_{p-1} k_i. p MACs per step, in Accum, where the
  // recurrence costs p per step and target. start_row() sets r_1 (times `scale`), next_row()
  // r_{h+1} from r_h.
  // Both also add the row into sum[0..p).
  void start_row(Accum* r, Accum scale, Accum* sum) const {
    for (int i = 0; i < p_; ++i) {
      r[i] = coef_[idx(i)] * scale;
      sum[i] += r[i];
    }
  }
  void next_row(Accum* r, Accum* sum) const {
    const int p = p_;
    const Accum last = r[p - 1];
    for (int i = p - 1; i >= 1; --i) {
      r[i] = r[i - 1] + last * coef_[idx(i)];
      sum[i] += r[i];
    }
    r[0] = last * coef_[idx(0)];
    sum[0] += r[0];
  }
  // The clamped modes' corrections of a forecast of positions built from the rows above
  // (ArClamp::correct_integrated()); recent(i, t): the newest p values, oldest first.
  template <typename Recent>
  void correct_integrated(int h, int mt, const Recent& recent, Accum scale, Scalar* out) const {
    clamp_.correct_integrated(coef_.data(), p_, h, mt, recent, scale, out);
  }

  // The recurrence on mt <= Lanes target channels, in Scalar: z holds the newest p values of
  // each target in rows 0..p-1 (row stride Lanes, oldest first, lanes past mt zero); rows
  // p..p+h-1 receive the forecast, and out[j * mt + t] (steps j < h) too, the clamped modes'
  // corrections added.
  template <int Lanes>
  void forecast(int h, int mt, Scalar* z, Scalar* out) const {
    const int p = p_;
    if constexpr (Lanes <= kNarrowLanes) {
      // Narrow (a wearable's capacity): all Lanes at once, a compile-time trip count the
      // compiler unrolls and vectorises; lanes past mt stay zero.
      for (int j = 0; j < h; ++j) step<Lanes, Lanes>(j, p, 0, z, mt, out);
    } else {
      // Wide (a host's capacity, 96 lanes for 15 targets): as many blocks of kLaneBlock lanes
      // as mt needs; the last may run past mt (those lanes are not written back) while it stays
      // within the row, else it narrows at run time. Each lane's sum is the same sequence of
      // products as above, so the results are too.
      for (int j = 0; j < h; ++j)
        for (int t0 = 0; t0 < mt; t0 += kLaneBlock) {
          if (t0 + kLaneBlock <= Lanes)
            step<Lanes, kLaneBlock>(j, p, t0, z, mt, out);
          else
            step<Lanes, 0>(j, p, t0, z, mt, out);
        }
    }
    clamp_.correct(
        coef_.data(), p, h, mt, [z](int i, int t) { return z[idx(i * Lanes + t)]; }, out);
  }

 private:
  static constexpr std::size_t idx(int i) { return static_cast<std::size_t>(i); }
  static constexpr int kNarrowLanes = 16;  // up to M5F5's 15 targets, and a wearable's
  static constexpr int kLaneBlock = 8;

  // Step j of the recurrence for lanes t0 .. t0 + Width - 1 (Width 0: t0 .. mt - 1, a run-time
  // count), those below mt into z's row p + j and out. A local accumulator: no aliasing with z.
  template <int Lanes, int Width>
  void step(int j, int p, int t0, Scalar* z, int mt, Scalar* out) const {
    constexpr int kAcc = Width > 0 ? Width : kLaneBlock;
    const int width = Width > 0 ? Width : mt - t0;
    detail::Array<Scalar, kAcc> acc{};
    for (int i = 0; i < p; ++i) {
      const Scalar k = coef_s_[idx(i)];
      const Scalar* src = &z[idx((j + i) * Lanes + t0)];
      if constexpr (Width > 0)
        for (std::size_t t = 0; t < Width; ++t) acc[t] += k * src[t];
      else
        for (int t = 0; t < width; ++t) acc[idx(t)] += k * src[t];
    }
    Scalar* dst = &z[idx((p + j) * Lanes + t0)];
    const int end = std::min(width, mt - t0);
    for (int t = 0; t < end; ++t) dst[t] = out[j * mt + t0 + t] = acc[idx(t)];
  }

  int p_ = 0;
  detail::Array<Accum, MaxP> coef_{};     // k
  detail::Array<Scalar, MaxP> coef_s_{};  // k in Scalar for the recurrence
  ArClamp<Accum, MaxP> clamp_;            // stability test, roots, unstable modes
};

}  // namespace takens::detail
