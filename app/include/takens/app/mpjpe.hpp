// SPDX-License-Identifier: Apache-2.0
// The field's short-term benchmark: mean per-joint position error (MPJPE, mm) on Human3.6M at
// 80 ... 1000 ms, as the trained motion predictors report it (docs/protocol.md, "Human3.6M
// MPJPE"): the 32 joints rebuilt on the standard skeleton, root-relative and each frame in its
// own root frame; 256 windows per action from numpy's seeded generator at 25 Hz; the 22
// predicted joints scored with the copy rules over all 32.
//
// Cost: each take read once (all 96 rows, one HDF5 read) and rebuilt in O(frames); then one
// forecast per window and method (the methods' own cost, see eval.hpp), windows on `threads`
// threads. Memory: the subject's rebuilt takes (96 doubles a frame at 50 Hz: ~70 MB for S5) and
// 8 errors per window and method.
#pragma once

#include "takens/app/eval.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <vector>

namespace takens::app {

namespace mpjpe {
inline constexpr int kJoints = 32;
// Martinez et al.'s skeleton (`forward_kinematics._some_variables`): each joint's parent (-1 for
// the root) and the length of the bone from its parent, mm (the offsets' norms).
inline constexpr std::array<int, kJoints> kParents = {-1, 0,  1,  2,  3,  4,  0,  6,  7,  8,  9,
                                                      0,  11, 12, 13, 14, 12, 16, 17, 18, 19, 20,
                                                      19, 22, 12, 24, 25, 26, 27, 28, 27, 30};
inline constexpr std::array<double, kJoints> kBoneLengthsMm = {
    0,          132.948591, 442.894612, 454.206447, 162.767078, 74.999437,  132.948826, 442.894413,
    454.206590, 162.767426, 74.999948,  0.1,        233.383263, 257.077681, 121.134938, 115.002227,
    257.077681, 151.034226, 278.882773, 251.733451, 0,          99.999627,  100.000188, 0,
    257.077681, 151.031437, 278.892924, 251.728680, 0,          99.999888,  137.499922, 0};
// The 22 joints a model predicts (all but the 4 taken from the truth and the 6 copies).
inline constexpr std::array<int, 22> kPredicted = {2,  3,  4,  5,  7,  8,  9,  10, 12, 13, 14,
                                                   15, 17, 18, 19, 21, 22, 25, 26, 27, 29, 30};
inline constexpr std::array<int, 4> kFromTruth = {0, 1, 6, 11};
inline constexpr std::array<int, 6> kCopies = {16, 20, 23, 24, 28, 31};
inline constexpr std::array<int, 6> kCopySources = {13, 19, 22, 13, 27, 30};
// Horizons (ms) and the target frames (1-based, 25 Hz) that score them.
inline constexpr std::array<int, 8> kHorizonsMs = {80, 160, 320, 400, 560, 720, 880, 1000};
inline constexpr std::array<int, 8> kTargetFrames = {2, 4, 8, 10, 14, 18, 22, 25};
inline constexpr int kObservedFrames = 50;  // 25 Hz frames of a window up to its last observed
inline constexpr int kTargetCount = 25;     // 25 Hz frames after it (1 s)
inline constexpr int kWindowsPerTake = 128;
inline constexpr std::uint32_t kSeed = 1234567890;
inline constexpr int kFileRateHz = 50;
// Frames of the 25 Hz take a window keeps after its first target (randint's upper bound).
inline constexpr int kStartLow = 16, kStartMargin = 150;
}  // namespace mpjpe

// numpy.random.RandomState(seed).randint(low, high) for 0 < high - low < 2^32: MT19937 words,
// masked to the next power of two above high - low - 1, rejected at or above high - low.
class NumpyRandint {
 public:
  explicit NumpyRandint(std::uint32_t seed) : mt_(seed) {}
  std::int64_t next(std::int64_t low, std::int64_t high);

