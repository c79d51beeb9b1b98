#include "retrace/map/map.hpp"

#include "retrace/common/binary_io.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace retrace {
namespace {

constexpr char kMagic[8] = {'R', 'T', 'M', 'A', 'P', '\0', '\0', '\0'};
// Version 2 adds the descriptor settings after the vocabulary checksum. A map of the default
// settings is written as version 1, byte for byte what earlier builds wrote and read.
// Version 3 adds the experiences: their table after the id counters, and each expanded frame's
// experience and use count. A map without experiences is written as version 1 or 2.
constexpr uint32_t kVersion = 3;
constexpr uint32_t kOldestVersion = 1;
constexpr size_t kSe3Bytes = 12 * sizeof(double);
constexpr size_t kEmptyFeatureBytes = 2 * sizeof(uint64_t);  // two array sizes
// id, T_prev_this, features, thumbnail size, loop flag, merged size, expanded count, odometry,
// ground-truth flag: the least a keyframe record takes on disk.
constexpr size_t kMinKeyframeBytes = 4 + kSe3Bytes + kEmptyFeatureBytes + 8 + 1 + 8 + 8 + 24 + 1;
constexpr size_t kMinExpandedBytes = 4 + kSe3Bytes + kEmptyFeatureBytes;

void put_se3(BinaryWriter& w, const SE3& T) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) w.put<double>(T.matrix()(r, c));
}
SE3 get_se3(BinaryReader& r) {
  SE3 T = SE3::Identity();
  for (int i = 0; i < 3; ++i)
    for (int c = 0; c < 4; ++c) T.matrix()(i, c) = r.get<double>();
  if (!is_finite(T)) throw InputError("non-finite transform");
  return T;
}

void check_camera(const PinholeCamera& K, const std::string& where) {
  const std::pair<const char*, double> fields[] = {{"width", K.width}, {"height", K.height},
                                                   {"fx", K.fx},       {"fy", K.fy},
                                                   {"cx", K.cx},       {"cy", K.cy}};
  for (const auto& [name, value] : fields)
    if (!std::isfinite(value)) throw InputError(where + ": camera " + name + " is not finite");
  for (const auto& [name, value] : fields)
    if (value <= 0 && name[0] != 'c')
      throw InputError(where + ": camera " + name + " must be positive");
  if (!K.valid()) throw InputError(where + ": invalid camera");
}

// Pixels are not stored: every stored point projects onto its pixel (stereo points are
// back-projected from it; merged points define it), so they are recomputed on load.
void put_features(BinaryWriter& w, const FeatureSet& f) {
  w.put_vector(f.descriptors);
  w.put_vector(f.points);
}
FeatureSet get_features(BinaryReader& r, const PinholeCamera& K) {
  FeatureSet f;
  f.descriptors = r.get_vector<Descriptor>();
  f.points = r.get_vector<Eigen::Vector3f>();
  if (f.points.size() != f.descriptors.size())
    throw InputError("feature arrays (descriptors, points) differ in size");
  f.pixels.resize(f.points.size());
  for (size_t i = 0; i < f.points.size(); ++i) {
    const Eigen::Vector3f& p = f.points[i];
    if (!(p.z() > 0) || !p.allFinite())
      throw InputError("3D point " + std::to_string(i) + " is not finite or not in front");
    f.pixels[i] = Eigen::Vector2f(static_cast<float>(K.fx * p.x() / p.z() + K.cx),
                                  static_cast<float>(K.fy * p.y() / p.z() + K.cy));
  }
  return f;
}

