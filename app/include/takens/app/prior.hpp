// SPDX-License-Identifier: Apache-2.0
// Training a prior (lib's takens/prior.hpp) from recordings, and its file.
//
// Training is a sum: each group of recordings (a subject's folder, or a file) gives its
// sufficient statistics (origin count, feature and target sums, the feature Gram and the
// feature-target cross products, the targets' squares), statistics merge by adding, and the
// prior is fitted once from the merged sums. So files can be read on many cores or machines
// (the Python module exposes the per-file statistics and the merge) and the result does not
// depend on how they were split.
//
// The fit is ridge regression on standardised features (each feature's penalty relative to its
// variance: the prior does not depend on units or on a channel's scale). Its strength is chosen
// per horizon by leave-one-group-out: every group in turn is scored by the prior fitted on the
// others (from the sums alone: the total minus that group), over a grid of strengths; with one
// group there is nothing to leave out and kDefaultRidge is taken. Groups are people where the
// caller can say so: the prior must serve people it has not seen, and a group left out is such
// a person.
//
// Cost: statistics O(origins features^2 + origins features targets) in blocked products;
// fitting O(groups features^3 + features^2 targets) (one eigendecomposition per group).
#pragma once

#include "takens/prior.hpp"
#include "takens/sim/motion.hpp"

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace takens::app {

// What a prior was trained on: it serves streams of the same layout only.
struct PriorLayout {
  std::string signal;              // "acceleration" (logs) or "position" (Human3.6M joints)
  std::string units;               // "m/s^2", "mm"
  std::vector<std::string> sites;  // 3 channels per site, in this order
  double rate_hz = 0;
  int window = 0;   // frames (at rate_hz) a feature vector reads
  int horizon = 0;  // frames ahead
  bool levels = false;
  int channels() const { return 3 * static_cast<int>(sites.size()); }
  int features() const { return channels() * ((levels ? 1 : 0) + window - 1); }
  int targets() const { return channels() * horizon; }
  // Empty when `other` can be served by a prior of this layout; else what differs, in words.
  std::string mismatch(const PriorLayout& stream) const;
};

// Seconds of context and of forecast a prior reads and gives unless told otherwise.
inline constexpr double kDefaultPriorHorizonS = 1.0;
// Accelerations: half a second, a step of a walk, so the window holds the other foot's last
// swing (the leave-one-subject-out comparison of windows is in docs/results.md); positions:
// the benchmark's 0.4 s.
inline constexpr double kDefaultPriorWindowS = 0.5;
inline constexpr double kDefaultMpjpePriorWindowS = 0.4;
// The ridge strength (relative to each feature's variance, per origin) when no group can be left
// out, and the grid leave-one-group-out chooses from.
inline constexpr double kDefaultRidge = 1e-2;
inline constexpr std::array<double, 9> kRidgeGrid = {1e-6, 1e-5, 1e-4, 1e-3, 1e-2,
                                                     1e-1, 1,    10,   100};

struct PriorStats {
  PriorLayout layout;
  std::string group;  // which group these origins belong to
  double origins = 0;
  Eigen::VectorXd feature_sum, target_sum, target_squares;  // target_squares: per target
  Eigen::MatrixXd feature_gram, cross;                      // features^2, features x targets

  explicit PriorStats(PriorLayout l = {}, std::string g = {});
  // Adds every origin of `frames` (channels x frames, oldest first; NaN marks a dropped sample)
  // whose window and horizon hold no NaN; `step` > 1 reads every step-th frame (a 25 Hz prior
  // from 50 Hz frames), from each of the `step` phases. Returns the origins added.
  std::size_t add(const Eigen::MatrixXd& frames, int step = 1);
  // Adds another group's sums (same layout: else Failure naming what differs).
  void merge(const PriorStats& other);
};

struct Prior {
  PriorLayout layout;
  Eigen::VectorXd feature_mean, target_mean;
  // features x targets, or with a rank r > 0 features x r and `basis` r x targets.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> weights, basis;
  int rank = 0;
  double rank_relative_error = NAN;  // the worst held-out group's error there / at full rank
  std::vector<double> ridge;         // per horizon, relative to feature variance
  std::vector<double> heldout_rms;   // per horizon: leave-one-group-out RMS error (NaN: none)
  std::vector<std::string> groups;   // what it was trained on
  double origins = 0;
  PriorView<double> view() const;
  Eigen::MatrixXd full_weights() const;  // features x targets, the factors multiplied out
};

// A prior's layout for accelerometer logs with these sites and rate: window and horizon given
// in seconds, rounded to frames.
PriorLayout log_prior_layout(const std::vector<std::string>& sites, double rate_hz, double window_s,
                             double horizon_s);
// Adds every origin of the log at `path` to `stats`: its sites and rate must be the layout's
// (else Failure naming the log and what differs); a time step over 1.5 frames is a gap, as a
// dropped sample is, and no origin spans one. Returns the origins added.
std::size_t add_log(PriorStats& stats, const std::string& path);

// The groups of `inputs` for training on logs: a folder is one group (one person: its *.csv
// logs, sorted), a file its own. Throws Failure for a folder without logs.
std::vector<std::vector<std::string>> log_groups(const std::vector<std::string>& inputs);

// One group's statistics: each log's on its own (add_log), merged in the order given, the same
// sums a cluster that makes each file's statistics and merges them in that order gets.
PriorStats group_stats(const PriorLayout& layout, const std::string& group,
                       const std::vector<std::string>& logs);

// Fits the prior from the groups' statistics (at least one origin in all). `progress`, when
// set, is called with steps done and total. `max_rank` > 0 caps the weights' rank (a device's
// budget: a forecast costs rank (features + targets) multiply-adds, its arrays as many values):
// the rank is then chosen among those up to the cap, the cap itself included, by the same
// held-out rule, and full rank is not a candidate unless it is within the cap.
Prior fit_prior(const std::vector<PriorStats>& groups,
                const std::function<void(int done, int total)>& progress = {}, int max_rank = 0);

// The file (docs/prior-format.md): magic, version, a JSON header (layout, training summary),
// the arrays as little-endian float64, a CRC-32 of everything before it. read_prior() throws
// Failure naming the file for a wrong magic or version, a truncated or corrupt file, a checksum
// that does not match, or non-finite values.
inline constexpr std::uint32_t kPriorFormatVersion = 2;  // reads 1 (no rank) too
void write_prior(const std::string& path, const Prior& prior);
Prior read_prior(const std::filesystem::path& path);

}  // namespace takens::app
