// SPDX-License-Identifier: Apache-2.0
// The paper's Table 4 (2 s context) reproduced on Human3.6M S5, where ../shared/data is present.
#include "data_path.hpp"
#include "takens/app/eval.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>

namespace {

std::map<std::string, double> published_column(const std::string& column) {
  std::ifstream in(takens::test::source_dir() /
                   "../shared/reference/table4-mse-h20-2s-context.csv");
  std::map<std::string, double> out;
  std::string line, cell;
  std::getline(in, line);
  std::vector<std::string> header;
  for (std::stringstream s(line); std::getline(s, cell, ',');) header.push_back(cell);
  const auto col = std::find(header.begin(), header.end(), column) - header.begin();
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    for (std::stringstream s(line); std::getline(s, cell, ',');) cells.push_back(cell);
    out[cells[0]] = std::stod(cells[static_cast<std::size_t>(col)]);
  }
  return out;
}

TEST(PaperTable4, Dmdd80ReproducesEveryPublishedCellWithinOnePercent) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  takens::app::EvalSettings o;
  o.context = 100;
  o.delays = 80;
  o.horizons = {20};
  const auto results =
      takens::app::evaluate(takens::app::h5_files_in(takens::test::shared_data() / "h36m/S5"), o);
  const auto paper = published_column("dmdd80");
  ASSERT_EQ(results.size(), 14u);  // Discussion is not in the data
  std::size_t windows = 0;
  for (const auto& r : results) {
    windows += r.windows;
    ASSERT_TRUE(paper.count(r.action)) << r.action;
    // The published cells have three significant figures: 1 % of the cell plus its rounding.
    EXPECT_NEAR(r.errors[0], paper.at(r.action), 0.01 * paper.at(r.action)) << r.action;
  }
  EXPECT_EQ(windows, 565u);
}

// One thread reads every take and runs every window itself (more takes than the reader's slots);
// two overlap reading and fitting. Other sites and accelerations take the derived-signal path.
TEST(PaperTable4, EvalGivesTheSameResultsOnOneThreadAsOnTwo) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  const auto files = takens::app::h5_files_in(takens::test::shared_data() / "h36m/S5");
  for (const auto signal : {takens::app::Signal::kPosition, takens::app::Signal::kAcceleration}) {
    takens::app::EvalSettings o;
    o.method = takens::app::Method::kCv;
    o.signal = signal;
    o.sites = takens::sim::site_names(takens::sim::SiteSet::kM5);
    o.threads = 1;
    const auto one = takens::app::evaluate(files, o);
    o.threads = 2;
    const auto two = takens::app::evaluate(files, o);
    ASSERT_EQ(one.size(), 14u);
    ASSERT_EQ(two.size(), one.size());
    for (std::size_t a = 0; a < one.size(); ++a) {
      EXPECT_EQ(one[a].action, two[a].action);
      EXPECT_EQ(one[a].windows, two[a].windows);
      EXPECT_EQ(one[a].errors, two[a].errors) << one[a].action;  // bit for bit
    }
  }
}

}  // namespace
