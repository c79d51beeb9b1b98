#include "sim/textures.hpp"

#include "retrace/common/config.hpp"

#include <opencv2/imgproc.hpp>

#include <cmath>

namespace retrace::sim {
namespace {

/// Fractal value noise in [-1, 1]: random grids of doubling resolution, smoothly upsampled.
cv::Mat fractal_noise(cv::RNG& rng, int w, int h, int base_cells, int octaves, double persistence) {
  cv::Mat acc = cv::Mat::zeros(h, w, CV_32F);
  double amp = 1, total = 0;
  int cells = base_cells;
  for (int o = 0; o < octaves; ++o) {
    const int gw = std::max(2, cells * w / std::max(w, h)),
              gh = std::max(2, cells * h / std::max(w, h));
    cv::Mat grid(gh, gw, CV_32F);
    rng.fill(grid, cv::RNG::UNIFORM, -1.0, 1.0);
    cv::Mat up;
    cv::resize(grid, up, cv::Size(w, h), 0, 0, cv::INTER_CUBIC);
    acc += up * amp;
    total += amp;
    amp *= persistence;
    cells *= 2;
  }
  return acc / total;
}

cv::Scalar jitter(cv::RNG& rng, cv::Scalar c, double amount) {
  for (int i = 0; i < 3; ++i) c[i] = std::clamp(c[i] + rng.uniform(-amount, amount), 0.0, 255.0);
  return c;
}

cv::Mat shade(const cv::Scalar& base, const cv::Mat& noise, double amplitude) {
  cv::Mat out(noise.size(), CV_8UC3);
  for (int y = 0; y < noise.rows; ++y)
    for (int x = 0; x < noise.cols; ++x) {
      const float n = noise.at<float>(y, x) * static_cast<float>(amplitude);
      auto& px = out.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) px[c] = cv::saturate_cast<uint8_t>(base[c] + n);
    }
  return out;
}

void random_shapes(cv::Mat& img, cv::RNG& rng, int count, bool saturated) {
  for (int i = 0; i < count; ++i) {
    cv::Scalar col = saturated
                         ? cv::Scalar(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255))
                         : cv::Scalar::all(rng.uniform(30, 230));
    const int kind = rng.uniform(0, 4);
    const cv::Point p(rng.uniform(0, img.cols), rng.uniform(0, img.rows));
    const int s = rng.uniform(img.rows / 16 + 2, img.rows / 3 + 3);
    switch (kind) {
      case 0:
        cv::rectangle(img, p, p + cv::Point(s, rng.uniform(s / 3 + 1, s + 2)), col, cv::FILLED);
        break;
      case 1:
        cv::circle(img, p, s / 2, col, cv::FILLED, cv::LINE_AA);
        break;
      case 2: {
        std::vector<cv::Point> tri{p, p + cv::Point(s, rng.uniform(-s, s)),
                                   p + cv::Point(rng.uniform(-s, s), s)};
        cv::fillConvexPoly(img, tri, col, cv::LINE_AA);
        break;
      }
      default: {
        const char letters[] = "ABCDEFGHKLMNPRSTUVWXYZ0123456789";
        std::string word;
        for (int k = rng.uniform(2, 6); k > 0; --k) word += letters[rng.uniform(0, 32)];
        cv::putText(img, word, p, cv::FONT_HERSHEY_SIMPLEX, s / 40.0 + 0.4, col,
                    std::max(1, s / 20), cv::LINE_AA);
      }
    }
  }
}

cv::Mat office_wall(cv::RNG& rng, int w, int h) {
  const cv::Scalar base = jitter(rng, cv::Scalar(200, 205, 210), 35);
  cv::Mat img = shade(base, fractal_noise(rng, w, h, 8, 6, 0.6), 22);
  // Skirting board and a dado rail: horizontal structure as in real offices.
  cv::rectangle(img, cv::Point(0, h - h / 14), cv::Point(w, h),
                jitter(rng, cv::Scalar(90, 100, 110), 30), cv::FILLED);
  cv::line(img, cv::Point(0, h * 5 / 8), cv::Point(w, h * 5 / 8), base * 0.75, std::max(2, h / 90));
  // Fittings: switches, sockets, frames, notices at random places.
  const int n = rng.uniform(18, 30);
  for (int i = 0; i < n; ++i) {
    const cv::Point p(rng.uniform(0, w), rng.uniform(h / 6, h - h / 10));
    const int s = rng.uniform(h / 40 + 2, h / 9 + 3);
    const cv::Scalar c = jitter(rng, base * rng.uniform(0.3, 1.2), 40);
    if (rng.uniform(0, 3) == 0)
      cv::rectangle(img, p, p + cv::Point(s, s * 3 / 2), c, std::max(1, s / 8));
    else
      cv::rectangle(img, p, p + cv::Point(s, s), c, cv::FILLED);
  }
  random_shapes(img, rng, 6, false);
  return img;
}

