// Uses the installed library as an application would: the vocabulary shipped with it, the
// frontend on an image, BoW, the planner. Exits non-zero when a result is wrong.
#include <retrace/bow/vocabulary.hpp>
#include <retrace/common/stats.hpp>
#include <retrace/features/frontend.hpp>
#include <retrace/repeat/planner.hpp>

#include <opencv2/core.hpp>

#include <cmath>
#include <cstdio>
#include <vector>

int main() {
  using namespace retrace;
  cv::Mat img(240, 320, CV_8UC1);
  cv::RNG rng(3);
  rng.fill(img, cv::RNG::UNIFORM, 0, 255);
  const FrameFeatures f = Frontend().extract(img);
  const Vocabulary voc = Vocabulary::load(VOCABULARY);
  const BowVector bow = voc.transform(f.descriptors);
  LocalPlanner planner;
  LaserGeometry laser;
  LaserScan scan;
  scan.ranges.assign(static_cast<size_t>(laser.count), 0.0f);  // no return: free
  const PlanResult r = planner.plan(scan, laser, {{3, 0}, {4, 0}, {5, 0}}, false);
  std::printf("%zu features, %zu words, median %.1f, plan v %.2f w %.3f\n", f.size(),
              bow.entries.size(), stats::median(std::vector<double>{3, 1, 2}), r.v, r.w);
  const bool ok = f.size() > 100 && !bow.empty() &&
                  stats::median(std::vector<double>{3, 1, 2}) == 2 &&
                  r.branch == PlanBranch::Candidates && std::abs(r.w) < 1e-9;
  return ok ? 0 : 1;
}
