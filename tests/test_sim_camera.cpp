// The simulated camera's exposure, noise, motion blur and vignetting, on synthetic images (no
// rendering): each property is what a real camera shows, measured on the images it gives.
#include "retrace/common/config.hpp"
#include "sim/camera_model.hpp"
#include "sim/scenario.hpp"
#include "sim/world.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>

using namespace retrace;
using namespace retrace::sim;

namespace {

CameraModelConfig realistic() {
  CameraModelConfig c;
  c.model = "realistic";
  return c;
}

/// Standard deviation of a flat patch's grey in the image's centre (where vignetting is flat).
double centre_noise(const cv::Mat& grey) {
  cv::Scalar mean, sd;
  cv::meanStdDev(grey(cv::Rect(grey.cols / 2 - 20, grey.rows / 2 - 20, 40, 40)), mean, sd);
  return sd[0];
}

double centre_mean(const cv::Mat& grey) {
  return cv::mean(grey(cv::Rect(grey.cols / 2 - 20, grey.rows / 2 - 20, 40, 40)))[0];
}

/// Sum of absolute horizontal differences: what a horizontal smear removes.
double horizontal_detail(const cv::Mat& grey) {
  cv::Mat dx;
  cv::Sobel(grey, dx, CV_32F, 1, 0);
  return cv::sum(cv::abs(dx))[0];
}

}  // namespace

TEST(SimCamera, IdealLeavesTheRenderedImageAsItIs) {
  CameraModel cam(CameraModelConfig{}, 1);
  cv::Mat img(120, 160, CV_8UC1);
  cv::randu(img, 0, 255);
  const cv::Mat before = img.clone();
  cam.expose(img, nullptr, 0.0, 1.0, 100);
  EXPECT_EQ(cv::norm(img, before, cv::NORM_INF), 0);
}

// The auto exposure brings a dark scene to the target grey, by longer exposure and then gain, and
// the noise that the gain amplifies grows as the light falls.
TEST(SimCamera, DarkerScenesAreExposedUpAndGetNoisier) {
  double last_noise = 0;
  for (const int level : {160, 60, 20, 6}) {
    CameraModel cam(realistic(), 2);
    cv::Mat out;
    for (int f = 0; f < 40; ++f) {  // 4 s at 10 Hz: settled
      out = cv::Mat(240, 320, CV_8UC1, cv::Scalar(level));
      cam.expose(out, nullptr, 0.1 * f, 0, 230);
    }
    const double mean = centre_mean(out) / 255, noise = centre_noise(out);
    std::printf("scene grey %3d: exposure %5.2f ms, gain %5.2f, centre grey %.2f, noise %.2f\n",
                level, cam.exposure_ms(), cam.gain(), mean, noise);
    if (level >= 20) {
      EXPECT_NEAR(mean, realistic().exposure_target, 0.08) << level;
    }
    EXPECT_GT(noise, last_noise) << level;
    last_noise = noise;
  }
  // At the darkest the gain is at its limit: the image stays darker than the target.
  CameraModel cam(realistic(), 3);
  cv::Mat out;
  for (int f = 0; f < 40; ++f) {
    out = cv::Mat(240, 320, CV_8UC1, cv::Scalar(1));
    cam.expose(out, nullptr, 0.1 * f, 0, 230);
  }
  EXPECT_DOUBLE_EQ(cam.gain(), realistic().max_gain);
  EXPECT_LT(centre_mean(out) / 255, realistic().exposure_target - 0.1);
}

// After the light drops, the first frames are too dark and the exposure catches up over about
// three time constants.
TEST(SimCamera, AutoExposureLagsBehindAChangeOfLight) {
  CameraModelConfig cfg = realistic();
  cfg.exposure_lag_s = 0.5;
  CameraModel cam(cfg, 4);
  cv::Mat out;
  double t = 0;
  for (int f = 0; f < 30; ++f, t += 0.1) {
    out = cv::Mat(240, 320, CV_8UC1, cv::Scalar(150));
    cam.expose(out, nullptr, t, 0, 230);
  }
  const double settled = centre_mean(out);
  std::vector<double> after;
  for (int f = 0; f < 30; ++f, t += 0.1) {
    out = cv::Mat(240, 320, CV_8UC1, cv::Scalar(60));
    cam.expose(out, nullptr, t, 0, 230);
    after.push_back(centre_mean(out));
  }
  EXPECT_LT(after[0], 0.75 * settled);             // the first dark frame: old exposure
  EXPECT_LT(after[2], after[8]);                   // catching up
  EXPECT_NEAR(after.back(), settled, 0.06 * 255);  // 3 s later: back at the target
}

