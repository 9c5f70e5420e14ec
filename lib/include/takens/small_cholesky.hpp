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
// The updates run column by column across the rows below (independent sums, so the processor
// overlaps them), each entry's sum taken in the same order as the textbook row-by-row form: the
// results are the same to the bit.
template <typename T>
bool cholesky_in_place(T* a, int p, int stride, T floor) {
  auto at = [a, stride](int i, int j) -> T& { return a[i * stride + j]; };
  for (int j = 0; j < p; ++j) {
    T djj = at(j, j);
    for (int k = 0; k < j; ++k) djj -= at(j, k) * at(j, k);
    if (!(djj > floor)) return false;
    const T ljj = std::sqrt(djj);
    at(j, j) = ljj;
    for (int k = 0; k < j; ++k) {
      const T ljk = at(j, k);
      for (int i = j + 1; i < p; ++i) at(i, j) -= at(i, k) * ljk;
    }
    for (int i = j + 1; i < p; ++i) at(i, j) = at(i, j) / ljj;
  }
  return true;
}

// Solves L L^T x = b with the factor of cholesky_in_place(); x overwrites b. The forward pass
// runs by columns (as the factor: the same sums in the same order), the backward one by rows.
template <typename T>
void cholesky_solve(const T* l, int p, int stride, T* b) {
  auto at = [l, stride](int i, int j) { return l[i * stride + j]; };
  for (int k = 0; k < p; ++k) {
    const T bk = b[k] / at(k, k);
    b[k] = bk;
    for (int i = k + 1; i < p; ++i) b[i] -= at(i, k) * bk;
  }
  for (int i = p - 1; i >= 0; --i) {
    T v = b[i];
    for (int k = i + 1; k < p; ++k) v -= at(k, i) * b[k];
    b[i] = v / at(i, i);
  }
}

}  // namespace takens::detail
