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
// MaxContext MaxColumns Accums for the band, GramEntries Accums for the Grams (sum_j c_j^2 used).
// No allocation, no exceptions.
#pragma once

#include "takens/stream/array.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace takens::detail {

// GramEntries: the Accums all models' Gram rings may take together (model j takes c_j^2, its
// rows c_j apart); by default room for MaxModels rings of MaxColumns^2, a caller whose layouts
// need less (the robust core's bag) says how much.
template <typename Scalar, typename Accum, int MaxChannels, int MaxContext, int MaxColumns,
          int MaxModels = 1, int GramEntries = MaxModels* MaxColumns* MaxColumns>
class DelayGram {
  static_assert(MaxModels >= 1 && MaxColumns >= 1 && MaxContext >= MaxColumns, "capacities");
  static_assert(GramEntries >= MaxColumns * MaxColumns, "room for one model of MaxColumns");

 public:
  // Whether `models` embeddings of these columns fit the Gram pool.
  static constexpr bool fits(int models, const int* columns) {
    int need = 0;
    for (int j = 0; j < models; ++j) need += columns[j] * columns[j];
    return need <= GramEntries;
  }

  // m values per vector; `models` embeddings, columns[j] ascending (<= MaxColumns), delays[j]
  // descending (dmax = delays[0] < MaxContext). The caller checks the sizes (and fits()).
  void configure(int m, int models, const int* columns, const int* delays) {
    m_ = m;
    models_ = models;
    int offset = 0;
    for (int j = 0; j < models; ++j) {
      columns_[idx(j)] = columns[j];
      delays_[idx(j)] = delays[j];
      goffset_[idx(j)] = offset;
      offset += columns[j] * columns[j];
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
    // From the model with the fewest delays up: the models ready and their newest rows' lags.
    detail::Array<int, MaxModels> glags{};
    int ready = 0;  // models_ - 1 down to models_ - ready
    for (int j = models_ - 1; j >= 0; --j) {
      const int c = columns_[idx(j)];
      const int d = delays_[idx(j)];
      if (a < static_cast<std::uint64_t>(d)) break;  // models with more delays are not ready either
      const std::uint64_t vectors = a - static_cast<std::uint64_t>(d) + 1;
      glags[idx(j)] = vectors < static_cast<std::uint64_t>(c) ? static_cast<int>(vectors) : c;
      ghead_[idx(j)] = ghead_[idx(j)] + 1 == c ? 0 : ghead_[idx(j)] + 1;
      ++ready;
    }
    // Lags in blocks of kBlock kept in registers across the band's rows: each lag's sum is
    // the rows l = 0, 1, .. in that order, as a row-by-row sweep makes it, so the Grams are
    // the same to the bit; the lags' loads and stores per row are gone.
    const int top = models_ - 1;
    for (int k0 = 0; ready > 0 && k0 < glags[idx(top)]; k0 += kBlock) {
      detail::Array<Accum, kBlock> acc{};
      int l = 0;
      for (int j = top; j > top - ready; --j) {
        const int width = glags[idx(j)] - k0;
        if (width <= 0) break;  // the models with more delays have fewer lags still
        const int d = delays_[idx(j)];
        if (width >= kBlock) {
          for (; l <= d; ++l) {
            const Accum* b = band_back(l) + k0;
            for (std::size_t k = 0; k < static_cast<std::size_t>(kBlock); ++k) acc[k] += b[k];
          }
        } else {
          for (; l <= d; ++l) {
            const Accum* b = band_back(l) + k0;
            for (int k = 0; k < width; ++k) acc[idx(k)] += b[k];
          }
        }
        Accum* grow = gram_back(j, 0) + k0;
        const int w = width < kBlock ? width : kBlock;
        for (int k = 0; k < w; ++k) grow[k] = acc[idx(k)];
      }
    }
    ++count_;
  }

  // The vector j back (0: the newest; j < cmax).
  const Scalar* vector_back(int j) const {
    return &vectors_[idx(back(vhead_, j, cmax_)) * MaxChannels];
  }
  // Model m's Gram row of the delay vector j back: row[k] = <h_e, h_{e-k}>, k < c_m.
  const Accum* gram_back(int m, int j) const {
    const int c = columns_[idx(m)];
    return &gram_[idx(goffset_[idx(m)] + back(ghead_[idx(m)], j, c) * c)];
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
  static constexpr int kBlock = 8;  // lags summed at once (registers: 8 on the M4F, 4 SSE2)
  // Each ring keeps the slot of its newest row (heads move by one per push; no division).
  static int back(int head, int j, int size) { return head - j < 0 ? head - j + size : head - j; }
  Scalar* vector_slot(int j) { return &vectors_[idx(back(vhead_, j, cmax_)) * MaxChannels]; }
  Accum* band_back(int j) { return &band_[idx(back(bhead_, j, dmax_ + 1)) * MaxColumns]; }
  Accum* gram_back(int m, int j) {
    const int c = columns_[idx(m)];
    return &gram_[idx(goffset_[idx(m)] + back(ghead_[idx(m)], j, c) * c)];
  }

  int m_ = 0, models_ = 1, cmax_ = 1, dmax_ = 0;
  detail::Array<int, MaxModels> columns_{}, delays_{}, goffset_{};
  std::uint64_t count_ = 0;
  int vhead_ = 0, bhead_ = 0;
  detail::Array<int, MaxModels> ghead_{};
  std::array<Scalar, static_cast<std::size_t>(MaxColumns) * MaxChannels> vectors_{};
  std::array<Accum, static_cast<std::size_t>(MaxContext) * MaxColumns> band_{};
  detail::Array<Accum, GramEntries> gram_{};  // model j's ring of c_j rows at goffset_[j]
};

}  // namespace takens::detail