cv::Mat poster(cv::RNG& rng, int w, int h) {
  cv::Mat img(h, w, CV_8UC3, jitter(rng, cv::Scalar(128, 128, 128), 120));
  random_shapes(img, rng, rng.uniform(14, 26), true);
  cv::rectangle(img, cv::Point(0, 0), cv::Point(w - 1, h - 1), cv::Scalar(20, 20, 20),
                std::max(2, w / 60));
  return img;
}

}  // namespace

uint64_t stable_hash(const std::string& s) {
  uint64_t h = 1469598103934665603ULL;
  for (char ch : s) h = (h ^ static_cast<uint8_t>(ch)) * 1099511628211ULL;
  return h;
}

cv::Size2d texture_extent(const std::string& style) {
  if (style == "office" || style == "plain" || style == "concrete") return {8.0, 2.6};
  if (style == "floor") return {4.0, 4.0};
  if (style == "ceiling") return {6.0, 6.0};
  return {1.0, 1.0};  // objects: one texture per unit of size
}

cv::Mat make_texture(const std::string& style, uint64_t seed, int width, int height) {
  cv::RNG rng(seed * 0x9E3779B97F4A7C15ULL + stable_hash(style));
  const int w = width, h = height;
  if (style == "office") return office_wall(rng, w, h);
  if (style == "poster") return poster(rng, w, h);
  if (style == "plain") {
    // Texture-poor on purpose: faint large-scale shading and one rail.
    cv::Mat img = shade(cv::Scalar(196, 198, 200), fractal_noise(rng, w, h, 3, 3, 0.5), 5);
    cv::line(img, cv::Point(0, h * 5 / 8), cv::Point(w, h * 5 / 8), cv::Scalar(170, 170, 172),
             std::max(2, h / 120));
    return img;
  }
  if (style == "concrete")
    return shade(cv::Scalar(150, 152, 155), fractal_noise(rng, w, h, 16, 7, 0.7), 45);
  if (style == "metal") {
    cv::Mat img =
        shade(jitter(rng, cv::Scalar(120, 125, 130), 30), fractal_noise(rng, w, h, 6, 5, 0.6), 20);
    for (int y = h / 5; y < h; y += h / 5) cv::line(img, {0, y}, {w, y}, cv::Scalar(50, 50, 55), 3);
    cv::circle(img, {w / 2, h / 10}, w / 30 + 2, cv::Scalar(30, 30, 30), cv::FILLED);
    return img;
  }
  if (style == "wood" || style == "crate") {
    cv::Mat grain = fractal_noise(rng, w / 8 + 2, h, 24, 5, 0.7);
    cv::resize(grain, grain, cv::Size(w, h), 0, 0, cv::INTER_LINEAR);
    cv::Mat img = shade(jitter(rng, cv::Scalar(60, 110, 160), 25), grain, 40);
    if (style == "crate") {
      cv::rectangle(img, {w / 12, h / 12}, {w - w / 12, h - h / 12}, cv::Scalar(30, 60, 90),
                    w / 20);
      cv::line(img, {w / 12, h / 12}, {w - w / 12, h - h / 12}, cv::Scalar(30, 60, 90), w / 20);
    }
    return img;
  }
  if (style == "door") {
    cv::Mat img(h, w, CV_8UC3, cv::Scalar(70, 90, 120));
    cv::rectangle(img, {w / 10, h / 12}, {w - w / 10, h / 2 - h / 24}, cv::Scalar(55, 70, 95),
                  cv::FILLED);
    cv::rectangle(img, {w / 10, h / 2 + h / 24}, {w - w / 10, h - h / 12}, cv::Scalar(55, 70, 95),
                  cv::FILLED);
    cv::circle(img, {w - w / 6, h / 2}, w / 25 + 2, cv::Scalar(180, 180, 190), cv::FILLED);
    return img;
  }
  if (style == "floor") {
    cv::Mat img = shade(cv::Scalar(120, 130, 140), fractal_noise(rng, w, h, 32, 6, 0.65), 30);
    const int tile = w / 8;
    for (int x = 0; x < w; x += tile) cv::line(img, {x, 0}, {x, h}, cv::Scalar(80, 85, 90), 2);
    for (int y = 0; y < h; y += tile) cv::line(img, {0, y}, {w, y}, cv::Scalar(80, 85, 90), 2);
    return img;
  }
  if (style == "ceiling") {
    cv::Mat img = shade(cv::Scalar(225, 225, 225), fractal_noise(rng, w, h, 8, 4, 0.5), 6);
    const int tile = w / 10;
    for (int x = 0; x < w; x += tile) cv::line(img, {x, 0}, {x, h}, cv::Scalar(190, 190, 190), 2);
    for (int y = 0; y < h; y += tile) cv::line(img, {0, y}, {w, y}, cv::Scalar(190, 190, 190), 2);
    return img;
  }
  throw InputError(
      "unknown texture style '" + style +
      "' (office, plain, concrete, wood, metal, crate, door, floor, ceiling, poster; a wall "
      "may also be glass)");
}

}  // namespace retrace::sim
