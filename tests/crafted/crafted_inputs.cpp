// The crafted-input regression suite (ctest cli.crafted): hostile inputs, generated here, given
// to the `retrace` program as a user would. Each case asserts the exit code, that the message
// names the file (or option) and what is wrong, that no raw library text reaches the user, the
// peak RSS of the command (wait4), that a pre-existing output is unchanged and that nothing is
// left behind in the case's folder.
//
// Usage: retrace_crafted [--sanitized] RETRACE_BIN SOURCE_DIR [NAME_FILTER]
// (prints "N passed, M failed"; with RETRACE_CRAFTED_SHOW set in the environment, every case's
// output as well, not only a failed one's). --sanitized: the binary is built with ASan, whose
// allocator and shadow memory make its RSS no measure of ours; peak RSS is then reported, not
// checked.
#include "retrace/common/input_file.hpp"
#include "retrace/io/run_dir.hpp"

#include <fcntl.h>
#include <malloc.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace fs = std::filesystem;
using namespace retrace;

namespace {

std::string g_bin, g_src;
fs::path g_work, g_base;

// ---------------------------------------------------------------- files

void put(const fs::path& p, const std::string& text) {
  std::error_code ec;
  fs::remove(p, ec);  // never write through a hard link into the base fixture
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

std::string get(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  if (at == std::string::npos) {
    std::cerr << "fixture: '" << from << "' not found\n";
    std::exit(2);
  }
  return s.replace(at, from.size(), to);
}

/// A copy of a base fixture folder: text files copied, images hard-linked (mutations go
/// through put(), which replaces the link).
void clone(const fs::path& from, const fs::path& to) {
  fs::create_directories(to);
  for (auto it = fs::recursive_directory_iterator(from); it != fs::recursive_directory_iterator();
       ++it) {
    const fs::path rel = it->path().lexically_relative(from);
    if (it->is_directory())
      fs::create_directories(to / rel);
    else if (it->path().extension() == ".png" || it->path().extension() == ".rvoc")
      fs::create_hard_link(it->path(), to / rel);
    else
      fs::copy_file(it->path(), to / rel);
  }
}

/// A PNG whose header says w x h; `rows` rows of grey zeros follow as real image data (a valid
/// PNG when rows == h), compressed in a stream (no buffer of the whole image).
std::string png_of_size(uint32_t w, uint32_t h, uint32_t rows) {
  std::string out("\x89PNG\r\n\x1a\n", 8);
  const auto be = [](uint32_t v) {
    std::string s(4, 0);
    for (int i = 0; i < 4; ++i) s[i] = static_cast<char>((v >> (24 - 8 * i)) & 0xFF);
    return s;
  };
  const auto chunk = [&](const char* type, const std::string& data) {
    std::string c = std::string(type, 4) + data;
    out += be(static_cast<uint32_t>(data.size())) + c +
           be(static_cast<uint32_t>(
               crc32(0, reinterpret_cast<const Bytef*>(c.data()), static_cast<uInt>(c.size()))));
  };
  chunk("IHDR", be(w) + be(h) + std::string("\x08\x00\x00\x00\x00", 5));
  z_stream z{};
  deflateInit(&z, 9);
  std::string row(w + 1, 0), idat;
  std::vector<unsigned char> buf(1 << 16);
  for (uint32_t r = 0; r <= rows; ++r) {
    const bool last = r == rows;
    z.next_in = reinterpret_cast<Bytef*>(row.data());
    z.avail_in = last ? 0 : static_cast<uInt>(row.size());
    do {
      z.next_out = buf.data();
      z.avail_out = static_cast<uInt>(buf.size());
      deflate(&z, last ? Z_FINISH : Z_NO_FLUSH);
      idat.append(reinterpret_cast<char*>(buf.data()), buf.size() - z.avail_out);
    } while (z.avail_out == 0);
  }
  deflateEnd(&z);
  chunk("IDAT", idat);
  chunk("IEND", "");
  return out;
}

std::string png(const cv::Mat& img) {
  std::vector<uchar> b;
  cv::imencode(".png", img, b);
  return std::string(b.begin(), b.end());
}

// ---------------------------------------------------------------- base fixtures

constexpr int kW = 320, kH = 240, kFrames = 30;

Calibration base_calibration() {
  Calibration c;
  c.stereo.left.width = kW, c.stereo.left.height = kH;
  c.stereo.left.fx = c.stereo.left.fy = 250, c.stereo.left.cx = 160, c.stereo.left.cy = 120;
  c.stereo.baseline = 0.128;  // 8 px at 4 m
  c.T_robot_camera.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  c.T_robot_camera.translation() = Vec3(0.1, 0, 0.3);
  return c;
}

cv::Mat texture() {
  cv::Mat big(kH, kW + 4 * kFrames + 80, CV_8U);
  cv::RNG rng(5);
  rng.fill(big, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(big, big, cv::Size(5, 5), 1.2);
  return big;
}

/// A textured wall 4 m ahead, the camera sliding along it: stereo (right = left shifted by the
/// disparity) or depth (4 m everywhere).
void make_run(const fs::path& dir, bool depth) {
  RunDirWriter w(dir, base_calibration(), !depth);
  const cv::Mat big = texture();
  for (int i = 0; i < kFrames; ++i) {
    const int shift = 4 * i;
    const cv::Mat left = big(cv::Rect(40 + shift, 0, kW, kH)).clone();
    const cv::Mat right = depth ? cv::Mat() : big(cv::Rect(40 + shift + 8, 0, kW, kH)).clone();
    FrameRecord r;
    r.index = i, r.time_s = 0.1 * i;
    r.odom = Pose2{0, -0.064 * i, 0};
    r.ground_truth = r.odom;
    w.add(r, left, right, LaserScan{r.time_s, std::vector<float>(361, 5.0f)},
          depth ? cv::Mat(kH, kW, CV_32F, cv::Scalar(4.0f)) : cv::Mat());
  }
  w.close();
}

void make_kitti(const fs::path& dir) {
  const cv::Mat big = texture();
  std::ostringstream poses, times;
  for (int i = 0; i < 6; ++i) {
    const int shift = 4 * i;
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", i);
    put(dir / "image_0" / name, png(big(cv::Rect(40 + shift, 0, kW, kH)).clone()));
    put(dir / "image_1" / name, png(big(cv::Rect(48 + shift, 0, kW, kH)).clone()));
    poses << "1 0 0 " << 0.064 * i << " 0 1 0 0 0 0 1 0\n";
    times << 0.1 * i << "\n";
  }
  put(dir / "calib.txt",
      "P0: 250 0 160 0 0 250 120 0 0 0 1 0\nP1: 250 0 160 -32 0 250 120 0 0 0 1 0\n");
  put(dir / "poses.txt", poses.str());
  put(dir / "times.txt", times.str());
}

void make_tum(const fs::path& dir) {
  std::ostringstream rgb, depth, gt;
  const cv::Mat big = texture();
  for (int i = 0; i < 6; ++i) {
    const std::string t = std::to_string(100 + 0.1 * i);
    put(dir / "rgb" / (t + ".png"), png(big(cv::Rect(4 * i, 0, kW, kH)).clone()));
    put(dir / "depth" / (t + ".png"), png(cv::Mat(kH, kW, CV_16U, cv::Scalar(20000))));
    rgb << t << " rgb/" << t << ".png\n";
    depth << t << " depth/" << t << ".png\n";
    gt << t << " " << 0.05 * i << " 0 0 0 0 0 1\n";
  }
  put(dir / "rgb.txt", "# colour images\n" + rgb.str());
  put(dir / "depth.txt", "# depth images\n" + depth.str());
  put(dir / "groundtruth.txt", "# timestamp tx ty tz qx qy qz qw\n" + gt.str());
}

const char* kSensorYaml =
    "%YAML:1.0\nsensor_type: camera\nT_BS:\n  cols: 4\n  rows: 4\n"
    "  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,\n"
    "         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,\n"
    "         -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,\n"
    "         0.0, 0.0, 0.0, 1.0]\n"
    "rate_hz: 20\nresolution: [752, 480]\ncamera_model: pinhole\n"
    "intrinsics: [458.654, 457.296, 367.215, 248.375]\n"
    "distortion_model: radial-tangential\n"
    "distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]\n";
const char* kSensorYaml1 =
    "%YAML:1.0\nsensor_type: camera\nT_BS:\n  cols: 4\n  rows: 4\n"
    "  data: [0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556,\n"
    "         0.999598781151, 0.0130119051815, 0.0251588363115, 0.0453689425024,\n"
    "         -0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038,\n"
    "         0.0, 0.0, 0.0, 1.0]\n"
    "rate_hz: 20\nresolution: [752, 480]\ncamera_model: pinhole\n"
    "intrinsics: [457.587, 456.134, 379.999, 255.238]\n"
    "distortion_model: radial-tangential\n"
    "distortion_coefficients: [-0.28368365, 0.07451284, -0.00010473, -3.55590700e-05]\n";

void make_euroc(const fs::path& dir) {
  const fs::path mav = dir / "mav0";
  cv::Mat img(480, 752, CV_8U);
  cv::RNG rng(3);
  rng.fill(img, cv::RNG::UNIFORM, 0, 255);
  std::ostringstream list, gt;
  list << "#timestamp [ns],filename\n";
  gt << "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
        "q_RS_z []\n";
  for (int i = 0; i < 4; ++i) {
    const std::string t = std::to_string(1403636579763555584LL + 50000000LL * i);
    list << t << "," << t << ".png\n";
    put(mav / "cam0" / "data" / (t + ".png"), png(img));
    put(mav / "cam1" / "data" / (t + ".png"), png(img));
  }
  for (int k = 0; k < 60; ++k)
    gt << (1403636579763555584LL - 10000000LL + 5000000LL * k) << "," << 0.01 * k
       << ",0,0,1,0,0,0\n";
  put(mav / "cam0" / "data.csv", list.str());
  put(mav / "cam1" / "data.csv", list.str());
  put(mav / "cam0" / "sensor.yaml", kSensorYaml);
  put(mav / "cam1" / "sensor.yaml", kSensorYaml1);
  put(mav / "state_groundtruth_estimate0" / "data.csv", gt.str());
}

// ---------------------------------------------------------------- running

struct Result {
  int code = -1;
  long rss_kb = 0;
  long parent_kb = 0;  ///< this process's resident size when it started the command
  double seconds = 0;
  std::string output;
};

/// `fsize_limit` > 0: the command runs with RLIMIT_FSIZE at that many bytes and SIGXFSZ ignored,
/// so that a write beyond it fails (EFBIG) as on a full disk.
Result run(const std::vector<std::string>& args, const fs::path& cwd, double timeout_s,
           long fsize_limit = 0) {
  Result r;
  const fs::path log = cwd / ".crafted-output";
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(g_bin.c_str()));
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  // fork, not posix_spawn: a vfork-like spawn makes this process's peak RSS the child's
  // starting peak (Linux records the old address space's high-water mark at exec); after fork
  // the child starts from this process's current resident size (~60 MB), an upper bound.
  {
    std::ifstream st("/proc/self/status");
    std::string line;
    while (std::getline(st, line))
      if (line.rfind("VmRSS:", 0) == 0) r.parent_kb = std::atol(line.c_str() + 6);
  }
  const std::string log_s = log.string(), cwd_s = cwd.string();
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    if (chdir(cwd_s.c_str()) != 0) _exit(126);
    const int in = open("/dev/null", O_RDONLY);
    const int out = open(log_s.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (in < 0 || out < 0) _exit(126);
    dup2(in, 0), dup2(out, 1), dup2(out, 2);
    if (fsize_limit > 0) {
      signal(SIGXFSZ, SIG_IGN);  // kept across execv
      const rlimit lim{static_cast<rlim_t>(fsize_limit), static_cast<rlim_t>(fsize_limit)};
      if (setrlimit(RLIMIT_FSIZE, &lim) != 0) _exit(126);
    }
    execv(argv[0], argv.data());
    _exit(127);
  }
  if (pid < 0) {
    r.output = "cannot start " + g_bin;
    return r;
  }
  int status = 0;
  rusage ru{};
  bool killed = false;
  for (;;) {
    const pid_t w = wait4(pid, &status, WNOHANG, &ru);
    if (w == pid) break;
    if (!killed &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > timeout_s) {
      kill(pid, SIGKILL);
      killed = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.rss_kb = ru.ru_maxrss;
  r.code = killed ? -9 : WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.output = get(log);
  fs::remove(log);
  if (killed) r.output += "\n(killed after " + std::to_string(timeout_s) + " s)";
  return r;
}

/// CRC-32 of a file's bytes, read in blocks.
std::string content_crc(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  static std::vector<char> buf(1 << 20);  // once: a fresh buffer per file costs page faults
  uLong crc = crc32(0, Z_NULL, 0);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    crc = crc32(crc, reinterpret_cast<const Bytef*>(buf.data()), static_cast<uInt>(in.gcount()));
  }
  return std::to_string(crc);
}

/// Every entry below `dir` with its type; a regular file with its size, modification time and
/// a checksum of its bytes, a symbolic link with its target: what a refused command must leave
/// exactly as it was.
std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> s;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, fs::directory_options::none, ec);
       it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (ec) break;
    const auto st = it->symlink_status(ec);
    std::string v = std::to_string(static_cast<int>(st.type()));
    if (fs::is_regular_file(st))
      v += " " + std::to_string(fs::file_size(it->path(), ec)) + " " +
           std::to_string(fs::last_write_time(it->path(), ec).time_since_epoch().count()) + " " +
           content_crc(it->path());
    else if (fs::is_symlink(st))
      v += " -> " + fs::read_symlink(it->path(), ec).string();
    s[it->path().lexically_relative(dir).string()] = v;
    if (fs::is_symlink(st)) it.disable_recursion_pending();
  }
  return s;
}