// Turning smears the image horizontally, more the faster it turns and the longer the exposure (a
// dim scene: 30 ms, 3.5 px at 0.5 rad/s with fx = 230 px).
TEST(SimCamera, TurningBlursHorizontallyAndVignettingDarkensTheCorners) {
  cv::Mat scene(240, 320, CV_8UC1);
  for (int y = 0; y < scene.rows; ++y)
    for (int x = 0; x < scene.cols; ++x)
      scene.at<uint8_t>(y, x) = static_cast<uint8_t>(((x / 4 + y / 4) % 2) ? 50 : 15);
  CameraModelConfig cfg = realistic();
  cfg.read_noise_e = 0, cfg.full_well_e = 1e7;  // noise out of the way of the blur measurement
  double last = 1e18;
  for (const double yaw_rate : {0.0, 0.5, 1.5}) {
    CameraModel cam(cfg, 5);
    cv::Mat out = scene.clone();
    cam.expose(out, nullptr, 0, yaw_rate, 230);  // the first frame is metered at once
    out = scene.clone();
    cam.expose(out, nullptr, 0.1, yaw_rate, 230);
    const double detail = horizontal_detail(out);
    EXPECT_LT(detail, last) << yaw_rate;
    last = detail;
  }
  cfg.motion_blur = false;
  CameraModel still(cfg, 6);
  cv::Mat flat(240, 320, CV_8UC1, cv::Scalar(120));
  still.expose(flat, nullptr, 0, 2.0, 230);
  const double corner = cv::mean(flat(cv::Rect(0, 0, 10, 10)))[0];
  // Linear brightness at the corner is (1 - vignetting) of the centre's; grey is gamma-encoded.
  EXPECT_NEAR(corner / centre_mean(flat), std::pow(1 - cfg.vignetting, 1 / 2.2), 0.03);
}

TEST(SimCamera, StereoPairsShareTheExposureButNotTheNoise) {
  CameraModel cam(realistic(), 7);
  cv::Mat left(240, 320, CV_8UC1, cv::Scalar(30)), right = left.clone();
  cam.expose(left, &right, 0, 0, 230);
  EXPECT_NEAR(centre_mean(left), centre_mean(right), 2.0);
  EXPECT_GT(cv::norm(left, right, cv::NORM_L1), 0);
  // The same seed gives the same images.
  CameraModel again(realistic(), 7);
  cv::Mat l2(240, 320, CV_8UC1, cv::Scalar(30)), r2 = l2.clone();
  again.expose(l2, &r2, 0, 0, 230);
  EXPECT_EQ(cv::norm(left, l2, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(right, r2, cv::NORM_INF), 0);
}

TEST(SimCamera, ScenarioCameraSettingsAreParsedAndChecked) {
  const char* base =
      "name: t\nwalls: [{a: [0, -1], b: [5, -1]}]\nteach: {route: [[0, 0], [3, 0]]}\n";
  const Scenario s = parse_scenario(
      std::string(base) + "camera: {model: realistic, max_gain: 8, motion_blur: false}\n",
      "t.yaml");
  EXPECT_TRUE(s.camera.enabled());
  EXPECT_EQ(s.camera.max_gain, 8);
  EXPECT_FALSE(s.camera.motion_blur);
  EXPECT_FALSE(parse_scenario(base, "t.yaml").camera.enabled());  // ideal unless asked
  for (const char* bad : {"camera: {model: fisheye}", "camera: {vignetting: 1.5}",
                          "camera: {max_exposure: 3}", "camera: {min_exposure_ms: 50}"}) {
    try {
      parse_scenario(std::string(base) + bad + "\n", "t.yaml");
      ADD_FAILURE() << bad << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("camera"), std::string::npos) << e.what();
    }
  }
}

// A night: the ambient light and the camera's headlight off at repeat, the ceiling lights on.
TEST(SimCamera, AmbientScaleDimsTheHeadlightAndAmbientOnlyAtRepeat) {
  const std::string base =
      "name: t\nwalls: [{a: [0, -1], b: [5, -1]}]\nlights: [{pos: [1, 0, 2.4], intensity: 0.5}]\n"
      "teach: {route: [[0, 0], [3, 0]]}\n";
  const Scenario s = parse_scenario(base + "repeat: {ambient_scale: 0}\n", "t.yaml");
  EXPECT_EQ(s.repeat.ambient_scale, 0);
  const auto teach = build_world(s, Phase::Teach, RobotGeometry{}, WorldOptions{}, s.start_pose());
  const auto night = build_world(s, Phase::Repeat, RobotGeometry{}, WorldOptions{}, s.start_pose());
  EXPECT_NE(teach.xml.find("headlight ambient=\"0.300 0.300 0.300\" diffuse=\"0.400"),
            std::string::npos);
  EXPECT_NE(night.xml.find("headlight ambient=\"0.000 0.000 0.000\" diffuse=\"0.000"),
            std::string::npos);
  EXPECT_NE(night.xml.find("diffuse=\"0.500 0.500 0.500\""), std::string::npos);  // the ceiling's
  EXPECT_THROW(parse_scenario(base + "repeat: {ambient_scale: -1}\n", "t.yaml"), InputError);
}
