#pragma once
// What a real camera does to the light that reaches it, applied to the rendered images: auto
// exposure that lags behind a change of light and raises the gain once the exposure time is at its
// longest, shot and read noise (which grow as the light falls, since fewer electrons carry the
// same grey), motion blur from the robot's turning during the exposure, and vignetting. The
// renderer's image stands for the scene's radiance at a reference exposure; `ideal` (the default)
// leaves it as it is.
#include <opencv2/core.hpp>

#include <cstdint>
#include <optional>
#include <random>
#include <string>

namespace retrace::sim {

struct CameraModelConfig {
  std::string model = "ideal";        ///< ideal | realistic
  double exposure_target = 0.45;      ///< mean grey (0-1) the auto exposure aims at
  double exposure_lag_s = 0.5;        ///< time constant of the auto exposure's approach
  double reference_exposure_ms = 10;  ///< the exposure at which the rendered image is right
  double max_exposure_ms = 30;        ///< longest exposure time; beyond it the gain rises
  double min_exposure_ms = 0.05;
  double max_gain = 16;       ///< analogue gain limit (a darker scene stays dark)
  double full_well_e = 6000;  ///< electrons of a saturated pixel at gain 1
  double read_noise_e = 6;    ///< read noise, electrons (standard deviation)
  double vignetting = 0.35;   ///< brightness lost at the image's corners (0: none)
  bool motion_blur = true;    ///< horizontal smear from turning during the exposure
  bool enabled() const { return model == "realistic"; }
  /// What is wrong with the settings ("camera.max_gain must be ..."), or nothing.
  std::optional<std::string> problem() const;
};

/// The state of one camera (a stereo pair shares one: exposure and gain are set together).
class CameraModel {
 public:
  CameraModel(CameraModelConfig cfg, uint64_t seed);

  /// The exposed image of rendered grey images (CV_8UC1, left and optionally right, modified in
  /// place) taken at time `t_s` while the camera turns at `yaw_rate` rad/s, its focal length `fx`
  /// pixels. Updates the auto exposure from this frame for the next (as real ones meter).
  void expose(cv::Mat& left, cv::Mat* right, double t_s, double yaw_rate, double fx);

  double exposure_ms() const { return exposure_ms_; }
  double gain() const { return gain_; }
  const CameraModelConfig& config() const { return cfg_; }

 private:
  /// Exposes one image in place; returns its mean brightness before blur and noise (linear).
  double develop(cv::Mat& grey, double blur_px);
  void meter(double mean_linear, double dt);

  CameraModelConfig cfg_;
  std::mt19937_64 rng_;
  double factor_ = 1;  ///< exposure time x gain, relative to the reference exposure
  double exposure_ms_, gain_ = 1;
  double last_t_s_ = -1;
  cv::Mat vignette_;  ///< per-pixel factor, built for the image size in use
};

}  // namespace retrace::sim