// ---------------------------------------------------------------- cases

struct Case {
  std::string name;
  std::function<void(const fs::path&)> setup;  ///< makes the inputs in the case's folder
  std::vector<std::string> args;               ///< run in the case's folder
  int code = 1;
  std::vector<std::string> expect;  ///< all in the output; the first names the file or option
  long rss_mb = 500;
  double timeout_s = 120;
  long fsize_limit = 0;  ///< > 0: RLIMIT_FSIZE of the command (bytes), as a disk that fills up
  size_t max_output_bytes = 0;  ///< > 0: a bound on what the command prints (warnings limited)
  std::vector<std::string> gone = {};  ///< entries of the case's folder that must not exist after
};

std::vector<Case> g_cases;

void add(std::string name, std::function<void(const fs::path&)> setup,
         std::vector<std::string> args, int code, std::vector<std::string> expect,
         long rss_mb = 500) {
  g_cases.push_back(
      {std::move(name), std::move(setup), std::move(args), code, std::move(expect), rss_mb});
}

std::string vocab() {
  return g_src + "/data/vocab/default.rvoc";
}

/// An earlier map as a map file starts (a file that is not a map is never replaced).
const std::string kEarlierMap = std::string("RTMAP\0\0\0", 8) + "an earlier map\n";

/// The pre-existing outputs every case's folder holds: a map file and an output folder (one that
/// Retrace wrote, so that --force may replace it). A refused command must leave both as they were.
void outputs(const fs::path& d) {
  put(d / "old.rmap", kEarlierMap);
  put(d / "old-out" / "keep.txt", "an earlier output\n");
  put(d / "old-out" / ".retrace-output", "written by retrace as its output folder\n");
}

std::vector<std::string> teach(const std::string& run = "run") {
  return {"teach", run, "--out", "old.rmap", "--vocab", vocab()};
}
std::vector<std::string> repeat(const std::string& run = "run",
                                const std::string& map = "map.rmap") {
  return {"repeat", run, "--map", map, "--out", "old-out", "--force", "--vocab", vocab()};
}

/// A run copied from the base, then changed by `f`.
std::function<void(const fs::path&)> run_with(std::function<void(const fs::path&)> f,
                                              const char* base = "run") {
  return [f, base](const fs::path& d) {
    outputs(d);
    clone(g_base / base, d / "run");
    fs::create_hard_link(g_base / "map.rmap", d / "map.rmap");
    if (f) f(d / "run");
  };
}

std::string calib_text() {
  return get(g_base / "run" / "calibration.json");
}

/// calibration.json with one textual replacement.
std::function<void(const fs::path&)> calib(const std::string& from, const std::string& to) {
  return run_with([from, to](const fs::path& r) {
    put(r / "calibration.json", replace(calib_text(), from, to));
  });
}

void calibration_cases() {
  const std::vector<std::tuple<std::string, std::string, std::string, std::vector<std::string>>> c =
      {
          {"width-fraction", "\"width\": 320", "\"width\": 320.5", {"camera.width", "integer"}},
          {"width-huge", "\"width\": 320", "\"width\": 1e30", {"camera.width", "integer"}},
          {"width-zero", "\"width\": 320", "\"width\": 0", {"camera.width"}},
          {"width-negative", "\"width\": 320", "\"width\": -5", {"camera.width"}},
          {"width-string", "\"width\": 320", "\"width\": \"320\"", {"camera.width", "number"}},
          {"height-100000", "\"height\": 240", "\"height\": 100000", {"camera.height"}},
          {"fx-string", "\"fx\": 250.0", "\"fx\": \"250\"", {"camera.fx", "number", "string"}},
          {"fx-zero", "\"fx\": 250.0", "\"fx\": 0", {"camera.fx"}},
          {"fx-negative", "\"fx\": 250.0", "\"fx\": -250", {"camera.fx"}},
          {"fx-1e300", "\"fx\": 250.0", "\"fx\": 1e300", {"camera.fx"}},
          {"fx-tiny", "\"fx\": 250.0", "\"fx\": 1e-300", {"camera.fx"}},
          {"fx-null", "\"fx\": 250.0", "\"fx\": null", {"camera.fx", "number"}},
          {"fx-list", "\"fx\": 250.0", "\"fx\": [250]", {"camera.fx", "number"}},
          {"fy-ratio", "\"fy\": 250.0", "\"fy\": 1000", {"camera.fy", "factor of 2"}},
          {"fy-missing", "\"fy\": 250.0,", "", {"camera.fy", "missing"}},
          {"cx-far", "\"cx\": 160.0", "\"cx\": 1e6", {"camera.cx"}},
          {"cy-far", "\"cy\": 120.0", "\"cy\": -1e6", {"camera.cy"}},
          {"baseline-negative", "\"baseline\": 0.128", "\"baseline\": -0.1", {"camera.baseline"}},
          {"baseline-100m", "\"baseline\": 0.128", "\"baseline\": 100", {"camera.baseline"}},
          {"typo-camera-key", "\"fx\"", "\"fxx\"", {"'camera.fxx'", "did you mean 'camera.fx'"}},
          {"typo-top-key", "\"laser\"", "\"lasr\"", {"'lasr'", "did you mean 'laser'"}},
          {"typo-laser-key",
           "\"range_max\"",
           "\"range_maxx\"",
           {"laser.range_maxx", "did you mean 'laser.range_max'"}},
          {"camera-extra-key", "\"camera\": {", "\"camera\": 5, \"x\": {", {"unknown key 'x'"}},
          {"range-max-negative", "\"range_max\": 10.0", "\"range_max\": -10", {"laser.range_max"}},
          {"range-min-above-max",
           "\"range_min\": 0.1",
           "\"range_min\": 20",
           {"laser.range_min", "range_max"}},
          {"range-min-equal-max",
           "\"range_min\": 0.1",
           "\"range_min\": 10.0",
           {"laser.range_min", "below"}},
          {"angle-increment-zero",
           "\"angle_increment\": 0.008726646259971648",
           "\"angle_increment\": 0",
           {"laser.angle_increment"}},
          {"angle-increment-negative",
           "\"angle_increment\": 0.008726646259971648",
           "\"angle_increment\": -0.0087",
           {"laser.angle_increment"}},
          {"angle-span-turns",
           "\"angle_increment\": 0.008726646259971648",
           "\"angle_increment\": 0.5",
           {"laser.angle_increment", "full turn"}},
          {"angle-min-huge",
           "\"angle_min\": -1.5707963267948966",
           "\"angle_min\": 1e9",
           {"laser.angle_min"}},
          {"laser-count-zero", "\"count\": 361", "\"count\": 0", {"laser.count"}},
          {"laser-count-huge", "\"count\": 361", "\"count\": 1e7", {"laser.count"}},
          {"laser-count-fraction", "\"count\": 361", "\"count\": 36.5", {"laser.count", "integer"}},
          {"laser-pose-short",
           "\"T_robot_laser\": [",
           "\"T_robot_laser\": [1, ",
           {"laser.T_robot_laser", "3 numbers"}},
          {"laser-far",
           "\"T_robot_laser\": [\n      0.22",
           "\"T_robot_laser\": [\n      200",
           {"laser.T_robot_laser.x"}},
          {"T-15-entries",
           "\"T_robot_camera\": [",
           "\"T_robot_camera\": [0, ",
           {"T_robot_camera", "16 numbers"}},
          {"T-string",
           "\"T_robot_camera\": [",
           "\"T_robot_camera\": [\"0\", ",
           {"T_robot_camera", "16 numbers"}},
          {"T-far",
           "\"T_robot_camera\": [\n    0.0,\n    0.0,\n    1.0,\n    0.1,",
           "\"T_robot_camera\": [\n    0.0,\n    0.0,\n    1.0,\n    150,",
           {"T_robot_camera[3]", "[-100, 100]", "150"}},
      };
  for (const auto& [name, from, to, expect] : c) {
    std::vector<std::string> e{"calibration.json"};
    e.insert(e.end(), expect.begin(), expect.end());
    add("calib/" + name + "/teach", calib(from, to), teach(), 1, e);
    add("calib/" + name + "/repeat", calib(from, to), repeat(), 1, e);
  }
  add("calib/missing", run_with([](const fs::path& r) { fs::remove(r / "calibration.json"); }),
      teach(), 1, {"calibration.json", "missing"});
  add("calib/empty", run_with([](const fs::path& r) { put(r / "calibration.json", ""); }), teach(),
      1, {"calibration.json", "not valid JSON"});
  add("calib/not-json", run_with([](const fs::path& r) { put(r / "calibration.json", "{camera"); }),
      teach(), 1, {"calibration.json", "not valid JSON"});
  add("calib/camera-number", run_with([](const fs::path& r) {
        put(r / "calibration.json",
            "{\"camera\": 5, \"T_robot_camera\": [0,0,1,0, -1,0,0,0, 0,-1,0,0, 0,0,0,1]}");
      }),
      teach(), 1, {"calibration.json", "'camera'", "object"});
  add("calib/array", run_with([](const fs::path& r) { put(r / "calibration.json", "[1, 2]"); }),
      teach(), 1, {"calibration.json", "object"});
  add("calib/folder", run_with([](const fs::path& r) {
        fs::remove(r / "calibration.json");
        fs::create_directory(r / "calibration.json");
      }),
      teach(), 1, {"calibration.json", "folder"});
  add("calib/symlink-loop", run_with([](const fs::path& r) {
        fs::remove(r / "calibration.json");
        fs::create_symlink("calibration.json", r / "calibration.json");
      }),
      teach(), 1, {"calibration.json", "loop"});
  add("calib/fifo", run_with([](const fs::path& r) {
        fs::remove(r / "calibration.json");
        mkfifo((r / "calibration.json").c_str(), 0644);
      }),
      teach(), 1, {"calibration.json", "not a regular file"});
  // 50 MB with the bulk under an unknown key: refused by its size, before it is parsed.
  add("calib/50MB-unknown-key", run_with([](const fs::path& r) {
        put(r / "calibration.json",
            replace(calib_text(), "\"laser\"",
                    "\"bulk\": \"" + std::string(50 << 20, 'x') + "\", \"laser\""));
      }),
      teach(), 1, {"calibration.json", "beyond the limit"});
  add("calib/small-unknown-key", run_with([](const fs::path& r) {
        put(r / "calibration.json",
            replace(calib_text(), "\"laser\"", "\"bulk\": [1, 2, 3], \"laser\""));
      }),
      teach(), 1, {"calibration.json", "unknown key 'bulk'"});
  add("calib/nested-500k-arrays", run_with([](const fs::path& r) {
        put(r / "calibration.json", std::string(500000, '[') + std::string(500000, ']'));
      }),
      teach(), 1, {"calibration.json", "JSON object"});
  add("calib/nested-150k-objects", run_with([](const fs::path& r) {
        std::string t;
        for (int i = 0; i < 150000; ++i) t += "{\"a\":";
        put(r / "calibration.json", t + "1" + std::string(150000, '}'));
      }),
      teach(), 1, {"calibration.json", "unknown key 'a'"});
  add("calib/identity-T/teach", run_with([](const fs::path& r) {
        std::string t = calib_text();
        const size_t a = t.find("\"T_robot_camera\"");
        const size_t b = t.find(']', a);
        t.replace(a, b - a + 1, "\"T_robot_camera\": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]");
        put(r / "calibration.json", t);
      }),
      teach(), 1, {"calibration.json", "T_robot_camera", "identity"});
  add("calib/T-translation-far", run_with([](const fs::path& r) {
        std::string t = calib_text();
        const size_t a = t.find("\"T_robot_camera\"");
        const size_t b = t.find(']', a);
        t.replace(a, b - a + 1, "\"T_robot_camera\": [0,0,1,1e9, -1,0,0,0, 0,-1,0,0, 0,0,0,1]");
        put(r / "calibration.json", t);
      }),
      teach(), 1, {"calibration.json", "T_robot_camera[3]"});
  add("calib/T-not-rotation", run_with([](const fs::path& r) {
        std::string t = calib_text();
        const size_t a = t.find("\"T_robot_camera\"");
        const size_t b = t.find(']', a);
        t.replace(a, b - a + 1, "\"T_robot_camera\": [0,0,2,0, -1,0,0,0, 0,-1,0,0, 0,0,0,1]");
        put(r / "calibration.json", t);
      }),
      teach(), 1, {"calibration.json", "T_robot_camera", "rotation"});
}

