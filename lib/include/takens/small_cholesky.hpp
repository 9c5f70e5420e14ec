// SPDX-License-Identifier: Apache-2.0
// Small dense Cholesky: factor and solve a p x p symmetric positive definite system in place.
//
// The streaming cores refit an AR model per frame from a p x p normal matrix (p = delay vectors
// - 1, tens at most): a plain, allocation-free Cholesky on a row-major array with a fixed row
// stride (the core's capacity) is all they need, and keeps the core free of Eigen's dynamic
// paths. Cost: p^3 / 6 multiply-adds and p square roots to factor, p^2 to solve.
#pragma once

#include <cmath>

namespace takens::detail {

// Factors the lower triangle of `a` (row i at a + i * stride) into L, A = L L^T, in place.
// False when a pivot is not above `floor` (the matrix is not positive definite to that
// tolerance); `a` is then partly overwritten.
template <typename T>
bool cholesky_in_place(T* a, int p, int stride, T floor) {
  auto at = [a, stride](int i, int j) -> T& { return a[i * stride + j]; };
  for (int j = 0; j < p; ++j) {
    T djj = at(j, j);
    for (int k = 0; k < j; ++k) djj -= at(j, k) * at(j, k);
    if (!(djj > floor)) return false;
    const T ljj = std::sqrt(djj);
    at(j, j) = ljj;
    // Four rows at a time: four independent sums (each in the order of the one-row loop, so
    // the factor is the same to the bit) that share the loads of row j.
    const T* lj = &at(j, 0);
    int i = j + 1;
    for (; i + 3 < p; i += 4) {
      T* a0 = &at(i, 0);
      T* a1 = &at(i + 1, 0);
      T* a2 = &at(i + 2, 0);
      T* a3 = &at(i + 3, 0);
      T v0 = a0[j], v1 = a1[j], v2 = a2[j], v3 = a3[j];
      for (int k = 0; k < j; ++k) {
        const T l = lj[k];
        v0 -= a0[k] * l;
        v1 -= a1[k] * l;
        v2 -= a2[k] * l;
        v3 -= a3[k] * l;
      }
      a0[j] = v0 / ljj;
      a1[j] = v1 / ljj;
      a2[j] = v2 / ljj;
      a3[j] = v3 / ljj;
    }
    for (; i < p; ++i) {
      T v = at(i, j);
      for (int k = 0; k < j; ++k) v -= at(i, k) * at(j, k);
      at(i, j) = v / ljj;
    }
  }
  return true;
}

// Solves L L^T x = b with the factor of cholesky_in_place(); x overwrites b.
template <typename T>
void cholesky_solve(const T* l, int p, int stride, T* b) {
  auto at = [l, stride](int i, int j) { return l[i * stride + j]; };
  for (int i = 0; i < p; ++i) {
    T v = b[i];
    for (int k = 0; k < i; ++k) v -= at(i, k) * b[k];
    b[i] = v / at(i, i);
  }
  for (int i = p - 1; i >= 0; --i) {
    T v = b[i];
    for (int k = i + 1; k < p; ++k) v -= at(k, i) * b[k];
    b[i] = v / at(i, i);
  }
}

}  // namespace takens::detail