Keyframe read_keyframe(BinaryReader& r, const PinholeCamera& camera, uint32_t version) {
  Keyframe k;
  k.id = KeyframeId{r.get<uint32_t>()};
  k.T_prev_this = get_se3(r);
  k.features = get_features(r, camera);
  const int tw = r.get<int32_t>(), th = r.get<int32_t>();
  if (tw < 0 || th < 0 || static_cast<size_t>(tw) * th > r.remaining())
    throw InputError("corrupt thumbnail size");
  if (tw > 0 && th > 0) {
    k.thumbnail = cv::Mat(th, tw, CV_8UC1);
    r.get_bytes(k.thumbnail.data, k.thumbnail.total());
  }
  if (r.get<uint8_t>()) {
    LoopEdge e;
    e.target = KeyframeId{r.get<uint32_t>()};
    e.T_target_this = get_se3(r);
    e.inliers = r.get<int32_t>();
    k.loop = e;
  }
  for (uint32_t id : r.get_vector<uint32_t>()) k.merged.push_back(KeyframeId{id});
  const auto ne = r.get<uint64_t>();
  if (ne > r.remaining() / kMinExpandedBytes) throw InputError("corrupt expanded-frame count");
  for (uint64_t i = 0; i < ne; ++i) {
    ExpandedFrame e;
    e.id = ExpandedFrameId{r.get<uint32_t>()};
    e.T_keyframe_frame = get_se3(r);
    e.features = get_features(r, camera);
    if (version >= 3) e.experience = r.get<uint32_t>(), e.uses = r.get<uint32_t>();
    k.expanded.push_back(std::move(e));
  }
  k.teach_odom.x = r.get<double>();
  k.teach_odom.y = r.get<double>();
  k.teach_odom.yaw = r.get<double>();
  if (r.get<uint8_t>()) {
    Pose2 g;
    g.x = r.get<double>(), g.y = r.get<double>(), g.yaw = r.get<double>();
    k.teach_ground_truth = g;
  }
  return k;
}

}  // namespace

KeyframeId Map::add(Keyframe kf) {
  kf.id = KeyframeId{next_id_++};
  for (const ExpandedFrame& e : kf.expanded)  // ids stay unique when frames come along
    next_expanded_ = std::max(next_expanded_, e.id.value + 1);
  index_[kf.id.value] = keyframes_.size();
  keyframes_.push_back(std::move(kf));
  return keyframes_.back().id;
}

const Keyframe& Map::at(KeyframeId id) const {
  auto it = index_.find(id.value);
  if (it == index_.end()) throw std::out_of_range("map: no keyframe " + std::to_string(id.value));
  return keyframes_[it->second];
}
Keyframe& Map::at(KeyframeId id) {
  return const_cast<Keyframe&>(static_cast<const Map&>(*this).at(id));
}

size_t Map::position(KeyframeId id) const {
  auto it = index_.find(id.value);
  if (it == index_.end()) throw std::out_of_range("map: no keyframe " + std::to_string(id.value));
  return it->second;
}

std::optional<KeyframeId> Map::next(KeyframeId id) const {
  const size_t p = position(id);
  if (p + 1 >= keyframes_.size()) return std::nullopt;
  return keyframes_[p + 1].id;
}

SE3 Map::relative(KeyframeId a, KeyframeId b) const {
  const size_t pa = position(a), pb = position(b);
  SE3 T = SE3::Identity();
  for (size_t i = std::min(pa, pb) + 1; i <= std::max(pa, pb); ++i)
    T = T * keyframes_[i].T_prev_this;
  return pa <= pb ? T : T.inverse();
}

void Map::replace_chain(std::vector<Keyframe> chain) {
  std::map<uint32_t, size_t> index;
  for (size_t i = 0; i < chain.size(); ++i) {
    const uint32_t id = chain[i].id.value;
    if (id >= next_id_)
      throw std::invalid_argument("map: replace_chain: keyframe id " + std::to_string(id) +
                                  " was not assigned by this map");
    if (!index.emplace(id, i).second)
      throw std::invalid_argument("map: replace_chain: keyframe id " + std::to_string(id) +
                                  " appears twice");
  }
  for (const auto& k : chain)
    if (k.loop && (!index.count(k.loop->target.value) || k.loop->target == k.id))
      throw std::invalid_argument("map: replace_chain: keyframe " + std::to_string(k.id.value) +
                                  " has a loop edge to " + std::to_string(k.loop->target.value) +
                                  ", not another keyframe of the chain");
  keyframes_ = std::move(chain);
  index_ = std::move(index);
}

void Map::set_loop(KeyframeId id, const LoopEdge& edge) {
  Keyframe& k = at(id);
  if (!contains(edge.target) || edge.target == id)
    throw std::invalid_argument("map: loop edge of keyframe " + std::to_string(id.value) + " to " +
                                std::to_string(edge.target.value) +
                                ", not another keyframe of the map");
  k.loop = edge;
}

size_t Map::attach_expanded(KeyframeId id, const SE3& T_keyframe_frame, FeatureSet features,
                            std::optional<uint32_t> experience, uint32_t uses) {
  Keyframe& k = at(id);
  ExpandedFrame e;
  e.id = ExpandedFrameId{next_expanded_++};
  e.T_keyframe_frame = T_keyframe_frame;
  e.features = std::move(features);
  e.uses = uses;
  if (experience) {
    e.experience = *experience;
  } else if (current_experience_) {
    e.experience = current_experience_->id;
    if (!has_experience(e.experience)) experiences_.push_back(*current_experience_);
  }
  k.expanded.push_back(std::move(e));
  return k.expanded.size() - 1;
}

