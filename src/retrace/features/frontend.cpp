#include "retrace/features/frontend.hpp"

#include "retrace/common/buckets.hpp"
#include "retrace/common/config.hpp"

#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstring>
#include <limits>
#include <random>

namespace retrace {
namespace {

constexpr int kPatchRadius = 15;           // BRIEF pairs lie within a 31x31 patch
constexpr int kBorder = kPatchRadius + 2;  // keypoints this far from the border are describable
constexpr int kFastRadius = 3;             // FAST's circle: it finds no corner closer to a border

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

/// The pattern as byte offsets from the keypoint for a given row step: two loads per test, no
/// per-sample address arithmetic. [2i] and [2i + 1] are test i's two points.
std::array<int, 512> brief_offsets(size_t step) {
  std::array<int, 512> off{};
  const auto& pat = brief_pattern();
  const int s = static_cast<int>(step);
  for (int i = 0; i < 256; ++i) {
    off[2 * i] = pat[i][1] * s + pat[i][0];
    off[2 * i + 1] = pat[i][3] * s + pat[i][2];
  }
  return off;
}

Descriptor brief_at(const uint8_t* centre, const std::array<int, 512>& off) {
  Descriptor d{0, 0, 0, 0};
  for (int w = 0; w < 4; ++w) {
    uint64_t bits = 0;
    for (int b = 0; b < 64; ++b) {
      const int i = w * 64 + b;
      bits |= static_cast<uint64_t>(centre[off[2 * i]] < centre[off[2 * i + 1]]) << b;
    }
    d[w] = bits;
  }
  return d;
}

/// Sizes of the pyramid levels: level l is the image scaled by 1 / scale^l.
cv::Size level_size(const cv::Mat& grey, double scale, int l) {
  const double s = std::pow(scale, l);
  return {static_cast<int>(grey.cols / s), static_cast<int>(grey.rows / s)};
}

/// Buffers reused from one image to the next (per thread, as extract() is const and may run on
/// several threads): fresh ones cost a page fault per 4 KB on every image.
struct Scratch {
  std::vector<cv::Mat> levels;           ///< pyramid levels 1, 2, ...
  std::vector<uint8_t> smooth, widened;  ///< BRIEF's smoothed image; the image widened for it
  std::vector<cv::KeyPoint> raw;
  /// Per pyramid level: did the last image's detection at fast_threshold give enough corners
  /// (-1: no image yet)? Consecutive images of a drive are alike, so this predicts which detection
  /// to run first. A cost choice only: the corners are the same either way.
  std::array<int8_t, 16> high_sufficed;
  Scratch() { high_sufficed.fill(-1); }
};
Scratch& scratch() {
  thread_local Scratch s;
  return s;
}

/// The scale pyramid, each level resized bilinearly from the full image. An area resize costs
/// about eight times as much at these non-integer factors; resizing each level from the one above
/// (as ORB does) is as fast but gave worse KITTI PnP directions. Stops before a level too small to
/// hold a describable feature. Levels past 0 live in scratch().
std::vector<cv::Mat> build_pyramid(const cv::Mat& grey, int levels, double scale) {
  std::vector<cv::Mat> pyr{grey};
  auto& store = scratch().levels;
  store.resize(static_cast<size_t>(std::max(0, levels - 1)));
  for (int l = 1; l < levels; ++l) {
    const cv::Size sz = level_size(grey, scale, l);
    if (sz.width < 2 * kBorder + 8 || sz.height < 2 * kBorder + 8) break;
    cv::resize(grey, store[l - 1], sz, 0, 0, cv::INTER_LINEAR);
    pyr.push_back(store[l - 1]);
  }
  return pyr;
}

/// The levels 0..n-1 (each smaller than the one before) shared out over at most `threads`
/// groups (at least 2 levels and 2 threads), one per thread: each level to the group with the
/// least area so far, which keeps the largest group's area near the smallest possible.
std::vector<std::vector<int>> level_groups(const std::vector<double>& area, int n, int threads) {
  const int count = std::clamp(threads, 1, n);
  std::vector<std::vector<int>> groups(static_cast<size_t>(count));
  std::vector<double> load(static_cast<size_t>(count), 0.0);
  for (int l = 0; l < n; ++l) {
    const auto g = static_cast<size_t>(std::min_element(load.begin(), load.end()) - load.begin());
    groups[g].push_back(l);
    load[g] += area[static_cast<size_t>(l)];
  }
  return groups;
}

}  // namespace

/// The 9x9, sigma 2 Gaussian of `grey` with reflected borders, as cv::GaussianBlur computes it
/// (its bit-exact 8-bit path). That path's cost per pixel grows with the width's remainder
/// modulo 64, as if the rest of each row after whole blocks of 64 ran pixel by pixel: up to 1.8x
/// just short of a multiple of 64 (measured on this machine's OpenCV 4.6). Images more than 8
/// columns past a multiple (all three coarser levels of a 640x480 image: 533, 444 and 370) are
/// blurred as a copy widened to a multiple of 64 by the mirrored columns that BORDER_REFLECT
/// would read: the image's own columns come out the same. Returns a view into scratch().
cv::Mat detail::brief_smoothing(const cv::Mat& grey) {
  constexpr int kLanes = 64, kCheapTail = 8, kRadius = 4;  // the kernel's half-width
  Scratch& sc = scratch();
  const int w = grey.cols;
  const bool widen = w % kLanes > kCheapTail && !grey.isSubmatrix();  // (a view takes another path)
  const int wide = widen ? (w + kRadius + kLanes - 1) / kLanes * kLanes : w;
  // Both images live in buffers kept across levels and images: a Mat per level size would be
  // freed and allocated again four times an image, and each time the heap is trimmed and grown,
  // its pages fault in anew.
  const size_t bytes = static_cast<size_t>(grey.rows) * static_cast<size_t>(wide);
  if (sc.smooth.size() < bytes) sc.smooth.resize(bytes);
  cv::Mat smooth(grey.rows, wide, CV_8UC1, sc.smooth.data());  // GaussianBlur writes into it
  if (!widen) {
    cv::GaussianBlur(grey, smooth, cv::Size(9, 9), 2.0, 2.0, cv::BORDER_REFLECT);
    return smooth;
  }
  if (sc.widened.size() < bytes) sc.widened.resize(bytes);
  cv::Mat widened(grey.rows, wide, CV_8UC1, sc.widened.data());
  for (int y = 0; y < grey.rows; ++y) {
    const uint8_t* src = grey.ptr<uint8_t>(y);
    uint8_t* dst = widened.ptr<uint8_t>(y);
    std::memcpy(dst, src, static_cast<size_t>(w));
    // BORDER_REFLECT: ...fgh|hgf...; columns past the kernel's reach only need to be defined.
    for (int x = w; x < wide; ++x) dst[x] = src[std::max(0, 2 * w - 1 - x)];
  }
  cv::GaussianBlur(widened, smooth, cv::Size(9, 9), 2.0, 2.0, cv::BORDER_REFLECT);
  return smooth(cv::Rect(0, 0, w, grey.rows));
}

std::vector<size_t> grid_filter(const std::vector<Keypoint>& pts, int width, int height,
                                int cell_px, int per_cell) {
  cell_px = std::max(1, cell_px);
  const int cols = (width + cell_px - 1) / cell_px, rows = (height + cell_px - 1) / cell_px;
  std::vector<uint32_t> cell(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    const int cx = std::clamp(static_cast<int>(pts[i].x) / cell_px, 0, cols - 1);
    const int cy = std::clamp(static_cast<int>(pts[i].y) / cell_px, 0, rows - 1);
    cell[i] = static_cast<uint32_t>(cy * cols + cx);
  }
  Buckets cells = bucket_by(cell, static_cast<size_t>(std::max(1, cols * rows)));
  std::vector<size_t> kept;
  for (size_t c = 0; c + 1 < cells.start.size(); ++c) {
    const auto first = cells.order.begin() + cells.start[c],
               last = cells.order.begin() + cells.start[c + 1];
    std::sort(first, last, [&](uint32_t a, uint32_t b) {
      return pts[a].score != pts[b].score ? pts[a].score > pts[b].score : a < b;
    });
    for (auto it = first; it != last && it - first < per_cell; ++it) kept.push_back(*it);
  }
  std::sort(kept.begin(), kept.end());
  return kept;
}

Frontend::Frontend(FrontendConfig cfg) : cfg_(std::move(cfg)) {
  cfg_.validate(ConfigCheck("frontend config"));
}

/// FAST corners at least kBorder from every edge, with the adaptive threshold applied: the first
/// of fast_threshold, its half, ... down to min_fast_threshold that yields `budget` corners, so
/// texture-poor images (the corridor) still get enough of them.
/// FAST's score is the highest threshold at which a pixel is still a corner, so the corners a
/// detection at threshold t finds are those of a detection at a lower one that score at least t:
/// one detection at the lowest threshold and a filter replace the repeated detections. A low
/// threshold costs three times a high one, so `try_high_first` (textured images, where the high
/// threshold usually suffices) tries it first; the corners are the same either way.
/// `high_sufficed` tells whether the high threshold alone gave `budget` corners.
std::vector<Keypoint> Frontend::fast_corners(const cv::Mat& grey, int budget, bool try_high_first,
                                             bool& high_sufficed) const {
  // FAST finds nothing within its circle's radius of the edge: a region kFastRadius wider than
  // the describable one gives the describable corners (on its edge line, non-maximum suppression
  // no longer sees the neighbours outside: a few more corners can survive there).
  const int m = kBorder - kFastRadius;
  const cv::Mat roi = grey(cv::Rect(m, m, grey.cols - 2 * m, grey.rows - 2 * m));
  std::vector<cv::KeyPoint>& raw = scratch().raw;
  bool done = false;
  if (try_high_first) {
    cv::FAST(roi, raw, cfg_.fast_threshold, true);
    done = static_cast<int>(raw.size()) >= budget || cfg_.fast_threshold <= cfg_.min_fast_threshold;
  }
  if (!done) cv::FAST(roi, raw, cfg_.min_fast_threshold, true);
  int th = cfg_.fast_threshold;
  auto count_at = [&](int t) {
    return std::count_if(raw.begin(), raw.end(), [&](const cv::KeyPoint& k) {
      return k.response >= static_cast<float>(t);
    });
  };
  high_sufficed = done || count_at(th) >= budget;
  while (th > cfg_.min_fast_threshold && count_at(th) < budget)
    th = std::max(cfg_.min_fast_threshold, th / 2);
  std::vector<Keypoint> pts;
  pts.reserve(raw.size());
  const auto off = static_cast<float>(m);
  for (const auto& k : raw)
    if (k.response >= static_cast<float>(th))
      pts.push_back({k.pt.x + off, k.pt.y + off, k.response, 0});
  return pts;
}

std::vector<Keypoint> Frontend::detect(const cv::Mat& grey, int budget_total, bool try_high_first,
                                       bool& high_sufficed) const {
  std::vector<Keypoint> pts = fast_corners(grey, budget_total, try_high_first, high_sufficed);
  const size_t n = pts.size();
  if (static_cast<int>(n) <= budget_total) return pts;
  // Even spread: a share of the budget per grid cell, the rest to the strongest leftovers.
  const int cell_w = (grey.cols + cfg_.grid_cols - 1) / cfg_.grid_cols;
  const int cell_h = (grey.rows + cfg_.grid_rows - 1) / cfg_.grid_rows;
  const int n_cells = cfg_.grid_cols * cfg_.grid_rows;
  const int per_cell = std::max(1, budget_total / n_cells);
  // Corners bucketed by cell, in detection order within a cell.
  std::vector<uint32_t> cell(n);
  for (size_t i = 0; i < n; ++i) {
    const int cx = std::min(cfg_.grid_cols - 1, static_cast<int>(pts[i].x) / cell_w);
    const int cy = std::min(cfg_.grid_rows - 1, static_cast<int>(pts[i].y) / cell_h);
    cell[i] = static_cast<uint32_t>(cy * cfg_.grid_cols + cx);
  }
  Buckets cells = bucket_by(cell, static_cast<size_t>(n_cells));
  // Ties in score go to the earlier corner, so the choice never depends on the sort's internals.
  auto stronger = [&](uint32_t a, uint32_t b) {
    return pts[a].score != pts[b].score ? pts[a].score > pts[b].score : a < b;
  };
  std::vector<char> taken(n, 0);
  std::vector<uint32_t> rest;
  rest.reserve(n);
  int budget = budget_total;
  for (int c = 0; c < n_cells; ++c) {
    const auto first = cells.order.begin() + cells.start[c],
               last = cells.order.begin() + cells.start[c + 1];
    const auto keep = std::min<std::ptrdiff_t>(last - first, std::min(per_cell, budget));
    std::partial_sort(first, first + keep, last, stronger);
    for (auto it = first; it != first + keep; ++it) taken[*it] = 1;
    budget -= static_cast<int>(keep);
    rest.insert(rest.end(), first + keep, last);
  }
  // Only which leftovers are the strongest matters (the output keeps detection order).
  const size_t extra = std::min(rest.size(), static_cast<size_t>(budget));
  if (extra < rest.size())
    std::nth_element(rest.begin(), rest.begin() + static_cast<std::ptrdiff_t>(extra), rest.end(),
                     stronger);
  for (size_t k = 0; k < extra; ++k) taken[rest[k]] = 1;
  std::vector<Keypoint> out;
  out.reserve(static_cast<size_t>(budget_total));
  for (size_t i = 0; i < n; ++i)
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
  if (cfg_.describe_scale < 1) return describe_coarse(grey, kps, out);
  // BRIEF's pre-smoothing (sigma = 2, Calonder et al.). A 9-tap triangular kernel of the same
  // variance runs in a third of the time but moved the KITTI PnP figures the wrong way.
  const cv::Mat smooth = detail::brief_smoothing(grey);
  const std::array<int, 512> off = brief_offsets(smooth.step[0]);
  for (size_t i = 0; i < kps.size(); ++i) {
    // FAST corners sit on whole pixels; the rounding only guards against a caller's keypoints.
    const int x = static_cast<int>(std::lround(kps[i].x)),
              y = static_cast<int>(std::lround(kps[i].y));
    out[i] = brief_at(smooth.ptr<uint8_t>(y) + x, off);
  }
}

void Frontend::describe_coarse(const cv::Mat& grey, const std::vector<Keypoint>& kps,
                               std::vector<Descriptor>& out) const {
  const double s = cfg_.describe_scale;
  const cv::Size small(std::max(1, static_cast<int>(std::lround(grey.cols * s))),
                       std::max(1, static_cast<int>(std::lround(grey.rows * s))));
  cv::Mat resized, padded;
  cv::resize(grey, resized, small, 0, 0, cv::INTER_AREA);
  // Corners kBorder from the full image's edge are nearer than that to the small one's: the
  // patch reaches into a mirrored margin.
  cv::copyMakeBorder(resized, padded, kBorder, kBorder, kBorder, kBorder, cv::BORDER_REFLECT);
  const cv::Mat smooth = detail::brief_smoothing(padded);
  const std::array<int, 512> off = brief_offsets(smooth.step[0]);
  const double sx = static_cast<double>(small.width) / grey.cols,
               sy = static_cast<double>(small.height) / grey.rows;
  for (size_t i = 0; i < kps.size(); ++i) {
    const int x = std::clamp(static_cast<int>(std::lround((kps[i].x + 0.5) * sx - 0.5)), 0,
                             small.width - 1) +
                  kBorder,
              y = std::clamp(static_cast<int>(std::lround((kps[i].y + 0.5) * sy - 0.5)), 0,
                             small.height - 1) +
                  kBorder;
    out[i] = brief_at(smooth.ptr<uint8_t>(y) + x, off);
  }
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
  const std::vector<cv::Mat> pyr = build_pyramid(grey, levels, cfg_.pyramid_scale);
  // Which detection runs first at a level: as on the last image at that level; on the first
  // image, as on the finer level before (coarser levels are sharper: when level 0 has enough
  // strong corners, they usually do too). Levels on other threads write only their own hint.
  auto& high_sufficed = scratch().high_sufficed;
  const int n_levels = static_cast<int>(pyr.size());
  std::vector<std::vector<Keypoint>> kps(static_cast<size_t>(n_levels));
  std::vector<std::vector<Descriptor>> desc(static_cast<size_t>(n_levels));
  auto run_level = [&](int l, bool finer_sufficed) {
    const int budget = levels == 1
                           ? cfg_.max_features
                           : std::max(1, static_cast<int>(cfg_.max_features * share[l] / total));
    int8_t& hint = high_sufficed[static_cast<size_t>(l)];
    bool sufficed = false;
    kps[l] = detect(pyr[l], budget, hint >= 0 ? hint > 0 : finer_sufficed, sufficed);
    hint = static_cast<int8_t>(sufficed);
    describe(pyr[l], kps[l], desc[l]);
    return sufficed;
  };
  if (cfg_.threads <= 1 || n_levels == 1) {
    bool finer_sufficed = true;
    for (int l = 0; l < n_levels; ++l) finer_sufficed = run_level(l, finer_sufficed);
  } else {
    const std::vector<std::vector<int>> groups = level_groups(share, n_levels, cfg_.threads);
    cv::parallel_for_(
        cv::Range(0, static_cast<int>(groups.size())),
        [&](const cv::Range& r) {
          for (int g = r.start; g < r.end; ++g)
            for (const int l : groups[g]) run_level(l, true);
        },
        static_cast<double>(groups.size()));
  }
  f.keypoints.reserve(static_cast<size_t>(cfg_.max_features));
  f.descriptors.reserve(static_cast<size_t>(cfg_.max_features));
  for (int l = 0; l < n_levels; ++l) {
    const float s = static_cast<float>(std::pow(cfg_.pyramid_scale, l));
    for (size_t i = 0; i < kps[l].size(); ++i) {
      Keypoint k = kps[l][i];
      k.x *= s, k.y *= s, k.level = l;
      f.keypoints.push_back(k);
      f.descriptors.push_back(desc[l][i]);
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
  if (!valid_describe_scale(describe_scale)) c.fail("describe_scale", "must be in (0.05, 1]");
  if (describe_scale < 1 && descriptor != DescriptorType::Brief)
    c.fail("describe_scale", "applies to the brief descriptor only");
  c.in_range("threads", threads, 1, 64);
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
