#include "bag.hpp"

#include "convert.hpp"
#include "retrace/common/binary_io.hpp"
#include "retrace/common/config.hpp"
#include "retrace/io/run_dir.hpp"

#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <tf2_msgs/TFMessage.h>

#include <map>

namespace retrace::ros1 {
namespace {

// Stamps of a run directory's frames in the bag: run times may start at 0, bag times may not.
constexpr double kBagEpoch = 1.0;

struct Timed {
  double t;
  Pose2 pose;
};

/// Pose at `t` interpolated in a time-sorted list; nothing outside it (beyond `slack`).
std::optional<Pose2> pose_at(const std::vector<Timed>& list, double t, double slack = 0.05) {
  if (list.empty() || t < list.front().t - slack || t > list.back().t + slack) return std::nullopt;
  auto after = std::lower_bound(list.begin(), list.end(), t,
                                [](const Timed& a, double x) { return a.t < x; });
  if (after == list.begin()) return after->pose;
  if (after == list.end()) return list.back().pose;
  const auto before = std::prev(after);
  const double span = after->t - before->t;
  const double f = span > 0 ? (t - before->t) / span : 1.0;
  const double dyaw = std::remainder(after->pose.yaw - before->pose.yaw, 2 * M_PI);
  return Pose2{before->pose.x + f * (after->pose.x - before->pose.x),
               before->pose.y + f * (after->pose.y - before->pose.y), before->pose.yaw + f * dyaw};
}

struct SmallMessages {
  std::vector<Timed> odom, ground_truth;
  std::vector<std::pair<double, LaserScan>> scans;
  std::optional<LaserGeometry> laser;
  std::string laser_frame;
  std::optional<sensor_msgs::CameraInfo> left_info, right_info;
  std::map<std::string, SE3> from_base;  ///< /tf_static children of the base frame
};

SmallMessages read_small(rosbag::Bag& bag, const BagTopics& t) {
  SmallMessages s;
  rosbag::View view(bag, rosbag::TopicQuery({t.odom, t.scan, t.ground_truth, t.left_info,
                                             t.right_info, "/tf_static"}));
  for (const rosbag::MessageInstance& m : view) {
    const std::string& topic = m.getTopic();
    if (auto o = m.instantiate<nav_msgs::Odometry>()) {
      const Timed p{o->header.stamp.toSec(), to_pose2(o->pose.pose)};
      if (!p.pose.finite()) continue;
      (topic == t.odom ? s.odom : s.ground_truth).push_back(p);
    } else if (auto l = m.instantiate<sensor_msgs::LaserScan>()) {
      if (!s.laser) s.laser = to_laser_geometry(*l), s.laser_frame = l->header.frame_id;
      if (s.laser && static_cast<int>(l->ranges.size()) == s.laser->count)
        s.scans.emplace_back(l->header.stamp.toSec(), to_scan(*l));
    } else if (auto i = m.instantiate<sensor_msgs::CameraInfo>()) {
      if (topic == t.left_info && !s.left_info) s.left_info = *i;
      if (topic == t.right_info && !s.right_info) s.right_info = *i;
    } else if (auto tf = m.instantiate<tf2_msgs::TFMessage>()) {
      for (const auto& tr : tf->transforms)
        if (tr.header.frame_id == t.base_frame || "/" + tr.header.frame_id == t.base_frame)
          s.from_base[tr.child_frame_id] = to_se3(tr.transform);
    }
  }
  auto by_time = [](const Timed& a, const Timed& b) { return a.t < b.t; };
  std::sort(s.odom.begin(), s.odom.end(), by_time);
  std::sort(s.ground_truth.begin(), s.ground_truth.end(), by_time);
  return s;
}

Calibration calibration_from(const SmallMessages& s, const std::string& camera_frame,
                             const BagTopics& t, const std::string& bag) {
  Calibration c;
  if (!s.left_info) throw InputError(bag + ": no camera info on " + t.left_info);
  const auto cam = to_pinhole(*s.left_info);
  if (!cam) throw InputError(bag + ": unusable projection matrix on " + t.left_info);
  c.stereo.left = *cam;
  if (s.right_info)
    if (const auto b = stereo_baseline(*s.right_info)) c.stereo.baseline = *b;
  const auto cam_tf = s.from_base.find(camera_frame);
  if (cam_tf == s.from_base.end())
    throw InputError(bag + ": no /tf_static transform " + t.base_frame + " -> " + camera_frame);
  c.T_robot_camera = cam_tf->second;
  if (s.laser) {
    c.laser = *s.laser;
    const auto laser_tf = s.from_base.find(s.laser_frame);
    if (laser_tf == s.from_base.end())
      throw InputError(bag + ": no /tf_static transform " + t.base_frame + " -> " + s.laser_frame);
    c.laser.T_robot_laser = Pose2::from_se3(laser_tf->second);
  }
  return c;
}

}  // namespace

BagImportSummary import_bag(const std::filesystem::path& path, const std::filesystem::path& out,
                            const BagTopics& t) {
  rosbag::Bag bag;
  try {
    bag.open(path.string(), rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw InputError("cannot open bag " + path.string() + ": " + e.what());
  }
  check_writable_dir(out, "output run directory");  // before reading the bag, not after it
  const SmallMessages s = read_small(bag, t);
  if (s.odom.empty()) throw InputError(path.string() + ": no odometry on " + t.odom);
  BagImportSummary sum;
  sum.laser = !s.scans.empty();
  sum.ground_truth = !s.ground_truth.empty();

  // Left images and their partner (right or depth) by stamp; frames in stamp order.
  std::map<ros::Time, sensor_msgs::Image::ConstPtr> left, right, depth;
  std::string camera_frame;
  {
    rosbag::View view(bag, rosbag::TopicQuery({t.left, t.right, t.depth}));
    for (const rosbag::MessageInstance& m : view) {
      auto img = m.instantiate<sensor_msgs::Image>();
      if (!img) continue;
      if (m.getTopic() == t.left) {
        left[img->header.stamp] = img;
        if (camera_frame.empty()) camera_frame = img->header.frame_id;
      } else {
        (m.getTopic() == t.right ? right : depth)[img->header.stamp] = img;
      }
    }
  }
  if (left.empty()) throw InputError(path.string() + ": no images on " + t.left);
  sum.right = !right.empty();
  sum.depth = right.empty() && !depth.empty();
  if (!sum.right && !sum.depth)
    throw InputError(path.string() + ": neither right images (" + t.right + ") nor depth (" +
                     t.depth + ")");
  if (s.left_info && !s.left_info->header.frame_id.empty())
    camera_frame = s.left_info->header.frame_id;
  const Calibration calib = calibration_from(s, camera_frame, t, path.string());

  RunDirWriter writer(out, calib, sum.right);
  for (const auto& [stamp, l] : left) {
    const double time = stamp.toSec();
    const auto odom = pose_at(s.odom, time);
    const auto& partners = sum.right ? right : depth;
    const auto partner = partners.find(stamp);
    if (!odom || partner == partners.end()) {
      ++sum.skipped;
      continue;
    }
    std::string why;
    const cv::Mat grey = to_grey(*l, &why);
    const cv::Mat other = sum.right ? to_grey(*partner->second, &why) : cv::Mat();
    const cv::Mat d = sum.depth ? to_depth(*partner->second, &why) : cv::Mat();
    if (grey.empty() || (sum.right && other.empty()) || (sum.depth && d.empty()))
      throw InputError(path.string() + ": image at " + std::to_string(time) + " s: " + why);
    FrameRecord rec;
    rec.index = sum.frames;
    rec.time_s = time;
    rec.odom = *odom;
    rec.ground_truth = pose_at(s.ground_truth, time);
    LaserScan scan;
    if (!s.scans.empty()) {
      auto nearest = std::min_element(s.scans.begin(), s.scans.end(), [&](auto& a, auto& b) {
        return std::abs(a.first - time) < std::abs(b.first - time);
      });
      scan = nearest->second;
      scan.time_s = nearest->first;
    }
    writer.add(rec, grey, other, scan, d);
    ++sum.frames;
  }
  writer.close();
  return sum;
}

int export_bag(const std::filesystem::path& run_dir, const std::filesystem::path& path,
               const BagTopics& t) {
  const RunDir run(run_dir);
  const Calibration& c = run.calibration();
  rosbag::Bag bag;
  try {
    bag.open(path.string(), rosbag::bagmode::Write);
  } catch (const rosbag::BagException& e) {
    throw InputError("cannot write bag " + path.string() + ": " + e.what());
  }
  const ros::Time t0(kBagEpoch + std::max(0.0, run.frames().front().time_s));
  tf2_msgs::TFMessage statics;
  auto add_static = [&](const std::string& child, const SE3& T) {
    geometry_msgs::TransformStamped tr;
    tr.header.stamp = t0;
    tr.header.frame_id = t.base_frame;
    tr.child_frame_id = child;
    tr.transform = to_transform(T);
    statics.transforms.push_back(tr);
  };
  SE3 T_left_right = SE3::Identity();
  T_left_right.translation() = Vec3(c.stereo.baseline, 0, 0);
  add_static("camera_left_optical", c.T_robot_camera);
  add_static("camera_right_optical", c.T_robot_camera * T_left_right);
  add_static("laser", c.laser.T_robot_laser.to_se3());
  bag.write("/tf_static", t0, statics);
  for (size_t i = 0; i < run.frames().size(); ++i) {
    const FrameRecord& f = run.frames()[i];
    const ros::Time stamp(kBagEpoch + f.time_s);
    std_msgs::Header h;
    h.stamp = stamp;
    h.frame_id = t.base_frame;
    nav_msgs::Odometry odom;
    odom.header = h;
    odom.header.frame_id = "odom";
    odom.child_frame_id = t.base_frame;
    odom.pose.pose = to_pose(f.odom);
    bag.write(t.odom, stamp, odom);
    tf2_msgs::TFMessage tf;
    geometry_msgs::TransformStamped tr;
    tr.header = odom.header;
    tr.child_frame_id = t.base_frame;
    tr.transform = to_transform(f.odom.to_se3());
    tf.transforms.push_back(tr);
    bag.write("/tf", stamp, tf);
    if (f.ground_truth) {
      nav_msgs::Odometry gt = odom;
      gt.header.frame_id = "world";
      gt.pose.pose = to_pose(*f.ground_truth);
      bag.write(t.ground_truth, stamp, gt);
    }
    if (run.has_laser()) {
      h.frame_id = "laser";
      bag.write(t.scan, stamp, from_scan(run.laser(static_cast<int>(i)), c.laser, h));
    }
    h.frame_id = "camera_left_optical";
    bag.write(t.left_info, stamp, from_pinhole(c.stereo.left, 0, h));
    bag.write(t.left, stamp, from_image(run.left(static_cast<int>(i)), h));
    if (run.has_right()) {
      h.frame_id = "camera_right_optical";
      bag.write(t.right_info, stamp, from_pinhole(c.stereo.left, c.stereo.baseline, h));
      bag.write(t.right, stamp, from_image(run.right(static_cast<int>(i)), h));
    }
    if (run.has_depth()) {  // beside the right images when the run has both (sim record --depth)
      sensor_msgs::Image d;
      const cv::Mat m = run.depth(static_cast<int>(i));
      d.header = h;
      d.height = m.rows, d.width = m.cols;
      d.encoding = "32FC1";
      d.step = m.cols * sizeof(float);
      d.data.assign(m.datastart, m.dataend);
      bag.write(t.depth, stamp, d);
    }
  }
  bag.close();
  return static_cast<int>(run.frames().size());
}

}  // namespace retrace::ros1