void frames_cases() {
  const auto frames = [](const std::string& text) {
    return run_with([text](const fs::path& r) { put(r / "frames.csv", text); });
  };
  const std::string h = "index,time_s,odom_x,odom_y,odom_yaw,gt_x,gt_y,gt_yaw\n";
  const std::vector<std::tuple<std::string, std::string, std::vector<std::string>>> c = {
      {"empty", "", {"frames.csv", "empty"}},
      {"header-only", h, {"frames.csv", "no frames"}},
      {"no-header", "0,0,0,0,0,,,\n1,0.1,0,0,0,,,\n", {"frames.csv", "line 1", "unknown column"}},
      {"typo-column",
       replace(h, "time_s", "tme_s") + "0,0,0,0,0,,,\n",
       {"frames.csv", "line 1", "did you mean 'time_s'"}},
      {"missing-column",
       "index,time_s,odom_x,odom_y\n0,0,0,0\n",
       {"frames.csv", "line 1", "odom_yaw"}},
      {"column-twice",
       "index,time_s,odom_x,odom_x,odom_y,odom_yaw\n0,0,0,0,0,0\n",
       {"frames.csv", "line 1", "named twice"}},
      {"gt-partial-header",
       "index,time_s,odom_x,odom_y,odom_yaw,gt_x\n0,0,0,0,0,0\n",
       {"frames.csv", "gt_x, gt_y, gt_yaw"}},
      {"index-negative", h + "-1,0,0,0,0,,,\n", {"frames.csv", "line 2", "index"}},
      {"index-fraction", h + "1.5,0,0,0,0,,,\n", {"frames.csv", "line 2", "index"}},
      {"index-huge", h + "1e300,0,0,0,0,,,\n", {"frames.csv", "line 2", "index"}},
      {"index-repeated", h + "0,0,0,0,0,,,\n0,0.1,0,0,0,,,\n", {"frames.csv", "line 3", "index"}},
      {"time-nan", h + "0,nan,0,0,0,,,\n", {"frames.csv", "line 2", "time_s"}},
      {"time-text", h + "0,abc,0,0,0,,,\n", {"frames.csv", "line 2", "time_s"}},
      {"odom-far", h + "0,0,1e300,0,0,,,\n", {"frames.csv", "line 2", "odom_x"}},
      {"odom-text", h + "0,0,x,0,0,,,\n", {"frames.csv", "line 2", "odom_x"}},
      {"gt-partial-row", h + "0,0,0,0,0,1,,\n", {"frames.csv", "line 2", "gt_x"}},
      {"gt-inf", h + "0,0,0,0,0,inf,0,0\n", {"frames.csv", "line 2", "gt_x"}},
      {"too-many-cells", h + "0,0,0,0,0,0,0,0,9\n", {"frames.csv", "line 2", "more cells"}},
      {"too-few-cells", h + "0,0,0,0\n", {"frames.csv", "line 2", "odom_yaw"}},
  };
  for (const auto& [name, text, expect] : c)
    add("frames/" + name, frames(text), teach(), 1, expect);
  add("frames/cell-10MB", run_with([h](const fs::path& r) {
        put(r / "frames.csv", h + "0,0," + std::string(10 << 20, '1') + ",0,0,,,\n");
      }),
      teach(), 1, {"frames.csv", "line 2", "odom_x"});
  add("frames/time-decreasing", run_with([](const fs::path& r) {
        std::string t = get(r / "frames.csv");
        put(r / "frames.csv", replace(t, "\n5,0.5", "\n5,0.05"));
      }),
      teach(), 1, {"frames.csv", "line 7", "time_s"});
  // A repeat needs time to advance too: with time standing still the controller's rate limits
  // and timers would hold nothing.
  add("frames/time-duplicate/repeat", run_with([](const fs::path& r) {
        std::string t = get(r / "frames.csv");
        put(r / "frames.csv", replace(t, "\n5,0.5", "\n5,0.4"));
      }),
      repeat(), 1, {"frames.csv", "line 7", "time_s", "duplicates"});
  // The header's columns swapped against the data: read by name, time becomes odometry and
  // the times run backwards, refused; the same columns consistently reordered are read right.
  add("frames/header-swapped", run_with([](const fs::path& r) {
        put(r / "frames.csv", replace(get(r / "frames.csv"), "index,time_s,odom_x,odom_y",
                                      "index,odom_y,odom_x,time_s"));
      }),
      teach(), 1, {"frames.csv", "time_s"});
  add("frames/columns-reordered-ok", run_with([](const fs::path& r) {
        std::istringstream in(get(r / "frames.csv"));
        std::string line, out;
        std::getline(in, line);
        out = "odom_yaw,odom_y,odom_x,time_s,index,gt_yaw,gt_y,gt_x\n";
        while (std::getline(in, line)) {
          std::vector<std::string> c;
          std::stringstream ss(line);
          std::string cell;
          while (std::getline(ss, cell, ',')) c.push_back(cell);
          out += c[4] + "," + c[3] + "," + c[2] + "," + c[1] + "," + c[0] + "," + c[7] + "," +
                 c[6] + "," + c[5] + "\n";
        }
        put(r / "frames.csv", out);
      }),
      teach(), 0, {"map old.rmap"});
  // 2M rows pointing at missing images: refused at the frame cap, before any image is tried.
  add("frames/2M-rows", run_with([h](const fs::path& r) {
        std::string t = h;
        t.reserve(60 << 20);
        for (int i = 0; i < 2000000; ++i)
          t += std::to_string(i) + "," + std::to_string(i) + ",0,0,0,,,\n";
        put(r / "frames.csv", t);
      }),
      teach(), 1, {"frames.csv", "more than 1000000 frames"});
  add("frames/most-images-missing", run_with([h](const fs::path& r) {
        std::string t = h;
        for (int i = 0; i < 200000; ++i)
          t += std::to_string(i) + "," + std::to_string(0.001 * i) + ",0," +
               std::to_string(-0.0001 * i) + ",0,,,\n";
        put(r / "frames.csv", t);
        fs::remove(r / "laser.csv");
      }),
      teach(), 1, {"run directory", "frames have no image file", "left/000030.png"});
  add("frames/most-images-missing/repeat", run_with([h](const fs::path& r) {
        std::string t = h;
        for (int i = 0; i < 100000; ++i)
          t += std::to_string(i) + "," + std::to_string(i) + ",0,0,0,,,\n";
        put(r / "frames.csv", t);
        fs::remove(r / "laser.csv");
      }),
      repeat(), 1, {"run directory", "frames have no image file"});
  add("frames/missing", run_with([](const fs::path& r) { fs::remove(r / "frames.csv"); }), teach(),
      1, {"frames.csv", "missing"});
  add("frames/folder", run_with([](const fs::path& r) {
        fs::remove(r / "frames.csv");
        fs::create_directory(r / "frames.csv");
      }),
      teach(), 1, {"frames.csv", "folder"});
}

