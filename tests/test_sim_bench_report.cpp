// The scoreboard of `retrace bench`: its table aggregates the runs' reports as it says, and its
// plots draw what the runs wrote.
#include "cli/bench_report.hpp"
#include "support/scratch.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <fstream>
#include <sstream>

using namespace retrace;
using namespace retrace::cli;

namespace {

BenchRun run(const std::string& method, uint64_t seed, bool success, const std::string& status,
             double end_error, double distance, int localisations, int contacts = 0) {
  nlohmann::json j = {{"success", success},
                      {"status", status},
                      {"endpoint_error_m", end_error},
                      {"path_rms_m", 0.1 * static_cast<double>(seed)},
                      {"repeat_distance_m", distance},
                      {"localizations", localisations},
                      {"step_ms_median", 2.0 * static_cast<double>(seed)},
                      {"step_breakdown_ms_median", {{"localize", 0.5 * static_cast<double>(seed)}}},
                      {"contacts", nlohmann::json::array()}};
  for (int k = 0; k < contacts; ++k) j["contacts"].push_back({{"t", k}});
  return {"office", method, seed, {}, j, {}, ""};
}

/// The table's cells of the row of `method`, split at '|' and trimmed.
std::vector<std::string> row_of(const std::string& table, const std::string& method) {
  std::istringstream in(table);
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::istringstream row(line);
    for (std::string c; std::getline(row, c, '|');) {
      const auto a = c.find_first_not_of(' '), b = c.find_last_not_of(' ');
      cells.push_back(a == std::string::npos ? "" : c.substr(a, b - a + 1));
    }
    if (cells.size() > 2 && cells[2] == method) return {cells.begin() + 1, cells.end()};
  }
  return {};
}

/// Pixels of exactly this BGR colour.
int count_colour(const cv::Mat& img, cv::Vec3b bgr) {
  int n = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) n += img.at<cv::Vec3b>(y, x) == bgr;
  return n;
}

}  // namespace

TEST(BenchReport, TableAggregatesEachScenarioAndMethodOverItsSeeds) {
  const std::vector<BenchRun> runs = {
      run("ours", 1, true, "arrived", 0.02, 20.0, 600),
      run("ours", 2, true, "arrived", 0.04, 20.0, 700),
      run("ours", 3, false, "arrived", 0.90, 25.0, 500, 2),
      run("bvtr", 1, false, "collided", 11.0, 10.0, 300, 5),
      run("bvtr", 2, false, "collided", 12.0, 10.0, 300, 1),
  };
  const std::string table = suite_table(runs, {"office"}, {"ours", "bvtr", "single-goal"});
  const auto ours = row_of(table, "ours");
  ASSERT_EQ(ours.size(), 12u) << table;
  EXPECT_EQ(ours[2], "3");                // seeds
  EXPECT_EQ(ours[3], "2/3");              // success
  EXPECT_EQ(ours[4], "0.040");            // end error median
  EXPECT_EQ(ours[5], "0.900");            // worst
  EXPECT_EQ(ours[6], "0.200");            // path RMS median (0.1, 0.2, 0.3)
  EXPECT_EQ(ours[7], "30.0");             // localisations per metre: 30, 35, 20
  EXPECT_EQ(ours[8], "4.0");              // step median (2, 4, 6)
  EXPECT_EQ(ours[9], "1.00");             // localise median (0.5, 1, 1.5)
  EXPECT_EQ(ours[10], "2");               // contacts summed
  EXPECT_EQ(ours[11], "arrived 0.90 m");  // the failure: arrived, too far off
  const auto bvtr = row_of(table, "bvtr");
  ASSERT_EQ(bvtr.size(), 12u);
  EXPECT_EQ(bvtr[3], "0/2");
  EXPECT_EQ(bvtr[4], "11.500");  // median of two: their mean
  EXPECT_EQ(bvtr[10], "6");
  EXPECT_EQ(bvtr[11], "collided");  // the same way of failing is named once
  const auto none = row_of(table, "single-goal");
  ASSERT_EQ(none.size(), 12u);
  EXPECT_EQ(none[2], "0");  // a method without runs is a row of zero runs, not a made-up one
  EXPECT_EQ(none[3], "0/0");
}

TEST(BenchReport, PathPlotDrawsARepeatOnlyFromTheRunsPathFile) {
  test::ScratchDir dir("bench_report_paths");
  BenchRun r = run("ours", 1, true, "arrived", 0.02, 20.0, 600);
  r.dir = dir / "office" / "ours" / "seed1";
  std::filesystem::create_directories(r.dir);
  const cv::Vec3b ours_colour(200, 80, 0);  // the first method's colour
  // Without a path.csv the world is drawn but no repeat path (nor its legend entry).
  plot_paths({r}, "office", {"ours"}, dir / "empty.png");
  const cv::Mat empty = cv::imread((dir / "empty.png").string());
  ASSERT_FALSE(empty.empty());
  EXPECT_EQ(count_colour(empty, ours_colour), 0);
  {
    std::ofstream csv(r.dir / "path.csv");
    csv << "phase,x,y\n";
    for (int k = 0; k <= 100; ++k) csv << "teach," << 0.11 * k << ",0\n";
    for (int k = 0; k <= 100; ++k) csv << "repeat," << 0.11 * k << ",0.2\n";
  }
  plot_paths({r}, "office", {"ours"}, dir / "paths.png");
  const cv::Mat drawn = cv::imread((dir / "paths.png").string());
  ASSERT_FALSE(drawn.empty());
  // An 11 m line 2 px wide at 40 px/m: hundreds of pixels of the method's colour.
  EXPECT_GT(count_colour(drawn, ours_colour), 500);
  // A damaged file draws no path rather than a wrong one.
  {
    std::ofstream csv(r.dir / "path.csv");
    csv << "phase,x,y\nrepeat,1,2\nrepeat,not-a-number,3\n";
  }
  plot_paths({r}, "office", {"ours"}, dir / "damaged.png");
  EXPECT_EQ(count_colour(cv::imread((dir / "damaged.png").string()), ours_colour), 0);
}

TEST(BenchReport, EndErrorPlotMarksEachMethodsRuns) {
  test::ScratchDir dir("bench_report_errors");
  const std::vector<BenchRun> runs = {run("ours", 1, true, "arrived", 0.02, 20.0, 600),
                                      run("bvtr", 1, false, "collided", 11.0, 10.0, 300)};
  plot_end_errors(runs, {"office"}, {"ours", "bvtr"}, dir / "a.png");
  plot_end_errors({runs[0]}, {"office"}, {"ours", "bvtr"}, dir / "b.png");
  const cv::Mat a = cv::imread((dir / "a.png").string()), b = cv::imread((dir / "b.png").string());
  ASSERT_FALSE(a.empty());
  ASSERT_EQ(a.size(), b.size());
  // bvtr's colour appears in its legend either way; its run adds a hollow dot and a median bar.
  const cv::Vec3b bvtr_colour(0, 0, 210);
  EXPECT_GT(count_colour(a, bvtr_colour), count_colour(b, bvtr_colour) + 20);
}
