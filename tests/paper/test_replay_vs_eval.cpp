// SPDX-License-Identifier: Apache-2.0
// Replaying a simulated log and `takens eval` on the same motion give the same DMDd errors where
// the settings match: Human3.6M Walking, ideal accelerometers at the take's own 50 Hz,
// M5 seen, the right hand scored, origins every 150 frames as eval's chunks; for the paper's
// DMDd, for the robust one and for the adaptive default, whose streaming
// forms replay runs.
#include "data_path.hpp"
#include "takens/sim/accelerometer.hpp"
#include "takens/sim/h36m.hpp"
#include "takens/app/eval.hpp"
#include "takens/app/replay.hpp"

#include <gtest/gtest.h>

namespace {

// Runs eval (batch, method `eval_method`) and replay (streaming, `stream`) on the same motion
// and compares their errors for the right hand at every horizon.
void compare(takens::app::Method eval_method, takens::app::StreamMethod stream, const char* label) {
  TAKENS_REQUIRE_SHARED("h36m/S5/Walking.h5");
  const auto take = takens::test::shared_data() / "h36m/S5/Walking.h5";
  const auto dir =
      std::filesystem::path(testing::TempDir()) / (std::string("replay_vs_eval_") + label);
  std::filesystem::create_directories(dir);
  std::filesystem::remove(dir / "Walking.h5");
  std::filesystem::create_symlink(take, dir / "Walking.h5");
  const std::vector<int> horizons = {5, 10, 20, 50};
  const auto m5 = takens::sim::site_names(takens::sim::SiteSet::kM5);

  takens::app::EvalSettings e;
  e.signal = takens::app::Signal::kAcceleration;
  e.sites = m5;
  e.targets = {"RightHand"};
  e.horizons = horizons;
  e.method = eval_method;
  const auto eval = takens::app::evaluate({dir / "Walking.h5"}, e);
  ASSERT_EQ(eval.size(), 1u);

  const auto log = takens::sim::simulate(takens::sim::read_h36m(take), m5,
                                         takens::sim::parse_sensor_model("ideal"));
  const std::string path = (dir / "walking_m5.csv").string();
  takens::sim::write_log(path, log);
  takens::app::ReplaySettings r;
  r.sites = m5;
  r.targets = {"RightHand"};
  r.horizons = horizons;
  r.stride = 150;
  r.methods = {stream};
  const auto rep = takens::app::replay({path}, r);
  EXPECT_EQ(rep.origins_scored, static_cast<std::int64_t>(eval[0].windows));
  // eval: mm per frame^2 at 50 Hz; the log: m/s^2 = mm/frame^2 * 50^2 / 1000.
  const double to_mps2_squared = (2500.0 / 1000.0) * (2500.0 / 1000.0);
  int compared = 0;
  for (const auto& row : rep.rows) {
    if (row.method != label || row.site != "RightHand") continue;
    ++compared;
    for (std::size_t k = 0; k < horizons.size(); ++k)
      EXPECT_NEAR(row.mean[k], eval[0].errors[k] * to_mps2_squared, 1e-6 * row.mean[k])
          << "horizon " << horizons[k];
  }
  EXPECT_EQ(compared, 1);
}

TEST(ReplayVsEval, SameDmddErrorsOnTheSameMotion) {
  compare(takens::app::Method::kDmdd, takens::app::StreamMethod::kPaper, "dmdd");
}

// The robust method: the streaming core in replay against the batch function in eval.
TEST(ReplayVsEval, SameRobustErrorsOnTheSameMotion) {
  compare(takens::app::Method::kRobust, takens::app::StreamMethod::kRobust, "robust");
}

// The default, adaptive method: its decisions need only the window, so the stream in
// replay and the batch in eval (on accelerations) agree too.
TEST(ReplayVsEval, SameAdaptiveErrorsOnTheSameMotion) {
  compare(takens::app::Method::kAdaptive, takens::app::StreamMethod::kAdaptive, "adaptive");
}
}  // namespace
