// Teach refuses recordings that cannot make a correct map, naming the file, frame and field, and
// skips (and counts) frames it can do without. Each test crafts its run directory in a temp dir.
#include "retrace/datasets/kitti_import.hpp"
#include "retrace/datasets/tum_import.hpp"
#include "retrace/io/run_dir.hpp"
#include "retrace/io/run_teach.hpp"
#include "support/scratch.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>

using namespace retrace;
namespace fs = std::filesystem;

namespace {

constexpr int kFrames = 40;

/// A textured fronto-parallel scene 4 m ahead: the right image is the left shifted by the
/// disparity fx * b / z, so stereo finds 3D points.
fs::path make_run(const std::string& name, bool odometry_matches_images = true) {
  const fs::path dir = test::scratch_path("teach_input_" + name);
  fs::remove_all(dir);
  Calibration c;
  c.stereo.left.width = 320, c.stereo.left.height = 240;
  c.stereo.left.fx = c.stereo.left.fy = 250, c.stereo.left.cx = 160, c.stereo.left.cy = 120;
  c.stereo.baseline = 0.128;  // 8 px at 4 m
  c.T_robot_camera.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  c.T_robot_camera.translation() = Vec3(0.1, 0, 0.3);
  RunDirWriter w(dir, c, true);
  cv::Mat big(240, 560, CV_8U);
  cv::RNG rng(5);
  rng.fill(big, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(big, big, cv::Size(5, 5), 1.2);
  for (int i = 0; i < kFrames; ++i) {
    // The camera slides right 4 px per frame: 4 * z / fx = 0.064 m along camera x, robot -y.
    const int shift = 4 * i;
    const cv::Mat left = big(cv::Rect(40 + shift, 0, 320, 240)).clone();
    const cv::Mat right = big(cv::Rect(40 + shift + 8, 0, 320, 240)).clone();
    FrameRecord r;
    r.index = i, r.time_s = 0.1 * i;
    r.odom = odometry_matches_images ? Pose2{0, -0.064 * i, 0} : Pose2{0.064 * i, 0, 0};
    w.add(r, left, right, LaserScan{r.time_s, std::vector<float>(361, 5.0f)});
  }
  w.close();
  return dir;
}

/// Removes the crafted run directory when the test ends.
struct TempRun {
  explicit TempRun(fs::path p) : path(std::move(p)) {}
  ~TempRun() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  fs::path path;
};

const Vocabulary& teach_vocabulary() {
  static const Vocabulary v =
      Vocabulary::load(fs::path(RETRACE_SOURCE_DIR) / "data/vocab/default.rvoc");
  return v;
}

/// Teaches and returns the InputError's message ("" when it succeeded).
std::string teach_error(const fs::path& dir) {
  try {
    const RunDir run(dir);
    RunTeachReport rep;
    teach_run(run, teach_vocabulary(), TeachConfig{}, rep);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

nlohmann::json read_json(const fs::path& f) {
  std::ifstream in(f);
  return nlohmann::json::parse(in);
}

void write_json(const fs::path& f, const nlohmann::json& j) {
  std::ofstream(f) << j.dump(2);
}

std::vector<std::string> read_lines(const fs::path& f) {
  std::ifstream in(f);
  std::vector<std::string> out;
  std::string l;
  while (std::getline(in, l)) out.push_back(l);
  return out;
}

void write_lines(const fs::path& f, const std::vector<std::string>& lines) {
  std::ofstream out(f);
  for (const auto& l : lines) out << l << "\n";
}

void set_T(const fs::path& dir, const std::vector<double>& T) {
  auto j = read_json(dir / "calibration.json");
  j["T_robot_camera"] = T;
  write_json(dir / "calibration.json", j);
}

#define EXPECT_MENTIONS(msg, ...)                \
  for (const char* part : {__VA_ARGS__})         \
  EXPECT_NE((msg).find(part), std::string::npos) \
      << "'" << (msg) << "' does not mention '" << part << "'"

}  // namespace

TEST(TeachInput, AcceptsTheWellFormedRun) {
  const TempRun tmp(make_run("good"));
  const fs::path& dir = tmp.path;
  const RunDir run(dir);
  RunTeachReport rep;
  const Map map = teach_run(run, teach_vocabulary(), TeachConfig{}, rep);
  EXPECT_GE(map.size(), 2u);
  EXPECT_EQ(rep.non_finite_odometry, 0);
  EXPECT_GT(rep.edges.checked, 0);
  EXPECT_EQ(rep.edges.disagree, 0);
}

TEST(TeachInput, ReportsOdometryEdgesThatVisionContradicts) {
  // Odometry says forward, the images say sideways: every verified edge disagrees.
  const TempRun tmp(make_run("contradicted", false));
  const fs::path& dir = tmp.path;
  const RunDir run(dir);
  RunTeachReport rep;
  teach_run(run, teach_vocabulary(), TeachConfig{}, rep);
  EXPECT_GT(rep.edges.disagree, 0);
  EXPECT_EQ(rep.edges.agree, 0);
  EXPECT_EQ(rep.edges.disagreements.size(), static_cast<size_t>(rep.edges.disagree));
}

TEST(TeachInput, RefusesImagesOfAnotherSize) {
  const TempRun tmp(make_run("size"));
  const fs::path& dir = tmp.path;
  cv::imwrite((dir / "left" / "000000.png").string(), cv::Mat(120, 160, CV_8U, cv::Scalar(9)));
  const std::string e = teach_error(dir);
  EXPECT_MENTIONS(e, "left/000000.png", "frame 0", "160x120", "camera.width");
}

TEST(TeachInput, RefusesIdentityExtrinsics) {
  const TempRun tmp(make_run("identity"));
  const fs::path& dir = tmp.path;
  set_T(dir, {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1});
  EXPECT_MENTIONS(teach_error(dir), "calibration.json", "T_robot_camera", "identity");
}

TEST(TeachInput, RefusesAllZeroExtrinsics) {
  const TempRun tmp(make_run("zero"));
  const fs::path& dir = tmp.path;
  set_T(dir, std::vector<double>(16, 0.0));
  EXPECT_MENTIONS(teach_error(dir), "calibration.json", "T_robot_camera", "rotation");
}

TEST(TeachInput, RefusesZeroNegativeOrMissingBaseline) {
  for (const char* what : {"zero", "negative", "missing"}) {
    const TempRun tmp(make_run(std::string("baseline_") + what));
    const fs::path& dir = tmp.path;
    auto j = read_json(dir / "calibration.json");
    if (std::string(what) == "missing")
      j["camera"].erase("baseline");
    else
      j["camera"]["baseline"] = std::string(what) == "zero" ? 0.0 : -0.12;
    write_json(dir / "calibration.json", j);
    EXPECT_MENTIONS(teach_error(dir), "calibration.json", "camera.baseline");
  }
}

TEST(TeachInput, RefusesWhenNoImageIsReadable) {
  const TempRun tmp(make_run("unreadable"));
  const fs::path& dir = tmp.path;
  for (int i = 0; i < kFrames; ++i) std::ofstream(dir / "left" / image_name(i)) << "not a png";
  EXPECT_MENTIONS(teach_error(dir), "no readable image", "left");
}

TEST(TeachInput, RefusesDecreasingOrDuplicateTimestamps) {
  for (const bool duplicate : {false, true}) {
    const TempRun tmp(make_run(duplicate ? "time_dup" : "time_back"));
    const fs::path& dir = tmp.path;
    auto lines = read_lines(dir / "frames.csv");
    // Line 12 of the file is frame 10: give it the time of frame 9 (or earlier).
    std::string& l = lines[11];
    const size_t a = l.find(','), b = l.find(',', a + 1);
    l = l.substr(0, a + 1) + (duplicate ? "0.9" : "0.5") + l.substr(b);
    write_lines(dir / "frames.csv", lines);
    EXPECT_MENTIONS(teach_error(dir), "frames.csv", "line 12", "frame 10", "time_s");
  }
}

TEST(TeachInput, RefusesShuffledFrames) {
  const TempRun tmp(make_run("shuffled"));
  const fs::path& dir = tmp.path;
  auto lines = read_lines(dir / "frames.csv");
  // Frames 5 and 30 swapped (times kept in order): odometry jumps 1.6 m in 0.1 s.
  auto odom_of = [](const std::string& l) { return l.substr(l.find(',', l.find(',') + 1)); };
  auto head_of = [](const std::string& l) { return l.substr(0, l.find(',', l.find(',') + 1)); };
  const std::string o5 = odom_of(lines[6]), o30 = odom_of(lines[31]);
  lines[6] = head_of(lines[6]) + o30;
  lines[31] = head_of(lines[31]) + o5;
  write_lines(dir / "frames.csv", lines);
  EXPECT_MENTIONS(teach_error(dir), "frames.csv", "frame 5", "odom_x/odom_y", "jump");
}

TEST(TeachInput, SkipsAndCountsNaNOdometry) {
  const TempRun tmp(make_run("nan"));
  const fs::path& dir = tmp.path;
  auto lines = read_lines(dir / "frames.csv");
  for (int frame : {3, 17}) {
    std::string& l = lines[frame + 1];
    l = l.substr(0, l.find(',', l.find(',') + 1)) + ",nan,nan,nan,,,";
  }
  write_lines(dir / "frames.csv", lines);
  const RunDir run(dir);
  RunTeachReport rep;
  const Map map = teach_run(run, teach_vocabulary(), TeachConfig{}, rep);
  EXPECT_EQ(rep.non_finite_odometry, 2);
  EXPECT_EQ(rep.stats.rejected_frames, 2);
  EXPECT_GE(map.size(), 2u);
}

TEST(KittiImport, PlanarPoseOfTheCameraMovingForwardIsRobotForward) {
  SE3 T_c0_ci = SE3::Identity();
  T_c0_ci.translation() = Vec3(0, 0, 2.0);       // 2 m along the optical axis
  T_c0_ci.linear() = so3_exp(Vec3(0, -0.1, 0));  // turned left (about camera y, which is down)
  const Pose2 p = planar_robot_pose(T_c0_ci, kitti_T_robot_camera());
  EXPECT_NEAR(p.x, 2.0, 1e-9);
  EXPECT_NEAR(p.y, 0.0, 1e-9);
  EXPECT_NEAR(p.yaw, 0.1, 1e-9);
}

TEST(KittiImport, DriftIsSeededAndGrowsWithDistance) {
  std::vector<Pose2> truth;
  for (int i = 0; i < 100; ++i) truth.push_back({0.5 * i, 0, 0});
  OdometryDrift d;
  const auto a = drifted_odometry(truth, d), b = drifted_odometry(truth, d);
  d.seed = 2;
  const auto c = drifted_odometry(truth, d);
  ASSERT_EQ(a.size(), truth.size());
  EXPECT_EQ(a.back().x, b.back().x);
  EXPECT_NE(a.back().x, c.back().x);
  const double err_mid = std::hypot(a[50].x - truth[50].x, a[50].y - truth[50].y);
  const double err_end = std::hypot(a[99].x - truth[99].x, a[99].y - truth[99].y);
  EXPECT_GT(err_end, err_mid);
  EXPECT_GT(err_end, 0.01 * 49.5);  // at least the 2 % scale bias, roughly
  d.scale_bias = d.scale_noise = d.yaw_bias_deg_per_m = d.yaw_noise_deg = 0;
  EXPECT_NEAR(drifted_odometry(truth, d).back().x, truth.back().x, 1e-9);
}

namespace {

/// A tiny KITTI-layout folder: `n` stereo pairs, calib.txt, and `poses` lines in poses.txt.
fs::path make_kitti(const std::string& name, int n, int poses) {
  const fs::path dir = test::scratch_path("kitti_import_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir / "image_0");
  fs::create_directories(dir / "image_1");
  for (int i = 0; i < n; ++i) {
    cv::imwrite((dir / "image_0" / image_name(i)).string(), cv::Mat(40, 60, CV_8U, cv::Scalar(i)));
    cv::imwrite((dir / "image_1" / image_name(i)).string(), cv::Mat(40, 60, CV_8U, cv::Scalar(i)));
  }
  std::ofstream(dir / "calib.txt") << "P0: 50 0 30 0 0 50 20 0 0 0 1 0\n"
                                   << "P1: 50 0 30 -25 0 50 20 0 0 0 1 0\n";
  std::ofstream ps(dir / "poses.txt");
  for (int i = 0; i < poses; ++i) ps << "1 0 0 0 0 1 0 0 0 0 1 " << 0.5 * i << "\n";
  return dir;
}

}  // namespace

TEST(KittiImport, WritesARunDirectoryWithGroundTruthAndOdometry) {
  const TempRun src(make_kitti("good", 6, 6));
  const TempRun out(test::scratch_path("kitti_import_good_out"));
  KittiImportOptions opt;
  opt.odometry = KittiImportOptions::Odometry::GroundTruth;
  opt.stride = 2, opt.offset = 1;
  const auto rep = import_kitti(src.path, out.path, opt);
  EXPECT_EQ(rep.frames, 3);  // frames 1, 3, 5
  const RunDir run(out.path);
  ASSERT_EQ(run.frames().size(), 3u);
  EXPECT_EQ(run.frames()[1].index, 3);
  EXPECT_NEAR(run.calibration().stereo.baseline, 0.5, 1e-12);
  EXPECT_EQ(run.calibration().stereo.left.width, 60);
  ASSERT_TRUE(run.frames()[1].ground_truth);
  EXPECT_NEAR(run.frames()[1].ground_truth->x, 1.5, 1e-9);  // 0.5 m per frame along camera z
  EXPECT_NEAR(run.frames()[1].odom.x, 1.5, 1e-9);
  EXPECT_TRUE(run.has_right());
  EXPECT_NO_THROW(check_run_for_teach(run));
  // The tables and the summary are whole files (written atomically), and the import leaves no
  // temporary file behind.
  std::ifstream csv(out.path / "frames.csv");
  const std::string text{std::istreambuf_iterator<char>(csv), {}};
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 4) << text;  // header and 3 frames
  EXPECT_TRUE(fs::exists(out.path / "summary.json"));
  for (const auto& e : fs::directory_iterator(out.path))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
}

TEST(KittiImport, AnUnwritableOutputIsFoundBeforeAnyWork) {
  const TempRun src(make_kitti("unwritable", 2, 2));
  const TempRun plain(test::scratch_path("kitti_import_plain_file"));
  std::ofstream(plain.path) << "a file, not a folder";
  try {
    import_kitti(src.path, plain.path / "out", {});
    ADD_FAILURE() << "an output inside a file accepted";
  } catch (const InputError& e) {
    EXPECT_MENTIONS(std::string(e.what()), "import output folder");
  }
  TumImportOptions tum;
  try {
    import_tum(src.path, plain.path / "out", tum);
    ADD_FAILURE() << "an output inside a file accepted";
  } catch (const InputError& e) {
    EXPECT_MENTIONS(std::string(e.what()), "import output folder");  // before its lists are read
  }
}

TEST(KittiImport, RefusesMissingFoldersAndMismatchedPoses) {
  const TempRun bad(make_kitti("poses", 4, 3));
  const TempRun out(test::scratch_path("kitti_import_bad_out"));
  try {
    import_kitti(bad.path, out.path, {});
    ADD_FAILURE() << "3 poses for 4 images accepted";
  } catch (const InputError& e) {
    EXPECT_MENTIONS(std::string(e.what()), "poses.txt", "3 poses for 4 images");
  }
  fs::remove_all(bad.path / "image_1");
  try {
    import_kitti(bad.path, out.path, {});
    ADD_FAILURE() << "missing right images accepted";
  } catch (const InputError& e) {
    EXPECT_MENTIONS(std::string(e.what()), "image_0/image_1");
  }
}

TEST(TumImport, AssociatesByTimeConvertsDepthAndMakesPlanarGroundTruth) {
  const TempRun src(test::scratch_path("tum_import"));
  const TempRun out(test::scratch_path("tum_import_out"));
  fs::remove_all(src.path);
  fs::create_directories(src.path / "rgb");
  fs::create_directories(src.path / "depth");
  std::ofstream rgb(src.path / "rgb.txt"), depth(src.path / "depth.txt"),
      gt(src.path / "groundtruth.txt");
  rgb << "# timestamp filename\n";
  gt << "# timestamp tx ty tz qx qy qz qw\n";
  // The world is turned 90 deg about its z; the camera moves 0.1 m per frame along its own z.
  const Eigen::Quaterniond q(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()));
  for (int i = 0; i < 5; ++i) {
    const double t = 1.0 + 0.1 * i;
    const std::string name = std::to_string(t);
    cv::imwrite((src.path / "rgb" / (name + ".png")).string(),
                cv::Mat(48, 64, CV_8UC3, cv::Scalar(10 * i, 20, 30)));
    cv::imwrite((src.path / "depth" / (name + ".png")).string(),
                cv::Mat(48, 64, CV_16U, cv::Scalar(5000)));  // 1 m in TUM units
    rgb << t << " rgb/" << name << ".png\n";
    depth << t + 0.005 << " depth/" << name << ".png\n";
    const Vec3 p = q * Vec3(0, 0, 0.1 * i);
    gt << t + 0.003 << ' ' << p.x() << ' ' << p.y() << ' ' << p.z() << ' ' << q.x() << ' ' << q.y()
       << ' ' << q.z() << ' ' << q.w() << "\n";
  }
  rgb.close(), depth.close(), gt.close();
  TumImportOptions opt;
  opt.odometry = ImportOdometry::GroundTruth;
  // freiburg3's intrinsics are for 640x480: for these 64x48 images they are refused.
  try {
    import_tum(src.path, out.path, opt);
    ADD_FAILURE() << "implausible intrinsics accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'--cx'"), std::string::npos) << e.what();
  }
  opt.camera.fx = opt.camera.fy = 53.5, opt.camera.cx = 32, opt.camera.cy = 24;
  const auto rep = import_tum(src.path, out.path, opt);
  EXPECT_EQ(rep.frames, 5);
  const RunDir run(out.path);
  EXPECT_TRUE(run.has_depth());
  EXPECT_FALSE(run.has_right());
  EXPECT_EQ(run.calibration().stereo.left.width, 64);
  EXPECT_NEAR(run.depth(2).at<float>(10, 10), 1.0, 1e-3);
  ASSERT_TRUE(run.frames()[4].ground_truth);
  EXPECT_NEAR(run.frames()[4].ground_truth->x, 0.4, 1e-6);  // forward, whatever the world frame
  EXPECT_NEAR(run.frames()[4].ground_truth->y, 0.0, 1e-6);
  EXPECT_NO_THROW(check_run_for_teach(run));

  opt.max_time_difference_s = 0.001;  // nothing within 1 ms: refused, saying why
  try {
    import_tum(src.path, out.path, opt);
    ADD_FAILURE() << "no association accepted";
  } catch (const InputError& e) {
    EXPECT_MENTIONS(std::string(e.what()), "rgb.txt", "ground-truth pose within");
  }
}
