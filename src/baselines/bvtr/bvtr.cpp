#include "baselines/bvtr/bvtr.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace retrace::bvtr {
namespace {

SE3 rot_z(double a) {
  SE3 T = SE3::Identity();
  T.linear() = Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix();
  return T;
}

double yaw_of(const SE3& T) {
  return std::atan2(T.linear()(1, 0), T.linear()(0, 0));
}

Vec2 xy(const SE3& T) {
  return T.translation().head<2>();
}

}  // namespace

cv::Mat prepare_image(const cv::Mat& grey, const BvtrConfig& cfg) {
  if (grey.empty()) throw std::invalid_argument("bvtr::prepare_image: empty image");
  cv::Mat g = grey;
  if (g.channels() == 3) cv::cvtColor(grey, g, cv::COLOR_BGR2GRAY);
  cv::Mat small, f;
  cv::resize(g, small, cv::Size(cfg.image_width, cfg.image_height), 0, 0, cv::INTER_AREA);
  small.convertTo(f, CV_32F);
  // Mean and standard deviation over each pixel's patch_size x patch_size neighbourhood.
  const cv::Size k(cfg.patch_size, cfg.patch_size);
  cv::Mat mean, sq_mean;
  cv::boxFilter(f, mean, CV_32F, k, cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  cv::boxFilter(f.mul(f), sq_mean, CV_32F, k, cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  cv::Mat out(f.size(), CV_32F);
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) {
      const float m = mean.at<float>(y, x);
      const float var = sq_mean.at<float>(y, x) - m * m;
      const float sd = var > 1e-6f ? std::sqrt(var) : 0.f;
      const float v = sd > 0 ? (f.at<float>(y, x) - m) / sd : 0.f;
      out.at<float>(y, x) = std::clamp(v, -1.f, 1.f);
    }
  return out;
}

std::vector<double> correlation_profile(const cv::Mat& query, const cv::Mat& teach) {
  if (query.size() != teach.size() || query.type() != CV_32F || teach.type() != CV_32F)
    throw std::invalid_argument("bvtr::compare_images: images of different size or type");
  const int half = query.cols / 2;
  cv::Mat padded, result;
  cv::copyMakeBorder(teach, padded, 0, 0, half, half, cv::BORDER_CONSTANT, cv::Scalar(0));
  // Sliding the query over the padded teach image: position i puts query column x over teach
  // column x + i - half, so the query's content is shifted by half - i relative to the teach's.
  cv::matchTemplate(padded, query, result, cv::TM_CCOEFF_NORMED);
  std::vector<double> prof(result.cols);
  for (int i = 0; i < result.cols; ++i) {
    const float c = result.at<float>(0, result.cols - 1 - i);  // index 0 = shift -half
    prof[i] = std::isfinite(c) ? c : -1.0;
  }
  return prof;
}

ShiftMatch compare_images(const cv::Mat& query, const cv::Mat& teach) {
  const auto prof = correlation_profile(query, teach);
  const int half = query.cols / 2;
  ShiftMatch m;
  for (size_t i = 0; i < prof.size(); ++i)
    // Ties: the smallest shift wins (a textureless view should not turn the robot).
    if (prof[i] > m.correlation ||
        (prof[i] == m.correlation && std::abs(static_cast<int>(i) - half) < std::abs(m.shift_px)))
      m.correlation = prof[i], m.shift_px = static_cast<int>(i) - half;
  return m;
}

bool Teacher::wants_keyframe(const Pose2& odom) const {
  if (route_.empty()) return true;
  const Pose2& last = route_.back().pose;
  return std::hypot(odom.x - last.x, odom.y - last.y) >= cfg_.keyframe_spacing_m ||
         std::abs(wrap_angle(odom.yaw - last.yaw)) >= cfg_.keyframe_angle_deg * M_PI / 180;
}

void Teacher::add(const cv::Mat& grey, const Pose2& odom) {
  route_.push_back({prepare_image(grey, cfg_), odom});
}

void Teacher::add_final(const cv::Mat& grey, const Pose2& odom) {
  if (!route_.empty()) {
    const Pose2& last = route_.back().pose;
    if (std::hypot(odom.x - last.x, odom.y - last.y) < 1e-3 &&
        std::abs(wrap_angle(odom.yaw - last.yaw)) < 1e-3) {
      route_.back().image = prepare_image(grey, cfg_);
      return;
    }
  }
  add(grey, odom);
}

Command drive_to_pose(const Pose2& robot, const Pose2& goal, bool stop_at_goal,
                      const BvtrConfig& cfg) {
  const double dx = goal.x - robot.x, dy = goal.y - robot.y;
  const double rho = std::hypot(dx, dy);
  const double alpha = wrap_angle(std::atan2(dy, dx) - robot.yaw);
  const double beta = wrap_angle(goal.yaw - robot.yaw - alpha);
  Command c;
  if (rho < cfg.turn_radius_m) {
    // At the goal: turn on the spot to its heading.
    c.w = std::clamp(cfg.k_turn * wrap_angle(goal.yaw - robot.yaw), -cfg.max_w, cfg.max_w);
    return c;
  }
  c.v = cfg.k_rho * rho;
  c.w = cfg.k_alpha * alpha + cfg.k_beta * beta;
  if (!stop_at_goal || c.v > cfg.max_v || std::abs(c.w) > cfg.max_w) {
    // Scale both to the limits, keeping the law's turn rate (curvature).
    const double curvature = c.w / c.v;  // v > 0 here
    const double v_at_max_w = cfg.max_w / std::max(1e-9, std::abs(curvature));
    c.v = std::min(cfg.max_v, v_at_max_w);
    // Driving through a goal ahead: not slower than min_v (w then saturates).
    if (!stop_at_goal && std::abs(alpha) < M_PI / 4) c.v = std::max(c.v, cfg.min_v);
    c.w = std::clamp(curvature * c.v, -cfg.max_w, cfg.max_w);
  }
  return c;
}

Repeater::Repeater(std::vector<Keyframe> route, double fov_rad, BvtrConfig cfg)
    : route_(std::move(route)), fov_(fov_rad), cfg_(cfg) {
  if (route_.empty()) throw std::invalid_argument("bvtr::Repeater: empty route");
  if (!(fov_ > 0)) throw std::invalid_argument("bvtr::Repeater: field of view must be positive");
}

bool Repeater::turning(size_t i) const {
  if (i == 0) return false;
  const SE3 d = route_[i - 1].pose.to_se3().inverse() * route_[i].pose.to_se3();
  return d.translation().head<2>().norm() < cfg_.turning_goal_ratio * cfg_.keyframe_spacing_m;
}

bool Repeater::stop_at_current() const {
  return turning(index_) || index_ + 1 == route_.size();
}

Pose2 Repeater::target() const {
  if (stop_at_current()) return Pose2::from_se3(goal_);
  SE3 ahead = SE3::Identity();
  ahead.translation().x() = cfg_.lookahead_ratio * cfg_.keyframe_spacing_m;
  return Pose2::from_se3(goal_ * ahead);
}

void Repeater::advance() {
  const size_t old = index_;
  if (index_ + 1 >= route_.size()) {
    finished_ = true;
    return;
  }
  ++index_;
  last_goal_ = goal_;
  // next goal = current goal x inverse(previous teach pose) x next teach pose
  goal_ = goal_ * route_[old].pose.to_se3().inverse() * route_[index_].pose.to_se3();
}

bool Repeater::skip_goal() {
  if (finished_ || index_ + 1 >= route_.size()) return false;
  advance();
  return true;
}

std::vector<Pose2> Repeater::goals_ahead(size_t n) const {
  std::vector<Pose2> out;
  SE3 g = goal_;
  for (size_t i = index_; i < route_.size() && out.size() < n; ++i) {
    if (i > index_) g = g * route_[i - 1].pose.to_se3().inverse() * route_[i].pose.to_se3();
    out.push_back(Pose2::from_se3(g));
  }
  return out;
}

void Repeater::correct(const Pose2& odom, StepInfo& info) {
  const SE3 C = odom.to_se3();
  const Vec2 seg = xy(goal_) - xy(last_goal_);
  const double u =
      seg.squaredNorm() > 1e-12 ? (xy(C) - xy(last_goal_)).dot(seg) / seg.squaredNorm() : 0.0;
  // Compare with the teach images around the current segment.
  const long n = static_cast<long>(route_.size());
  const long i = static_cast<long>(index_);
  const long lo = std::max(0L, i - 1 - cfg_.search_range);
  const long hi = std::min(n - 1, i + cfg_.search_range);
  std::vector<double> corr(hi - lo + 1), heading(hi - lo + 1);
  for (long j = lo; j <= hi; ++j) {
    const ShiftMatch m = compare_images(image_, route_[j].image);
    corr[j - lo] = m.correlation;
    heading[j - lo] = shift_to_heading(m.shift_px, fov_, image_.cols);
    info.correlation = std::max(info.correlation, m.correlation);
    ++info.comparisons;
  }
  if (turning(index_)) return;  // turns on the spot are driven by odometry alone

  // Heading: blend the offsets of the previous and next teach images by u. The camera turned
  // left of the taught view means the robot must turn right: rotate the goal clockwise.
  double rotation = 0;
  const double c0 = corr[i - 1 - lo], c1 = corr[i - lo];
  if (u >= 0 && u <= 1 && std::max(c0, c1) >= cfg_.recognition_threshold) {
    const double offset = (1 - u) * heading[i - 1 - lo] + u * heading[i - lo];
    rotation = -cfg_.rotation_gain * offset;
  }

  // Along the path: where the correlations put the robot between the teach images (teach image
  // j at j - i + 0.5 in units of spacing, the segment's middle at 0), against where u puts it.
  double weight_sum = 0, pos = 0;
  for (long j = lo; j <= hi; ++j) {
    const double c = std::max(0.0, corr[j - lo] - cfg_.recognition_threshold);
    weight_sum += c;
    pos += c * (static_cast<double>(j - i) + 0.5);
  }
  double path_distance = 0;  // positive: lengthen the way to the goal
  if (weight_sum > 0) {
    const double error = pos / weight_sum - (u - 0.5);  // > 0: the images say we are ahead
    path_distance = -cfg_.path_gain * error * cfg_.keyframe_spacing_m;
  }
  SE3 offset = C.inverse() * goal_;
  const double dist = offset.translation().head<2>().norm();
  if (dist < 1e-9 || -path_distance > dist) {
    advance();
    return;
  }
  const double scale = (dist + path_distance) / dist;
  offset = rot_z(rotation) * offset;
  offset.translation() *= scale;
  goal_ = C * offset;
  info.heading_correction = rotation;
  info.path_correction = scale;
}

StepInfo Repeater::update(const cv::Mat& grey, const Pose2& odom) {
  StepInfo info;
  if (!started_) {
    // The route is anchored at the robot's pose now: goal 0 is here.
    started_ = true;
    const SE3 anchor = odom.to_se3() * route_.front().pose.to_se3().inverse();
    last_goal_ = anchor * route_.front().pose.to_se3();
    index_ = 0;
    goal_ = last_goal_;
    if (route_.size() > 1) {
      index_ = 1;
      goal_ = anchor * route_[1].pose.to_se3();
    } else {
      finished_ = true;
    }
  }
  if (!finished_ && !grey.empty()) {
    image_ = prepare_image(grey, cfg_);
    correct(odom, info);
  }
  if (!finished_) {
    const Pose2 t = target();
    const SE3 delta = odom.to_se3().inverse() * t.to_se3();
    const double dist = delta.translation().head<2>().norm();
    const bool final_goal = index_ + 1 == route_.size();
    bool reached = false;
    if (!pass_by_projection_) {
      reached = dist < cfg_.lookahead_ratio * cfg_.keyframe_spacing_m &&
                std::abs(yaw_of(delta)) < cfg_.goal_theta_tolerance_deg * M_PI / 180;
    } else {
      // Without heading control: the goal is passed when the robot is beyond it along the
      // segment (and not far from it), or close to the target; the route's end must be met.
      const Vec2 seg = xy(goal_) - xy(last_goal_);
      const Vec2 rel = Vec2(odom.x, odom.y) - xy(goal_);
      const double to_goal = rel.norm();
      const bool beyond = seg.squaredNorm() > 1e-12 && rel.dot(seg) > 0;
      reached = final_goal ? to_goal < cfg_.planner_final_reach_m ||
                                 (beyond && to_goal < 2 * cfg_.planner_final_reach_m)
                           : dist < cfg_.lookahead_ratio * cfg_.keyframe_spacing_m ||
                                 (beyond && to_goal < cfg_.planner_pass_radius_m);
    }
    if (reached) advance();
  }
  info.finished = finished_;
  info.goal_index = index_;
  info.target = target();
  info.stop_at_goal = stop_at_current();
  return info;
}

Command Repeater::step(const cv::Mat& grey, const Pose2& odom, StepInfo* info) {
  const StepInfo s = update(grey, odom);
  if (info) *info = s;
  if (s.finished) return {};
  return drive_to_pose(odom, s.target, s.stop_at_goal, cfg_);
}

}  // namespace retrace::bvtr