void laser_cases() {
  const auto laser = [](std::function<std::string(const std::string&)> f) {
    return run_with([f](const fs::path& r) { put(r / "laser.csv", f(get(r / "laser.csv"))); });
  };
  const auto row = [](const std::string& t, int line, const std::string& with) {
    std::istringstream in(t);
    std::string l, out;
    int n = 0;
    while (std::getline(in, l)) out += (++n == line ? with : l) + "\n";
    return out;
  };
  std::string ranges;
  for (int i = 0; i < 361; ++i) ranges += ",5";
  add("laser/header-wrong",
      laser([](const std::string& t) { return replace(t, "index,time_s", "time,index"); }),
      repeat(), 1, {"laser.csv", "line 1"});
  // index and time_s swapped in the header only: read by name, the times become indices and
  // the first row that differs is refused naming the line; swapped in the rows as well, the
  // same scans are read.
  add("laser/header-columns-swapped",
      laser([](const std::string& t) { return replace(t, "index,time_s", "time_s,index"); }),
      repeat(), 1, {"laser.csv", "line 3", "index 0.1", "frame 1"});
  add("laser/columns-swapped-ok", laser([](const std::string& t) {
        std::istringstream in(replace(t, "index,time_s", "time_s,index"));
        std::string l, out;
        std::getline(in, l);
        out = l + "\n";
        while (std::getline(in, l)) {
          const size_t a = l.find(','), b = l.find(',', a + 1);
          out += l.substr(a + 1, b - a - 1) + "," + l.substr(0, a) + l.substr(b) + "\n";
        }
        return out;
      }),
      repeat(), 0, {"frames localised"});
  add("laser/count-short", laser([row](const std::string& t) { return row(t, 3, "1,0.1,5,5,5"); }),
      repeat(), 1, {"laser.csv", "line 3", "3 ranges", "laser.count"});
  add("laser/count-long",
      laser([row, ranges](const std::string& t) { return row(t, 3, "1,0.1" + ranges + ",5"); }),
      repeat(), 1, {"laser.csv", "line 3", "more than the 361"});
  add("laser/line-10MB", laser([row](const std::string& t) {
        std::string l = "1,0.1";
        l.reserve(10 << 20);
        while (l.size() < (10u << 20)) l += ",5";
        return row(t, 3, l);
      }),
      repeat(), 1, {"laser.csv", "line 3", "more than the 361"});
  add("laser/index-mismatch",
      laser([row, ranges](const std::string& t) { return row(t, 3, "7,0.1" + ranges); }), repeat(),
      1, {"laser.csv", "line 3", "frame 1"});
  add("laser/bad-number", laser([row, ranges](const std::string& t) {
        return row(t, 3, "1,0.1,abc" + ranges.substr(2));
      }),
      repeat(), 1, {"laser.csv", "line 3", "abc"});
  add("laser/time-nan",
      laser([row, ranges](const std::string& t) { return row(t, 3, "1,nan" + ranges); }), repeat(),
      1, {"laser.csv", "line 3", "time_s"});
  add("laser/fewer-scans",
      laser([](const std::string& t) { return t.substr(0, t.rfind('\n', t.size() - 2) + 1); }),
      repeat(), 1, {"laser.csv", "scans for"});
  add("laser/more-scans",
      laser([ranges](const std::string& t) { return t + "99,9" + ranges + "\n"; }), repeat(), 1,
      {"laser.csv", "more scans than"});
  add("laser/empty", laser([](const std::string&) { return std::string(); }), repeat(), 1,
      {"laser.csv", "empty"});
  // nan, inf and negative beams are unknown, 0 no return: accepted.
  add("laser/nan-inf-zero-negative-ok", laser([row](const std::string& t) {
        std::string l = "1,0.1,nan,inf,-inf,0,-2";
        for (int i = 5; i < 361; ++i) l += ",5";
        return row(t, 3, l);
      }),
      repeat(), 0, {"frames localised"});
}

void image_cases() {
  const auto image = [](const std::string& rel, std::function<std::string()> bytes,
                        const char* base = "run") {
    return run_with([rel, bytes](const fs::path& r) { put(r / rel, bytes()); }, base);
  };
  const auto all_left = [](std::function<std::string()> bytes) {
    return run_with([bytes](const fs::path& r) {
      const std::string b = bytes();
      for (int i = 0; i < kFrames; ++i) put(r / "left" / image_name(i), b);
    });
  };
  // A valid 875 KB PNG of 30000 x 30000: refused from its header, never decoded.
  static const std::string big = png_of_size(30000, 30000, 30000);
  std::printf("a valid PNG of 30000x30000: %zu KB\n", big.size() >> 10);
  add("image/png-30000/teach", image("left/000000.png", [] { return big; }), teach(), 1,
      {"left/000000.png", "30000x30000"});
  add("image/png-30000/repeat", image("left/000005.png", [] { return big; }), repeat(), 1,
      {"left/000005.png", "30000x30000"});
  add("image/png-60000-header",
      image("left/000000.png", [] { return png_of_size(60000, 60000, 2); }), teach(), 1,
      {"left/000000.png", "60000x60000"});
  add("image/png-60000-header/repeat",
      image("left/000003.png", [] { return png_of_size(60000, 60000, 2); }), repeat(), 1,
      {"left/000003.png", "60000x60000"});
  add("image/png-zero", image("left/000000.png", [] { return png_of_size(0, 0, 0); }), teach(), 1,
      {"left/000000.png", "0x0"});
  add("image/other-size-left",
      image("left/000000.png", [] { return png(cv::Mat(120, 160, CV_8U, 9)); }), teach(), 1,
      {"left/000000.png", "160x120", "camera.width"});
  add("image/other-size-right",
      image("right/000000.png", [] { return png(cv::Mat(120, 160, CV_8U, 9)); }), teach(), 1,
      {"right/000000.png", "160x120"});
  add("image/other-size-repeat",
      image("left/000002.png", [] { return png(cv::Mat(120, 160, CV_8U, 9)); }), repeat(), 1,
      {"left/000002.png", "160x120"});
  add("image/other-size-depth",
      image(
          "depth/000000.png", [] { return png(cv::Mat(120, 160, CV_16U, 9)); }, "run_depth"),
      teach(), 1, {"depth/000000.png", "160x120"});
  add("image/depth-8-bit",
      run_with(
          [](const fs::path& r) {
            for (int i = 0; i < kFrames; ++i)
              put(r / "depth" / image_name(i), png(cv::Mat(kH, kW, CV_8U, 4)));
          },
          "run_depth"),
      teach(), 1, {"run/depth/000000.png", "no readable image", "16-bit"});
  add("image/depth-all-zero",
      run_with(
          [](const fs::path& r) {
            for (int i = 0; i < kFrames; ++i)
              put(r / "depth" / image_name(i), png(cv::Mat(kH, kW, CV_16U, cv::Scalar(0))));
          },
          "run_depth"),
      teach(), 1, {"run/depth", "no 3D points", "no valid depth"});
  add("image/depth-ok", run_with({}, "run_depth"), teach(), 0, {"map old.rmap"});
  add("image/stereo-blank-right", run_with([](const fs::path& r) {
        for (int i = 0; i < kFrames; ++i)
          put(r / "right" / image_name(i), png(cv::Mat(kH, kW, CV_8U, cv::Scalar(0))));
      }),
      teach(), 1, {"run/right", "no 3D points", "stereo match"});
  add("image/jpeg-huge-sof",
      image("left/000000.png",
            [] {
              std::string j("\xFF\xD8\xFF\xC0\x00\x11\x08\xEA\x60\xEA\x60\x01\x01\x11\x00", 15);
              return j + std::string(64, 0);
            }),
      teach(), 1, {"left/000000.png", "60000x60000"});
  add("image/bmp-huge",
      image("left/000000.png",
            [] {
              std::string b(64, 0);
              b[0] = 'B', b[1] = 'M';
              const int32_t w = 50000, h = -50000;
              std::memcpy(&b[18], &w, 4), std::memcpy(&b[22], &h, 4);
              return b;
            }),
      teach(), 1, {"left/000000.png", "50000x50000"});
  add("image/text-not-image", all_left([] { return std::string("not an image\n"); }), teach(), 1,
      {"run/left/000000.png", "no readable image", "not a PNG, JPEG or BMP"});
  const auto frame = [] { return png(texture()(cv::Rect(0, 0, kW, kH)).clone()); };
  add("image/truncated-png", all_left([frame] { return frame().substr(0, 200); }), teach(), 1,
      {"run/left/000000.png", "no readable image", "cut short"});
  add("image/one-truncated-ok",
      image("left/000000.png", [frame] { return frame().substr(0, 300); }), teach(), 0,
      {"map old.rmap"});
  add("image/one-missing-ok",
      run_with([](const fs::path& r) { fs::remove(r / "left" / image_name(9)); }), teach(), 0,
      {"map old.rmap"});
  // 300 frames (each of the 30 images ten times, the odometry moving with the images), 120 of
  // them missing or not images, in blocks: taught (exit 0) with the unreadable images and the
  // skipped frames warned about ten times each, then counted, the output bounded.
  add("image/minority-unreadable-ok", run_with([](const fs::path& r) {
        std::string t = "index,time_s,odom_x,odom_y,odom_yaw,gt_x,gt_y,gt_yaw\n";
        for (int i = 0; i < 10 * kFrames; ++i) {
          for (const char* side : {"left", "right"}) {
            fs::remove(r / side / image_name(i));
            fs::create_hard_link(g_base / "run" / side / image_name(i / 10),
                                 r / side / image_name(i));
          }
          t += std::to_string(i) + "," + std::to_string(0.01 * i) + ",0," +
               std::to_string(-0.064 * (i / 10)) + ",0,,,\n";
          if (i % 25 >= 10 && i % 25 < 20) {
            fs::remove(r / "left" / image_name(i));
            if (i % 2) put(r / "left" / image_name(i), "not an image\n");
          }
        }
        put(r / "frames.csv", t);
        fs::remove(r / "laser.csv");
      }),
      teach(), 0,
      {"map old.rmap", "further unreadable images are counted, not logged",
       "more unreadable images (not logged)", "more skipped frames (not logged)",
       "frames 300, skipped"});
  g_cases.back().max_output_bytes = 8 << 10;
  add("image/folder-as-image", run_with([](const fs::path& r) {
        fs::remove(r / "left" / image_name(0));
        fs::create_directory(r / "left" / image_name(0));
      }),
      teach(), 0, {"not a regular file"});
  add("image/symlink-loop", run_with([](const fs::path& r) {
        for (int i = 0; i < kFrames; ++i) {
          fs::remove(r / "left" / image_name(i));
          fs::create_symlink(image_name(i), r / "left" / image_name(i));
        }
      }),
      teach(), 1, {"run/left/000000.png", "frames have no image file"});
  add("image/all-missing-repeat", run_with([](const fs::path& r) { fs::remove_all(r / "left"); }),
      repeat(), 1, {"run/left/000000.png", "frames have no image file"});
}

