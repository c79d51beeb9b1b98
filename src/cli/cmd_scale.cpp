// `retrace scale`: how the map and localisation scale with route length. Pieces taught
// separately (each a recorded run and its map) are joined end to start into one long chain;
// the command reports the joined map's size on disk and load time, and times localisation of
// recorded frames at the start, middle and end of the chain and against growing prefixes of it.
#include "cli/commands.hpp"
#include "cli/defaults.hpp"
#include "retrace/common/binary_io.hpp"
#include "retrace/common/config.hpp"
#include "retrace/common/log.hpp"
#include "retrace/common/output_path.hpp"
#include "retrace/common/stats.hpp"
#include "retrace/features/frontend.hpp"
#include "retrace/io/run_dir.hpp"
#include "retrace/map/map.hpp"
#include "retrace/repeat/localizer.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <map>
#include <memory>

namespace retrace::cli {
namespace {

namespace fs = std::filesystem;

struct ScaleArgs {
  std::string pieces, out, vocab;
  int frames = 60;  ///< probe frames per place
  bool force = false;
};

struct Piece {
  fs::path dir;
  Map map;
  double length_m = 0;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Every subfolder of `dir` holding map.rmap and a run/ directory, in name order.
std::vector<Piece> load_pieces(const fs::path& dir) {
  std::vector<fs::path> dirs;
  for (const auto& e : fs::directory_iterator(dir))
    if (fs::exists(e.path() / "map.rmap") && fs::exists(e.path() / "run" / "frames.csv"))
      dirs.push_back(e.path());
  std::sort(dirs.begin(), dirs.end());
  if (dirs.empty())
    throw InputError("scale: " + dir.string() + " has no piece folders (map.rmap and run/)");
  std::vector<Piece> out;
  for (const auto& d : dirs) {
    Map m = Map::load(d / "map.rmap");
    const double len = m.stats().route_length_m;
    out.push_back({d, std::move(m), len});
  }
  return out;
}

/// The first `n` pieces as one chain, each piece's start following the previous piece's end (a
/// jump the odometry never made: the joint is only ever inside a window, never localised across).
Map join(const std::vector<Piece>& pieces, size_t n, std::vector<size_t>* offsets = nullptr) {
  Map out(pieces.front().map.camera(), pieces.front().map.T_robot_camera());
  out.vocabulary_checksum = pieces.front().map.vocabulary_checksum;
  out.descriptors = pieces.front().map.descriptors;
  out.clustered = true;
  for (size_t p = 0; p < n; ++p) {
    const Map& m = pieces[p].map;
    if (offsets) offsets->push_back(out.size());
    std::map<uint32_t, KeyframeId> ids;
    for (const Keyframe& k : m.keyframes()) {
      Keyframe copy = k;
      copy.loop.reset();
      if (ids.empty()) copy.T_prev_this = SE3::Identity();
      ids[k.id.value] = out.add(std::move(copy));
    }
    for (const Keyframe& k : m.keyframes())
      if (k.loop && ids.count(k.loop->target.value))
        out.set_loop(ids.at(k.id.value),
                     {ids.at(k.loop->target.value), k.loop->T_target_this, k.loop->inliers});
    out.raw_keyframes += m.clustered ? m.raw_keyframes : m.size();
    out.clustered = out.clustered && m.clustered;
  }
  return out;
}

/// Recorded frames of one piece to localise: `n` spread evenly over its drive (the first and last
/// twentieth left out), so that a probe sees the piece's textured and its plain stretches alike.
struct Probe {
  size_t piece;
  std::vector<FrameRecord> records;
  std::vector<FrameFeatures> features;
};

Probe make_probe(const std::vector<Piece>& pieces, size_t piece, int n, const Frontend& fe) {
  const RunDir run(pieces[piece].dir / "run");
  Probe p{piece, {}, {}};
  const auto& frames = run.frames();
  const size_t first = frames.size() / 20, span = frames.size() - 2 * first;
  for (int k = 0; k < n; ++k) {
    const size_t i = first + span * static_cast<size_t>(k) / static_cast<size_t>(n);
    p.records.push_back(frames[i]);
    p.features.push_back(fe.extract(run.left(static_cast<int>(i))));
  }
  return p;
}

struct ProbeResult {
  double median_ms = 0, p90_ms = 0;
  int localised = 0, frames = 0;
};

/// The keyframe of `piece` (global chain position from `offset`) nearest to a teach odometry pose.
KeyframeId nearest_keyframe(const Map& joined, const Map& piece, size_t offset, const Pose2& odom) {
  size_t best = 0;
  double best_d = 1e18;
  for (size_t i = 0; i < piece.size(); ++i) {
    const Pose2& t = piece.keyframes()[i].teach_odom;
    const double d = std::hypot(t.x - odom.x, t.y - odom.y);
    if (d < best_d) best_d = d, best = i;
  }
  return joined.keyframes()[offset + best].id;
}

/// Localises each probe frame predicted at the keyframe nearest by teach odometry, as a repeat
/// does with a prediction: the window of candidates follows that keyframe. Times `localize` only.
ProbeResult run_probe(const Probe& probe, const Map& joined, const Map& piece, size_t offset,
                      const Vocabulary& voc) {
  const SE3 T_rc = joined.T_robot_camera();
  std::vector<double> ms;
  ProbeResult r;
  const Localizer loc(joined, voc);  // one frame at a time: no frame's failures carry over
  for (size_t i = 0; i < probe.records.size(); ++i) {
    const SE3 T_o_c = probe.records[i].odom.to_se3() * T_rc;
    const KeyframeId k = nearest_keyframe(joined, piece, offset, probe.records[i].odom);
    const std::pair<KeyframeId, SE3> pred{
        k, (joined.at(k).teach_odom.to_se3() * T_rc).inverse() * T_o_c};
    const auto t0 = std::chrono::steady_clock::now();
    LocalizeQuery q;
    q.prediction = pred;
    const auto l = loc.localize(probe.features[i], q);
    ms.push_back(1e3 * seconds_since(t0));
    r.localised += l.has_value();
  }
  r.frames = static_cast<int>(ms.size());
  r.median_ms = stats::median(ms, 0);
  r.p90_ms = stats::quantile(ms, 0.9, 0);
  return r;
}

double prefix_length(const std::vector<Piece>& pieces, size_t n) {
  double s = 0;
  for (size_t i = 0; i < n; ++i) s += pieces[i].length_m;
  return s;
}

/// Localisation time per frame against route length, as a PNG.
void plot_curve(const std::vector<std::pair<double, ProbeResult>>& curve, const fs::path& file) {
  const int w = 640, h = 400, l = 70, t = 40, pw = 520, ph = 300;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  double xmax = 1, ymax = 0.1;
  for (const auto& [len, r] : curve) xmax = std::max(xmax, len), ymax = std::max(ymax, r.p90_ms);
  ymax *= 1.2;
  const auto pt = [&](double x, double y) {
    return cv::Point(l + static_cast<int>(pw * x / xmax), t + ph - static_cast<int>(ph * y / ymax));
  };
  const auto text = [&](const std::string& s, cv::Point p) {
    cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, 0.42, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  };
  cv::rectangle(img, pt(0, 0), pt(xmax, ymax), cv::Scalar(0, 0, 0), 1);
  for (int k = 0; k <= 4; ++k) {
    text(fmt::format("{:.2f}", ymax * k / 4), pt(0, ymax * k / 4) + cv::Point(-60, 4));
    text(fmt::format("{:.0f}", xmax * k / 4), pt(xmax * k / 4, 0) + cv::Point(-10, 18));
  }
  for (size_t i = 0; i < curve.size(); ++i) {
    const auto& [len, r] = curve[i];
    cv::circle(img, pt(len, r.median_ms), 5, cv::Scalar(200, 80, 0), cv::FILLED, cv::LINE_AA);
    cv::line(img, pt(len, r.median_ms), pt(len, r.p90_ms), cv::Scalar(200, 80, 0), 1);
    if (i > 0)
      cv::line(img, pt(curve[i - 1].first, curve[i - 1].second.median_ms), pt(len, r.median_ms),
               cv::Scalar(200, 80, 0), 2, cv::LINE_AA);
  }
  text("localisation time per frame (ms, median; line to 90th percentile) vs map route length (m)",
       {10, 20});
  std::vector<uint8_t> png;
  if (!cv::imencode(".png", img, png)) throw InputError("cannot encode plot " + file.string());
  atomic_write(file, png);
}

nlohmann::json to_json(const ProbeResult& r) {
  return {{"median_ms", r.median_ms},
          {"p90_ms", r.p90_ms},
          {"localised", r.localised},
          {"frames", r.frames}};
}

/// Map size on disk and load time of the whole joined chain.
nlohmann::json measure_map(const Map& full, const fs::path& out) {
  const fs::path file = out / "long.rmap";
  auto t0 = std::chrono::steady_clock::now();
  full.save(file);
  const double save_s = seconds_since(t0);
  std::vector<double> load_s;
  for (int k = 0; k < 3; ++k) {
    t0 = std::chrono::steady_clock::now();
    const Map m = Map::load(file);
    load_s.push_back(seconds_since(t0));
  }
  const auto st = full.stats();
  return {{"route_length_m", st.route_length_m},
          {"keyframes_raw", full.raw_keyframes},
          {"keyframes_clustered", st.keyframes},
          {"points", st.points},
          {"bytes", fs::file_size(file)},
          {"save_s", save_s},
          {"load_s_median", stats::median(load_s, 0)}};
}

int run_scale(const ScaleArgs& a) {
  const fs::path vocab_path = a.vocab.empty() ? default_vocabulary() : fs::path(a.vocab);
  PendingOutput pending(a.out, OutputKind::Folder, "output folder",
                        {{a.pieces, "input pieces folder"}, {vocab_path, "input vocabulary"}},
                        a.force);
  const fs::path out = pending.temp();
  const Vocabulary voc = Vocabulary::load(vocab_path);
  const std::vector<Piece> pieces = load_pieces(a.pieces);
  std::vector<size_t> offsets;
  auto t0 = std::chrono::steady_clock::now();
  const Map full = join(pieces, pieces.size(), &offsets);
  const double join_s = seconds_since(t0);
  nlohmann::json j = {{"pieces", pieces.size()}, {"join_s", join_s}};
  j["map"] = measure_map(full, out);
  t0 = std::chrono::steady_clock::now();
  { const Localizer index(full, voc); }
  j["localizer_build_s"] = seconds_since(t0);
  const Frontend fe;
  // Start, middle and end of the whole chain.
  for (const auto& [name, piece] : {std::pair<std::string, size_t>{"start", 0},
                                    {"middle", pieces.size() / 2},
                                    {"end", pieces.size() - 1}}) {
    const Probe probe = make_probe(pieces, piece, a.frames, fe);
    const ProbeResult r = run_probe(probe, full, pieces[piece].map, offsets[piece], voc);
    j["places"][name] = to_json(r);
    j["places"][name]["at_m"] = prefix_length(pieces, piece) + pieces[piece].length_m / 4;
    log().info("{}: {:.3f} ms median, {}/{} localised", name, r.median_ms, r.localised, r.frames);
  }
  // The same frames (the first piece's) against ever longer prefixes of the chain.
  const Probe probe = make_probe(pieces, 0, a.frames, fe);
  std::vector<std::pair<double, ProbeResult>> curve;
  for (size_t n = 1; n <= pieces.size();
       n = n < pieces.size() ? std::min(pieces.size(), n * 2) : n + 1) {
    const Map prefix = join(pieces, n);
    const ProbeResult r = run_probe(probe, prefix, pieces[0].map, 0, voc);
    curve.emplace_back(prefix.stats().route_length_m, r);
    j["curve"].push_back(to_json(r));
    j["curve"].back()["route_length_m"] = curve.back().first;
    j["curve"].back()["keyframes"] = prefix.size();
    log().info("prefix {:.0f} m: {:.3f} ms median", curve.back().first, r.median_ms);
  }
  plot_curve(curve, out / "localisation_vs_length.png");
  write_text_file(out / "scale.json", j.dump(2) + "\n");
  pending.commit();
  std::printf("%s\n", j.dump(2).c_str());
  return 0;
}

}  // namespace

void register_scale(CLI::App& app) {
  auto* s =
      app.add_subcommand("scale",
                         "Join separately taught pieces into one long map; size, load time and "
                         "localisation time per frame along it and against its length");
  auto a = std::make_shared<ScaleArgs>();
  s->add_option("pieces", a->pieces, "Folder of piece folders, each with map.rmap and run/")
      ->required()
      ->check(CLI::ExistingDirectory);
  s->add_option("--out", a->out, "Output folder: scale.json, long.rmap, the plot")->required();
  s->add_option("--vocab", a->vocab, "Vocabulary file (default: data/vocab/default.rvoc)");
  s->add_option("--frames", a->frames, "Frames localised per place")->check(int_range(1, 10000));
  s->add_flag("--force", a->force, "Replace an existing non-empty output folder");
  commands().push_back({s, [a] { return run_scale(*a); }});
}

}  // namespace retrace::cli
