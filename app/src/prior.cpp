// SPDX-License-Identifier: Apache-2.0
#include "takens/app/prior.hpp"

#include "takens/sim/log.hpp"
#include "takens/sim/output_file.hpp"

#include <zlib.h>
#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <mutex>
#include <sstream>
#include <thread>

namespace takens::app {

std::string PriorLayout::mismatch(const PriorLayout& s) const {
  auto join = [](const std::vector<std::string>& v) {
    std::string out;
    for (const auto& x : v) out += (out.empty() ? "" : ",") + x;
    return out;
  };
  std::ostringstream why;
  if (s.signal != signal)
    why << "it was trained on " << signal << ", the stream is " << s.signal;
  else if (s.sites != sites)
    why << "it was trained for sites " << join(sites) << ", the stream has " << join(s.sites);
  else if (s.units != units)
    why << "its units are " << units << ", the stream's " << s.units;
  else if (!(rate_hz > 0) || !(s.rate_hz > 0))
    why << "a rate is unknown";
  else {
    const double ratio = s.rate_hz / rate_hz;
    if (std::abs(ratio - std::round(ratio)) > 1e-6 || std::round(ratio) < 1)
      why << "it was trained at " << rate_hz << " Hz, the stream runs at " << s.rate_hz
          << " Hz (a whole multiple of the prior's rate is needed)";
  }
  return why.str();
}

PriorStats::PriorStats(PriorLayout l, std::string g) : layout(std::move(l)), group(std::move(g)) {
  const int p = layout.features(), q = layout.targets();
  feature_sum = Eigen::VectorXd::Zero(p);
  target_sum = Eigen::VectorXd::Zero(q);
  target_squares = Eigen::VectorXd::Zero(q);
  feature_gram = Eigen::MatrixXd::Zero(p, p);
  cross = Eigen::MatrixXd::Zero(p, q);
}

std::size_t PriorStats::add(const Eigen::MatrixXd& frames, int step) {
  const int c = layout.channels(), w = layout.window, h = layout.horizon;
  if (frames.rows() != c)
    throw sim::Failure("a recording of " + std::to_string(frames.rows()) +
                       " channels for a prior of " + std::to_string(c));
  if (step < 1) throw sim::Failure("step must be 1 or more");
  const PriorView<double> view{c, w, h, layout.levels, nullptr, nullptr, nullptr};
  const int p = layout.features(), q = layout.targets();
  constexpr int kBlock = 512;  // origins per blocked product
  Eigen::MatrixXd phi(p, kBlock), y(q, kBlock);
  int filled = 0;
  std::size_t added = 0;
  auto flush = [&] {
    if (filled == 0) return;
    const auto f = phi.leftCols(filled);
    const auto t = y.leftCols(filled);
    feature_sum += f.rowwise().sum();
    target_sum += t.rowwise().sum();
    target_squares += t.array().square().matrix().rowwise().sum();
    feature_gram.selfadjointView<Eigen::Lower>().rankUpdate(f);
    cross.noalias() += f * t.transpose();
    origins += filled;
    filled = 0;
  };
  const Eigen::Index n = frames.cols();
  for (int phase = 0; phase < step; ++phase) {
    // Origins t (in frames of this phase's sequence) with w - 1 frames before and h after.
    const Eigen::Index len = phase < n ? (n - phase + step - 1) / step : 0;
    auto at = [&](Eigen::Index k) { return frames.col(phase + k * step); };
    // A frame is usable when finite; count the run of finite frames to skip NaN origins fast.
    std::vector<char> ok(static_cast<std::size_t>(len));
    for (Eigen::Index k = 0; k < len; ++k) ok[static_cast<std::size_t>(k)] = at(k).allFinite();
    Eigen::Index run = 0;  // finite frames ending at k + h
    for (Eigen::Index k = 0; k < len; ++k) {
      run = ok[static_cast<std::size_t>(k)] ? run + 1 : 0;
      const Eigen::Index t = k - h;  // origin whose last target is frame k
      if (t < w - 1 || run < w + h) continue;
      prior_features(
          view, [&](int back) { return at(t - back).data(); }, phi.col(filled).data());
      const auto now = at(t);
      for (int j = 1; j <= h; ++j) y.col(filled).segment((j - 1) * c, c) = at(t + j) - now;
      ++added;
      if (++filled == kBlock) flush();
    }
  }
  flush();
  return added;
}

void PriorStats::merge(const PriorStats& o) {
  const std::string why = layout.mismatch(o.layout);
  if (!why.empty() || o.layout.window != layout.window || o.layout.horizon != layout.horizon ||
      o.layout.levels != layout.levels || o.layout.rate_hz != layout.rate_hz)
    throw sim::Failure("statistics of " + o.group + " do not merge with " + group + ": " +
                       (why.empty() ? "another window, horizon, rate or feature set" : why));
  origins += o.origins;
  feature_sum += o.feature_sum;
  target_sum += o.target_sum;
  target_squares += o.target_squares;
  feature_gram += o.feature_gram;
  cross += o.cross;
}

PriorLayout log_prior_layout(const std::vector<std::string>& sites, double rate_hz, double window_s,
                             double horizon_s) {
  if (!(rate_hz > 0)) throw sim::Failure("a log without a rate cannot train a prior");
  PriorLayout l;
  l.signal = "acceleration";
  l.units = "m/s^2";
  l.sites = sites;
  l.rate_hz = rate_hz;
  l.window = std::max(2, static_cast<int>(std::lround(window_s * rate_hz)));
  l.horizon = std::max(1, static_cast<int>(std::lround(horizon_s * rate_hz)));
  return l;
}

std::size_t add_log(PriorStats& stats, const std::string& path) {
  const sim::AccelerometerLog log = sim::read_log(path);
  PriorLayout mine = stats.layout;
  mine.sites = log.header.sites;
  mine.rate_hz = log.header.rate_hz;
  const std::string why = stats.layout.mismatch(mine);
  if (!why.empty() || log.header.rate_hz != stats.layout.rate_hz)
    throw sim::Failure(path + ": does not fit the prior being trained: " +
                       (why.empty() ? "its rate differs" : why));
  // A time step of more than 1.5 frames is a gap: a column of NaN goes between.
  const double frame_s = 1.0 / log.header.rate_hz;
  std::vector<Eigen::Index> gaps;
  for (Eigen::Index k = 1; k < log.t_s.size(); ++k)
    if (!(log.t_s(k) - log.t_s(k - 1) <= 1.5 * frame_s)) gaps.push_back(k);
  if (gaps.empty()) return stats.add(log.accel);
  Eigen::MatrixXd x(log.accel.rows(), log.accel.cols() + Eigen::Index(gaps.size()));
  Eigen::Index out = 0;
  std::size_t g = 0;
  for (Eigen::Index k = 0; k < log.accel.cols(); ++k) {
    if (g < gaps.size() && gaps[g] == k) {
      x.col(out++).setConstant(std::numeric_limits<double>::quiet_NaN());
      ++g;
    }
    x.col(out++) = log.accel.col(k);
  }
  return stats.add(x);
}

std::vector<std::vector<std::string>> log_groups(const std::vector<std::string>& inputs) {
  std::vector<std::vector<std::string>> groups;
  for (const auto& input : inputs) {
    if (!std::filesystem::is_directory(input)) {
      groups.push_back({input});
      continue;
    }
    std::vector<std::string> logs;
    for (const auto& e : std::filesystem::directory_iterator(input))
      if (e.is_regular_file() && e.path().extension() == ".csv") logs.push_back(e.path().string());
    std::sort(logs.begin(), logs.end());
    if (logs.empty()) throw sim::Failure(input + ": no *.csv logs in this folder");
    groups.push_back(std::move(logs));
  }
  return groups;
}

PriorStats group_stats(const PriorLayout& layout, const std::string& group,
                       const std::vector<std::string>& logs) {
  PriorStats total(layout, group);
  for (std::size_t i = 0; i < logs.size(); ++i) {
    PriorStats one(layout, group);
    add_log(one, logs[i]);
    if (i == 0)
      total = std::move(one);
    else
      total.merge(one);
  }
  return total;
}

PriorView<double> Prior::view() const {
  return {layout.channels(),
          layout.window,
          layout.horizon,
          layout.levels,
          feature_mean.data(),
          target_mean.data(),
          weights.data(),
          rank,
          rank > 0 ? basis.data() : nullptr};
}

namespace {

// The ridge solution of a set of sums in the standardised eigenbasis: weights(lambda) =
// scale V diag(1 / (eigenvalues + lambda)) coef, for the targets kept in `coef`.
struct Solved {
  double n = 0;
  Eigen::VectorXd feature_mean, target_mean, inv_scale, eigenvalues;
  Eigen::MatrixXd basis;         // inv_scale V: features x features
  Eigen::MatrixXd coef;          // V^T (standardised cross / n): features x targets
  Eigen::VectorXd target_scale;  // per target: the RMS spread of its horizon's targets
};

Solved solve(const PriorStats& s) {
  Solved r;
  r.n = s.origins;
  const double n = s.origins;
  r.feature_mean = s.feature_sum / n;
  r.target_mean = s.target_sum / n;
  Eigen::MatrixXd g = s.feature_gram.selfadjointView<Eigen::Lower>();
  g -= n * r.feature_mean * r.feature_mean.transpose();
  const Eigen::MatrixXd b = s.cross - n * r.feature_mean * r.target_mean.transpose();
  // A feature that never moved (a channel held constant) gets weight 0, not a division by 0.
  const Eigen::VectorXd var = (g.diagonal() / n).cwiseMax(0.0);
  const double floor = std::max(var.maxCoeff(), 1e-300) * 1e-14;
  r.inv_scale = var.unaryExpr([&](double v) { return v > floor ? 1.0 / std::sqrt(v) : 0.0; });
  const Eigen::MatrixXd gs = r.inv_scale.asDiagonal() * g * r.inv_scale.asDiagonal() / n;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(gs);
  r.eigenvalues = eig.eigenvalues().cwiseMax(0.0);
  r.basis = r.inv_scale.asDiagonal() * eig.eigenvectors();
  r.coef = eig.eigenvectors().transpose() * (r.inv_scale.asDiagonal() * b) / n;
  const int c = s.layout.channels();
  const Eigen::ArrayXd target_var =
      (s.target_squares.array() / n - r.target_mean.array().square()).max(0.0);
  r.target_scale.resize(target_var.size());
  for (Eigen::Index h = 0; h * c < target_var.size(); ++h) {
    const double v = target_var.segment(h * c, c).mean();
    r.target_scale.segment(h * c, c).setConstant(v > 0 ? std::sqrt(v) : 1.0);
  }
  return r;
}

PriorStats difference(const PriorStats& total, const PriorStats& part) {
  PriorStats d = total;
  d.origins -= part.origins;
  d.feature_sum -= part.feature_sum;
  d.target_sum -= part.target_sum;
  d.target_squares -= part.target_squares;
  d.feature_gram -= part.feature_gram;
  d.cross -= part.cross;
  return d;
}

// The horizons whose strength is chosen by leave-one-group-out: about 1.5x apart, and the last;
// each horizon takes the strength of the nearest of them (in ratio).
std::vector<int> scored_horizons(int horizon) {
  std::vector<int> out;
  for (double h = 1; h < horizon; h *= 1.5) {
    const int k = static_cast<int>(std::lround(h));
    if (out.empty() || out.back() != k) out.push_back(k);
  }
  if (out.empty() || out.back() != horizon) out.push_back(horizon);
  return out;
}

}  // namespace

namespace {

// A fold of leave-one-group-out: the prior fitted without group g, and g's sums in that fit's
// standardised eigenbasis (centred on the fit's means), at the scored targets `cols`. For
// weights in that basis, wt (features x cols), g's squared error per column is
// yg - 2 colsum(wt .* ct) + colsum(wt .* (m wt)).
struct Fold {
  Solved fit;
  Eigen::MatrixXd m, ct;
  Eigen::ArrayXd yg;
};

Fold make_fold(const PriorStats& total, const PriorStats& part, const std::vector<int>& cols) {
  Fold f;
  f.fit = solve(difference(total, part));
  const double ng = part.origins;
  const Eigen::VectorXd& mf = f.fit.feature_mean;
  const Eigen::VectorXd mt = f.fit.target_mean(cols);
  Eigen::MatrixXd gg = part.feature_gram.selfadjointView<Eigen::Lower>();
  gg += -part.feature_sum * mf.transpose() - mf * part.feature_sum.transpose() +
        ng * mf * mf.transpose();
  const Eigen::MatrixXd cg = part.cross(Eigen::all, cols) - part.feature_sum * mt.transpose() -
                             mf * part.target_sum(cols).transpose() + ng * mf * mt.transpose();
  f.yg = part.target_squares(cols).array() - 2 * mt.array() * part.target_sum(cols).array() +
         ng * mt.array().square();
  f.m = f.fit.basis.transpose() * gg * f.fit.basis;
  f.ct = f.fit.basis.transpose() * cg;
  return f;
}

// Held-out squared error per scored horizon (c columns each) of weights wt in the fold's basis.
std::vector<double> fold_error(const Fold& f, const Eigen::MatrixXd& wt, int c) {
  const Eigen::ArrayXd e = f.yg - 2 * (wt.array() * f.ct.array()).colwise().sum().transpose() +
                           (wt.array() * (f.m * wt).array()).colwise().sum().transpose();
  std::vector<double> out(static_cast<std::size_t>(e.size() / c));
  for (std::size_t k = 0; k < out.size(); ++k)
    out[k] = e.segment(static_cast<Eigen::Index>(k) * c, c).sum();
  return out;
}

// The weights of a fit in its eigenbasis at every target, each horizon at its own strength.
Eigen::MatrixXd basis_weights(const Solved& fit, const std::vector<double>& ridge_per_horizon,
                              int c) {
  Eigen::MatrixXd wt(fit.coef.rows(), fit.coef.cols());
  for (std::size_t h = 0; h < ridge_per_horizon.size(); ++h) {
    const Eigen::VectorXd shrink = (fit.eigenvalues.array() + ridge_per_horizon[h]).inverse();
    const auto at = static_cast<Eigen::Index>(h) * c;
    wt.middleCols(at, c) = shrink.asDiagonal() * fit.coef.middleCols(at, c);
  }
  return wt;
}

// The target patterns of a fit, strongest first: the right singular vectors of its fitted values
// over the training origins, each horizon's divided by that horizon's spread (targets x
// patterns, orthonormal in that scaled space). The scaling makes every horizon count alike, as
// the rank's held-out criterion counts them: unscaled, the far horizons' larger displacements
// would take every pattern. In the eigenbasis the fitted values' Gram is wt^T diag(eigenvalues)
// wt, so A = diag(sqrt(eigenvalues)) wt / scale is their square root, and its left singular
// vectors (from A A^T, features^2) give the patterns A^T u / sigma. For weights of rank r:
// wt diag(1 / scale) V_r V_r^T diag(scale).
Eigen::MatrixXd target_patterns(const Solved& fit, const Eigen::MatrixXd& wt) {
  const Eigen::MatrixXd a =
      fit.eigenvalues.cwiseSqrt().asDiagonal() * wt * fit.target_scale.cwiseInverse().asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(a * a.transpose());
  const Eigen::VectorXd s2 = eig.eigenvalues().reverse();
  const Eigen::MatrixXd u = eig.eigenvectors().rowwise().reverse();
  Eigen::Index kept = 0;  // patterns above the numerical noise of the largest
  while (kept < s2.size() && s2(kept) > std::max(s2(0), 1e-300) * 1e-12) ++kept;
  return a.transpose() * u.leftCols(kept) * s2.head(kept).cwiseSqrt().cwiseInverse().asDiagonal();
}

// Ranks tried for the prior's factored weights: about 1.5x apart, as the scored horizons are.
std::vector<int> rank_grid(int full) {
  std::vector<int> out;
  for (double r = 1; r < full; r *= 1.5) {
    const int k = static_cast<int>(std::lround(r));
    if (out.empty() || out.back() != k) out.push_back(k);
  }
  return out;
}

}  // namespace

Prior fit_prior(const std::vector<PriorStats>& groups,
                const std::function<void(int, int)>& progress, int max_rank) {
  if (groups.empty()) throw sim::Failure("no recordings to train on");
  if (max_rank < 0) throw sim::Failure("the rank's cap must be 0 (none) or more");
  PriorStats total = groups.front();
  for (std::size_t g = 1; g < groups.size(); ++g) total.merge(groups[g]);
  const PriorLayout& L = total.layout;
  const int p = L.features(), c = L.channels(), H = L.horizon;
  if (total.origins < 2 * p)
    throw sim::Failure("only " + std::to_string(static_cast<long long>(total.origins)) +
                       " origins for " + std::to_string(p) +
                       " features: record more, or a shorter window");
  const std::vector<int> scored = scored_horizons(H);
  std::vector<int> cols;  // the targets scored: every channel at the scored horizons
  for (int h : scored)
    for (int ch = 0; ch < c; ++ch) cols.push_back((h - 1) * c + ch);
  const std::size_t G = groups.size();
  const bool cross_validate = G >= 2;
  const int steps = cross_validate ? 2 * static_cast<int>(G) + 1 : 1;
  std::atomic<int> done{0};
  std::mutex progress_mutex;
  auto step_done = [&] {
    const int d = done.fetch_add(1) + 1;
    if (progress) {
      std::lock_guard lock(progress_mutex);
      progress(d, steps);
    }
  };
  // Each group in turn on the machine's cores (each holds a few features^2 matrices).
  auto each_group = [&](const std::function<void(std::size_t)>& work) {
    const unsigned n_threads = std::max(
        1u, std::min<unsigned>(std::thread::hardware_concurrency(), static_cast<unsigned>(G)));
    std::atomic<std::size_t> next{0};
    std::vector<std::thread> pool;
    auto worker = [&] {
      for (std::size_t g; (g = next.fetch_add(1)) < G;) {
        if (groups[g].origins > 0) work(g);
        step_done();
      }
    };
    for (unsigned t = 1; t < n_threads; ++t) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
  };

  // 1. The ridge strength per scored horizon: the grid's least held-out error summed over groups.
  // err[g][i][k]: group g's held-out squared error at grid strength i, scored horizon k.
  std::vector<Fold> folds(G);
  std::vector<std::vector<std::vector<double>>> err(
      G, std::vector<std::vector<double>>(kRidgeGrid.size(), std::vector<double>(scored.size())));
  double heldout_origins = 0;
  if (cross_validate) {
    each_group([&](std::size_t g) {
      folds[g] = make_fold(total, groups[g], cols);
      const Eigen::MatrixXd a = folds[g].fit.coef(Eigen::all, cols);
      for (std::size_t i = 0; i < kRidgeGrid.size(); ++i) {
        const Eigen::VectorXd shrink = (folds[g].fit.eigenvalues.array() + kRidgeGrid[i]).inverse();
        err[g][i] = fold_error(folds[g], shrink.asDiagonal() * a, c);
      }
    });
    for (const auto& g : groups) heldout_origins += g.origins;
  }
  std::vector<double> best_ridge(scored.size(), kDefaultRidge), best_rms(scored.size(), NAN);
  if (cross_validate)
    for (std::size_t k = 0; k < scored.size(); ++k) {
      std::size_t best = 0;
      std::vector<double> sum(kRidgeGrid.size(), 0.0);
      for (std::size_t i = 0; i < kRidgeGrid.size(); ++i) {
        for (std::size_t g = 0; g < G; ++g) sum[i] += err[g][i][k];
        if (sum[i] < sum[best]) best = i;
      }
      best_ridge[k] = kRidgeGrid[best];
      best_rms[k] = std::sqrt(std::max(sum[best], 0.0) / (heldout_origins * c));
    }
  Prior prior;
  prior.layout = L;
  prior.origins = total.origins;
  for (const auto& g : groups) prior.groups.push_back(g.group);
  for (int h = 1; h <= H; ++h) {
    std::size_t k = 0;  // the scored horizon nearest in ratio
    for (std::size_t j = 1; j < scored.size(); ++j)
      if (std::abs(std::log(double(scored[j]) / h)) < std::abs(std::log(double(scored[k]) / h)))
        k = j;
    prior.ridge.push_back(best_ridge[k]);
    prior.heldout_rms.push_back(scored[k] == h ? best_rms[k] : NAN);
  }

  // 2. The rank: the targets of all horizons are forecast through their strongest few patterns
  // (reduced-rank ridge). Each fold scores every rank of the grid, relative to its own full-rank
  // error, averaged over the scored horizons (so no horizon's scale dominates); the rank taken is
  // the one whose worst-served held-out group fares best (minimax over the people left out; the
  // smaller rank on a tie, full rank when no rank does better than it for every group): the
  // prior serves people it has not seen, and the worst of them is the one to guard.
  const int full_rank = std::min(p, L.targets());
  const bool capped = max_rank > 0 && max_rank < full_rank;
  std::vector<int> ranks = rank_grid(capped ? max_rank : full_rank);
  if (capped) ranks.push_back(max_rank);
  std::vector<std::vector<double>> relative(G, std::vector<double>(ranks.size() + 1, NAN));
  if (cross_validate) {
    each_group([&](std::size_t g) {
      const Fold& f = folds[g];
      const Eigen::MatrixXd wt = basis_weights(f.fit, prior.ridge, c);
      const std::vector<double> full = fold_error(f, wt(Eigen::all, cols), c);
      const Eigen::MatrixXd v = target_patterns(f.fit, wt);
      const Eigen::MatrixXd wv = wt * f.fit.target_scale.cwiseInverse().asDiagonal() * v;
      const Eigen::MatrixXd vc = (f.fit.target_scale.asDiagonal() * v)(cols, Eigen::all);
      for (std::size_t i = 0; i <= ranks.size(); ++i) {
        const auto r = i < ranks.size() ? std::min<Eigen::Index>(ranks[i], v.cols()) : v.cols();
        const std::vector<double> e =
            i < ranks.size() ? fold_error(f, wv.leftCols(r) * vc.leftCols(r).transpose(), c) : full;
        double rel = 0;
        for (std::size_t k = 0; k < e.size(); ++k) rel += full[k] > 0 ? e[k] / full[k] : 1.0;
        relative[g][i] = rel / static_cast<double>(e.size());
      }
    });
    std::vector<double> worst(ranks.size() + 1, 0.0);
    for (std::size_t i = 0; i <= ranks.size(); ++i)
      for (std::size_t g = 0; g < G; ++g)
        if (groups[g].origins > 0) worst[i] = std::max(worst[i], relative[g][i]);
    // Under a cap full rank is out: the cap itself is the last candidate.
    const std::size_t last = capped ? ranks.size() - 1 : ranks.size();
    std::size_t chosen = last;
    for (std::size_t i = 0; i < last; ++i)
      if (worst[i] < worst[chosen]) chosen = i;  // strictly: the smaller rank on a tie
    prior.rank = chosen < ranks.size() ? ranks[chosen] : 0;
    prior.rank_relative_error = worst[chosen];
  } else if (capped) {
    prior.rank = max_rank;  // nothing to leave out: the cap is the rank
  }

  const Solved all = solve(total);
  prior.feature_mean = all.feature_mean;
  prior.target_mean = all.target_mean;
  const Eigen::MatrixXd wt = basis_weights(all, prior.ridge, c);
  if (prior.rank > 0) {
    const Eigen::MatrixXd v = target_patterns(all, wt);
    prior.rank = static_cast<int>(std::min<Eigen::Index>(prior.rank, v.cols()));
    const Eigen::MatrixXd vr = v.leftCols(prior.rank);
    prior.weights = all.basis * (wt * all.target_scale.cwiseInverse().asDiagonal() * vr);
    prior.basis = (all.target_scale.asDiagonal() * vr).transpose();
  } else {
    prior.weights = all.basis * wt;
  }
  if (progress) progress(steps, steps);
  if (!prior.weights.allFinite() || !prior.basis.allFinite() || !prior.target_mean.allFinite())
    throw sim::Failure("the fitted prior is not finite (recordings with values too large?)");
  return prior;
}

Eigen::MatrixXd Prior::full_weights() const {
  if (rank == 0) return weights;
  return weights * basis;
}

// --- the file --------------------------------------------------------------------------------

namespace {

constexpr char kMagic[8] = {'T', 'A', 'K', 'P', 'R', 'I', 'O', 'R'};

void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out += static_cast<char>((v >> (8 * i)) & 0xFF);
}
std::uint32_t get_u32(const unsigned char* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 |
         std::uint32_t(p[3]) << 24;
}
void put_doubles(std::string& out, const double* v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    std::uint64_t bits;
    std::memcpy(&bits, v + i, 8);
    for (int b = 0; b < 8; ++b) out += static_cast<char>((bits >> (8 * b)) & 0xFF);
  }
}
std::uint32_t crc_of(const std::string& bytes, std::size_t n) {
  return static_cast<std::uint32_t>(
      crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(n)));
}
nlohmann::json nan_as_null(const std::vector<double>& v) {
  nlohmann::json out = nlohmann::json::array();
  for (double x : v) out.push_back(std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr));
  return out;
}

}  // namespace