void map_vocab_cases() {
  const auto with = [](std::function<void(const fs::path&)> f) {
    return run_with([f](const fs::path& r) {
      if (f) f(r.parent_path());
    });
  };
  const auto map_bytes = [with](std::function<std::string()> b) {
    return with([b](const fs::path& d) {
      fs::remove(d / "map.rmap");
      put(d / "map.rmap", b());
    });
  };
  const std::string real = get(g_base / "map.rmap");
  add("map/missing", with([](const fs::path& d) { fs::remove(d / "map.rmap"); }), repeat(), 1,
      {"map.rmap"});
  add("map/empty", map_bytes([] { return std::string(); }), repeat(), 1, {"map.rmap"});
  add("map/text", map_bytes([] { return std::string("not a map\n"); }), repeat(), 1, {"map.rmap"});
  add("map/truncated", map_bytes([real] { return real.substr(0, real.size() / 2); }), repeat(), 1,
      {"map.rmap"});
  add("map/one-byte-off", map_bytes([real] {
        std::string m = real;
        m[m.size() / 3] ^= 0x40;
        return m;
      }),
      repeat(), 1, {"map.rmap"});
  add("map/folder", with([](const fs::path& d) {
        fs::remove(d / "map.rmap");
        fs::create_directory(d / "map.rmap");
      }),
      repeat(), 1, {"map.rmap"});
  add("map/random-bytes", map_bytes([] {
        std::string m(1 << 20, 0);
        cv::RNG rng(9);
        for (auto& c : m) c = static_cast<char>(rng.uniform(0, 256));
        return m;
      }),
      repeat(), 1, {"map.rmap"});
  add("map/other-camera", with([](const fs::path& d) {
        put(d / "run" / "calibration.json", replace(replace(get(d / "run" / "calibration.json"),
                                                            "\"width\": 320", "\"width\": 640"),
                                                    "\"height\": 240", "\"height\": 480"));
      }),
      repeat(), 1, {"calibration.json", "640x480", "the map's 320x240"});
  add("map/as-run", with({}),
      {"repeat", "map.rmap", "--map", "map.rmap", "--out", "old-out", "--force", "--vocab",
       vocab()},
      1, {"map.rmap"});
  add("map/teach-replaces-old-map-ok", with({}), teach(), 0, {"map old.rmap"});
  const auto voc = [with](const std::string& name, std::function<std::string()> b) {
    add("vocab/" + name + "/teach", with([b](const fs::path& d) { put(d / "v.rvoc", b()); }),
        {"teach", "run", "--out", "old.rmap", "--vocab", "v.rvoc"}, 1, {"v.rvoc"});
    add("vocab/" + name + "/repeat", with([b](const fs::path& d) { put(d / "v.rvoc", b()); }),
        {"repeat", "run", "--map", "map.rmap", "--out", "old-out", "--force", "--vocab", "v.rvoc"},
        1, {"v.rvoc"});
  };
  const std::string v = get(vocab());
  voc("empty", [] { return std::string(); });
  voc("text", [] { return std::string("vocabulary\n"); });
  voc("truncated", [v] { return v.substr(0, v.size() / 2); });
  voc("bit-flip", [v] {
    std::string w = v;
    w[w.size() / 2] ^= 1;
    return w;
  });
  voc("map-as-vocab", [real] { return real; });
  add("vocab/missing", with({}), {"teach", "run", "--out", "old.rmap", "--vocab", "none.rvoc"}, 1,
      {"none.rvoc"});
  add("vocab/folder", with([](const fs::path& d) { fs::create_directory(d / "vd"); }),
      {"teach", "run", "--out", "old.rmap", "--vocab", "vd"}, 1, {"vd"});
}

void config_cases() {
  const std::vector<std::tuple<std::string, std::string, std::vector<std::string>>> c = {
      {"typo", "keyframe_distanse: 0.3\n", {"c.yaml", "did you mean 'keyframe_distance'"}},
      {"duplicate-key",
       "cluster: true\ncluster: false\n",
       {"c.yaml", "line 2", "duplicate key 'cluster'", "line 1"}},
      {"duplicate-nested",
       "frontend:\n  threads: 1\n  threads: 2\n",
       {"c.yaml", "line 3", "duplicate key 'threads'"}},
      {"type-string", "cluster: maybe\n", {"c.yaml", "'cluster'", "true or false", "maybe"}},
      {"type-number",
       "edge_max_error_deg: ten\n",
       {"c.yaml", "'edge_max_error_deg'", "a number", "ten"}},
      {"type-list", "edge_max_error_deg: [1, 2]\n", {"c.yaml", "'edge_max_error_deg'", "a list"}},
      {"range", "edge_max_error_deg: -1\n", {"c.yaml", "'edge_max_error_deg'", "[0, 180]"}},
      {"nan", "edge_max_error_deg: .nan\n", {"c.yaml", "'edge_max_error_deg'", "finite"}},
      {"root-list", "- a\n- b\n", {"c.yaml", "map of keys"}},
      {"section-scalar", "frontend: 3\n", {"c.yaml", "'frontend.'", "map"}},
      {"bad-yaml", "a: [1, 2\n", {"c.yaml", "not valid YAML"}},
      {"tab-indent", "frontend:\n\tthreads: 2\n", {"c.yaml", "not valid YAML"}},
      {"2MB", "# " + std::string(2 << 20, 'x') + "\n", {"c.yaml", "beyond the limit"}},
      {"alias-bomb",
       "a: &a [x, x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
       "c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]\nd: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, "
       "*c]\n"
       "e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]\nf: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e, "
       "*e]\n"
       "g: [*f, *f, *f, *f, *f, *f, *f, *f, *f, *f]\n",
       {"c.yaml", "more than 200000 values"}},
      {"deep-nesting", std::string(5000, '[') + std::string(5000, ']') + "\n", {"c.yaml"}},
      {"binary", std::string("\x00\x01\xff\xfe", 4), {"c.yaml"}},
  };
  for (const auto& [name, text, expect] : c) {
    const auto setup =
        run_with([text](const fs::path& r) { put(r.parent_path() / "c.yaml", text); });
    add("config/" + name + "/teach", setup,
        {"teach", "run", "--out", "old.rmap", "--vocab", vocab(), "--config", "c.yaml"}, 1, expect);
  }
  const std::vector<std::tuple<std::string, std::string, std::vector<std::string>>> r = {
      {"typo", "planner:\n  sped: 1\n", {"c.yaml", "did you mean 'planner.speed'"}},
      {"duplicate-key",
       "planner:\n  speed: 0.3\n  speed: 0.5\n",
       {"c.yaml", "duplicate key 'speed'"}},
      {"type", "planner:\n  speed: fast\n", {"c.yaml", "'planner.speed'", "a number"}},
      {"range", "planner:\n  max_accel: -1\n", {"c.yaml", "'planner.max_accel'"}},
      {"alias-cycle", "planner: &p\n  x: *p\n", {"c.yaml"}},
  };
  for (const auto& [name, text, expect] : r) {
    const auto setup =
        run_with([text](const fs::path& rr) { put(rr.parent_path() / "c.yaml", text); });
    add("config/" + name + "/repeat", setup,
        {"repeat", "run", "--map", "map.rmap", "--out", "old-out", "--force", "--vocab", vocab(),
         "--config", "c.yaml"},
        1, expect);
  }
}

