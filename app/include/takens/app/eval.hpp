// SPDX-License-Identifier: Apache-2.0
// The paper's evaluation protocol (docs/protocol.md) over a set of Human3.6M takes.
//
// Each take is cut into consecutive, non-overlapping chunks of context + 50 frames from frame
// 0 (a last partial chunk is dropped). The first `context` frames are the model's input; the
// next h frames are the truth for horizon h. The error of a chunk at horizon h is the mean of
// squared differences over all target observables and all h predicted frames (eq. 7), and an
// action's error the mean over its chunks, every take of the action pooled. Windows are
// independent and run on `threads` threads, which start on the first take's windows while the
// next takes are read. Cost: one DMDd fit per chunk (see dmd.hpp); each take read once, with
// one HDF5 read, into one of four buffers reused in turn (memory: four takes, not the folder).
#pragma once

#include "takens/batch/dmd.hpp"
#include "takens/defaults.hpp"
#include "takens/sim/motion.hpp"

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace takens::app {

// robust: the robust DMDd (robust_dmdd.hpp, batch; replay and anticipate stream it).
// adaptive: the default of replay and anticipate (adaptive_dmdd.hpp, batch): the robust DMDd
// with the range clip (accelerations only) and the stillness weight, from the context alone.
// prior: a trained prior (prior.hpp) with the gate that decides, window by window, how far to
// trust it against the adaptive DMDd and holding.
enum class Method { kDmdd, kZero, kCv, kRobust, kAdaptive, kPrior };
struct Prior;
enum class Metric { kMse, kPskl };
enum class Signal { kPosition, kAcceleration };
// How a window's DMDd is computed: the explicit delay matrix's SVD (fit_dmd, the reference),
// the method of snapshots (fit_dmd_snapshots: the same model from the small Gram matrix of the
// columns, far cheaper), or automatic: snapshots, redone with the SVD when the kept singular values
// span more than kSnapshotsMaxCondition (there the Gram's squared condition number leaves too few
// digits).
enum class Solver { kAutomatic, kSvd, kSnapshots };
inline constexpr double kSnapshotsMaxCondition = 1e6;

Method parse_method(
    const std::string& name);  // "dmdd", "zero", "cv", "robust", "adaptive", "prior"
Metric parse_metric(const std::string& name);  // "mse", "pskl"
Signal parse_signal(const std::string& name);  // "position", "acceleration"
Solver parse_solver(const std::string& name);  // "auto", "svd", "snapshots"
const char* to_string(Method m);

struct EvalSettings {
  int context = defaults::kContext;      // frames the model sees
  int delays = defaults::kDelays;        // d
  std::vector<int> horizons{5, 10, 20};  // frames (50 Hz: 0.1, 0.2, 0.4 s)
  int chunk_extra = 50;                  // chunk = context + chunk_extra frames
  Method method = Method::kDmdd;
  Metric metric = Metric::kMse;
  Signal signal = Signal::kPosition;  // acceleration: second time difference per frame^2
  std::vector<std::string> sites = sim::site_names(sim::SiteSet::kM17);  // what the model sees
  std::vector<std::string> targets;  // what is scored; empty: the same as `sites`
  bool reconstruct = false;          // Table 3: reconstruction error of the context instead
  DmdSettings<double> dmd;
  Solver solver = Solver::kAutomatic;  // forecasts; reconstructions always use the SVD
  int threads = 0;                     // 0: every hardware thread
  // Called now and then from a worker thread (serialised) with windows done and total.
  std::function<void(std::size_t done, std::size_t total)> progress;
  // Called before each take is read, from the calling thread (workers may be running windows).
  std::function<void(const std::filesystem::path& take)> on_file;
  // When set: wall time from the workers' start to the last window done (the files are read
  // while the first windows run).
  double* loop_seconds = nullptr;
};

struct ActionResult {
  std::string action;
  std::size_t windows = 0;
  std::vector<double> errors;   // one per horizon (reconstruct: one value)
  std::size_t failed_fits = 0;  // windows whose DMDd fit failed (forecast held the last frame)
  // Forecasts, per horizon: the largest ratio over the action's windows of the window's error to
  // zero-order hold's on the same window (windows where holding is exact are left out).
  std::vector<double> worst_vs_zero;
};

// What a window's forecast needs: the method and the settings of the DMDd family.
struct WindowMethod {
  Method method = Method::kDmdd;
  int delays = defaults::kDelays;
  Signal signal = Signal::kPosition;
  DmdSettings<double> dmd;
  Solver solver = Solver::kAutomatic;
  const Prior* prior = nullptr;  // kPrior: the prior, trained at the input's rate / prior_step
  int prior_step = 1;
};
WindowMethod window_method(const EvalSettings& options);

// The `hmax` frames after `input` (channels x context frames, oldest first) by one method, into
// `pred` (channels x hmax). False when the model was unusable or its forecast not finite: `pred`
// then holds the last frame (zero-order hold), so a failed window is scored as holding, never as
// NaN. Thread-safe (the paper's DMDd keeps its buffers per thread).
bool forecast_window(const Eigen::Ref<const Eigen::MatrixXd>& input, int hmax,
                     const WindowMethod& method, Eigen::MatrixXd& pred);

// Runs the protocol over `files` (Human3.6M takes). Results are sorted by action name.
// Throws sim::Failure for an unreadable file or options that cannot work (delays >= context - 2,
// a chunk longer than every take, an unknown site).
std::vector<ActionResult> evaluate(const std::vector<std::filesystem::path>& files,
                                   const EvalSettings& options);

// The *.h5 files of a folder, sorted; throws sim::Failure when it is missing or holds none.
std::vector<std::filesystem::path> h5_files_in(const std::filesystem::path& dir);

// Power-spectrum KL divergence (Hernandez, Gall, Moreno-Noguer, ICCV 2019) between a set of
// ground-truth and predicted sequences: see eval.cpp for the exact definition used.
class PowerSpectrumKl {
 public:
  PowerSpectrumKl(int channels, int length);
  void add(const Eigen::MatrixXd& truth, const Eigen::MatrixXd& predicted);  // channels x length
  double value() const;  // mean over channels of the symmetric KL of the mean spectra

 private:
  int channels_, length_;
  Eigen::MatrixXd truth_power_, predicted_power_;  // channels x bins, summed over sequences
};

}  // namespace takens::app