uint32_t Map::begin_experience(std::string label, std::string when) {
  current_experience_ = Experience{next_experience_++, std::move(label), std::move(when)};
  return current_experience_->id;
}

size_t Map::expanded_of(uint32_t experience) const {
  size_t n = 0;
  for (const auto& k : keyframes_)
    for (const auto& e : k.expanded) n += e.experience == experience;
  return n;
}

bool Map::has_experience(uint32_t id) const {
  return std::any_of(experiences_.begin(), experiences_.end(),
                     [&](const Experience& x) { return x.id == id; });
}

const ExpandedFrame* Map::expanded(KeyframeId k, ExpandedFrameId e) const {
  for (const ExpandedFrame& f : at(k).expanded)
    if (f.id == e) return &f;
  return nullptr;
}

ExpandedFrame* Map::expanded(KeyframeId k, ExpandedFrameId e) {
  return const_cast<ExpandedFrame*>(static_cast<const Map&>(*this).expanded(k, e));
}

void Map::count_use(KeyframeId k, ExpandedFrameId e) {
  if (ExpandedFrame* f = expanded(k, e)) ++f->uses;
}

size_t Map::prune_expanded(size_t cap_per_keyframe) {
  size_t dropped = 0;
  for (Keyframe& k : keyframes_) {
    if (k.expanded.size() <= cap_per_keyframe) continue;
    // Most useful first: more uses, then the newer experience, then the newer frame.
    std::stable_sort(k.expanded.begin(), k.expanded.end(),
                     [](const ExpandedFrame& a, const ExpandedFrame& b) {
                       if (a.uses != b.uses) return a.uses > b.uses;
                       if (a.experience != b.experience) return a.experience > b.experience;
                       return a.id.value > b.id.value;
                     });
    dropped += k.expanded.size() - cap_per_keyframe;
    k.expanded.resize(cap_per_keyframe);
    std::sort(k.expanded.begin(), k.expanded.end(),
              [](const ExpandedFrame& a, const ExpandedFrame& b) { return a.id < b.id; });
  }
  std::erase_if(experiences_, [&](const Experience& x) { return expanded_of(x.id) == 0; });
  return dropped;
}

std::optional<uint32_t> Map::current_experience() const {
  if (!current_experience_) return std::nullopt;
  return current_experience_->id;
}

size_t Map::forget_experience(uint32_t id) {
  size_t dropped = 0;
  for (Keyframe& k : keyframes_)
    dropped +=
        std::erase_if(k.expanded, [&](const ExpandedFrame& e) { return e.experience == id; });
  std::erase_if(experiences_, [&](const Experience& x) { return x.id == id; });
  return dropped;
}

void Map::reindex() {
  index_.clear();
  for (size_t i = 0; i < keyframes_.size(); ++i) index_[keyframes_[i].id.value] = i;
}

MapStats Map::stats() const {
  MapStats s;
  s.keyframes = keyframes_.size();
  for (size_t i = 0; i < keyframes_.size(); ++i) {
    const auto& k = keyframes_[i];
    s.points += k.features.size();
    s.loops += k.loop.has_value();
    s.expanded_frames += k.expanded.size();
    s.merged_keyframes += k.merged.size();
    if (i > 0) s.route_length_m += k.T_prev_this.translation().norm();
  }
  return s;
}

void Map::save(const std::filesystem::path& file) const {
  std::vector<uint8_t> bytes = serialize();
  BinaryWriter w;
  w.put_bytes(bytes.data(), bytes.size());
  w.seal();
  atomic_write(file, w.buffer());
}