void scenario_cases() {
  using Text = std::function<std::string()>;
  const auto scen = [](Text text) {
    return [text](const fs::path& d) {
      outputs(d);
      put(d / "s.yaml", text());
    };
  };
  const auto record = [] {
    return std::vector<std::string>{"sim",     "record",  "s.yaml", "--out",    "old-out",
                                    "--force", "--width", "64",     "--height", "48"};
  };
  const std::string route = "teach:\n  route: [[0, 0], [0.8, 0]]\n";
  // The large ones made when their case runs, not held by this process (whose resident size a
  // child's peak RSS would include).
  const Text walls10k = [route] {
    std::string t = "walls:\n";
    for (int i = 0; i < 10000; ++i)
      t += "  - {a: [" + std::to_string(i) + ", 1], b: [" + std::to_string(i) + ".5, 1]}\n";
    return t + route;
  };
  const Text aliases = [route] {
    std::string t = "walls: [&w {a: [0, 1], b: [1, 1]}";
    for (int i = 0; i < 100000; ++i) t += ", *w";
    return t + "]\n" + route;
  };
  const Text waypoints = [] {
    std::string t = "teach:\n  route: [";
    for (int i = 0; i < 1000000; ++i) t += (i ? ", [" : "[") + std::to_string(i % 1000) + ", 0]";
    return t + "]\n";
  };
  const Text waypoints_small = [] {
    std::string t = "teach:\n  route: [";
    for (int i = 0; i < 12000; ++i)
      t += (i ? ", [" : "[") + std::to_string(i % 10) + ", " + std::to_string(i % 7) + "]";
    return t + "]\n";
  };
  const Text segments = [] {
    std::string t = "corridor:\n  segments:\n";
    for (int i = 0; i < 3000; ++i) t += "    - {straight: 0.1}\n";
    return t;
  };
  const Text movers = [] {
    std::string t = "extends: hallway\nrepeat:\n  movers:\n";
    for (int i = 0; i < 150; ++i)
      t += "    - {name: m" + std::to_string(i) + ", from: [1, 0], to: [2, 0]}\n";
    return t;
  };
  const Text long_walls = [route] {
    std::string t = route + "walls:\n";
    for (int i = 0; i < 200; ++i)
      t += "  - {a: [0, " + std::to_string(i + 2) + "], b: [16, " + std::to_string(i + 2) + "]}\n";
    return t;
  };
  const Text string100 = [] { return "name: " + std::string(100 << 20, 'x') + "\n"; };
  const Text list100 = [] {
    std::string t = "walls: [";
    t.reserve(101 << 20);
    while (t.size() < (100u << 20)) t += "1, ";
    return t + "1]\n";
  };
  const auto T = [](std::string t) -> Text { return [t] { return t; }; };
  const std::vector<std::tuple<std::string, Text, std::vector<std::string>>> c = {
      {"bad-yaml", T("walls: [\n"), {"s.yaml", "not valid YAML"}},
      {"duplicate-key", T(route + "teach: {speed: 0.3}\n"), {"s.yaml", "duplicate key 'teach'"}},
      {"duplicate-nested",
       T("teach:\n  route: [[0, 0], [1, 0]]\n  speed: 0.2\n  speed: 0.3\n"),
       {"s.yaml", "line 4", "duplicate key 'speed'"}},
      {"100MB-string", string100, {"s.yaml", "beyond the limit"}},
      {"100MB-list", list100, {"s.yaml", "beyond the limit"}},
      {"1e6-waypoints", waypoints, {"s.yaml", "beyond the limit"}},
      {"12k-waypoints", waypoints_small, {"s.yaml", "teach.route", "at most 10000"}},
      {"10k-walls", walls10k, {"s.yaml", "'walls' has 10000 entries"}},
      {"100k-aliases", aliases, {"s.yaml", "more than 200000 values"}},
      {"3k-segments", segments, {"s.yaml", "corridor.segments"}},
      {"150-movers", movers, {"s.yaml", "repeat.movers"}},
      {"wall-1e300",
       T(route + "walls:\n  - {a: [1e300, 0], b: [0, 0]}\n"),
       {"s.yaml", "walls[0] end point", "beyond"}},
      {"wall-1e5",
       T(route + "walls:\n  - {a: [1e5, 0], b: [0, 0]}\n"),
       {"s.yaml", "walls[0]", "10000 m"}},
      {"wall-nan",
       T(route + "walls:\n  - {a: [.nan, 0], b: [0, 0]}\n"),
       {"s.yaml", "walls[0]", "finite"}},
      {"wall-height-1e9",
       T(route + "walls:\n  - {a: [0, 1], b: [1, 1], height: 1e9}\n"),
       {"s.yaml", "walls[0]", "1000 m"}},
      {"wall-type",
       T(route + "walls:\n  - {a: [zero, 0], b: [0, 0]}\n"),
       {"s.yaml", "'a' must be a number", "zero"}},
      {"box-far",
       T(route + "boxes:\n  - {name: b, center: [0, 2e4], size: [1, 1, 1]}\n"),
       {"s.yaml", "box 'b' center"}},
      {"box-huge",
       T(route + "boxes:\n  - {name: b, center: [0, 2], size: [1, 1, 5000]}\n"),
       {"s.yaml", "box 'b' size"}},
      {"route-far", T("teach:\n  route: [[0, 0], [1e7, 0]]\n"), {"s.yaml", "teach.route[1]"}},
      {"route-type",
       T("teach:\n  route: [[0, 0], [a, 0]]\n"),
       {"s.yaml", "'route' must be a number"}},
      {"speed-type",
       T(route + "repeat: {odometry_noise: lots}\n"),
       {"s.yaml", "odometry_noise", "a number"}},
      {"seed-negative", T(route + "seed: -1\n"), {"s.yaml", "'seed'", "whole number"}},
      {"typo", T(route + "wals: []\n"), {"s.yaml", "unknown key 'wals'", "did you mean 'walls'"}},
      {"root-list", T("- 1\n- 2\n"), {"s.yaml", "map"}},
      {"extends-self", T("extends: s.yaml\n"), {"s.yaml", "cycle"}},
      {"alias-bomb",
       T("a: &a [x, x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
         "c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]\nd: &d [*c, *c, *c, *c, *c, *c, *c, *c, "
         "*c, *c]\n"
         "e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]\nf: [*e, *e, *e, *e, *e, *e, *e, *e, *e, "
         "*e]\n"),
       {"s.yaml", "more than 200000 values"}},
      {"corridor-too-long",
       T("corridor:\n  segments:\n    - {straight: 5000}\n"),
       {"s.yaml", "corridor is longer"}},
      {"texture-budget", long_walls, {"textures"}},
      {"mover-speed",
       T("extends: hallway\nrepeat:\n  movers:\n    - {name: m, from: [1, 0], to: [2, 0], speed: "
         "1e9}\n"),
       {"s.yaml", "mover 'm'", "speed"}},
      {"light-intensity",
       T(route + "lights:\n  - {pos: [0, 0, 2], intensity: 1e9}\n"),
       {"s.yaml", "lights[0].intensity"}},
      {"expect-type",
       T(route + "repeat: {expect: [a]}\n"),
       {"s.yaml", "repeat.expect", "a string"}},
  };
  for (const auto& [name, text, expect] : c)
    add("scenario/" + name, scen(text), record(), 1, expect);
  add("scenario/extends-missing-relative",
      [](const fs::path& d) {
        outputs(d);
        put(d / "worlds" / "s.yaml", "extends: base.yaml\n");
        put(d / "base.yaml", "name: decoy\n");
      },
      {"sim", "record", "worlds/s.yaml", "--out", "old-out", "--force"}, 1,
      {"worlds/base.yaml", "relative to the file"});
  // A relative `extends` is relative to the file naming it, not to the working directory.
  add("scenario/extends-relative-to-file",
      [](const fs::path& d) {
        outputs(d);
        put(d / "worlds" / "base.yaml", "name: base\nteach:\n  route: [[0, 0], [1e9, 0]]\n");
        put(d / "worlds" / "child.yaml", "extends: base.yaml\n");
        put(d / "base.yaml", "name: decoy\n");
      },
      {"sim", "record", "worlds/child.yaml", "--out", "old-out", "--force", "--width", "64",
       "--height", "48"},
      1, {"worlds/base.yaml", "teach.route[1]"});
}

