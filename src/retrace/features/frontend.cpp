#include "retrace/features/frontend.hpp"

#include "retrace/common/config.hpp"

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstring>
#include <limits>
#include <numeric>
#include <random>

namespace retrace {
namespace {

constexpr int kPatchRadius = 15;           // BRIEF pairs lie within a 31x31 patch
constexpr int kBorder = kPatchRadius + 2;  // keypoints this far from the border are describable

/// BRIEF test pairs: 256 point pairs drawn once from an isotropic Gaussian (sigma = S/5, S = 31),
/// Calonder et al.'s "G II" sampling, with a fixed seed so descriptors are reproducible.
const std::vector<std::array<int8_t, 4>>& brief_pattern() {
  static const auto pattern = [] {
    std::mt19937 rng(0x5EEDu);
    std::normal_distribution<double> g(0.0, 31.0 / 5.0);
    auto draw = [&] {
      return static_cast<int8_t>(
          std::clamp(std::lround(g(rng)), long{-kPatchRadius}, long{kPatchRadius}));
    };
    std::vector<std::array<int8_t, 4>> p(256);
    for (auto& q : p) q = {draw(), draw(), draw(), draw()};
    return p;
  }();
  return pattern;
}

Descriptor brief_at(const cv::Mat& smooth, int x, int y) {
  Descriptor d{0, 0, 0, 0};
  const auto& pat = brief_pattern();
  for (int i = 0; i < 256; ++i) {
    const auto& q = pat[i];
    const uint8_t a = smooth.at<uint8_t>(y + q[1], x + q[0]);
    const uint8_t b = smooth.at<uint8_t>(y + q[3], x + q[2]);
    if (a < b) d[i >> 6] |= uint64_t{1} << (i & 63);
  }
  return d;
}

}  // namespace

std::vector<size_t> grid_filter(const std::vector<Keypoint>& pts, int width, int height,
                                int cell_px, int per_cell) {
  cell_px = std::max(1, cell_px);
  const int cols = (width + cell_px - 1) / cell_px, rows = (height + cell_px - 1) / cell_px;
  std::vector<std::vector<size_t>> cells(static_cast<size_t>(std::max(1, cols * rows)));
  for (size_t i = 0; i < pts.size(); ++i) {
    const int cx = std::clamp(static_cast<int>(pts[i].x) / cell_px, 0, cols - 1);
    const int cy = std::clamp(static_cast<int>(pts[i].y) / cell_px, 0, rows - 1);
    cells[cy * cols + cx].push_back(i);
  }
  std::vector<size_t> kept;
  for (auto& c : cells) {
    std::sort(c.begin(), c.end(), [&](size_t a, size_t b) {
      return pts[a].score != pts[b].score ? pts[a].score > pts[b].score : a < b;
    });
    for (int k = 0; k < per_cell && k < static_cast<int>(c.size()); ++k) kept.push_back(c[k]);
  }
  std::sort(kept.begin(), kept.end());
  return kept;
}

Frontend::Frontend(FrontendConfig cfg) : cfg_(std::move(cfg)) {
  cfg_.validate(ConfigCheck("frontend config"));
}

std::vector<Keypoint> Frontend::detect(const cv::Mat& grey, int budget_total) const {
  std::vector<cv::KeyPoint> raw;
  // Adaptive threshold: texture-poor images (the corridor) still get enough corners.
  for (int th = cfg_.fast_threshold;; th = std::max(cfg_.min_fast_threshold, th / 2)) {
    raw.clear();
    cv::FAST(grey, raw, th, true);
    if (static_cast<int>(raw.size()) >= budget_total || th <= cfg_.min_fast_threshold) break;
  }
  std::vector<Keypoint> pts;
  pts.reserve(raw.size());
  for (const auto& k : raw)
    if (k.pt.x >= kBorder && k.pt.y >= kBorder && k.pt.x < grey.cols - kBorder &&
        k.pt.y < grey.rows - kBorder)
      pts.push_back({k.pt.x, k.pt.y, k.response, 0});
  if (static_cast<int>(pts.size()) <= budget_total) return pts;
  // Even spread: a share of the budget per grid cell, the rest to the strongest leftovers.
  const int cell_w = (grey.cols + cfg_.grid_cols - 1) / cfg_.grid_cols;
  const int cell_h = (grey.rows + cfg_.grid_rows - 1) / cfg_.grid_rows;
  const int per_cell = std::max(1, budget_total / (cfg_.grid_cols * cfg_.grid_rows));
  std::vector<std::vector<size_t>> cells(cfg_.grid_cols * cfg_.grid_rows);
  for (size_t i = 0; i < pts.size(); ++i) {
    const int cx = std::min(cfg_.grid_cols - 1, static_cast<int>(pts[i].x) / cell_w);
    const int cy = std::min(cfg_.grid_rows - 1, static_cast<int>(pts[i].y) / cell_h);
    cells[cy * cfg_.grid_cols + cx].push_back(i);
  }
  std::vector<char> taken(pts.size(), 0);
  std::vector<size_t> rest;
  int budget = budget_total;
  for (auto& c : cells) {
    std::sort(c.begin(), c.end(), [&](size_t a, size_t b) { return pts[a].score > pts[b].score; });
    for (size_t k = 0; k < c.size(); ++k) {
      if (static_cast<int>(k) < per_cell && budget > 0) {
        taken[c[k]] = 1;
        --budget;
      } else {
        rest.push_back(c[k]);
      }
    }
  }
  std::sort(rest.begin(), rest.end(), [&](size_t a, size_t b) {
    return pts[a].score != pts[b].score ? pts[a].score > pts[b].score : a < b;
  });
  for (size_t k = 0; k < rest.size() && budget > 0; ++k, --budget) taken[rest[k]] = 1;
  std::vector<Keypoint> out;
  out.reserve(budget_total);
  for (size_t i = 0; i < pts.size(); ++i)
    if (taken[i]) out.push_back(pts[i]);
  return out;
}

void Frontend::describe(const cv::Mat& grey, std::vector<Keypoint>& kps,
                        std::vector<Descriptor>& out) const {
  out.resize(kps.size());
  if (cfg_.descriptor == DescriptorType::Orb) {
    std::vector<cv::KeyPoint> cv_kps;
    for (const auto& k : kps) cv_kps.emplace_back(cv::Point2f(k.x, k.y), 31.f, -1.f, k.score);
    cv::Mat desc;
    cv::ORB::create()->compute(grey, cv_kps, desc);
    // ORB may drop keypoints; keep the ones it described.
    kps.clear();
    out.resize(cv_kps.size());
    for (size_t i = 0; i < cv_kps.size(); ++i) {
      kps.push_back({cv_kps[i].pt.x, cv_kps[i].pt.y, cv_kps[i].response, 0});
      std::memcpy(out[i].data(), desc.ptr(static_cast<int>(i)), 32);
    }
    return;
  }
  cv::Mat smooth;
  cv::GaussianBlur(grey, smooth, cv::Size(9, 9), 2.0, 2.0, cv::BORDER_REFLECT);
  for (size_t i = 0; i < kps.size(); ++i)
    out[i] = brief_at(smooth, static_cast<int>(std::lround(kps[i].x)),
                      static_cast<int>(std::lround(kps[i].y)));
}

FrameFeatures Frontend::extract(const cv::Mat& grey) const {
  if (grey.empty()) throw InputError("frontend: empty image");
  if (grey.type() != CV_8UC1) throw InputError("frontend: expected an 8-bit grey image");
  if (grey.cols < 2 * kBorder + 8 || grey.rows < 2 * kBorder + 8)
    throw InputError("frontend: image too small for features");
  FrameFeatures f;
  f.width = grey.cols;
  f.height = grey.rows;
  const int levels = std::max(1, cfg_.pyramid_levels);
  // Budget per level proportional to its area, as in ORB's pyramid.
  std::vector<double> share(levels);
  double total = 0;
  for (int l = 0; l < levels; ++l) total += share[l] = std::pow(cfg_.pyramid_scale, -2.0 * l);
  cv::Mat level_img = grey;
  for (int l = 0; l < levels; ++l) {
    if (l > 0) {
      const double s = std::pow(cfg_.pyramid_scale, l);
      cv::resize(grey, level_img,
                 cv::Size(static_cast<int>(grey.cols / s), static_cast<int>(grey.rows / s)), 0, 0,
                 cv::INTER_AREA);
      if (level_img.cols < 2 * kBorder + 8 || level_img.rows < 2 * kBorder + 8) break;
    }
    const int budget = levels == 1
                           ? cfg_.max_features
                           : std::max(1, static_cast<int>(cfg_.max_features * share[l] / total));
    std::vector<Keypoint> kps = detect(level_img, budget);
    std::vector<Descriptor> desc;
    describe(level_img, kps, desc);
    const float s = static_cast<float>(std::pow(cfg_.pyramid_scale, l));
    for (size_t i = 0; i < kps.size(); ++i) {
      kps[i].x *= s, kps[i].y *= s, kps[i].level = l;
      f.keypoints.push_back(kps[i]);
      f.descriptors.push_back(desc[i]);
    }
  }
  f.points.assign(f.keypoints.size(),
                  Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
  return f;
}

namespace {
/// Bilinear sample of an 8-bit image.
inline double sample(const cv::Mat& img, double x, int y) {
  const int x0 = static_cast<int>(std::floor(x));
  const double fx = x - x0;
  const uint8_t* row = img.ptr<uint8_t>(y);
  return (1 - fx) * row[x0] + fx * row[x0 + 1];
}
}  // namespace

/// Sub-pixel refinement of a disparity by 1-D Gauss-Newton on the zero-mean patch difference
/// (Lucas-Kanade along the epipolar line); removes the parabola fit's pixel-locking bias.
std::optional<double> refine_disparity(const cv::Mat& left, const cv::Mat& right, int u, int v,
                                       double d0, int r) {
  double d = d0;
  const int n = (2 * r + 1) * (2 * r + 1);
  for (int it = 0; it < 5; ++it) {
    if (u - d - r - 2 < 0 || u - d + r + 2 >= right.cols) return std::nullopt;
    double ml = 0, mr = 0;
    for (int y = -r; y <= r; ++y)
      for (int x = -r; x <= r; ++x)
        ml += left.at<uint8_t>(v + y, u + x), mr += sample(right, u + x - d, v + y);
    ml /= n, mr /= n;
    double num = 0, den = 0;
    for (int y = -r; y <= r; ++y)
      for (int x = -r; x <= r; ++x) {
        const double xr = u + x - d;
        const double res = (left.at<uint8_t>(v + y, u + x) - ml) - (sample(right, xr, v + y) - mr);
        const double g =
            0.5 * (sample(right, xr + 1, v + y) - sample(right, xr - 1, v + y));  // dR/dx
        num += g * res;  // d res / d d = +g
        den += g * g;
      }
    if (den < 1e-6) return std::nullopt;
    const double step = -num / den;
    d += std::clamp(step, -0.5, 0.5);
    if (std::abs(d - d0) > 1.0) return std::nullopt;
    if (std::abs(step) < 1e-3) break;
  }
  return d;
}

std::optional<double> match_disparity(const cv::Mat& left, const cv::Mat& right, int u, int v,
                                      int max_disparity, const FrontendConfig& cfg) {
  const int r = cfg.stereo_window / 2;
  if (v - r < 0 || v + r >= left.rows || u - r < 0 || u + r >= left.cols) return std::nullopt;
  const int n = (2 * r + 1) * (2 * r + 1);
  // Left patch, zero-mean.
  std::vector<float> lp(n);
  double mean = 0;
  for (int y = -r, k = 0; y <= r; ++y)
    for (int x = -r; x <= r; ++x, ++k) mean += lp[k] = left.at<uint8_t>(v + y, u + x);
  mean /= n;
  double var = 0;
  for (auto& p : lp) p -= static_cast<float>(mean), var += p * p;
  if (var < n * 4.0) return std::nullopt;  // flat patch: disparity is unobservable
  const int dmax = std::min(max_disparity, u - r);
  if (dmax < 1) return std::nullopt;
  std::vector<double> score(dmax + 1, -1.0);
  for (int d = 0; d <= dmax; ++d) {
    double sum = 0, sum2 = 0, cross = 0;
    for (int y = -r, k = 0; y <= r; ++y) {
      const uint8_t* row = right.ptr<uint8_t>(v + y) + (u - d);
      for (int x = -r; x <= r; ++x, ++k) {
        const double q = row[x];
        sum += q, sum2 += q * q, cross += lp[k] * q;
      }
    }
    const double rvar = sum2 - sum * sum / n;
    if (rvar > 1e-6) score[d] = cross / std::sqrt(var * rvar);
  }
  const int best = static_cast<int>(std::max_element(score.begin(), score.end()) - score.begin());
  if (score[best] < cfg.min_zncc || best == 0 || best == dmax) return std::nullopt;
  for (int d = 0; d <= dmax; ++d)
    if (std::abs(d - best) > 1 && score[d] > score[best] - cfg.uniqueness) return std::nullopt;
  // Parabola through the three scores around the peak: sub-pixel disparity.
  const double a = score[best - 1], b = score[best], c = score[best + 1];
  const double den = a - 2 * b + c;
  const double offset = den < -1e-9 ? 0.5 * (a - c) / den : 0.0;
  const double d0 = best + std::clamp(offset, -0.5, 0.5);
  return refine_disparity(left, right, u, v, d0, r).value_or(d0);
}

void Frontend::triangulate_stereo(FrameFeatures& f, const cv::Mat& left, const cv::Mat& right,
                                  const StereoCamera& cam) const {
  if (right.empty() || right.size() != left.size() || right.type() != CV_8UC1)
    throw InputError("frontend: right image missing or not matching the left image");
  const auto& K = cam.left;
  const int max_d = static_cast<int>(std::ceil(K.fx * cam.baseline / cfg_.min_depth));
  for (size_t i = 0; i < f.size(); ++i) {
    const auto& kp = f.keypoints[i];
    auto d = match_disparity(left, right, static_cast<int>(std::lround(kp.x)),
                             static_cast<int>(std::lround(kp.y)), max_d, cfg_);
    if (!d) continue;
    // Disparity was measured at the rounded pixel; depth belongs to that pixel's ray.
    const double z = cam.depth_from_disparity(*d);
    if (z < cfg_.min_depth || z > cfg_.max_depth) continue;
    const Vec3 p = K.backproject(Vec2(std::lround(kp.x), std::lround(kp.y)), z);
    f.points[i] = p.cast<float>();
  }
}

void Frontend::points_from_depth(FrameFeatures& f, const cv::Mat& depth,
                                 const PinholeCamera& cam) const {
  if (depth.empty()) throw InputError("frontend: empty depth image");
  for (size_t i = 0; i < f.size(); ++i) {
    const int u = static_cast<int>(std::lround(f.keypoints[i].x)),
              v = static_cast<int>(std::lround(f.keypoints[i].y));
    if (u < 0 || v < 0 || u >= depth.cols || v >= depth.rows) continue;
    double z = depth.type() == CV_32F   ? depth.at<float>(v, u)
               : depth.type() == CV_16U ? depth.at<uint16_t>(v, u) * 1e-3
                                        : std::numeric_limits<double>::quiet_NaN();
    if (!(z >= cfg_.min_depth && z <= cfg_.max_depth)) continue;
    f.points[i] = cam.backproject(Vec2(u, v), z).cast<float>();
  }
}

void FrontendConfig::validate(const ConfigCheck& c) const {
  c.in_range("max_features", max_features, 1, 100000);
  c.in_range("fast_threshold", fast_threshold, 1, 255);
  c.in_range("min_fast_threshold", min_fast_threshold, 1, fast_threshold);
  c.in_range("grid_cols", grid_cols, 1, 256);
  c.in_range("grid_rows", grid_rows, 1, 256);
  if (descriptor != DescriptorType::Brief && descriptor != DescriptorType::Orb)
    c.fail("descriptor", "must be brief or orb");
  c.in_range("pyramid_levels", pyramid_levels, 1, 16);
  c.in_range("pyramid_scale", pyramid_scale, 1, 4);
  if (pyramid_levels > 1 && pyramid_scale <= 1)
    c.fail("pyramid_scale", "must be > 1 when pyramid_levels > 1");
  c.in_range("stereo_window", stereo_window, 3, 51);
  if (stereo_window % 2 == 0) c.fail("stereo_window", "must be odd");
  c.positive("min_depth", min_depth);
  c.less("min_depth", min_depth, "max_depth", max_depth);
  c.in_range("min_zncc", min_zncc, -1, 1);
  c.in_range("uniqueness", uniqueness, 0, 2);
}

}  // namespace retrace