void write_prior(const std::string& path, const Prior& prior) {
  const PriorLayout& L = prior.layout;
  const nlohmann::json header = {
      {"format", "takens prior"},
      {"signal", L.signal},
      {"units", L.units},
      {"sites", L.sites},
      {"channels", L.channels()},
      {"rate_hz", L.rate_hz},
      {"window_frames", L.window},
      {"horizon_frames", L.horizon},
      {"levels", L.levels},
      {"features", L.features()},
      {"targets", L.targets()},
      {"rank", prior.rank},
      {"normalisation", "ridge on features standardised by their training variance"},
      {"training",
       {{"groups", prior.groups},
        {"origins", prior.origins},
        {"ridge_per_horizon", prior.ridge},
        {"rank_heldout_relative_error", std::isfinite(prior.rank_relative_error)
                                            ? nlohmann::json(prior.rank_relative_error)
                                            : nlohmann::json(nullptr)},
        {"heldout_rms_per_horizon", nan_as_null(prior.heldout_rms)}}}};
  const std::string text = header.dump();
  std::string out(kMagic, sizeof kMagic);
  put_u32(out, kPriorFormatVersion);
  put_u32(out, static_cast<std::uint32_t>(text.size()));
  out += text;
  put_doubles(out, prior.feature_mean.data(), static_cast<std::size_t>(prior.feature_mean.size()));
  put_doubles(out, prior.target_mean.data(), static_cast<std::size_t>(prior.target_mean.size()));
  put_doubles(out, prior.weights.data(), static_cast<std::size_t>(prior.weights.size()));
  if (prior.rank > 0)
    put_doubles(out, prior.basis.data(), static_cast<std::size_t>(prior.basis.size()));
  put_u32(out, crc_of(out, out.size()));
  sim::OutputFile file(path);
  file.stream().write(out.data(), static_cast<std::streamsize>(out.size()));
  file.commit();
}

