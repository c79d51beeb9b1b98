#include "sim/camera_model.hpp"

#include "retrace/common/config.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace retrace::sim {

namespace {

constexpr double kGamma = 2.2;  // the renderer's (and a camera's) encoding, near enough sRGB

/// 8-bit grey to linear radiance (0-1).
const cv::Mat& linear_lut() {
  static const cv::Mat lut = [] {
    cv::Mat l(1, 256, CV_32F);
    for (int i = 0; i < 256; ++i) l.at<float>(i) = static_cast<float>(std::pow(i / 255.0, kGamma));
    return l;
  }();
  return lut;
}

cv::Mat to_linear(const cv::Mat& grey) {
  cv::Mat out;
  cv::LUT(grey, linear_lut(), out);  // a float table gives a float image
  return out;
}

/// A horizontal box of `length` pixels (fractional: the two end taps weighted by the rest).
cv::Mat box_kernel(double length) {
  const int n = 2 * static_cast<int>(std::ceil((length - 1) / 2)) + 1;  // odd, >= length
  cv::Mat k(1, n, CV_32F, cv::Scalar(1));
  const double end = (length - (n - 2)) / 2;  // weight of each end tap
  k.at<float>(0) = k.at<float>(n - 1) = static_cast<float>(end);
  return k / cv::sum(k)[0];
}

}  // namespace

std::optional<std::string> CameraModelConfig::problem() const {
  const std::pair<bool, std::string> rules[] = {
      {model == "ideal" || model == "realistic",
       "model must be ideal or realistic, not '" + model + "'"},
      {exposure_target > 0 && exposure_target < 1, "exposure_target must be in (0, 1)"},
      {exposure_lag_s >= 0 && exposure_lag_s <= 60, "exposure_lag_s must be in [0, 60]"},
      {reference_exposure_ms > 0 && reference_exposure_ms <= 1000,
       "reference_exposure_ms must be in (0, 1000]"},
      {min_exposure_ms > 0 && min_exposure_ms <= max_exposure_ms && max_exposure_ms <= 1000,
       "min_exposure_ms and max_exposure_ms must satisfy 0 < min <= max <= 1000"},
      {max_gain >= 1 && max_gain <= 1000, "max_gain must be in [1, 1000]"},
      {full_well_e >= 10 && full_well_e <= 1e7, "full_well_e must be in [10, 1e7]"},
      {read_noise_e >= 0 && read_noise_e <= 1000, "read_noise_e must be in [0, 1000]"},
      {vignetting >= 0 && vignetting < 1, "vignetting must be in [0, 1)"}};
  for (const auto& [ok, what] : rules)
    if (!ok) return "camera." + what;
  return std::nullopt;
}

CameraModel::CameraModel(CameraModelConfig cfg, uint64_t seed)
    : cfg_(std::move(cfg)), rng_(seed), exposure_ms_(cfg_.reference_exposure_ms) {
  if (const auto p = cfg_.problem()) throw InputError("camera model: " + *p);
}

void CameraModel::expose(cv::Mat& left, cv::Mat* right, double t_s, double yaw_rate, double fx) {
  if (!cfg_.enabled() || left.empty()) return;
  CV_Assert(left.type() == CV_8UC1);
  if (vignette_.size() != left.size()) {
    // Brightness falls with the square of the distance from the centre, by `vignetting` at the
    // corners (cos^4 falloff, to second order).
    vignette_.create(left.size(), CV_32F);
    const double cx = (left.cols - 1) / 2.0, cy = (left.rows - 1) / 2.0;
    const double r2max = cx * cx + cy * cy;
    for (int y = 0; y < left.rows; ++y)
      for (int x = 0; x < left.cols; ++x)
        vignette_.at<float>(y, x) = static_cast<float>(
            1 - cfg_.vignetting * ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / r2max);
  }
  const double blur_px = cfg_.motion_blur ? std::abs(yaw_rate) * exposure_ms_ * 1e-3 * fx : 0;
  const double dt = last_t_s_ < 0 ? -1 : t_s - last_t_s_;
  last_t_s_ = t_s;
  const double mean_out = develop(left, blur_px);
  if (right && !right->empty()) develop(*right, blur_px);
  meter(mean_out, dt);
}

double CameraModel::develop(cv::Mat& grey, double blur_px) {
  cv::Mat lin = to_linear(grey);
  // What the meter reads: the exposed brightness before blur and noise.
  const double mean_out = cv::mean(lin.mul(vignette_))[0] * factor_;
  if (blur_px > 1)
    cv::filter2D(lin, lin, CV_32F, box_kernel(blur_px), {-1, -1}, 0, cv::BORDER_REFLECT);
  lin = lin.mul(vignette_) * factor_;
  // Shot noise (Poisson in the electrons collected, normal at these counts) and read noise, in
  // output units: variance = gain * x / full_well + (gain * read / full_well)^2.
  cv::Mat var = lin * (gain_ / cfg_.full_well_e);
  var = cv::max(var, 0) + std::pow(gain_ * cfg_.read_noise_e / cfg_.full_well_e, 2);
  cv::Mat sigma, noise(lin.size(), CV_32F);
  cv::sqrt(var, sigma);
  cv::RNG rng(rng_());
  rng.fill(noise, cv::RNG::NORMAL, 0, 1);
  lin += noise.mul(sigma);
  cv::Mat clipped = cv::min(cv::max(lin, 0), 1), encoded;
  cv::pow(clipped, 1 / kGamma, encoded);
  encoded.convertTo(grey, CV_8U, 255);
  return mean_out;
}

void CameraModel::meter(double mean_linear, double dt) {
  const double target = std::pow(cfg_.exposure_target, kGamma);
  const double want = factor_ * target / std::max(mean_linear, 1e-6);
  // First-order approach in log exposure; the first frame is metered at once (a camera starts
  // from its last setting, not from a guess).
  const double a = dt < 0 || cfg_.exposure_lag_s <= 0 ? 1 : 1 - std::exp(-dt / cfg_.exposure_lag_s);
  factor_ *= std::pow(want / factor_, a);
  const double t_ref = cfg_.reference_exposure_ms;
  factor_ = std::clamp(factor_, cfg_.min_exposure_ms / t_ref,
                       cfg_.max_exposure_ms / t_ref * cfg_.max_gain);
  exposure_ms_ = std::clamp(factor_ * t_ref, cfg_.min_exposure_ms, cfg_.max_exposure_ms);
  gain_ = std::max(1.0, factor_ * t_ref / exposure_ms_);
}

}  // namespace retrace::sim