std::vector<uint8_t> Map::serialize() const {
  BinaryWriter w;
  w.put_bytes(kMagic, 8);
  bool v3 = !experiences_.empty();
  for (const auto& k : keyframes_)
    for (const auto& e : k.expanded) v3 = v3 || e.experience != kUnlabelledExperience || e.uses;
  const bool v1 = !v3 && descriptors == DescriptorSettings{};
  w.put<uint32_t>(v1 ? 1 : v3 ? 3 : 2);
  w.put<int32_t>(camera_.width);
  w.put<int32_t>(camera_.height);
  for (double v : {camera_.fx, camera_.fy, camera_.cx, camera_.cy}) w.put<double>(v);
  put_se3(w, T_robot_camera_);
  w.put<uint64_t>(vocabulary_checksum);
  if (!v1) {
    w.put<uint8_t>(static_cast<uint8_t>(descriptors.type));
    w.put<double>(descriptors.describe_scale);
  }
  w.put<uint8_t>(clustered ? 1 : 0);
  w.put<uint64_t>(raw_keyframes);
  w.put<uint32_t>(next_id_);
  w.put<uint32_t>(next_expanded_);
  if (v3) {
    w.put<uint32_t>(next_experience_);
    w.put<uint64_t>(experiences_.size());
    for (const Experience& x : experiences_) {
      w.put<uint32_t>(x.id);
      w.put_string(x.label);
      w.put_string(x.when);
    }
  }
  w.put<uint64_t>(keyframes_.size());
  for (const auto& k : keyframes_) {
    w.put<uint32_t>(k.id.value);
    put_se3(w, k.T_prev_this);
    put_features(w, k.features);
    const bool thumb =
        !k.thumbnail.empty() && k.thumbnail.type() == CV_8UC1 && k.thumbnail.isContinuous();
    w.put<int32_t>(thumb ? k.thumbnail.cols : 0);
    w.put<int32_t>(thumb ? k.thumbnail.rows : 0);
    if (thumb) w.put_bytes(k.thumbnail.data, k.thumbnail.total());
    w.put<uint8_t>(k.loop ? 1 : 0);
    if (k.loop) {
      w.put<uint32_t>(k.loop->target.value);
      put_se3(w, k.loop->T_target_this);
      w.put<int32_t>(k.loop->inliers);
    }
    std::vector<uint32_t> merged;
    for (auto id : k.merged) merged.push_back(id.value);
    w.put_vector(merged);
    w.put<uint64_t>(k.expanded.size());
    for (const auto& e : k.expanded) {
      w.put<uint32_t>(e.id.value);
      put_se3(w, e.T_keyframe_frame);
      put_features(w, e.features);
      if (v3) w.put<uint32_t>(e.experience), w.put<uint32_t>(e.uses);
    }
    for (double v : {k.teach_odom.x, k.teach_odom.y, k.teach_odom.yaw}) w.put<double>(v);
    w.put<uint8_t>(k.teach_ground_truth ? 1 : 0);
    if (k.teach_ground_truth)
      for (double v : {k.teach_ground_truth->x, k.teach_ground_truth->y, k.teach_ground_truth->yaw})
        w.put<double>(v);
  }
  return std::move(w.buffer());
}

bool Map::is_map_payload(const std::vector<uint8_t>& payload) {
  return payload.size() >= 8 && std::memcmp(payload.data(), kMagic, 8) == 0;
}

Map Map::load(const std::filesystem::path& file) {
  const auto bytes = read_checked_file(file, "map");
  if (!is_map_payload(bytes) && bytes.size() >= 5 && std::memcmp(bytes.data(), "RTNET", 5) == 0)
    throw InputError(file.string() +
                     " is a route network (several routes); a mission names where to go "
                     "(retrace sim --to, retrace map info lists its places)");
  return deserialize(bytes, file.string());
}

