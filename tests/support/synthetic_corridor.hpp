#pragma once
// A synthetic corridor for localisation tests: two textured walls and a ceiling strip of random
// points with random descriptors, 16 m long, and routes through it made of keyframes a metre
// apart (exact pixels and 3D points, projected from known camera poses). `map` is the route from
// z = 0 to 10 facing along it; `route()` makes others, forwards or backwards, over a part of it.
// Corridors of another `seed` share nothing: their places are different places.
#include "retrace/bow/vocabulary.hpp"
#include "retrace/features/frontend.hpp"
#include "retrace/map/map.hpp"
#include "retrace/repeat/localizer.hpp"

#include <random>

namespace retrace::test {

struct SyntheticCorridor {
  PinholeCamera K{320, 240, 230, 230, 159.5, 119.5};
  std::vector<Vec3> points;  ///< world frame: x right, y down, z along the route
  std::vector<Descriptor> descriptors;
  Map map{K, SE3::Identity()};
  Vocabulary voc;

  explicit SyntheticCorridor(uint64_t seed = 7) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> along(0, 16), height(-0.9, 0.9), across(-1.2, 1.2);
    for (int i = 0; i < 1500; ++i) {
      const double side = i % 3 == 0 ? -1.3 : i % 3 == 1 ? 1.3 : 0;
      points.push_back(side != 0 ? Vec3(side, height(rng), along(rng))
                                 : Vec3(across(rng), -1.0, along(rng)));
      descriptors.push_back({rng(), rng(), rng(), rng()});
    }
    map = route(0, 10);
    std::vector<std::vector<Descriptor>> images;
    for (const Keyframe& k : map.keyframes()) images.push_back(k.features.descriptors);
    voc = Vocabulary::train(images, VocabularyParams{8, 3, 5, 1});
  }
  /// Camera `z` metres along the corridor, facing along it (or back, towards z = 0).
  static SE3 at(double z, bool backwards = false) {
    SE3 T = SE3::Identity();
    T.translation() = Vec3(0, 0, z);
    if (backwards) T.linear() = Eigen::AngleAxisd(M_PI, Vec3::UnitY()).toRotationMatrix();
    return T;
  }
  /// What the camera at `z` sees (exact pixels, 3D points in its frame).
  FrameFeatures frame(double z, bool backwards = false) const {
    FrameFeatures f;
    f.width = K.width, f.height = K.height;
    const SE3 T_c_w = at(z, backwards).inverse();
    for (size_t i = 0; i < points.size(); ++i) {
      const Vec3 p = T_c_w * points[i];
      if (p.z() < 0.5 || p.z() > 8) continue;
      const auto px = K.project(p);
      if (!px || px->x() < 0 || px->y() < 0 || px->x() >= K.width || px->y() >= K.height) continue;
      f.keypoints.push_back({static_cast<float>(px->x()), static_cast<float>(px->y()), 1, 0});
      f.descriptors.push_back(descriptors[i]);
      f.points.push_back(p.cast<float>());
    }
    return f;
  }
  /// Keyframes every metre from `from_z` to `to_z` (either way), facing the way it goes.
  Map route(double from_z, double to_z) const {
    Map m{K, SE3::Identity()};
    const bool backwards = to_z < from_z;
    const double step = backwards ? -1.0 : 1.0;
    std::optional<SE3> before;
    for (double z = from_z; backwards ? z >= to_z - 1e-9 : z <= to_z + 1e-9; z += step) {
      Keyframe kf;
      const SE3 T_w_c = at(z, backwards);
      if (before) kf.T_prev_this = before->inverse() * T_w_c;
      before = T_w_c;
      const FrameFeatures f = frame(z, backwards);
      for (size_t i = 0; i < f.size(); ++i) {
        kf.features.pixels.emplace_back(f.keypoints[i].x, f.keypoints[i].y);
        kf.features.descriptors.push_back(f.descriptors[i]);
        kf.features.points.push_back(f.points[i]);
      }
      m.add(std::move(kf));
    }
    return m;
  }
  KeyframeId keyframe(int k) const { return map.keyframes()[k].id; }
  /// Where a match puts the camera along the route.
  double z_of(const Localization& loc) const {
    return (map.relative(keyframe(0), loc.keyframe) * loc.T_k_c).translation().z();
  }
};

}  // namespace retrace::test
