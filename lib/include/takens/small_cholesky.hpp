// SPDX-License-Identifier: Apache-2.0
// Small dense Cholesky: factor and solve a p x p symmetric positive definite system in place.
//
// The streaming cores refit an AR model per frame from a p x p normal matrix (p = delay vectors
// - 1, tens at most): a plain, allocation-free Cholesky on the lower triangle, stored either
// row-major with a fixed row stride or packed (row i at i (i + 1) / 2: half the memory), is all
// they need, and keeps the core free of Eigen's dynamic paths. Both storages run the same
// sums in the same order; the packed form multiplies by the pivots' reciprocals. Cost: p^3 / 6
// multiply-adds and p square roots to factor, p^2 to solve.
#pragma once

#include <cmath>

namespace takens::detail {

// Factors the lower triangle (row i at row(i), entries 0..i) into L, A = L L^T, in place. False
// when a pivot is not above `floor` (the matrix is not positive definite to that tolerance); the
// rows are then partly overwritten. Reciprocal: the diagonal holds 1 / L(j, j) and every
// division by it is a multiplication (the same to rounding, not to the bit; a division costs
// several multiplications on a host and sits in the solve's chain of dependent steps).
template <typename T, bool Reciprocal, typename Row>
bool cholesky_rows(const Row& row, int p, T floor) {
  for (int j = 0; j < p; ++j) {
    T* lj = row(j);
    T djj = lj[j];
    for (int k = 0; k < j; ++k) djj -= lj[k] * lj[k];
    if (!(djj > floor)) return false;
    const T ljj = std::sqrt(djj);
    const T inv = T(1) / ljj;
    lj[j] = Reciprocal ? inv : ljj;
    // Four rows at a time: four independent sums (each in the order of the one-row loop, so
    // the factor is the same to the bit) that share the loads of row j.
    int i = j + 1;
    for (; i + 3 < p; i += 4) {
      T* a0 = row(i);
      T* a1 = row(i + 1);
      T* a2 = row(i + 2);
      T* a3 = row(i + 3);
      T v0 = a0[j], v1 = a1[j], v2 = a2[j], v3 = a3[j];
      for (int k = 0; k < j; ++k) {
        const T l = lj[k];
        v0 -= a0[k] * l;
        v1 -= a1[k] * l;
        v2 -= a2[k] * l;
        v3 -= a3[k] * l;
      }
      a0[j] = Reciprocal ? v0 * inv : v0 / ljj;
      a1[j] = Reciprocal ? v1 * inv : v1 / ljj;
      a2[j] = Reciprocal ? v2 * inv : v2 / ljj;
      a3[j] = Reciprocal ? v3 * inv : v3 / ljj;
    }
    for (; i < p; ++i) {
      T* ai = row(i);
      T v = ai[j];
      for (int k = 0; k < j; ++k) v -= ai[k] * lj[k];
      ai[j] = Reciprocal ? v * inv : v / ljj;
    }
  }
  return true;
}

// Solves L L^T x = b with the factor of cholesky_rows(); x overwrites b.
template <typename T, bool Reciprocal, typename Row>
void cholesky_solve_rows(const Row& row, int p, T* b) {
  for (int i = 0; i < p; ++i) {
    const T* li = row(i);
    T v = b[i];
    for (int k = 0; k < i; ++k) v -= li[k] * b[k];
    b[i] = Reciprocal ? v * li[i] : v / li[i];
  }
  for (int i = p - 1; i >= 0; --i) {
    T v = b[i];
    for (int k = i + 1; k < p; ++k) v -= row(k)[i] * b[k];
    b[i] = Reciprocal ? v * row(i)[i] : v / row(i)[i];
  }
}

// Row-major storage: row i at a + i * stride.
template <typename T>
bool cholesky_in_place(T* a, int p, int stride, T floor) {
  return cholesky_rows<T, false>([a, stride](int i) { return a + i * stride; }, p, floor);
}
template <typename T>
void cholesky_solve(const T* l, int p, int stride, T* b) {
  cholesky_solve_rows<T, false>([l, stride](int i) { return l + i * stride; }, p, b);
}

// Packed storage: row i at a + i (i + 1) / 2, p (p + 1) / 2 values; the diagonal holds the
// reciprocals (the robust core's fit).
constexpr int packed_row(int i) {
  return i * (i + 1) / 2;
}
template <typename T>
bool cholesky_packed_in_place(T* a, int p, T floor) {
  return cholesky_rows<T, true>([a](int i) { return a + packed_row(i); }, p, floor);
}
template <typename T>
void cholesky_packed_solve(const T* l, int p, T* b) {
  cholesky_solve_rows<T, true>([l](int i) { return l + packed_row(i); }, p, b);
}

}  // namespace takens::detail
