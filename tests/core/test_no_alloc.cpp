// SPDX-License-Identifier: Apache-2.0
// Proof that the streaming anticipators (the paper's and the robust one) never allocate after
// construction, and that the batch DmdOperator does not once its buffers have a window's size.
//
// A counting replacement of every global operator new (and, outside sanitizer builds, of C's
// malloc/calloc/realloc through glibc's __libc_* entry points) counts allocations while
// armed; Eigen's EIGEN_RUNTIME_NO_MALLOC check (defined for this binary in CMake) is switched
// off too, so a future Eigen use inside the core would assert. Each test constructs the
// anticipator first, arms the counter, runs 10,000 frames of push (which refits) and
// forecast(20) over inputs that take every path (companion, clamped roots, truncated,
// rank zero, rejected frames, guarded forecasts), disarms and expects zero allocations.
#include <Eigen/Core>

#include "takens/batch/dmd_operator.hpp"
#include "takens/stream/adaptive_anticipator.hpp"
#include "takens/stream/anticipator.hpp"
#include "takens/stream/robust_anticipator.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <new>
#include <random>

namespace {
std::atomic<bool> g_armed{false};
std::atomic<long> g_allocations{0};
void note() {
  if (g_armed.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
}
}  // namespace

#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__) && !defined(TAKENS_NO_MALLOC_HOOK)
// C allocations too (glibc lets the program interpose malloc; the real one stays reachable).
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* malloc(std::size_t n) {
  note();
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  note();
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  note();
  return __libc_realloc(p, n);
}
}
#define TAKENS_TEST_MALLOC_HOOKED 1
namespace {
void* raw_alloc(std::size_t n) {
  return __libc_malloc(n);
}  // counted once, by operator new
}  // namespace
#else
namespace {
void* raw_alloc(std::size_t n) {
  return std::malloc(n);
}
}  // namespace
#endif

// Replacement operators forward new to malloc and delete to free by design.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

