#include "retrace/teach/teacher.hpp"

#include "retrace/common/config.hpp"
#include "retrace/common/log.hpp"

#include <opencv2/imgproc.hpp>

#include <unordered_map>

namespace retrace {

Teacher::Teacher(const Vocabulary& vocabulary, const StereoCamera& camera,
                 const SE3& T_robot_camera, TeachConfig cfg)
    : voc_(vocabulary),
      camera_(camera),
      T_robot_camera_(T_robot_camera),
      cfg_(std::move(cfg)),
      frontend_(cfg_.frontend),
      map_(camera.left, T_robot_camera),
      db_(&vocabulary) {
  if (vocabulary.empty()) throw InputError("teach: the vocabulary is empty");
  validate_tree(cfg_, "teach config");  // a config given in code is checked like a loaded one
  map_.vocabulary_checksum = vocabulary.checksum();
  map_.descriptors = cfg_.frontend.descriptor_settings();
  vocabulary.check_descriptor_type(cfg_.frontend.descriptor, "teach");
}

bool Teacher::wants_keyframe(const Pose2& odom) const {
  if (!last_kf_odom_) return true;
  const double d = std::hypot(odom.x - last_kf_odom_->x, odom.y - last_kf_odom_->y);
  const double a = std::abs(wrap_angle(odom.yaw - last_kf_odom_->yaw)) * 180 / M_PI;
  if (d >= cfg_.keyframe_distance || a >= cfg_.keyframe_angle_deg) return true;
  // Every N frames, but only when the robot moved: standing still must not fill the map.
  return frames_since_kf_ + 1 >= cfg_.keyframe_every &&
         (d >= cfg_.min_motion || a >= cfg_.min_turn_deg);
}

bool Teacher::add_frame(const TeachFrame& frame) {
  return add(frame, false);
}

bool Teacher::add_final_frame(const TeachFrame& frame) {
  return add(frame, true);
}

bool Teacher::add(const TeachFrame& frame, bool force) {
  ++stats_.frames;
  const bool wanted = frame.odom.finite() && wants_keyframe(frame.odom);
  ++frames_since_kf_;
  if (!frame.odom.finite()) {
    ++stats_.rejected_frames;
    skipped_.warn(fmt::format("teach: skipping frame {} (non-finite odometry)", stats_.frames - 1));
    return false;
  }
  const bool moved = !last_kf_odom_ ||
                     std::hypot(frame.odom.x - last_kf_odom_->x, frame.odom.y - last_kf_odom_->y) >
                         cfg_.min_motion;
  // Frames that would not become keyframes need no images (callers may skip loading them).
  if (!(force && moved) && !wanted) return false;
  if (frame.left.empty()) {
    ++stats_.rejected_frames;
    skipped_.warn(fmt::format("teach: skipping frame {} (empty image)", stats_.frames - 1));
    return false;
  }
  cv::Mat grey = frame.left;
  if (grey.channels() == 3) cv::cvtColor(grey, grey, cv::COLOR_BGR2GRAY);
  FrameFeatures f = frontend_.extract(grey);
  if (!frame.depth.empty())
    frontend_.points_from_depth(f, frame.depth, camera_.left);
  else if (!frame.right.empty())
    frontend_.triangulate_stereo(f, grey, frame.right, camera_);
  else {
    ++stats_.rejected_frames;
    skipped_.warn(fmt::format("teach: frame {} has neither a right image nor depth; skipped",
                              stats_.frames - 1));
    return false;
  }
  Keyframe kf;
  for (size_t i = 0; i < f.size(); ++i) {
    if (!f.has_point(i)) continue;
    kf.features.pixels.emplace_back(f.keypoints[i].x, f.keypoints[i].y);
    kf.features.descriptors.push_back(f.descriptors[i]);
    kf.features.points.push_back(f.points[i]);
  }
  // The route's end is always a keyframe (it is the final goal), however few features it has.
  if (static_cast<int>(kf.features.size()) < cfg_.min_keyframe_features && !force) {
    ++stats_.rejected_frames;
    weak_.warn(fmt::format("teach: frame {} has only {} 3D features; not a keyframe",
                           stats_.frames - 1, kf.features.size()));
    return false;
  }
  const SE3 T_o_c = frame.odom.to_se3() * T_robot_camera_;
  if (last_kf_odom_) kf.T_prev_this = (last_kf_odom_->to_se3() * T_robot_camera_).inverse() * T_o_c;
  kf.teach_odom = frame.odom;
  kf.teach_ground_truth = frame.ground_truth;
  if (cfg_.thumbnail_width > 0) {
    const int w = cfg_.thumbnail_width, h = std::max(1, w * grey.rows / grey.cols);
    cv::resize(grey, kf.thumbnail, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  }
  FrameFeatures with3d;  // the keyframe's own features as a frame, for loop verification
  with3d.width = f.width, with3d.height = f.height;
  for (size_t i = 0; i < kf.features.size(); ++i) {
    with3d.keypoints.push_back({kf.features.pixels[i].x(), kf.features.pixels[i].y(), 0});
    with3d.descriptors.push_back(kf.features.descriptors[i]);
  }
  if (cfg_.check_edges && last_kf_odom_ && !map_.empty())
    check_edge(map_.keyframes().back(), f, kf.T_prev_this);
  BowVector bow = voc_.transform(kf.features.descriptors);
  if (cfg_.detect_loops) detect_loop(kf, bow, with3d);
  db_.add(bow);
  bows_.push_back(std::move(bow));
  map_.add(std::move(kf));
  last_kf_odom_ = frame.odom;
  frames_since_kf_ = 0;
  ++stats_.keyframes_raw;
  return true;
}

void Teacher::check_edge(const Keyframe& prev, const FrameFeatures& current,
                         const SE3& T_prev_this) {
  ++edges_.checked;
  const double length = T_prev_this.translation().norm();
  const MotionSigma sigma = cfg_.edge_sigma.scaled_translation(0.1 * length, 2.0 * length);
  WindowConfig wc;
  const auto windows =
      predicted_windows(prev.features.points, T_prev_this.inverse(), sigma, camera_.left, wc);
  MatchConfig mc = cfg_.loop_match;
  mc.radius_px = wc.min_radius_px;
  auto matches = match_in_windows(windows, prev.features.descriptors, current, mc);
  std::vector<Vec3> P;
  std::vector<Vec2> U;
  for (const auto& m : matches) {
    P.push_back(prev.features.points[m.ref].cast<double>());
    U.emplace_back(current.keypoints[m.frame].x, current.keypoints[m.frame].y);
  }
  // The odometry is what is being checked: it seeds RANSAC's competition but does not bound the
  // answer.
  PnpConfig pc = cfg_.pnp;
  pc.max_prior_m = 0, pc.max_prior_deg = 0;
  const PnpResult r = solve_pnp(P, U, camera_.left, pc, T_prev_this.inverse());
  if (!r.ok) {
    ++edges_.unverified;
    log().debug("teach: edge to keyframe {} unverified ({}, {} matches)", map_.size(),
                to_string(r.verdict), P.size());
    return;
  }
  const SE3 d = T_prev_this.inverse() * r.T_c_p.inverse();
  const double em = d.translation().norm(), ed = rotation_angle(d) * 180 / M_PI;
  edges_.errors_m.push_back(em), edges_.errors_deg.push_back(ed);
  if (em > cfg_.edge_max_error_m + cfg_.edge_max_error_frac * length ||
      ed > cfg_.edge_max_error_deg) {
    ++edges_.disagree;
    edges_.disagreements.push_back({map_.size(), em, ed, length});
    log().warn(
        "teach: odometry edge to keyframe {} ({:.2f} m) disagrees with vision by {:.2f} m, "
        "{:.1f} deg",
        map_.size(), length, em, ed);
  } else {
    ++edges_.agree;
  }
}

void Teacher::detect_loop(Keyframe& kf, const BowVector& bow, const FrameFeatures& feats) {
  QueryOptions q;
  q.max_results = static_cast<size_t>(cfg_.loop_candidates);
  q.exclude_recent = static_cast<size_t>(std::max(0, cfg_.loop_exclude_recent - 1));
  if (db_.size() <= q.exclude_recent) return;
  const auto results = db_.query(bow, q);
  for (const auto& r : results) {
    if (r.score < cfg_.loop_min_score) break;
    const Keyframe& cand = map_.keyframes()[r.entry];
    std::vector<Vec2> centres;
    for (const auto& p : cand.features.pixels) centres.push_back(p.cast<double>());
    auto matches = match_in_windows(centres, cand.features.descriptors, feats, cfg_.loop_match);
    matches = grid_filter_matches(matches, feats, cfg_.loop_match);
    if (static_cast<int>(matches.size()) < cfg_.loop_min_inliers) continue;
    std::vector<Vec3> P;
    std::vector<Vec2> U;
    for (const auto& m : matches) {
      P.push_back(cand.features.points[m.ref].cast<double>());
      U.emplace_back(feats.keypoints[m.frame].x, feats.keypoints[m.frame].y);
    }
    const PnpResult pr = solve_pnp(P, U, camera_.left, cfg_.pnp);
    if (!pr.ok || pr.inliers < cfg_.loop_min_inliers) continue;
    kf.loop = LoopEdge{cand.id, pr.T_c_p.inverse(), pr.inliers};  // T_L(i)_i
    ++stats_.loops;
    log().debug("teach: loop edge to keyframe {} ({} inliers, score {:.3f})", cand.id.value,
                pr.inliers, r.score);
    return;
  }
}

Map Teacher::finish() {
  skipped_.summary();
  weak_.summary();
  map_.raw_keyframes = map_.size();
  if (cfg_.cluster && map_.size() > 1) cluster_report_ = cluster_keyframes(map_, bows_, cfg_);
  stats_.keyframes = static_cast<int>(map_.size());
  stats_.points = static_cast<int>(map_.stats().points);
  return std::move(map_);
}

namespace {

/// Adds the points of `src` (camera frame j) into `dst` (frame i), T_i_j given; skips points that
/// duplicate one already there (within 5 px, allowing for odometry error, and a similar
/// descriptor).
void merge_points(Keyframe& dst, const Keyframe& src, const SE3& T_i_j, const PinholeCamera& K,
                  int max_points) {
  auto key = [](const Eigen::Vector2f& p) {
    return (static_cast<int64_t>(std::floor(p.x() / 5.0f)) << 32) ^
           static_cast<int64_t>(std::floor(p.y() / 5.0f) + 100000);
  };
  std::unordered_multimap<int64_t, size_t> cells;
  for (size_t k = 0; k < dst.features.size(); ++k) cells.emplace(key(dst.features.pixels[k]), k);
  const double margin_x = 0.5 * K.width, margin_y = 0.5 * K.height;
  for (size_t n = 0; n < src.features.size(); ++n) {
    if (static_cast<int>(dst.features.size()) >= max_points) return;
    const Vec3 p = T_i_j * src.features.points[n].cast<double>();
    if (p.z() < 0.2) continue;
    const Vec2 u(K.fx * p.x() / p.z() + K.cx, K.fy * p.y() / p.z() + K.cy);
    if (u.x() < -margin_x || u.y() < -margin_y || u.x() > K.width + margin_x ||
        u.y() > K.height + margin_y)
      continue;
    const Eigen::Vector2f uf = u.cast<float>();
    bool duplicate = false;
    for (int dx = -1; dx <= 1 && !duplicate; ++dx)
      for (int dy = -1; dy <= 1 && !duplicate; ++dy) {
        auto range = cells.equal_range(key(uf + Eigen::Vector2f(dx * 5.0f, dy * 5.0f)));
        for (auto it = range.first; it != range.second; ++it)
          if ((dst.features.pixels[it->second] - uf).norm() < 5.0f &&
              hamming(dst.features.descriptors[it->second], src.features.descriptors[n]) < 50) {
            duplicate = true;
            break;
          }
      }
    if (duplicate) continue;
    cells.emplace(key(uf), dst.features.size());
    dst.features.pixels.push_back(uf);
    dst.features.descriptors.push_back(src.features.descriptors[n]);
    dst.features.points.push_back(p.cast<float>());
  }
}

}  // namespace

ClusterReport cluster_keyframes(Map& map, const std::vector<BowVector>& bows,
                                const TeachConfig& cfg) {
  ClusterReport rep;
  // Works on a copy of the chain (relative transforms are re-expressed as clusters end), then
  // hands the representatives to the map.
  std::vector<Keyframe> kfs = map.keyframes();
  rep.keyframes_before = kfs.size();
  for (const auto& k : kfs) rep.points_before += k.features.size();
  if (bows.size() != kfs.size())
    throw std::logic_error("cluster_keyframes: one BoW vector per keyframe needed");
  std::vector<Keyframe> out;
  std::unordered_map<uint32_t, std::pair<size_t, SE3>>
      rep_of;  // raw id -> (output index, T_rep_raw)
  size_t i = 0;
  while (i < kfs.size()) {
    // K_i becomes a representative; its T_prev_this was already re-expressed relative to the
    // previous representative when that one's cluster ended.
    Keyframe r = kfs[i];
    rep_of[r.id.value] = {out.size(), SE3::Identity()};
    SE3 T_i_j = SE3::Identity();
    size_t j = i + 1;
    // Walk forward while the BoW similarity with K_i stays above the threshold (paper), bounded in
    // span, distance and rotation so that goals stay close enough for the planner.
    // The route's last keyframe is never merged away: it is the final goal.
    while (j + 1 < kfs.size()) {
      const SE3 T_next = T_i_j * kfs[j].T_prev_this;
      if (static_cast<int>(j - i) > cfg.cluster_max_span ||
          T_next.translation().norm() > cfg.cluster_max_distance ||
          rotation_angle(T_next) * 180 / M_PI > cfg.cluster_max_angle_deg ||
          bow_score(bows[i], bows[j]) < cfg.cluster_similarity)
        break;
      T_i_j = T_next;
      merge_points(r, kfs[j], T_i_j, map.camera(), cfg.cluster_max_points);
      r.merged.push_back(kfs[j].id);
      rep_of[kfs[j].id.value] = {out.size(), T_i_j};
      if (!r.loop && kfs[j].loop)
        r.loop = kfs[j].loop, r.loop->T_target_this = kfs[j].loop->T_target_this * T_i_j.inverse();
      ++j;
    }
    // The next representative S(i) is K_j; its relative transform becomes T_i_S(i).
    if (j < kfs.size()) kfs[j].T_prev_this = T_i_j * kfs[j].T_prev_this;
    out.push_back(std::move(r));
    i = j;
  }
  // Loop edges now point at representatives: T_rep(t)_this = T_rep(t)_t * T_t_this.
  for (auto& k : out) {
    if (!k.loop) continue;
    auto it = rep_of.find(k.loop->target.value);
    if (it == rep_of.end()) {
      k.loop.reset();
      continue;
    }
    k.loop->T_target_this = it->second.second * k.loop->T_target_this;
    k.loop->target = out[it->second.first].id;
    if (k.loop->target == k.id) k.loop.reset();
  }
  map.replace_chain(std::move(out));
  map.clustered = true;
  rep.keyframes_after = map.size();
  for (const auto& k : map.keyframes()) rep.points_after += k.features.size();
  return rep;
}

void TeachConfig::validate(const ConfigCheck& c) const {
  c.in_range("keyframe_every", keyframe_every, 1, 100000);
  c.positive("keyframe_distance", keyframe_distance);
  c.in_range("keyframe_angle_deg", keyframe_angle_deg, 0.01, 360);
  c.non_negative("min_motion", min_motion);
  c.in_range("min_turn_deg", min_turn_deg, 0, 360);
  c.in_range("min_keyframe_features", min_keyframe_features, 4, 100000);
  c.in_range("loop_exclude_recent", loop_exclude_recent, 0, 1000000);
  c.in_range("loop_min_score", loop_min_score, 0, 1);
  c.in_range("loop_candidates", loop_candidates, 1, 1000);
  c.in_range("loop_min_inliers", loop_min_inliers, 4, 100000);
  c.in_range("cluster_similarity", cluster_similarity, 0, 1);
  c.in_range("cluster_max_span", cluster_max_span, 1, 10000);
  c.non_negative("cluster_max_distance", cluster_max_distance);
  c.in_range("cluster_max_angle_deg", cluster_max_angle_deg, 0, 360);
  c.in_range("cluster_max_points", cluster_max_points, 1, 1000000);
  c.in_range("thumbnail_width", thumbnail_width, 0, 1024);
  c.in_range("edge_max_error_m", edge_max_error_m, 0, 100);
  c.in_range("edge_max_error_frac", edge_max_error_frac, 0, 10);
  c.in_range("edge_max_error_deg", edge_max_error_deg, 0, 180);
}

}  // namespace retrace