Map Map::deserialize(const std::vector<uint8_t>& bytes, const std::string& name) {
  const std::filesystem::path file = name;
  BinaryReader r(bytes.data(), bytes.size(), "map " + file.string());
  char magic[8];
  r.get_bytes(magic, 8);
  if (std::memcmp(magic, kMagic, 8) != 0) throw InputError(file.string() + " is not a Retrace map");
  const auto version = r.get<uint32_t>();
  if (version < kOldestVersion || version > kVersion)
    throw InputError("map " + file.string() + " has version " + std::to_string(version) +
                     ", this build reads versions " + std::to_string(kOldestVersion) + " to " +
                     std::to_string(kVersion));
  Map m;
  m.camera_.width = r.get<int32_t>();
  m.camera_.height = r.get<int32_t>();
  m.camera_.fx = r.get<double>();
  m.camera_.fy = r.get<double>();
  m.camera_.cx = r.get<double>();
  m.camera_.cy = r.get<double>();
  check_camera(m.camera_, "map " + file.string());
  try {
    m.T_robot_camera_ = get_se3(r);
  } catch (const InputError& e) {
    throw InputError("map " + file.string() + ": T_robot_camera: " + e.what());
  }
  m.vocabulary_checksum = r.get<uint64_t>();
  if (version >= 2) {
    const auto type = r.get<uint8_t>();
    if (type > static_cast<uint8_t>(DescriptorType::Orb))
      throw InputError("map " + file.string() + ": unknown descriptor type " +
                       std::to_string(type));
    m.descriptors.type = static_cast<DescriptorType>(type);
    m.descriptors.describe_scale = r.get<double>();
    if (!valid_describe_scale(m.descriptors.describe_scale))
      throw InputError("map " + file.string() + ": describe_scale " +
                       std::to_string(m.descriptors.describe_scale) + " outside (0.05, 1]");
  }
  m.clustered = r.get<uint8_t>() != 0;
  m.raw_keyframes = r.get<uint64_t>();
  m.next_id_ = r.get<uint32_t>();
  m.next_expanded_ = r.get<uint32_t>();
  if (version >= 3) {
    m.next_experience_ = r.get<uint32_t>();
    const auto ne = r.get<uint64_t>();
    if (ne > r.remaining() / 20) throw InputError("map " + file.string() + ": corrupt experiences");
    for (uint64_t i = 0; i < ne; ++i) {
      Experience x;
      x.id = r.get<uint32_t>();
      x.label = r.get_string();
      x.when = r.get_string();
      if (x.id == kUnlabelledExperience || x.id >= m.next_experience_)
        throw InputError("map " + file.string() + ": experience id " + std::to_string(x.id) +
                         " out of range");
      m.experiences_.push_back(std::move(x));
    }
  }
  const auto n = r.get<uint64_t>();
  // Checked against the smallest possible record, so that a corrupt count cannot make the
  // loader allocate far more than the file could hold.
  if (n > r.remaining() / kMinKeyframeBytes)
    throw InputError("map " + file.string() + ": corrupt keyframe count");
  m.keyframes_.reserve(n);
  for (uint64_t i = 0; i < n; ++i) {
    try {
      m.keyframes_.push_back(read_keyframe(r, m.camera_, version));
    } catch (const InputError& e) {
      const std::string what = e.what();
      if (what.rfind("map ", 0) == 0) throw;  // the reader's own message names the file
      throw InputError("map " + file.string() + ": keyframe record " + std::to_string(i) + ": " +
                       what);
    }
  }

  if (r.remaining() != 0) throw InputError("map " + file.string() + ": trailing bytes");
  m.reindex();
  for (const auto& k : m.keyframes_)
    if (k.loop && !m.contains(k.loop->target))
      throw InputError("map " + file.string() + ": keyframe " + std::to_string(k.id.value) +
                       " has a loop edge to missing keyframe " +
                       std::to_string(k.loop->target.value));
  for (const auto& k : m.keyframes_)
    for (const auto& e : k.expanded)
      if (e.experience != kUnlabelledExperience && !m.has_experience(e.experience))
        throw InputError("map " + file.string() + ": expanded frame " + std::to_string(e.id.value) +
                         " of unknown experience " + std::to_string(e.experience));
  return m;
}

std::string camera_mount_difference(const Map& map, const SE3& T_robot_camera_now,
                                    double tolerance_m, double tolerance_deg) {
  if (!is_finite(T_robot_camera_now)) return "the camera's mount on the robot is not finite";
  const SE3& taught = map.T_robot_camera();
  const double moved_m = (T_robot_camera_now.translation() - taught.translation()).norm();
  const double turned_deg = rotation_angle(taught.inverse() * T_robot_camera_now) * 180 / M_PI;
  if (moved_m <= tolerance_m && turned_deg <= tolerance_deg) return {};
  const Vec3& a = taught.translation();
  const Vec3& b = T_robot_camera_now.translation();
  return fmt::format(
      "the camera is mounted {:.3f} m and {:.1f} deg from where the map was taught with it "
      "(robot frame: taught at ({:.3f}, {:.3f}, {:.3f}) m, now at ({:.3f}, {:.3f}, {:.3f}) m; at "
      "most {:.3f} m and {:.1f} deg): every pose would be off by that. Fix the camera's TF (or "
      "its mount), or teach the route again",
      moved_m, turned_deg, a.x(), a.y(), a.z(), b.x(), b.y(), b.z(), tolerance_m, tolerance_deg);
}

}  // namespace retrace
