// SPDX-License-Identifier: Apache-2.0
// The contract every streaming core keeps, one typed suite run against each: the
// paper's (Anticipator), the robust (RobustAnticipator) and the adaptive (AdaptiveAnticipator)
// cores, in float and double, raw and through the sized.hpp aliases. Not ready before `context`
// frames; a NaN/inf frame rejected, counted and the state unchanged; reset and gaps start over
// exactly; only finite forecasts; a horizon beyond capacity refused; configure() refusing what
// exceeds the capacities; the batch reference's forecast on a sliding window; no allocation
// after construction. What only one core does stays in its own test file.
#include "takens/batch/adaptive_dmdd.hpp"
#include "takens/batch/dmd.hpp"
#include "takens/batch/robust_dmdd.hpp"
#include "takens/sized.hpp"
#include "takens/stream/adaptive_anticipator.hpp"
#include "takens/stream/anticipator.hpp"
#include "takens/stream/robust_anticipator.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <memory>
#include <new>
#include <random>
#include <span>
#include <type_traits>
#include <vector>

// Counting operator new: armed around the streaming loop of NoAllocationAfterConstruction.
namespace {
std::atomic<bool> g_armed{false};
std::atomic<long> g_allocations{0};
void* counted(std::size_t n) {
  if (g_armed.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
}  // namespace
void* operator new(std::size_t n) {
  return counted(n);
}
void* operator new[](std::size_t n) {
  return counted(n);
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

namespace {

using takens::Status;
using Matrix = Eigen::MatrixXd;

// Sizes of every instantiation: 3 channels, context 40, 24 delays (c = 16; the robust bag's
// largest model needs 24 columns), horizon capacity 12.
constexpr int kM = 3, kN = 40, kD = 24, kH = 12;
constexpr int kPaperCols = takens::paper_columns(kN, kD);    // 16
constexpr int kRobustCols = takens::robust_columns(kN, kD);  // 24

enum class Kind { kPaper, kRobust, kAdaptive };

template <typename CoreT, Kind K>
struct Traits {
  using Core = CoreT;
  using Scalar = typename Core::scalar_type;
  static constexpr Kind kind = K;
};

template <typename S>
using Paper = takens::Anticipator<S, kM, kN, kPaperCols, kH>;
template <typename S>
using Robust = takens::RobustAnticipator<S, kM, kN, kRobustCols, kH>;
template <typename S>
using Adaptive = takens::AdaptiveAnticipator<S, kM, kN, kRobustCols, kH>;

using Cores = ::testing::Types<
    Traits<Paper<double>, Kind::kPaper>, Traits<Paper<float>, Kind::kPaper>,
    Traits<Robust<double>, Kind::kRobust>, Traits<Robust<float>, Kind::kRobust>,
    Traits<Adaptive<double>, Kind::kAdaptive>, Traits<Adaptive<float>, Kind::kAdaptive>,
    Traits<takens::SizedAnticipator<float, kM, kN, kD, kH>, Kind::kPaper>,
    Traits<takens::SizedRobustAnticipator<double, kM, kN, kD, kH>, Kind::kRobust>,
    Traits<takens::SizedAdaptiveAnticipator<float, kM, kN, kD, kH>, Kind::kAdaptive>>;

template <typename T>
class StreamContract : public ::testing::Test {
 protected:
  using CoreT = typename T::Core;
  using ScalarT = typename T::Scalar;
  using Settings = typename CoreT::Settings;

  static Settings settings() {
    Settings c;
    c.channels = kM;
    c.context = kN;
    c.delays = kD;
    return c;
  }

  // Motion-like frames: two tones per channel, an offset, a little noise.
  static Matrix signal(int frames, unsigned seed = 7) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> g(0.0, 0.02);
    Matrix w(kM, frames);
    for (int k = 0; k < frames; ++k)
      for (int i = 0; i < kM; ++i)
        w(i, k) = 2.0 * i + std::sin(0.21 * k + i) + 0.5 * std::cos(0.05 * k * (i + 1)) + g(rng);
    return w;
  }

  static std::vector<ScalarT> frame(const Matrix& w, Eigen::Index t) {
    std::vector<ScalarT> f(kM);
    for (int i = 0; i < kM; ++i) f[static_cast<std::size_t>(i)] = static_cast<ScalarT>(w(i, t));
    return f;
  }

  // Pushes frames [from, to) of w; every push must be accepted.
  static void feed(CoreT& c, const Matrix& w, Eigen::Index from, Eigen::Index to) {
    for (Eigen::Index t = from; t < to; ++t) {
      const std::vector<ScalarT> f = frame(w, t);
      const Status st = c.push(f.data());
      ASSERT_TRUE(st == Status::kOk || st == Status::kNotReady) << "frame " << t;
    }
  }

  static std::vector<ScalarT> forecast(CoreT& c, int h, Status expect) {
    std::vector<ScalarT> out(static_cast<std::size_t>(h * kM), ScalarT(-99));
    EXPECT_EQ(c.forecast(h, out.data()), expect);
    return out;
  }

  // The batch reference's forecast of the window (kM x kN): targets x h.
  static Matrix reference(const Matrix& window, int h, const Settings& s) {
    Matrix out;
    if constexpr (T::kind == Kind::kPaper) {
      takens::DmdSettings<double> o;
      o.amplitudes = takens::AmplitudeFit::kNewestColumn;
      o.clamp_unstable = s.clamp_unstable;
      takens::DmdModel<double> model;
      EXPECT_EQ(takens::fit_dmd(window, s.delays, o, model), Status::kOk);
      out = takens::forecast(model, h);
    } else if constexpr (T::kind == Kind::kRobust) {
      takens::RobustDmddSettings<double> o;
      o.delays = s.delays;
      EXPECT_EQ(takens::forecast_robust_dmdd(window, h, o, out), Status::kOk);
    } else {
      takens::AdaptiveDmddSettings<double> o;
      o.robust.delays = s.delays;
      EXPECT_EQ(takens::forecast_adaptive_dmdd(window, h, o, out), Status::kOk);
    }
    return out;
  }
};

TYPED_TEST_SUITE(StreamContract, Cores);

TYPED_TEST(StreamContract, NotReadyBeforeTheContextThenReady) {
  using Core = typename TestFixture::CoreT;
  using S = typename TestFixture::ScalarT;
  Core c;
  ASSERT_EQ(c.configure(TestFixture::settings()), Status::kOk);
  // No frame yet: zeros and kNotReady.
  const std::vector<S> none = TestFixture::forecast(c, 4, Status::kNotReady);
  for (S v : none) EXPECT_EQ(v, S(0));
  const Matrix w = TestFixture::signal(kN);
  for (int t = 0; t + 1 < kN; ++t) {
    const std::vector<S> f = TestFixture::frame(w, t);
    EXPECT_EQ(c.push(f.data()), Status::kNotReady) << "frame " << t;
    EXPECT_FALSE(c.ready());
    EXPECT_EQ(c.frames_held(), t + 1);
  }
  // Before the context a forecast holds the newest frame.
  const std::vector<S> held = TestFixture::forecast(c, 3, Status::kFallbackHold);
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < kM; ++i)
      EXPECT_EQ(held[static_cast<std::size_t>(j * kM + i)], static_cast<S>(w(i, kN - 2)));
  const std::vector<S> f = TestFixture::frame(w, kN - 1);
  EXPECT_EQ(c.push(f.data()), Status::kOk);
  EXPECT_TRUE(c.ready());
  EXPECT_EQ(c.frames_held(), kN);
  EXPECT_EQ(c.stats().frames, static_cast<std::uint64_t>(kN));
}

TYPED_TEST(StreamContract, NonFiniteFramesAreRejectedCountedAndChangeNothing) {
  using Core = typename TestFixture::CoreT;
  using S = typename TestFixture::ScalarT;
  const Matrix w = TestFixture::signal(90);
  auto clean = std::make_unique<Core>(), dirty = std::make_unique<Core>();
  ASSERT_EQ(clean->configure(TestFixture::settings()), Status::kOk);
  ASSERT_EQ(dirty->configure(TestFixture::settings()), Status::kOk);
  std::vector<S> bad = TestFixture::frame(w, 0);
  for (Eigen::Index t = 0; t < w.cols(); ++t) {
    if (t == 20 || t == 60) {  // before and after the context is full
      bad[1] = std::numeric_limits<S>::quiet_NaN();
      EXPECT_EQ(dirty->push(bad.data()), Status::kNonFiniteInput);
      bad[1] = S(0);
      bad[2] = -std::numeric_limits<S>::infinity();
      EXPECT_EQ(dirty->push(bad.data()), Status::kNonFiniteInput);
      bad[2] = S(0);
    }
    TestFixture::feed(*clean, w, t, t + 1);
    TestFixture::feed(*dirty, w, t, t + 1);
  }
  EXPECT_EQ(dirty->stats().rejected_frames, 4u);
  EXPECT_EQ(clean->stats().rejected_frames, 0u);
  EXPECT_EQ(dirty->stats().frames, clean->stats().frames);
  EXPECT_EQ(dirty->stats().refits, clean->stats().refits);
  EXPECT_EQ(dirty->frames_held(), clean->frames_held());
  const std::vector<S> a = TestFixture::forecast(*clean, kH, Status::kOk);
  const std::vector<S> b = TestFixture::forecast(*dirty, kH, Status::kOk);
  EXPECT_EQ(a, b);  // bit for bit: the rejected frames left no trace
}

TYPED_TEST(StreamContract, ResetStartsOverExactly) {
  using Core = typename TestFixture::CoreT;
  const Matrix w = TestFixture::signal(120);
  auto used = std::make_unique<Core>(), fresh = std::make_unique<Core>();
  ASSERT_EQ(used->configure(TestFixture::settings()), Status::kOk);
  ASSERT_EQ(fresh->configure(TestFixture::settings()), Status::kOk);
  TestFixture::feed(*used, w, 0, 70);
  (void)TestFixture::forecast(*used, kH, Status::kOk);
  used->reset();
  EXPECT_FALSE(used->ready());
  EXPECT_EQ(used->frames_held(), 0);
  EXPECT_EQ(used->stats().frames, 0u);
  EXPECT_EQ(used->stats().forecasts, 0u);
  (void)TestFixture::forecast(*used, 2, Status::kNotReady);
  used->reset();
  TestFixture::feed(*used, w, 30, 120);
  TestFixture::feed(*fresh, w, 30, 120);
  EXPECT_EQ(TestFixture::forecast(*used, kH, Status::kOk),
            TestFixture::forecast(*fresh, kH, Status::kOk));
}

// A gap restarts the stream, as replay and anticipate do: every forecast after it is the one a
// fresh core gives on the frames since the gap, at every origin.
TYPED_TEST(StreamContract, AfterAGapTheStreamIsAFreshOne) {
  using Core = typename TestFixture::CoreT;
  using S = typename TestFixture::ScalarT;
  const Matrix w = TestFixture::signal(160, 11);
  auto s = std::make_unique<Core>(), fresh = std::make_unique<Core>();
  ASSERT_EQ(s->configure(TestFixture::settings()), Status::kOk);
  ASSERT_EQ(fresh->configure(TestFixture::settings()), Status::kOk);
  TestFixture::feed(*s, w, 0, 75);
  s->reset();  // the gap: frame 75 follows a dropped sample
  int compared = 0;
  for (Eigen::Index t = 75; t < w.cols(); ++t) {
    TestFixture::feed(*s, w, t, t + 1);
    TestFixture::feed(*fresh, w, t, t + 1);
    if (!s->ready()) continue;
    std::vector<S> a(kH * kM), b(kH * kM);
    const Status sa = s->forecast(kH, a.data());
    const Status sb = fresh->forecast(kH, b.data());
    ASSERT_EQ(sa, sb) << "frame " << t;
    ASSERT_EQ(a, b) << "frame " << t;
    ++compared;
  }
  EXPECT_EQ(compared, 160 - 75 - kN + 1);
}

TYPED_TEST(StreamContract, ForecastsAreFiniteWhateverTheFrames) {
  using Core = typename TestFixture::CoreT;
  using S = typename TestFixture::ScalarT;
  auto c = std::make_unique<Core>();
  ASSERT_EQ(c->configure(TestFixture::settings()), Status::kOk);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  const double huge = std::is_same_v<S, float> ? 1e30 : 1e150;
  std::vector<S> f(kM), out(kH * kM);
  for (int t = 0; t < 480; ++t) {
    // Segments of 40 frames: huge noise, alternating growing, constant, zero, tiny, exponential.
    const int segment = (t / 40) % 6;
    for (int i = 0; i < kM; ++i) {
      double v = std::pow(1.2, t % 40) * (i + 1);
      if (segment == 0) v = huge * u(rng);
      if (segment == 1) v = (t % 2 ? 1 : -1) * huge * (1 + 1e-3 * t);
      if (segment == 2) v = 3.0;
      if (segment == 3) v = 0.0;
      if (segment == 4) v = 1e-30 * u(rng);
      f[static_cast<std::size_t>(i)] = static_cast<S>(v);
    }
    ASSERT_NE(c->push(f.data()), Status::kBadArgument);
    const Status st = c->forecast(kH, out.data());
    ASSERT_TRUE(st == Status::kOk || st == Status::kFallbackHold || st == Status::kNotReady);
    for (S v : out) ASSERT_TRUE(std::isfinite(v)) << "frame " << t;
  }
}

TYPED_TEST(StreamContract, AHorizonBeyondTheCapacityIsRefused) {
  using Core = typename TestFixture::CoreT;
  using S = typename TestFixture::ScalarT;
  Core c;
  ASSERT_EQ(c.configure(TestFixture::settings()), Status::kOk);
  TestFixture::feed(c, TestFixture::signal(kN + 5), 0, kN + 5);
  std::vector<S> out((kH + 1) * kM, S(-7));
  EXPECT_EQ(c.forecast(kH + 1, out.data()), Status::kBadArgument);
  EXPECT_EQ(c.forecast(0, out.data()), Status::kBadArgument);
  EXPECT_EQ(c.forecast(-1, out.data()), Status::kBadArgument);
  for (S v : out) EXPECT_EQ(v, S(-7));  // untouched
  // The sized form: the span must hold h x targets values.
  EXPECT_EQ(c.forecast(kH, std::span<S>(out.data(), kH * kM - 1)), Status::kBadArgument);
  EXPECT_EQ(c.forecast(kH, std::span<S>(out.data(), kH * kM)), Status::kOk);
  EXPECT_EQ(c.stats().forecasts, 1u);
}

TYPED_TEST(StreamContract, ConfigureRefusesWhatExceedsTheCapacities) {
  using Core = typename TestFixture::CoreT;
  using S = typename TestFixture::ScalarT;
  Core c;
  auto s = TestFixture::settings();
  s.channels = Core::max_channels + 1;
  EXPECT_EQ(c.configure(s), Status::kCapacityExceeded);
  EXPECT_EQ(c.config_status(), Status::kCapacityExceeded);
  s = TestFixture::settings();
  s.context = Core::max_context + 1;
  EXPECT_EQ(c.configure(s), Status::kCapacityExceeded);
  s = TestFixture::settings();
  s.delays = kD - 2;  // more delay vectors than MaxColumns holds
  EXPECT_EQ(c.configure(s), Status::kCapacityExceeded);
  s = TestFixture::settings();
  s.delays = kN - 2;  // 2 delay vectors
  EXPECT_EQ(c.configure(s), Status::kWindowTooShort);
  s = TestFixture::settings();
  s.target_count = Core::max_targets + 1;
  EXPECT_EQ(c.configure(s), Status::kCapacityExceeded);
  s = TestFixture::settings();
  s.target_count = 1;
  s.targets[0] = kM;  // not a channel
  EXPECT_EQ(c.configure(s), Status::kBadArgument);
  s = TestFixture::settings();
  s.refit_period = 0;
  EXPECT_EQ(c.configure(s), Status::kBadArgument);
  s = TestFixture::settings();
  s.runaway_factor = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(c.configure(s), Status::kBadArgument);
  // Unconfigured after a failed configure().
  const std::vector<S> f(kM, S(1));
  EXPECT_EQ(c.push(f.data()), Status::kBadArgument);
  std::vector<S> out(kM);
  EXPECT_EQ(c.forecast(1, out.data()), Status::kBadArgument);
  EXPECT_EQ(c.configure(TestFixture::settings()), Status::kOk);
  EXPECT_EQ(c.push(f.data()), Status::kNotReady);
}

// At every 4th origin of a sliding stream, the core's forecast is its batch reference's on the
// same window (without the runaway guard, which the batch has not).
TYPED_TEST(StreamContract, EqualsItsBatchReferenceOnASlidingWindow) {
  using Core = typename TestFixture::CoreT;
  using S = typename TestFixture::ScalarT;
  auto s = TestFixture::settings();
  s.runaway_factor = S(0);
  auto c = std::make_unique<Core>();
  ASSERT_EQ(c->configure(s), Status::kOk);
  const Matrix w = TestFixture::signal(110, 3);
  // Float frames: 6e-8 rounding amplified by the model (the paper's uncentred Gram most).
  const double tolerance =
      std::is_same_v<S, double> ? 1e-7 : (TypeParam::kind == Kind::kPaper ? 2e-2 : 2e-3);
  double worst = 0;
  int compared = 0;
  std::vector<S> out(kH * kM);
  for (Eigen::Index t = 0; t < w.cols(); ++t) {
    TestFixture::feed(*c, w, t, t + 1);
    if (!c->ready() || (t + 1 - kN) % 4 != 0) continue;
    ASSERT_EQ(c->forecast(kH, out.data()), Status::kOk) << "frame " << t;
    const Matrix want = TestFixture::reference(w.middleCols(t + 1 - kN, kN), kH, s);
    const double scale = w.middleCols(t + 1 - kN, kN).cwiseAbs().maxCoeff();
    for (int j = 0; j < kH; ++j)
      for (int i = 0; i < kM; ++i)
        worst = std::max(
            worst,
            std::abs(static_cast<double>(out[static_cast<std::size_t>(j * kM + i)]) - want(i, j)) /
                scale);
    ++compared;
  }
  EXPECT_GT(compared, 15);
  EXPECT_LT(worst, tolerance);
}

// The counter below sees an allocation (else NoAllocationAfterConstruction could not fail).
TEST(StreamContractCounter, SeesOperatorNew) {
  g_allocations = 0;
  g_armed = true;
  auto p = std::make_unique<std::vector<int>>(100);
  g_armed = false;
  EXPECT_GE(g_allocations.load(), 2);
}

TYPED_TEST(StreamContract, NoAllocationAfterConstruction) {
  using Core = typename TestFixture::CoreT;
  using S = typename TestFixture::ScalarT;
  auto c = std::make_unique<Core>();
  ASSERT_EQ(c->configure(TestFixture::settings()), Status::kOk);
  const Matrix w = TestFixture::signal(600);
  std::vector<S> frames(static_cast<std::size_t>(w.size()));
  for (Eigen::Index t = 0; t < w.cols(); ++t)
    for (int i = 0; i < kM; ++i)
      frames[static_cast<std::size_t>(t * kM + i)] = static_cast<S>(w(i, t));
  std::vector<S> out(kH * kM);
  int bad = 0;
  g_allocations = 0;
  g_armed = true;
  for (Eigen::Index t = 0; t < w.cols(); ++t) {
    if (t == 300) c->reset();
    bad += c->push(&frames[static_cast<std::size_t>(t * kM)]) == Status::kBadArgument ? 1 : 0;
    bad += c->forecast(kH, out.data()) == Status::kBadArgument ? 1 : 0;
    (void)c->refit();
  }
  (void)c->configure(TestFixture::settings());
  g_armed = false;
  EXPECT_EQ(g_allocations.load(), 0);
  EXPECT_EQ(bad, 0);
  EXPECT_EQ(c->stats().frames, 0u);  // configure() restarted the statistics
}

}  // namespace