Prior read_prior(const std::filesystem::path& path) {
  const std::string where = path.string() + ": ";
  std::ifstream in(path, std::ios::binary);
  if (!in) throw sim::Failure(where + "cannot open (" + std::strerror(errno) + ")");
  // A prior is features x targets doubles: refuse a size no layout of this format can have
  // before reading it all (a device file, a wrong path).
  constexpr std::uintmax_t kMaxBytes = std::uintmax_t{1} << 31;
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && size > kMaxBytes) throw sim::Failure(where + "larger than any prior (2 GiB)");
  std::string bytes;
  char buf[65536];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    bytes.append(buf, static_cast<std::size_t>(in.gcount()));
    if (bytes.size() > kMaxBytes) throw sim::Failure(where + "larger than any prior (2 GiB)");
  }
  const auto* u = reinterpret_cast<const unsigned char*>(bytes.data());
  if (bytes.size() < 16 || std::memcmp(bytes.data(), kMagic, 8) != 0)
    throw sim::Failure(where + "not a Takens prior (no TAKPRIOR magic)");
  const std::uint32_t version = get_u32(u + 8);
  if (version != kPriorFormatVersion && version != 1)
    throw sim::Failure(where + "prior format version " + std::to_string(version) +
                       "; this Takens reads version " + std::to_string(kPriorFormatVersion));
  const std::size_t header_bytes = get_u32(u + 12);
  if (16 + header_bytes + 4 > bytes.size()) throw sim::Failure(where + "truncated (header)");
  const std::uint32_t stored = get_u32(u + bytes.size() - 4);
  if (crc_of(bytes, bytes.size() - 4) != stored)
    throw sim::Failure(where + "checksum mismatch: the file is corrupt or truncated");
  nlohmann::json h;
  try {
    h = nlohmann::json::parse(bytes.substr(16, header_bytes));
  } catch (const std::exception& e) {
    throw sim::Failure(where + "header is not JSON (" + e.what() + ")");
  }
  Prior p;
  try {
    p.layout.signal = h.at("signal").get<std::string>();
    p.layout.units = h.at("units").get<std::string>();
    p.layout.sites = h.at("sites").get<std::vector<std::string>>();
    p.layout.rate_hz = h.at("rate_hz").get<double>();
    p.layout.window = h.at("window_frames").get<int>();
    p.layout.horizon = h.at("horizon_frames").get<int>();
    p.layout.levels = h.at("levels").get<bool>();
    if (version >= 2) p.rank = h.at("rank").get<int>();
    const auto& t = h.at("training");
    p.groups = t.at("groups").get<std::vector<std::string>>();
    p.origins = t.at("origins").get<double>();
    p.ridge = t.at("ridge_per_horizon").get<std::vector<double>>();
    if (version >= 2 && !t.at("rank_heldout_relative_error").is_null())
      p.rank_relative_error = t.at("rank_heldout_relative_error").get<double>();
    for (const auto& v : t.at("heldout_rms_per_horizon"))
      p.heldout_rms.push_back(v.is_null() ? NAN : v.get<double>());
  } catch (const std::exception& e) {
    throw sim::Failure(where + "header lacks a field (" + e.what() + ")");
  }
  const PriorLayout& L = p.layout;
  if (L.sites.empty() || L.window < 2 || L.horizon < 1 || !(L.rate_hz > 0) ||
      L.features() > 100000 || L.targets() > 100000 || p.rank < 0 ||
      p.rank > std::min(L.features(), L.targets()))
    throw sim::Failure(where + "header sizes out of range");
  const std::size_t pf = static_cast<std::size_t>(L.features()),
                    q = static_cast<std::size_t>(L.targets()), r = static_cast<std::size_t>(p.rank),
                    cols = r > 0 ? r : q;
  const std::size_t doubles = pf + q + pf * cols + r * q;
  if (16 + header_bytes + 8 * doubles + 4 != bytes.size())
    throw sim::Failure(where + "size does not match its header (" + std::to_string(bytes.size()) +
                       " bytes)");
  const unsigned char* d = u + 16 + header_bytes;
  auto take = [&](double* out, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i, d += 8) {
      std::uint64_t bits = 0;
      for (int b = 0; b < 8; ++b) bits |= std::uint64_t(d[b]) << (8 * b);
      std::memcpy(out + i, &bits, 8);
    }
  };
  p.feature_mean.resize(static_cast<Eigen::Index>(pf));
  p.target_mean.resize(static_cast<Eigen::Index>(q));
  p.weights.resize(static_cast<Eigen::Index>(pf), static_cast<Eigen::Index>(cols));
  p.basis.resize(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(q));
  take(p.feature_mean.data(), pf);
  take(p.target_mean.data(), q);
  take(p.weights.data(), pf * cols);
  take(p.basis.data(), r * q);
  if (!p.feature_mean.allFinite() || !p.target_mean.allFinite() || !p.weights.allFinite() ||
      !p.basis.allFinite())
    throw sim::Failure(where + "holds NaN or infinite values");
  return p;
}

}  // namespace takens::app