void* operator new(std::size_t n) {
  note();
  if (void* p = raw_alloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  note();
  if (void* p = raw_alloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  note();
  return raw_alloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  note();
  return raw_alloc(n ? n : 1);
}
void* operator new(std::size_t n, std::align_val_t a) {
  note();
  const std::size_t al = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) {
  return operator new(n, a);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}

namespace {

struct Armed {
  Armed() {
    g_allocations = 0;
    Eigen::internal::set_is_malloc_allowed(false);
    g_armed = true;
  }
  ~Armed() {
    g_armed = false;
    Eigen::internal::set_is_malloc_allowed(true);
  }
};

// The counter is live: an allocation while armed is seen (so the tests below can fail).
TEST(NoAlloc, CounterSeesOperatorNew) {
  long seen = 0;
  {
    Armed armed;
    auto* p = new int(3);
    seen = g_allocations;
    delete p;
  }
  EXPECT_EQ(seen, 1);
}

#ifdef TAKENS_TEST_MALLOC_HOOKED
TEST(NoAlloc, CounterSeesMalloc) {
  long seen = 0;
  {
    Armed armed;
    void* volatile p = std::malloc(64);
    seen = g_allocations;
    std::free(p);
  }
  EXPECT_EQ(seen, 1);
}
#endif

// Motion-like input: offsets of ~1000, a few tones per channel, slow drift, small noise;
// frames 3000..3999 constant (truncated form), 5000..5499 zero (rank zero), every 997th frame
// NaN (rejected), frames 7000..7199 a growing oscillation (clamped roots, guarded forecasts).
template <typename Scalar>
void make_frame(int k, int m, std::mt19937& rng, Scalar* out) {
  std::normal_distribution<double> noise(0.0, 0.05);
  for (int ch = 0; ch < m; ++ch) {
    double v = 1000.0 * std::cos(0.7 * ch) + 80.0 * std::sin(0.09 * k + 0.4 * ch) +
               25.0 * std::sin(0.23 * k + 1.1 * ch) + 0.02 * k + noise(rng);
    if (k >= 3000 && k < 4000) v = 250.0 + ch;
    if (k >= 5000 && k < 5500) v = 0.0;
    if (k >= 7000 && k < 7200) v = std::exp(0.03 * (k - 7000)) * std::sin(0.3 * k + ch);
    out[ch] = static_cast<Scalar>(v);
  }
  if (k % 997 == 5) out[k % m] = std::numeric_limits<Scalar>::quiet_NaN();
}

// Constructs `Core`, then runs 10,000 frames of push + forecast(20) armed; `paths(stats)` checks
// that the input took the core's paths.
template <typename Core, typename Paths>
void run_10000_frames_with(int m, int targets, int refit_period, Paths paths) {
  using Scalar = typename Core::scalar_type;
  typename Core::Settings cfg;
  cfg.channels = m;
  cfg.context = 100;
  cfg.delays = 80;
  cfg.target_count = targets;
  for (int t = 0; t < targets; ++t) cfg.targets[static_cast<std::size_t>(t)] = (t * 7) % m;
  cfg.refit_period = refit_period;
  cfg.runaway_factor = Scalar(20);
  auto core = std::make_unique<Core>();  // constructed (and allocated) before arming
  ASSERT_EQ(core->configure(cfg), takens::Status::kOk);
  std::mt19937 rng(42);
  std::array<Scalar, Core::max_channels> frame{};
  std::array<Scalar, Core::max_targets * 20> out{};
  int bad = 0;
  std::uint64_t refused = 0, bad_calls = 0;  // pushes refused (NaN/inf), calls with bad arguments
  {
    Armed armed;
    for (int k = 0; k < 10000; ++k) {
      make_frame<Scalar>(k, m, rng, frame.data());
      const takens::Status ps = core->push(frame.data());
      refused += ps == takens::Status::kNonFiniteInput ? 1 : 0;
      bad_calls += ps == takens::Status::kBadArgument ? 1 : 0;
      bad_calls += core->forecast(20, out.data()) == takens::Status::kBadArgument ? 1 : 0;
      for (int j = 0; j < 20 * targets; ++j)
        bad += std::isfinite(out[static_cast<std::size_t>(j)]) ? 0 : 1;
    }
  }
  EXPECT_EQ(g_allocations.load(), 0);
  EXPECT_EQ(bad, 0);
  const auto& s = core->stats();
  EXPECT_EQ(s.frames + s.rejected_frames, 10000u);
  EXPECT_GT(s.rejected_frames, 0u);
  EXPECT_EQ(refused, s.rejected_frames);
  EXPECT_EQ(bad_calls, 0u);
  paths(s);
}

template <typename Core>
void run_10000_frames(int m, int targets, int refit_period) {
  run_10000_frames_with<Core>(m, targets, refit_period, [](const auto& s) {
    EXPECT_GT(s.truncated_refits, 0u);
    EXPECT_GT(s.rank_zero_refits, 0u);
    EXPECT_GT(s.clamped_refits, 0u);
    EXPECT_GT(s.guarded_forecasts + s.fallback_forecasts, 0u);
  });
}

// The robust core: fitted, clamped and still (zero-velocity) models.
template <typename Core>
void run_robust_10000_frames(int m, int targets, int refit_period) {
  run_10000_frames_with<Core>(m, targets, refit_period, [](const auto& s) {
    EXPECT_GT(s.still_models, 0u);
    EXPECT_GT(s.clamped_models, 0u);
  });
}

TEST(NoAlloc, M5F5FloatTenThousandFrames) {
  run_10000_frames<takens::Anticipator<float, 15, 100, 20, 20>>(15, 15, 1);
}
TEST(NoAlloc, M17F17DoubleTenThousandFrames) {
  run_10000_frames<takens::Anticipator<double, 51, 100, 20, 20>>(51, 51, 1);
}
TEST(NoAlloc, M5F1FloatRefitEveryFourthFrame) {
  run_10000_frames<takens::Anticipator<float, 15, 100, 20, 20, 3>>(15, 3, 4);
}

// The adaptive core (the default): the robust core's paths, and both of its own decisions.
template <typename Core>
void run_adaptive_10000_frames(int m, int targets, int refit_period) {
  run_10000_frames_with<Core>(m, targets, refit_period, [](const auto& s) {
    EXPECT_GT(s.still_models, 0u);
    EXPECT_GT(s.clamped_models, 0u);
    EXPECT_GT(s.still_forecasts + s.shrunk_forecasts, 0u);
    EXPECT_GT(s.clipped_values, 0u);
  });
}

TEST(NoAlloc, AdaptiveM5F5FloatTenThousandFrames) {
  run_adaptive_10000_frames<takens::AdaptiveAnticipator<float, 15, 100, 30, 20>>(15, 15, 1);
}
TEST(NoAlloc, AdaptiveM17F17DoubleTenThousandFrames) {
  run_adaptive_10000_frames<takens::AdaptiveAnticipator<double, 51, 100, 30, 20>>(51, 51, 1);
}

TEST(NoAlloc, RobustM5F5FloatTenThousandFrames) {
  run_robust_10000_frames<takens::RobustAnticipator<float, 15, 100, 30, 20>>(15, 15, 1);
}
TEST(NoAlloc, RobustM17F17DoubleTenThousandFrames) {
  run_robust_10000_frames<takens::RobustAnticipator<double, 51, 100, 30, 20>>(51, 51, 1);
}

// The batch operator form (dmd_operator.hpp), as eval runs it: once its buffers have grown to a
// window's size and rank, a window of that size costs one allocation, fit and forecast: the
// (c-1)-scalar workspace Eigen's SelfAdjointEigenSolver::compute() makes to form Q (the way around
// it, Tridiagonalization + computeFromTridiagonal + Q E, measured 8 % slower). fit_dmd_snapshots()
// and forecast() make 46.
TEST(NoAlloc, DmdOperatorWindowAfterWindow) {
  std::mt19937 rng(7);
  Eigen::MatrixXd window(51, 150);
  auto fill = [&](int start) {
    for (int k = 0; k < window.cols(); ++k) make_frame(start + k, 51, rng, &window(0, k));
  };
  takens::DmdSettings<double> settings;
  settings.max_rank = 19;
  takens::DmdOperator<double> op;
  Eigen::MatrixXd out;
  fill(6);  // (frame 5 is one of make_frame's NaN frames)
  ASSERT_EQ(op.fit(window.leftCols(100), 80, settings), takens::Status::kOk);
  ASSERT_EQ(op.forecast(20, out), takens::Status::kOk);
  long seen = 0;
  int fitted = 0;
  for (int start = 156; start < 2500; start += 150) {
    fill(start);
    if (!window.allFinite()) continue;  // make_frame's NaN frames
    Armed armed;
    if (op.fit(window.leftCols(100), 80, settings) == takens::Status::kOk &&
        op.forecast(20, out) == takens::Status::kOk)
      ++fitted;
    seen += g_allocations;
  }
  EXPECT_GT(fitted, 10);
  EXPECT_LE(seen, fitted);
}

}  // namespace
