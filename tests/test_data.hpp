#pragma once
// Helpers to find the real camera data beside the repository; tests skip cleanly without it.
#include "retrace/geometry/se3.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace retrace::test {

inline std::filesystem::path shared_data() {
  if (const char* env = std::getenv("RETRACE_DATA")) return env;
  return RETRACE_SHARED_DATA;
}

/// Image `i` of a grief-seasons folder (`000000042.png`), grey; empty when missing.
inline cv::Mat grief_image(const std::filesystem::path& dir, int i) {
  char b[32];
  std::snprintf(b, sizeof b, "%09d.png", i);
  return cv::imread((dir / b).string(), cv::IMREAD_GRAYSCALE);
}

#define RETRACE_REQUIRE_DATA(sub)                                                \
  const std::filesystem::path data_dir = ::retrace::test::shared_data() / (sub); \
  if (!std::filesystem::exists(data_dir)) GTEST_SKIP() << "real data not found: " << data_dir

struct Kitti {
  std::filesystem::path dir;
  double fx, fy, cx, cy, baseline;
  std::vector<SE3> T_w_c;
  cv::Mat left(int i) const { return img("image_l", i); }
  cv::Mat right(int i) const { return img("image_r", i); }
  cv::Mat img(const char* sub, int i) const {
    char b[32];
    std::snprintf(b, sizeof b, "%06d.png", i);
    return cv::imread((dir / sub / b).string(), cv::IMREAD_GRAYSCALE);
  }
};

inline Kitti load_kitti(const std::filesystem::path& dir) {
  Kitti k;
  k.dir = dir;
  std::ifstream c(dir / "calib.txt");
  std::string tag;
  std::vector<double> p0(12), p1(12);
  auto read_row = [&](std::vector<double>& p) {
    std::string first;
    c >> first;
    // Lines may start with a "P0:" tag or directly with numbers.
    size_t k0 = 0;
    if (first.find(':') == std::string::npos) p[k0++] = std::stod(first);
    for (size_t i = k0; i < 12; ++i) c >> p[i];
  };
  read_row(p0);
  read_row(p1);
  k.fx = p0[0], k.fy = p0[5], k.cx = p0[2], k.cy = p0[6];
  k.baseline = -p1[3] / p1[0];
  std::ifstream ps(dir / "poses.txt");
  std::vector<double> m(12);
  while (ps >> m[0]) {
    for (int i = 1; i < 12; ++i) ps >> m[i];
    SE3 T = SE3::Identity();
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 4; ++col) T.matrix()(r, col) = m[r * 4 + col];
    k.T_w_c.push_back(T);
  }
  return k;
}

}  // namespace retrace::test
