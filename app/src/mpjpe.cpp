// SPDX-License-Identifier: Apache-2.0
#include "takens/app/mpjpe.hpp"

#include "takens/app/eval_check.hpp"
#include "takens/app/prior.hpp"
#include "takens/sim/h36m.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <map>
#include <mutex>
#include <numeric>
#include <sstream>
#include <thread>

namespace takens::app {

using namespace mpjpe;

std::int64_t NumpyRandint::next(std::int64_t low, std::int64_t high) {
  const auto range = static_cast<std::uint32_t>(high - low - 1);  // the largest value drawn
  if (range == 0) return low;  // numpy draws no word for a single value
  std::uint32_t mask = range;
  mask |= mask >> 1;
  mask |= mask >> 2;
  mask |= mask >> 4;
  mask |= mask >> 8;
  mask |= mask >> 16;
  for (;;) {
    const std::uint32_t v = static_cast<std::uint32_t>(mt_()) & mask;
    if (v <= range) return low + v;
  }
}

std::size_t rebuild_standard_joints(const double* rows, std::size_t frames, double* out) {
  using V3 = Eigen::Vector3d;
  for (std::size_t k = 0; k < frames; ++k) {
    auto raw = [&](int j) {
      return V3(rows[(3 * j) * frames + k], rows[(3 * j + 1) * frames + k],
                rows[(3 * j + 2) * frames + k]);
    };
    std::array<V3, kJoints> p;
    p[0] = V3::Zero();  // the root subtracted: bones only
    for (int j = 1; j < kJoints; ++j) {
      const V3 bone = raw(j) - raw(kParents[j]);
      const double n = bone.norm();
      if (!std::isfinite(n)) return k;
      // A joint the data puts on its parent (a zero bone) keeps no direction: it stays on the
      // parent, as the standard skeleton's zero-length bones do.
      p[j] = p[kParents[j]] + (n > 0 ? V3(bone * (kBoneLengthsMm[j] / n)) : V3::Zero());
    }
    V3 x = p[6] - p[1];
    V3 y = p[11] - p[0];
    if (!(x.norm() > 0)) return k;
    x.normalize();
    y -= y.dot(x) * x;
    if (!(y.norm() > 0)) return k;
    y.normalize();
    const V3 z = x.cross(y);
    double* f = out + static_cast<std::size_t>(3 * kJoints) * k;
    for (int j = 0; j < kJoints; ++j) {
      f[3 * j] = x.dot(p[j]);
      f[3 * j + 1] = y.dot(p[j]);
      f[3 * j + 2] = z.dot(p[j]);
    }
  }
  return frames;
}

std::vector<MpjpeWindow> mpjpe_windows(int frames_25hz_take1, int frames_25hz_take2) {
  const std::array<int, 2> n = {frames_25hz_take1, frames_25hz_take2};
  for (int t = 0; t < 2; ++t)
    if (n[t] - kStartMargin <= kStartLow)
      throw sim::Failure("take " + std::to_string(t + 1) + " has " + std::to_string(n[t]) +
                         " frames at 25 Hz: the benchmark's windows need more than " +
                         std::to_string(kStartLow + kStartMargin));
  NumpyRandint rng(kSeed);
  std::vector<MpjpeWindow> w;
  w.reserve(2 * kWindowsPerTake);
  for (int i = 0; i < kWindowsPerTake; ++i)
    for (int t = 0; t < 2; ++t)
      w.push_back({t, static_cast<int>(rng.next(kStartLow, n[t] - kStartMargin))});
  return w;
}

namespace {

// The benchmark's actions and the file-name stems that hold them (the paper's Photo is the
// benchmark's takingphoto; some releases spell the long names out).
struct ActionName {
  const char* name;
  std::vector<std::string> stems;
};
const std::vector<ActionName>& action_names() {
  static const std::vector<ActionName> names = {
      {"directions", {"Directions"}},
      {"discussion", {"Discussion"}},
      {"eating", {"Eating"}},
      {"greeting", {"Greeting"}},
      {"phoning", {"Phoning"}},
      {"posing", {"Posing"}},
      {"purchases", {"Purchases"}},
      {"sitting", {"Sitting"}},
      {"sittingdown", {"SittingDown"}},
      {"smoking", {"Smoking"}},
      {"takingphoto", {"Photo", "TakingPhoto"}},
      {"waiting", {"Waiting"}},
      {"walking", {"Walking"}},
      {"walkingdog", {"WalkDog", "WalkingDog"}},
      {"walkingtogether", {"WalkTogether", "WalkingTogether"}}};
  return names;
}

// S5's subactions as the public loaders number them (where byte order of the names differs).
const std::map<std::string, std::array<const char*, 2>>& s5_takes() {
  static const std::map<std::string, std::array<const char*, 2>> takes = {
      {"sittingdown", {"SittingDown.h5", "SittingDown 1.h5"}},
      {"takingphoto", {"Photo.h5", "Photo 2.h5"}}};
  return takes;
}

}  // namespace

std::vector<MpjpeAction> mpjpe_actions(const std::filesystem::path& dir,
                                       std::vector<std::string>* missing) {
  const auto files = h5_files_in(dir);  // sorted: byte order of the names
  const bool s5 = dir.filename() == "S5" || dir.parent_path().filename() == "S5";
  std::vector<MpjpeAction> actions;
  if (missing) missing->clear();
  for (const auto& a : action_names()) {
    std::vector<std::filesystem::path> takes;
    for (const auto& f : files)
      for (const auto& stem : a.stems)
        if (sim::h36m_action(f) == stem) takes.push_back(f);
    if (takes.empty()) {
      if (missing) missing->push_back(a.name);
      continue;
    }
    if (takes.size() != 2) {
      std::string list;
      for (const auto& t : takes) list += (list.empty() ? "" : ", ") + t.filename().string();
      throw sim::Failure(dir.string() + ": action " + a.name + " has " +
                         std::to_string(takes.size()) + " takes (" + list +
                         "); the benchmark takes two");
    }
    MpjpeAction act{a.name, {takes[0], takes[1]}};
    if (s5) {
      auto it = s5_takes().find(a.name);
      if (it != s5_takes().end())
        for (int t = 0; t < 2; ++t) act.takes[t] = dir / it->second[t];
    }
    actions.push_back(std::move(act));
  }
  if (actions.empty())
    throw sim::Failure(dir.string() + ": none of the benchmark's actions (Walking.h5, ...) here");
  return actions;
}

int mpjpe_max_context(int rate_hz) {
  // The earliest window's last observed 25 Hz frame is kStartLow + 49.
  const int last_25hz = kStartLow + kObservedFrames - 1;
  return (rate_hz == 25 ? last_25hz : 2 * last_25hz) + 1;
}

namespace {

// A take rebuilt, frame-major (96 doubles a frame), at the files' 50 Hz.
struct Take {
  std::vector<double> joints;
  int frames_50hz = 0;
  int frames_25hz() const { return (frames_50hz + 1) / 2; }
  const double* frame(int k50) const { return joints.data() + std::size_t(3 * kJoints) * k50; }
};

Take read_take(const std::filesystem::path& file) {
  thread_local sim::RowBuffer rows;
  static const std::vector<int> all = [] {
    std::vector<int> ids(kJoints);
    std::iota(ids.begin(), ids.end(), 0);
    return ids;
  }();
  const std::size_t n = sim::read_h36m_rows(file, rows, all);
  Take t;
  t.frames_50hz = static_cast<int>(n);
  t.joints.resize(std::size_t(3 * kJoints) * n);
  const std::size_t bad = rebuild_standard_joints(rows.data(), n, t.joints.data());
  if (bad < n)
    throw sim::Failure(file.string() + ": frame " + std::to_string(bad) +
                       " cannot be rebuilt on the standard skeleton (a position not finite, or "
                       "hips or spine without a direction)");
  return t;
}

// Mean over the 32 joints of the Euclidean error of one target frame: `pred` holds the 22
// predicted joints' coordinates (66 values), `truth` the 96 of the rebuilt frame.
double frame_mpjpe(const double* pred, const double* truth) {
  std::array<double, 3 * kJoints> full;
  std::copy(truth, truth + 3 * kJoints, full.begin());
  for (std::size_t i = 0; i < kPredicted.size(); ++i)
    for (int c = 0; c < 3; ++c) full[3 * kPredicted[i] + c] = pred[3 * i + c];
  for (std::size_t i = 0; i < kCopies.size(); ++i)
    for (int c = 0; c < 3; ++c) full[3 * kCopies[i] + c] = full[3 * kCopySources[i] + c];
  double sum = 0;
  for (int j = 0; j < kJoints; ++j) {
    const double dx = full[3 * j] - truth[3 * j], dy = full[3 * j + 1] - truth[3 * j + 1],
                 dz = full[3 * j + 2] - truth[3 * j + 2];
    sum += std::sqrt(dx * dx + dy * dy + dz * dz);
  }
  return sum / kJoints;
}

double median_of(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  if (v.size() % 2) return *mid;
  return 0.5 * (*mid + *std::max_element(v.begin(), mid));
}

}  // namespace

PriorLayout mpjpe_prior_layout(double rate_hz, int window, int horizon, bool levels) {
  PriorLayout l;
  l.signal = "position";
  l.units = "mm";
  for (int j : kPredicted) l.sites.push_back("joint" + std::to_string(j));
  l.rate_hz = rate_hz;
  l.window = window;
  l.horizon = horizon;
  l.levels = levels;
  return l;
}

PriorStats mpjpe_prior_stats(const std::filesystem::path& dir, const PriorLayout& layout) {
  const std::string why = mpjpe_prior_layout(layout.rate_hz, 2, 1, false).mismatch(layout);
  if (!why.empty() || (layout.rate_hz != 25 && layout.rate_hz != 50))
    throw sim::Failure("not a layout of the benchmark's prior: " +
                       (why.empty() ? std::string("rate 25 or 50 Hz") : why));
  PriorStats stats(layout, dir.filename().string());
  const int step = static_cast<int>(std::lround(kFileRateHz / layout.rate_hz));
  for (const auto& action : mpjpe_actions(dir)) {
    for (const auto& file : action.takes) {
      const Take t = read_take(file);
      Eigen::MatrixXd x(3 * Eigen::Index(kPredicted.size()), t.frames_50hz);
      for (int k = 0; k < t.frames_50hz; ++k)
        for (std::size_t j = 0; j < kPredicted.size(); ++j)
          for (int c = 0; c < 3; ++c)
            x(Eigen::Index(3 * j + c), k) = t.frame(k)[3 * kPredicted[j] + c];
      stats.add(x, step);
    }
  }
  return stats;
}

std::vector<MpjpeRow> evaluate_mpjpe(const std::vector<MpjpeAction>& actions,
                                     const MpjpeSettings& o) {
  if (o.rate_hz != 25 && o.rate_hz != 50)
    throw sim::Failure("rate " + std::to_string(o.rate_hz) +
                       " Hz: the benchmark's frames are "
                       "at 50 Hz (the files) or 25 Hz (the trained models')");
  if (o.methods.empty()) throw sim::Failure("no method given");
  if (o.threads < 0 || o.threads > kMaxEvalThreads)
    throw sim::Failure("threads " + std::to_string(o.threads) + ": 0 (every core) to " +
                       std::to_string(kMaxEvalThreads));
  const int max_context = mpjpe_max_context(o.rate_hz);
  if (o.context < 3 || o.context > max_context)
    throw sim::Failure("context " + std::to_string(o.context) + " frames at " +
                       std::to_string(o.rate_hz) + " Hz: 3 to " + std::to_string(max_context) +
                       " (the earliest windows end " + std::to_string(max_context) +
                       " frames into their take)");
  int prior_step = 1;
  for (Method m : o.methods) {
    if (m != Method::kPrior) continue;
    if (!o.prior)
      throw sim::Failure("method prior needs a prior (takens train --protocol h36m-mpjpe)");
    const PriorLayout stream = mpjpe_prior_layout(o.rate_hz, 2, 1, false);
    const std::string why = o.prior->layout.mismatch(stream);
    if (!why.empty()) throw sim::Failure("the prior does not fit the benchmark: " + why);
    prior_step = static_cast<int>(std::lround(o.rate_hz / o.prior->layout.rate_hz));
    if ((o.prior->layout.window - 1) * prior_step + 1 > o.context)
      throw sim::Failure("the prior reads " + std::to_string(o.prior->layout.window) +
                         " frames at " + std::to_string(o.prior->layout.rate_hz) +
                         " Hz, more than the context of " + std::to_string(o.context) + " frames");
    if (o.prior->layout.horizon * prior_step < kTargetCount * o.rate_hz / 25)
      throw sim::Failure("the prior forecasts " + std::to_string(o.prior->layout.horizon) +
                         " frames, short of the benchmark's 1 s");
  }
  for (Method m : o.methods)
    if (m == Method::kDmdd || m == Method::kRobust || m == Method::kAdaptive)
      if (o.delays < 1 || delay_columns(o.context, o.delays) < 3)
        throw sim::Failure(std::to_string(o.delays) + " delays do not fit a context of " +
                           std::to_string(o.context) + " frames (1 to " +
                           std::to_string(o.context - 3) + ")");

  // Read and rebuild every take (two per action) first: the windows then run independently.
  std::vector<std::array<Take, 2>> takes(actions.size());
  struct Job {
    std::size_t action;
    MpjpeWindow window;
  };
  std::vector<Job> jobs;
  for (std::size_t a = 0; a < actions.size(); ++a) {
    for (int t = 0; t < 2; ++t) {
      if (o.on_file) o.on_file(actions[a].takes[t]);
      takes[a][t] = read_take(actions[a].takes[t]);
    }
    try {
      for (const MpjpeWindow& w :
           mpjpe_windows(takes[a][0].frames_25hz(), takes[a][1].frames_25hz()))
        jobs.push_back({a, w});
    } catch (const sim::Failure& e) {
      throw sim::Failure(actions[a].name + ": " + e.what());
    }
  }

  const int step = o.rate_hz == 25 ? 2 : 1;    // 50 Hz file frames per method frame
  const int hmax = kTargetCount * (2 / step);  // method frames up to the last target
  const std::size_t n_methods = o.methods.size();
  // errors[job][method][horizon] and the zero-velocity error of each job and horizon.
  std::vector<double> errors(jobs.size() * n_methods * kHorizonsMs.size());
  std::vector<double> zero(jobs.size() * kHorizonsMs.size());
  std::vector<unsigned char> failed(jobs.size() * n_methods, 0);
  WindowMethod wm;
  wm.delays = o.delays;
  wm.dmd = o.dmd;
  wm.solver = o.solver;
  wm.signal = Signal::kPosition;
  wm.prior = o.prior;
  wm.prior_step = prior_step;

  std::atomic<std::size_t> next{0}, done{0};
  std::mutex progress_mutex;
  auto worker = [&] {
    Eigen::MatrixXd input(3 * kPredicted.size(), o.context), pred;
    for (;;) {
      const std::size_t i = next.fetch_add(1);
      if (i >= jobs.size()) return;
      const Job& job = jobs[i];
      const Take& take = takes[job.action][job.window.take];
      const int last_50hz = 2 * (job.window.start + kObservedFrames - 1);
      for (int c = 0; c < o.context; ++c) {
        const double* f = take.frame(last_50hz - (o.context - 1 - c) * step);
        for (std::size_t j = 0; j < kPredicted.size(); ++j)
          for (int k = 0; k < 3; ++k) input(Eigen::Index(3 * j + k), c) = f[3 * kPredicted[j] + k];
      }
      for (std::size_t h = 0; h < kHorizonsMs.size(); ++h) {
        const double* truth = take.frame(last_50hz + 2 * kTargetFrames[h]);
        zero[i * kHorizonsMs.size() + h] = frame_mpjpe(input.col(o.context - 1).data(), truth);
      }
      for (std::size_t m = 0; m < n_methods; ++m) {
        WindowMethod mine = wm;
        mine.method = o.methods[m];
        if (!forecast_window(input, hmax, mine, pred)) failed[i * n_methods + m] = 1;
        for (std::size_t h = 0; h < kHorizonsMs.size(); ++h) {
          const int col = kTargetFrames[h] * (2 / step) - 1;  // method frames ahead, 0-based
          const double* truth = take.frame(last_50hz + 2 * kTargetFrames[h]);
          errors[(i * n_methods + m) * kHorizonsMs.size() + h] =
              frame_mpjpe(pred.col(col).data(), truth);
        }
      }
      const std::size_t d = done.fetch_add(1) + 1;
      if (o.progress && (d % 64 == 0 || d == jobs.size())) {
        std::lock_guard lock(progress_mutex);
        o.progress(d, jobs.size());
      }
    }
  };
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const unsigned n_threads = o.threads > 0 ? unsigned(o.threads) : hw;
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < n_threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();

  std::vector<MpjpeRow> rows;
  for (std::size_t m = 0; m < n_methods; ++m) {
    MpjpeRow average{to_string(o.methods[m]), "average"};
    for (std::size_t a = 0; a < actions.size(); ++a) {
      MpjpeRow r{to_string(o.methods[m]), actions[a].name};
      std::array<std::vector<double>, 8> per_h;
      for (std::size_t i = 0; i < jobs.size(); ++i) {
        if (jobs[i].action != a) continue;
        ++r.windows;
        r.failed += failed[i * n_methods + m];
        for (std::size_t h = 0; h < kHorizonsMs.size(); ++h) {
          const double e = errors[(i * n_methods + m) * kHorizonsMs.size() + h];
          per_h[h].push_back(e);
          r.mean_mm[h] += e;
          r.worse_than_zero[h] += e > zero[i * kHorizonsMs.size() + h] ? 1.0 : 0.0;
        }
      }
      for (std::size_t h = 0; h < kHorizonsMs.size(); ++h) {
        r.mean_mm[h] /= double(r.windows);
        r.worse_than_zero[h] /= double(r.windows);
        r.median_mm[h] = median_of(per_h[h]);
        average.mean_mm[h] += r.mean_mm[h] / double(actions.size());
        average.median_mm[h] += r.median_mm[h] / double(actions.size());
        average.worse_than_zero[h] += r.worse_than_zero[h] / double(actions.size());
      }
      average.windows += r.windows;
      average.failed += r.failed;
      rows.push_back(std::move(r));
    }
    rows.push_back(std::move(average));
  }
  return rows;
}

// --- published results -----------------------------------------------------------------------

extern const char* const kPublishedMpjpeCsv;  // data/published/h36m-mpjpe.csv (published_mpjpe.cpp)

namespace {
// One RFC 4180 line: fields, with double-quoted ones unquoted.
std::vector<std::string> csv_fields(const std::string& line) {
  std::vector<std::string> out(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char ch = line[i];
    if (quoted) {
      if (ch == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        out.back() += '"';
        ++i;
      } else if (ch == '"') {
        quoted = false;
      } else {
        out.back() += ch;
      }
    } else if (ch == '"') {
      quoted = true;
    } else if (ch == ',') {
      out.emplace_back();
    } else if (ch != '\r') {
      out.back() += ch;
    }
  }
  return out;
}
}  // namespace

const std::vector<PublishedMpjpe>& published_mpjpe() {
  static const std::vector<PublishedMpjpe> rows = [] {
    std::vector<PublishedMpjpe> out;
    std::istringstream in(kPublishedMpjpeCsv);
    std::string line;
    std::getline(in, line);  // header: model,source,mpjpe_80ms,...
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      const auto f = csv_fields(line);
      PublishedMpjpe p{f.at(0), f.at(1)};
      for (std::size_t h = 0; h < kHorizonsMs.size(); ++h)
        p.mean_mm[h] = 2 + h < f.size() && !f[2 + h].empty()
                           ? std::stod(f[2 + h])
                           : std::numeric_limits<double>::quiet_NaN();
      out.push_back(std::move(p));
    }
    return out;
  }();
  return rows;
}

}  // namespace takens::app
