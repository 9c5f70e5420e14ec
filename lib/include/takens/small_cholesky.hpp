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
    for (int i = j + 1; i < p; ++i) {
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
