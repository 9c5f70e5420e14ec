// SPDX-License-Identifier: Apache-2.0
// SmallComplex: the few complex operations the streaming core needs, without <complex>.
//
// libstdc++'s <complex> pulls in <sstream> (and with it the stream library) for operator<<;
// firmware builds of the core want none of that. This is a plain aggregate of two reals with
// +, -, *, / (Smith's division, no spurious overflow), magnitude and polar. Cost: the
// obvious flops, no allocation, no exceptions.
#pragma once

#include <cmath>

namespace takens {

template <typename T>
struct SmallComplex {
  T re = 0, im = 0;

  constexpr SmallComplex() = default;
  constexpr SmallComplex(T r, T i = T(0)) : re(r), im(i) {}  // NOLINT: implicit from real

  constexpr T real() const { return re; }
  constexpr T imag() const { return im; }

  friend constexpr SmallComplex operator+(SmallComplex a, SmallComplex b) {
    return {a.re + b.re, a.im + b.im};
  }
  friend constexpr SmallComplex operator-(SmallComplex a, SmallComplex b) {
    return {a.re - b.re, a.im - b.im};
  }
  friend constexpr SmallComplex operator*(SmallComplex a, SmallComplex b) {
    return {a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re};
  }
  friend constexpr SmallComplex operator*(SmallComplex a, T s) { return {a.re * s, a.im * s}; }
  friend constexpr SmallComplex operator*(T s, SmallComplex a) { return {a.re * s, a.im * s}; }
  friend constexpr SmallComplex operator/(SmallComplex a, T s) { return {a.re / s, a.im / s}; }
  friend SmallComplex operator/(SmallComplex a, SmallComplex b) {
    // Smith (1962): scale by the larger component of b.
    if (std::abs(b.re) >= std::abs(b.im)) {
      const T r = b.im / b.re, den = b.re + b.im * r;
      return {(a.re + a.im * r) / den, (a.im - a.re * r) / den};
    }
    const T r = b.re / b.im, den = b.re * r + b.im;
    return {(a.re * r + a.im) / den, (a.im * r - a.re) / den};
  }
  friend SmallComplex operator/(T s, SmallComplex b) { return SmallComplex(s) / b; }
  SmallComplex& operator+=(SmallComplex b) { return *this = *this + b; }
  SmallComplex& operator-=(SmallComplex b) { return *this = *this - b; }
  SmallComplex& operator*=(SmallComplex b) { return *this = *this * b; }
  friend constexpr bool operator==(SmallComplex a, SmallComplex b) {
    return a.re == b.re && a.im == b.im;
  }
};

template <typename T>
T abs(SmallComplex<T> z) {
  return std::sqrt(z.re * z.re + z.im * z.im);
}  // not hypot: its overflow guard costs several times more, and our magnitudes are far from
   // overflow

template <typename T>
bool isfinite(SmallComplex<T> z) {
  return std::isfinite(z.re) && std::isfinite(z.im);
}

template <typename T>
SmallComplex<T> polar(T r, T theta) {
  return {r * std::cos(theta), r * std::sin(theta)};
}

}  // namespace takens