 private:
  std::mt19937 mt_;
};

// Rebuilds one take: `rows` as read (row-major 96 x frames: joint j's x, y, z in rows 3j..3j+2,
// mm, world frame) into `out` (frame-major: frame k's 96 values at out + 96 k) on the standard
// skeleton (each bone's direction kept, the standard length taken, from the root down), minus
// the root, each frame rotated into its own root frame (x: hip line 1 -> 6; y: root -> joint 11
// orthogonalised; z = x cross y). Returns the first frame that cannot be rebuilt (non-finite,
// or hips / spine without a direction), or `frames` when all are.
std::size_t rebuild_standard_joints(const double* rows, std::size_t frames, double* out);

// One window of the protocol: which of the action's two takes, and its 25 Hz start (the last
// observed 25 Hz frame is start + 49, the targets start + 50 ... start + 74).
struct MpjpeWindow {
  int take = 0;
  int start = 0;
};
// The 256 windows of an action whose takes have these 25 Hz frame counts, in the generator's
// order (take 1, take 2, alternating). Throws sim::Failure when a take is too short for it.
std::vector<MpjpeWindow> mpjpe_windows(int frames_25hz_take1, int frames_25hz_take2);

// An action of a subject's folder and its two takes (subaction 1, then 2).
struct MpjpeAction {
  std::string name;  // the benchmark's name: walking, ..., takingphoto, walkingdog, ...
  std::array<std::filesystem::path, 2> takes;
};
// The actions found in `dir`, sorted by name. S5 (a folder named S5) takes the public loaders'
// file mapping; any other subject the two files of an action in byte order of their names.
// `missing` receives the benchmark's actions absent from the folder. Throws sim::Failure for a
// missing folder, none of the actions, or an action with other than two takes.
std::vector<MpjpeAction> mpjpe_actions(const std::filesystem::path& dir,
                                       std::vector<std::string>* missing = nullptr);

struct Prior;
struct PriorLayout;
struct PriorStats;

// The layout of a prior for this benchmark: positions (mm) of the 22 predicted joints
// ("joint2", ...), rebuilt as the benchmark rebuilds them, at `rate_hz` (25 or 50).
PriorLayout mpjpe_prior_layout(double rate_hz, int window, int horizon, bool levels);
// The statistics of every take of the benchmark's actions in `dir` (a subject), all origins of
// both 25 Hz phases (at 25 Hz) or of the 50 Hz frames. Throws sim::Failure as evaluate_mpjpe.
PriorStats mpjpe_prior_stats(const std::filesystem::path& dir, const PriorLayout& layout);

struct MpjpeSettings {
  std::vector<Method> methods{Method::kDmdd};
  int rate_hz = 50;  // the frames the methods see: the files' 50 Hz, or the models' 25 Hz
  int context = defaults::kContext;  // frames at rate_hz
  int delays = defaults::kDelays;
  DmdSettings<double> dmd;
  Solver solver = Solver::kAutomatic;
  int threads = 0;               // 0: every hardware thread
  const Prior* prior = nullptr;  // for Method::kPrior
  // Called now and then (serialised) with windows done and total.
  std::function<void(std::size_t done, std::size_t total)> progress;
  // Called before each take is read, from the calling thread.
  std::function<void(const std::filesystem::path& take)> on_file;
};

// One method on one action (or action "average": the mean over actions of every column).
struct MpjpeRow {
  std::string method, action;
  std::size_t windows = 0;
  std::size_t failed = 0;  // windows whose model failed or was not finite: scored as holding
  std::array<double, 8> mean_mm{}, median_mm{};
  std::array<double, 8> worse_than_zero{};  // share of windows above zero-velocity's error
};

// The largest context (frames at rate_hz) whose every window lies inside its take.
int mpjpe_max_context(int rate_hz);

// Runs the protocol: per method (in the order given), a row per action then the average.
// Throws sim::Failure for unreadable takes and settings that cannot work (a context reaching
// before a take's first frame, delays that do not fit it, a rate other than 25 or 50).
std::vector<MpjpeRow> evaluate_mpjpe(const std::vector<MpjpeAction>& actions,
                                     const MpjpeSettings& settings);

// Published results to stand beside (data/published/h36m-mpjpe.csv, compiled in): averages in
// mm, NaN where a paper gives none.
struct PublishedMpjpe {
  std::string model, source;
  std::array<double, 8> mean_mm{};
};
const std::vector<PublishedMpjpe>& published_mpjpe();

}  // namespace takens::app