void importer_cases() {
  const auto src = [](const char* base, std::function<void(const fs::path&)> f) {
    return [base, f](const fs::path& d) {
      outputs(d);
      clone(g_base / base, d / "src");
      if (f) f(d / "src");
    };
  };
  const auto imp = [](const char* fmt, std::vector<std::string> extra = {}) {
    std::vector<std::string> a{"import", fmt, "src", "--out", "old-out", "--force"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  // Each base imports (the fixtures are valid).
  add("import/kitti-ok", src("kitti", {}), imp("kitti"), 0, {"run directory old-out"});
  add("import/tum-ok", src("tum", {}),
      imp("tum", {"--fx", "125", "--fy", "125", "--cx", "160", "--cy", "120"}), 0,
      {"run directory old-out"});
  add("import/euroc-ok", src("euroc", {}), imp("euroc"), 0, {"run directory old-out"});
  // KITTI options and files.
  const std::vector<std::tuple<std::string, std::vector<std::string>, std::vector<std::string>>>
      ko = {
          {"rate-zero",
           {"--rate", "0", "--odometry", "gt"},
           {"'--rate'", "[0.01, 10000]", "not 0"}},
          {"rate-nan", {"--rate", "nan"}, {"--rate"}},
          {"drift-noise-nan", {"--drift-scale-noise", "nan"}, {"--drift-scale-noise", "finite"}},
          {"drift-bias-1e308",
           {"--drift-scale-bias", "1e308"},
           {"'--drift-scale-bias'", "[-0.5, 0.5]", "1e+308"}},
          {"drift-yaw-inf", {"--drift-yaw-bias", "inf"}, {"--drift-yaw-bias"}},
          {"drift-yaw-noise-negative", {"--drift-yaw-noise", "-1"}, {"--drift-yaw-noise"}},
          {"T-identity",
           {"--T-robot-camera", "1 0 0 0 0 1 0 0 0 0 1 0"},
           {"--T-robot-camera", "identity"}},
          {"T-not-rigid", {"--T-robot-camera", "2 0 0 0 0 1 0 0 0 0 1 0"}, {"--T-robot-camera"}},
          {"T-too-few", {"--T-robot-camera", "1 0 0"}, {"--T-robot-camera", "12 or 16"}},
          {"stride-zero", {"--stride", "0"}, {"--stride"}},
          {"stride-fraction", {"--stride", "1.5"}, {"--stride", "whole number"}},
          {"seed-negative", {"--seed", "-1"}, {"--seed"}},
          {"offset-beyond", {"--offset", "100"}, {"offset beyond"}},
          {"odometry-unknown", {"--odometry", "wheels"}, {"--odometry"}},
      };
  for (const auto& [name, extra, expect] : ko)
    add("import/kitti-" + name, src("kitti", {}), imp("kitti", extra),
        name.find("fraction") != std::string::npos || name == "stride-zero" ||
                name == "seed-negative"
            ? 2
            : 1,
        expect);
  const std::vector<std::tuple<std::string, std::string, std::string, std::vector<std::string>>>
      kf = {
          {"calib-fx-zero",
           "calib.txt",
           "P0: 0 0 160 0 0 250 120 0 0 0 1 0\nP1: 250 0 160 -32 0 250 120 0 0 0 1 0\n",
           {"calib.txt", "P0 fx", "is 0", "positive"}},
          {"calib-fx-1e300",
           "calib.txt",
           "P0: 1e300 0 160 0 0 1e300 120 0 0 0 1 0\nP1: 1e300 0 160 -32e298 0 250 120 0 0 0 1 0\n",
           {"calib.txt", "P0.fx"}},
          {"calib-baseline-negative",
           "calib.txt",
           "P0: 250 0 160 0 0 250 120 0 0 0 1 0\nP1: 250 0 160 32 0 250 120 0 0 0 1 0\n",
           {"calib.txt", "P1[3]", "is 32", "negative"}},
          {"calib-baseline-1km",
           "calib.txt",
           "P0: 250 0 160 0 0 250 120 0 0 0 1 0\nP1: 250 0 160 -250000 0 250 120 0 0 0 1 0\n",
           {"calib.txt", "baseline"}},
          {"calib-text", "calib.txt", "P0: a b c\n", {"calib.txt line 1", "bad number 'a'", "P0"}},
          {"calib-short", "calib.txt", "P0: 250 0 160 0\n", {"calib.txt", "12 numbers"}},
          {"poses-nan",
           "poses.txt",
           "1 0 0 nan 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 "
           "1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 0\n",
           {"poses.txt", "line 1"}},
          {"poses-far", "poses.txt", "1 0 0 1e9 0 1 0 0 0 0 1 0\n", {"poses.txt", "line 1"}},
          {"poses-count",
           "poses.txt",
           "1 0 0 0 0 1 0 0 0 0 1 0\n",
           {"poses.txt", "1 poses for 6 images"}},
          {"poses-text", "poses.txt", "one two\n", {"poses.txt", "line 1", "12 numbers"}},
          {"times-nan", "times.txt", "0\nnan\n0.2\n0.3\n0.4\n0.5\n", {"times.txt", "not finite"}},
          {"times-text", "times.txt", "0\nx\n", {"times.txt", "bad time 'x'"}},
          {"times-count", "times.txt", "0\n0.1\n", {"times.txt", "2 times for 6 images"}},
      };
  for (const auto& [name, file, text, expect] : kf)
    add("import/kitti-" + name,
        src("kitti", [file, text](const fs::path& s) { put(s / file, text); }), imp("kitti"), 1,
        expect);
  add("import/kitti-png-30000",
      src("kitti",
          [](const fs::path& s) {
            put(s / "image_0" / "000000.png", png_of_size(30000, 30000, 10));
          }),
      imp("kitti"), 1, {"image_0/000000.png", "30000x30000"});
  add("import/kitti-sizes-differ",
      src("kitti",
          [](const fs::path& s) {
            put(s / "image_1" / "000003.png", png(cv::Mat(120, 160, CV_8U, 5)));
          }),
      imp("kitti"), 1, {"image_1/000003.png", "320x240"});
  add("import/kitti-missing-right",
      src("kitti", [](const fs::path& s) { fs::remove(s / "image_1" / "000002.png"); }),
      imp("kitti"), 1, {"image_1/000002.png", "missing"});
  // TUM.
  const std::vector<std::string> tk{"--fx", "125", "--fy", "125", "--cx", "160", "--cy", "120"};
  const auto tum_opt = [tk](std::vector<std::string> over) {
    std::vector<std::string> a = tk;
    for (size_t i = 0; i + 1 < over.size(); i += 2) {
      auto it = std::find(a.begin(), a.end(), over[i]);
      if (it != a.end())
        *(it + 1) = over[i + 1];
      else
        a.insert(a.end(), {over[i], over[i + 1]});
    }
    return a;
  };
  const std::vector<std::tuple<std::string, std::vector<std::string>, std::vector<std::string>>>
      to = {
          {"fx-zero", {"--fx", "0"}, {"--fx"}},
          {"fx-nan", {"--fx", "nan"}, {"--fx"}},
          {"fx-1e300", {"--fx", "1e300"}, {"--fx"}},
          {"fy-ratio", {"--fy", "1000"}, {"--fy"}},
          {"cx-far", {"--cx", "1e9"}, {"--cx"}},
          {"default-intrinsics-other-size", {}, {}},
          {"depth-scale-zero", {"--depth-scale", "0"}, {"--depth-scale"}},
          {"depth-scale-nan", {"--depth-scale", "nan"}, {"--depth-scale"}},
          {"T-identity", {"--T-robot-camera", "1 0 0 0 0 1 0 0 0 0 1 0"}, {"identity"}},
          {"odometry-vo", {"--odometry", "vo"}, {"--odometry"}},
          {"drift-noise-nan", {"--drift-scale-noise", "nan"}, {"--drift-scale-noise"}},
      };
  for (const auto& [name, over, expect] : to) {
    if (name == "default-intrinsics-other-size") {
      add("import/tum-" + name, src("tum", {}), imp("tum"), 1, {"--cx", "320x240"});
      continue;
    }
    add("import/tum-" + name, src("tum", {}), imp("tum", tum_opt(over)), 1, expect);
  }
  add("import/tum-depth-8-bit",
      src("tum",
          [](const fs::path& s) {
            for (const auto& e : fs::directory_iterator(s / "depth"))
              put(e.path(), png(cv::Mat(kH, kW, CV_8U, 3)));
          }),
      imp("tum", tk), 1, {"16-bit depth"});
  add("import/tum-depth-other-size",
      src("tum",
          [](const fs::path& s) {
            for (const auto& e : fs::directory_iterator(s / "depth"))
              put(e.path(), png(cv::Mat(48, 64, CV_16U, 3)));
          }),
      imp("tum", tk), 1, {"depth/", "64x48"});
  add("import/tum-png-30000",
      src("tum",
          [](const fs::path& s) {
            for (const auto& e : fs::directory_iterator(s / "rgb"))
              put(e.path(), png_of_size(30000, 30000, 10));
          }),
      imp("tum", tk), 1, {"rgb/", "30000x30000"});
  add("import/tum-gt-quaternion",
      src("tum", [](const fs::path& s) { put(s / "groundtruth.txt", "100 0 0 0 0 0 0 5\n"); }),
      imp("tum", tk), 1, {"groundtruth.txt", "line 1", "quaternion"});
  add("import/tum-gt-nan",
      src("tum", [](const fs::path& s) { put(s / "groundtruth.txt", "100 nan 0 0 0 0 0 1\n"); }),
      imp("tum", tk), 1, {"groundtruth.txt", "line 1"});
  add("import/tum-rgb-missing", src("tum", [](const fs::path& s) { fs::remove(s / "rgb.txt"); }),
      imp("tum", tk), 1, {"rgb.txt", "missing"});
  // EuRoC.
  const auto sensor = [src](const std::string& from, const std::string& to) {
    return src("euroc", [from, to](const fs::path& s) {
      put(s / "mav0" / "cam0" / "sensor.yaml", replace(kSensorYaml, from, to));
    });
  };
  const std::vector<std::tuple<std::string, std::string, std::string, std::vector<std::string>>>
      eu = {
          {"resolution-12000",
           "resolution: [752, 480]",
           "resolution: [12000, 12000]",
           {"sensor.yaml", "resolution", "12000x12000"}},
          {"resolution-100000",
           "resolution: [752, 480]",
           "resolution: [100000, 100000]",
           {"sensor.yaml", "resolution"}},
          {"resolution-fraction",
           "resolution: [752, 480]",
           "resolution: [752.5, 480]",
           {"sensor.yaml", "resolution", "whole"}},
          {"resolution-text",
           "resolution: [752, 480]",
           "resolution: [wide, 480]",
           {"sensor.yaml", "resolution"}},
          {"duplicate-key",
           "rate_hz: 20\n",
           "rate_hz: 20\nrate_hz: 30\n",
           {"sensor.yaml", "duplicate key 'rate_hz'"}},
          {"camera-model-list",
           "camera_model: pinhole",
           "camera_model: [pinhole]",
           {"sensor.yaml", "camera_model", "string"}},
          {"camera-model-other",
           "camera_model: pinhole",
           "camera_model: omni",
           {"sensor.yaml", "camera_model 'omni'"}},
          {"intrinsics-zero", "intrinsics: [458.654", "intrinsics: [0", {"sensor.yaml", "fu"}},
          {"intrinsics-1e300",
           "intrinsics: [458.654, 457.296",
           "intrinsics: [1e300, 1e300",
           {"sensor.yaml", "fu"}},
          {"intrinsics-short",
           "intrinsics: [458.654, ",
           "intrinsics: [",
           {"sensor.yaml", "intrinsics"}},
          {"T-not-rigid",
           "data: [0.0148655429818",
           "data: [3.0148655429818",
           {"sensor.yaml", "T_BS", "rigid"}},
          {"T-missing", "T_BS:", "T_XX:", {"sensor.yaml", "T_BS"}},
          {"distortion-huge",
           "distortion_coefficients: [-0.28340811",
           "distortion_coefficients: [-1e300",
           {"sensor.yaml", "distortion_coefficients[0]"}},
          {"distortion-model",
           "distortion_model: radial-tangential",
           "distortion_model: equidistant",
           {"sensor.yaml", "equidistant"}},
          {"not-yaml", "rate_hz: 20\n", "rate_hz: [20\n", {"sensor.yaml", "not valid YAML"}},
      };
  for (const auto& [name, from, to, expect] : eu)
    add("import/euroc-" + name, sensor(from, to), imp("euroc"), 1, expect);
  add("import/euroc-sensor-2MB",
      src("euroc",
          [](const fs::path& s) {
            put(s / "mav0" / "cam0" / "sensor.yaml",
                std::string(kSensorYaml) + "# " + std::string(2 << 20, 'x') + "\n");
          }),
      imp("euroc"), 1, {"sensor.yaml", "beyond the limit"});
  add("import/euroc-cam1-above",
      src("euroc",
          [](const fs::path& s) {
            // cam1 with cam0's orientation, moved mostly along the image's vertical axis.
            std::string y = kSensorYaml;
            y = replace(y, "0.025715529948, -0.064676986768", "0.025715529948, 0.064676986768");
            y = replace(y, "0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975",
                        "0.0148655429818, -0.999880929698, 0.00414029679422, 0.2");
            put(s / "mav0" / "cam1" / "sensor.yaml", y);
          }),
      imp("euroc"), 1, {"cam1/sensor.yaml", "above or below cam0"});
  // cam1's sensor.yaml a copy of cam0's: the two cameras coincide, no stereo to rectify.
  add("import/euroc-cameras-coincide",
      src("euroc",
          [](const fs::path& s) { put(s / "mav0" / "cam1" / "sensor.yaml", kSensorYaml); }),
      imp("euroc"), 1, {"cam0/sensor.yaml", "cam1/sensor.yaml", "coincide"});
  add("import/euroc-cam1-other-resolution",
      src("euroc",
          [](const fs::path& s) {
            put(s / "mav0" / "cam1" / "sensor.yaml",
                replace(kSensorYaml1, "resolution: [752, 480]", "resolution: [640, 480]"));
          }),
      imp("euroc"), 1, {"cam1/sensor.yaml", "640x480", "752x480"});
  add("import/euroc-timestamp-bad",
      src("euroc",
          [](const fs::path& s) { put(s / "mav0" / "cam0" / "data.csv", "#t,f\n12x,a.png\n"); }),
      imp("euroc"), 1, {"cam0/data.csv", "line 2", "12x"});
  add("import/euroc-image-other-size",
      src("euroc",
          [](const fs::path& s) {
            for (const auto& e : fs::directory_iterator(s / "mav0" / "cam1" / "data"))
              put(e.path(), png(cv::Mat(48, 64, CV_8U, 1)));
          }),
      imp("euroc"), 1, {"cam1/data/", "64x48"});
  add("import/euroc-image-30000",
      src("euroc",
          [](const fs::path& s) {
            for (const auto& e : fs::directory_iterator(s / "mav0" / "cam0" / "data"))
              put(e.path(), png_of_size(30000, 30000, 10));
          }),
      imp("euroc"), 1, {"cam0/data/", "30000x30000"});
  add("import/euroc-gt-quaternion",
      src("euroc",
          [](const fs::path& s) {
            put(s / "mav0" / "state_groundtruth_estimate0" / "data.csv",
                "#t\n1403636579763555584,0,0,0,3,0,0,0\n");
          }),
      imp("euroc"), 1, {"state_groundtruth_estimate0/data.csv", "line 2", "quaternion"});
  add("import/euroc-not-layout",
      [](const fs::path& d) {
        outputs(d);
        fs::create_directories(d / "src");
      },
      imp("euroc"), 1, {"mav0/cam0"});
}

void option_and_output_cases() {
  const auto plain = [](const fs::path& d) {
    outputs(d);
    clone(g_base / "run", d / "run");
    fs::create_hard_link(g_base / "map.rmap", d / "map.rmap");
  };
  add("option/width-fraction", plain,
      {"sim", "record", "hallway", "--out", "old-out", "--width", "320.5"}, 2,
      {"--width", "whole number", "320.5"});
  add("option/width-text", plain,
      {"sim", "record", "hallway", "--out", "old-out", "--width", "wide"}, 2,
      {"--width", "whole number"});
  add("option/seeds-zero", plain, {"bench", "--seeds", "0", "--out", "old-out"}, 2,
      {"--seeds", "[1, 1000000]"});
  add("option/jobs-fraction", plain, {"bench", "--jobs", "1.5", "--out", "old-out"}, 2,
      {"--jobs", "whole number"});
  add("option/vocab-k-fraction", plain,
      {"vocab", "train", "run/left", "--out", "old.rmap", "-k", "2.5"}, 2,
      {"--branching", "whole number"});
  add("option/seed-huge", plain,
      {"sim", "record", "hallway", "--out", "old-out", "--seed", "99999999999999999999"}, 2,
      {"seed must be"});
  add("output/teach-into-run", plain, {"teach", "run", "--out", "run/map.rmap", "--vocab", vocab()},
      1, {"run/map.rmap"});
  add("output/teach-over-vocab", plain, {"teach", "run", "--out", vocab(), "--vocab", vocab()}, 1,
      {"default.rvoc"});
  add("output/teach-dev-null", plain, {"teach", "run", "--out", "/dev/null", "--vocab", vocab()}, 1,
      {"/dev/null"});
  add("output/repeat-into-map", plain,
      {"repeat", "run", "--map", "map.rmap", "--out", "map.rmap", "--force", "--vocab", vocab()}, 1,
      {"map.rmap"});
  add("output/repeat-non-empty", plain,
      {"repeat", "run", "--map", "map.rmap", "--out", "old-out", "--vocab", vocab()}, 1,
      {"old-out"});
  add("output/repeat-over-run", plain,
      {"repeat", "run", "--map", "map.rmap", "--out", "run", "--force", "--vocab", vocab()}, 1,
      {"output folder run", "is the input run directory run"});
  add("output/import-into-source",
      [](const fs::path& d) {
        outputs(d);
        clone(g_base / "kitti", d / "src");
      },
      {"import", "kitti", "src", "--out", "src/out", "--force"}, 1, {"src/out"});
  // sim record over a recorded run without --force: refused before any work, the run as it was
  // (an in-place overwrite would leave the old right images beside the new left ones).
  add("output/record-over-run",
      [](const fs::path& d) {
        outputs(d);
        clone(g_base / "run", d / "old-run");
      },
      {"sim", "record", "hallway", "--out", "old-run", "--width", "64", "--height", "48"}, 1,
      {"old-run", "not empty", "--force"});
  add("output/teach-fifo",
      [plain](const fs::path& d) {
        plain(d);
        mkfifo((d / "pipe").c_str(), 0644);
      },
      {"teach", "run", "--out", "pipe", "--vocab", vocab()}, 1, {"pipe", "FIFO"});
  // What killed writers left beside an output (temporaries of a process no longer running, an
  // earlier version's `.NAME.tmpDIGITS`): gone after the next successful write there.
  const auto stale = [plain](const fs::path& d) {
    plain(d);
    put(d / ".old.rmap.retrace-tmp-999999999-0badf00d", "half a map");
    put(d / ".old.rmap.tmp4242", "half a map");
    put(d / ".old-out.retrace-tmp-999999999-0badf00d" / "frames.csv", "half a run");
  };
  add("output/teach-stale-temporaries-ok", stale, teach(), 0, {"map old.rmap"});
  g_cases.back().gone = {".old.rmap.retrace-tmp-999999999-0badf00d", ".old.rmap.tmp4242"};
  add("output/repeat-stale-temporary-ok", stale, repeat(), 0, {"frames localised"});
  g_cases.back().gone = {".old-out.retrace-tmp-999999999-0badf00d"};
  add("output/record-dangling-link",
      [](const fs::path& d) {
        outputs(d);
        fs::create_symlink("nowhere/x", d / "link");
      },
      {"sim", "record", "hallway", "--out", "link"}, 1, {"link"});
  add("vocab-train/png-30000",
      [](const fs::path& d) {
        outputs(d);
        put(d / "imgs" / "a.png", png(texture()));
        put(d / "imgs" / "b.png", png_of_size(30000, 30000, 10));
      },
      {"vocab", "train", "imgs", "--out", "v.rvoc", "-k", "2", "-L", "1"}, 1,
      {"imgs/b.png", "30000x30000"});
  add("vocab-train/text-skipped",
      [](const fs::path& d) {
        outputs(d);
        put(d / "imgs" / "a.png", png(texture()));
        put(d / "imgs" / "b.png", "not an image");
        put(d / "imgs" / "c.png", "not an image");
      },
      {"vocab", "train", "imgs", "--out", "v.rvoc", "-k", "2", "-L", "2"}, 0,
      {"skipping", "imgs/b.png"});
  const auto bench_json = [](const std::string& text) {
    return [text](const fs::path& d) {
      outputs(d);
      put(d / "old-out" / "bench.json", text);
    };
  };
  const std::vector<std::string> bench{"bench",   "--out",   "old-out", "--scenarios",
                                       "hallway", "--seeds", "1"};
  add("bench/settings-2MB", bench_json(std::string(2 << 20 | 3, ' ') + "{}"), bench, 1,
      {"bench.json", "beyond the limit"});
  add("bench/settings-not-json", bench_json("{\"seeds\": "), bench, 1,
      {"bench.json", "not valid JSON"});
  add("bench/settings-list", bench_json("[1, 2]"), bench, 1, {"bench.json", "not a JSON object"});
  add("run/symlink-loop",
      [](const fs::path& d) {
        outputs(d);
        fs::create_symlink("run", d / "run");
      },
      teach(), 1, {"run", "loop of symbolic links"});
  add("run/a-file",
      [](const fs::path& d) {
        outputs(d);
        put(d / "run", "x");
      },
      teach(), 1, {"run directory run", "not a folder"});
  add("run/missing", [](const fs::path& d) { outputs(d); }, teach(), 1,
      {"run directory run", "does not exist"});
  // A disk that fills up while the output is written (the file size limit makes every write
  // beyond 32 KB fail): refused naming the output, the earlier one as it was, nothing left.
  add("output/teach-disk-full", plain, teach(), 1, {"old.rmap", "File too large"});
  g_cases.back().fsize_limit = 32 << 10;
  add("output/record-disk-full", plain,
      {"sim", "record", "hallway", "--out", "old-out", "--force", "--width", "64", "--height",
       "48"},
      1, {"old-out/laser.csv", "File too large"});
  g_cases.back().fsize_limit = 16 << 10;
  add("ok/teach", plain, teach(), 0, {"map old.rmap"});
  add("ok/repeat", plain, repeat(), 0, {"frames localised"});
}

bool contains_all(const std::string& out, const std::vector<std::string>& parts,
                  std::string& missing) {
  for (const auto& p : parts)
    if (out.find(p) == std::string::npos) {
      missing = p;
      return false;
    }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  bool sanitized = false;
  if (argc > 1 && std::string(argv[1]) == "--sanitized") sanitized = true, ++argv, --argc;
  if (argc < 3) {
    std::cerr << "usage: retrace_crafted RETRACE_BIN SOURCE_DIR [NAME_FILTER]\n";
    return 2;
  }
  mallopt(M_MMAP_THRESHOLD, 256 << 10);  // large buffers go back to the system when freed
  g_bin = fs::absolute(argv[1]).string();
  g_src = fs::absolute(argv[2]).string();
  const std::string filter = argc > 3 ? argv[3] : "";
  const bool show = std::getenv("RETRACE_CRAFTED_SHOW") != nullptr;
  g_work = fs::temp_directory_path() / ("retrace_crafted_" + std::to_string(getpid()));
  fs::remove_all(g_work);
  g_base = g_work / "base";
  fs::create_directories(g_base);
  const auto t0 = std::chrono::steady_clock::now();
  make_run(g_base / "run", false);
  make_run(g_base / "run_depth", true);
  make_kitti(g_base / "kitti");
  make_tum(g_base / "tum");
  make_euroc(g_base / "euroc");
  {
    const Result r = run(
        {"-q", "teach", "run", "--out", "map.rmap", "--vocab", g_src + "/data/vocab/default.rvoc"},
        g_base, 300);
    if (r.code != 0) {
      std::cerr << "fixture: teaching the base run failed:\n" << r.output << "\n";
      return 2;
    }
  }
  calibration_cases();
  frames_cases();
  laser_cases();
  image_cases();
  map_vocab_cases();
  config_cases();
  scenario_cases();
  importer_cases();
  option_and_output_cases();

  // Raw library text that must never reach the user.
  const std::vector<std::string> raw{"yaml-cpp",         "[json.exception",  "OpenCV(",
                                     "terminate called", "filesystem error", "Assertion",
                                     "bad conversion",   "std::bad_alloc",   "what():"};
  int passed = 0, failed = 0, index = 0;
  double worst_rss = 0;
  std::string worst;
  for (const Case& c : g_cases) {
    ++index;
    if (!filter.empty() && c.name.find(filter) == std::string::npos) continue;
    std::string name = c.name;
    std::replace(name.begin(), name.end(), '/', '_');
    const fs::path dir = g_work / "cases" / (std::to_string(index) + "-" + name);
    fs::create_directories(dir);
    c.setup(dir);
    malloc_trim(0);  // a child's peak RSS includes this process's resident size at the spawn
    const auto before = snapshot(dir);
    const Result r = run(c.args, dir, c.timeout_s, c.fsize_limit);
    std::vector<std::string> problems;
    if (r.code != c.code)
      problems.push_back("exit " + std::to_string(r.code) + ", want " + std::to_string(c.code));
    std::string missing;
    if (!contains_all(r.output, c.expect, missing))
      problems.push_back("no '" + missing + "' in the output");
    if (c.max_output_bytes > 0 && r.output.size() > c.max_output_bytes)
      problems.push_back("output of " + std::to_string(r.output.size()) + " bytes > " +
                         std::to_string(c.max_output_bytes));
    for (const auto& w : raw)
      if (r.output.find(w) != std::string::npos) problems.push_back("raw library text '" + w + "'");
    if (!sanitized && r.rss_kb > c.rss_mb * 1024)
      problems.push_back("peak RSS " + std::to_string(r.rss_kb / 1024) + " MB > " +
                         std::to_string(c.rss_mb) + " MB");
    if (r.rss_kb / 1024.0 > worst_rss) worst_rss = r.rss_kb / 1024.0, worst = c.name;
    const auto after = snapshot(dir);
    if (c.code != 0 && after != before) {
      for (const auto& [k, v] : after)
        if (!before.count(k))
          problems.push_back("left behind: " + k);
        else if (before.at(k) != v)
          problems.push_back("changed: " + k);
      for (const auto& [k, v] : before)
        if (!after.count(k)) problems.push_back("removed: " + k);
    }
    for (const auto& g : c.gone)
      if (after.count(g)) problems.push_back("still there: " + g);
    for (const auto& [k, v] : after)
      if (k.find(".retrace-tmp") != std::string::npos ||
          k.find(".retrace-old") != std::string::npos)
        problems.push_back("temporary left behind: " + k);
    if (c.code != 0 && get(dir / "old.rmap") != kEarlierMap)
      problems.push_back("the earlier map changed");
    if (problems.empty()) {
      ++passed;
      std::printf("ok   %-48s exit %d  %5ld MB  %5.2f s  (suite %ld MB)\n", c.name.c_str(), r.code,
                  r.rss_kb / 1024, r.seconds, r.parent_kb / 1024);
      if (show) std::printf("       output: %s\n", r.output.c_str());
      fs::remove_all(dir);
    } else {
      ++failed;
      std::printf("FAIL %-48s exit %d  %5ld MB  %5.2f s\n", c.name.c_str(), r.code, r.rss_kb / 1024,
                  r.seconds);
      for (const auto& p : problems) std::printf("       %s\n", p.c_str());
      std::string out =
          r.output.size() > 1500 ? "..." + r.output.substr(r.output.size() - 1500) : r.output;
      std::printf("       output: %s\n", out.c_str());
    }
    std::fflush(stdout);
  }
  std::printf("crafted inputs: %zu cases, %.0f s; largest peak RSS %.0f MB (%s)\n", g_cases.size(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
              worst_rss, worst.c_str());
  std::printf("%d passed, %d failed\n", passed, failed);
  if (failed == 0) fs::remove_all(g_work);
  return failed == 0 ? 0 : 1;
}
