// SPDX-License-Identifier: Apache-2.0
// DelayGram: the rings and the incremental delay-vector Gram a streaming DMDd core keeps.
//
// What it is. A ring of the newest `cmax` vectors (frames, or frame differences) of m values, a
// band ring of their inner products <v_a, v_{a-k}>, k < cmax (the newest dmax + 1 rows), and
// for each of up to MaxModels delay embeddings (model j: c_j delay vectors of d_j + 1 vectors
// each) a ring of the newest c_j rows of its delay-vector Gram <h_e, h_{e-k}>, k < c_j. Each
// Gram row is a fresh exact sum of d_j + 1 band rows (no add/subtract recurrence, so nothing
// drifts); the models, ordered by columns ascending (delays descending), share one running sum
// over the band: the one with the fewest delays is a prefix of the others. Used by the paper's
// core (anticipator.hpp, one model over the frames) and the robust one (robust_anticipator.hpp,
// up to three models over the differences).
//
// What it costs. push(): cmax m MACs for the band row and about sum_j c_j (d_j - d_{j+1}) adds
// for the Gram rows, in Accum. Memory (fixed): MaxColumns MaxChannels Scalars for the vectors,
// MaxContext MaxColumns Accums for the band, MaxModels MaxColumns^2 Accums for the Grams. No
// allocation, no exceptions.
#pragma once

#include "takens/stream/array.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace takens::detail {

template <typename Scalar, typename Accum, int MaxChannels, int MaxContext, int MaxColumns,
          int MaxModels = 1>
class DelayGram {
  static_assert(MaxModels >= 1 && MaxColumns >= 1 && MaxContext >= MaxColumns, "capacities");

 public:
  // m values per vector; `models` embeddings, columns[j] ascending (<= MaxColumns), delays[j]
  // descending (dmax = delays[0] < MaxContext). The caller checks the sizes.
  void configure(int m, int models, const int* columns, const int* delays) {
    m_ = m;
    models_ = models;
    for (int j = 0; j < models; ++j) {
      columns_[idx(j)] = columns[j];
      delays_[idx(j)] = delays[j];
    }
    cmax_ = columns_[idx(models - 1)];
    dmax_ = delays_[0];
    reset();
  }

  // Forgets every vector.
  void reset() {
    count_ = 0;
    vhead_ = cmax_ - 1;  // the first push lands in slot 0
    bhead_ = dmax_;
    for (int j = 0; j < models_; ++j) ghead_[idx(j)] = columns_[idx(j)] - 1;
  }

  // Vectors pushed since reset.
  std::uint64_t count() const { return count_; }
  int columns(int j) const { return columns_[idx(j)]; }
  int max_columns() const { return cmax_; }

  // Takes the newest vector (m values): its band row, then each model's newest Gram row once
  // that model's newest delay vector exists.
  void push(const Scalar* v) {
    const std::uint64_t a = count_;  // absolute index of this vector
    vhead_ = vhead_ + 1 == cmax_ ? 0 : vhead_ + 1;
    bhead_ = bhead_ + 1 == dmax_ + 1 ? 0 : bhead_ + 1;
    Scalar* slot = vector_slot(0);
    for (int i = 0; i < m_; ++i) slot[i] = v[i];
    // Inner products with the cmax - 1 vectors before it.
    Accum* brow = band_back(0);
    const int lags = a < static_cast<std::uint64_t>(cmax_) ? static_cast<int>(a) + 1 : cmax_;
    for (int k = 0; k < lags; ++k) {
      const Scalar* older = vector_back(k);
      Accum s = 0;
      for (int i = 0; i < m_; ++i) s += static_cast<Accum>(slot[i]) * static_cast<Accum>(older[i]);
      brow[k] = s;
    }
    // From the model with the fewest delays up; a local sum (no aliasing with the band, it
    // vectorises).
    detail::Array<Accum, MaxColumns> acc{};
    int l = 0;
    for (int j = models_ - 1; j >= 0; --j) {
      const int c = columns_[idx(j)];
      const int d = delays_[idx(j)];
      if (a < static_cast<std::uint64_t>(d)) break;  // models with more delays are not ready either
      const std::uint64_t vectors = a - static_cast<std::uint64_t>(d) + 1;
      const int glags = vectors < static_cast<std::uint64_t>(c) ? static_cast<int>(vectors) : c;
      for (; l <= d; ++l) {
        const Accum* b = band_back(l);
        for (int k = 0; k < glags; ++k) acc[idx(k)] += b[k];
      }
      ghead_[idx(j)] = ghead_[idx(j)] + 1 == c ? 0 : ghead_[idx(j)] + 1;
      Accum* grow = gram_back(j, 0);
      for (int k = 0; k < glags; ++k) grow[k] = acc[idx(k)];
    }
    ++count_;
  }

  // The vector j back (0: the newest; j < cmax).
  const Scalar* vector_back(int j) const {
    return &vectors_[idx(back(vhead_, j, cmax_)) * MaxChannels];
  }
  // Model m's Gram row of the delay vector j back: row[k] = <h_e, h_{e-k}>, k < c_m.
  const Accum* gram_back(int m, int j) const {
    return &gram_[idx(m)][idx(back(ghead_[idx(m)], j, columns_[idx(m)])) * MaxColumns];
  }
  // G(s, t), s <= t, of model m's delay vectors 0..c_m - 1 (c_m - 1 ends at the newest vector).
  Accum gram(int m, int s, int t) const { return gram_back(m, columns_[idx(m)] - 1 - t)[t - s]; }

  // Channel targets[t] of the newest p vectors into rows 0..p-1 of z (row stride `stride`,
  // oldest first).
  template <typename Index>
  void load_recent(int p, int mt, const Index& targets, Scalar* z, int stride) const {
    for (int i = 0; i < p; ++i) {
      const Scalar* v = vector_back(p - 1 - i);
      Scalar* dst = &z[idx(i * stride)];
      for (int t = 0; t < mt; ++t) dst[t] = v[targets[idx(t)]];
    }
  }

 private:
  static constexpr std::size_t idx(int i) { return static_cast<std::size_t>(i); }
  // Each ring keeps the slot of its newest row (heads move by one per push; no division).
  static int back(int head, int j, int size) { return head - j < 0 ? head - j + size : head - j; }
  Scalar* vector_slot(int j) { return &vectors_[idx(back(vhead_, j, cmax_)) * MaxChannels]; }
  Accum* band_back(int j) { return &band_[idx(back(bhead_, j, dmax_ + 1)) * MaxColumns]; }
  Accum* gram_back(int m, int j) {
    return &gram_[idx(m)][idx(back(ghead_[idx(m)], j, columns_[idx(m)])) * MaxColumns];
  }

  int m_ = 0, models_ = 1, cmax_ = 1, dmax_ = 0;
  detail::Array<int, MaxModels> columns_{}, delays_{};
  std::uint64_t count_ = 0;
  int vhead_ = 0, bhead_ = 0;
  detail::Array<int, MaxModels> ghead_{};
  std::array<Scalar, static_cast<std::size_t>(MaxColumns) * MaxChannels> vectors_{};
  std::array<Accum, static_cast<std::size_t>(MaxContext) * MaxColumns> band_{};
  detail::Array<detail::Array<Accum, static_cast<std::size_t>(MaxColumns) * MaxColumns>, MaxModels>
      gram_{};
};

}  // namespace takens::detail
