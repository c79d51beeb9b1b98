// Place recognition on real descriptors: BoW transform and database queries (figures quoted in
// docs/evaluation.md). Descriptors come from the shared real images; without them every
// benchmark here skips.
#include "retrace/bow/database.hpp"
#include "retrace/bow/vocabulary.hpp"
#include "retrace/features/frontend.hpp"

#include <benchmark/benchmark.h>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <filesystem>
#include <random>

using namespace retrace;
namespace fs = std::filesystem;

namespace {

constexpr size_t kEntries = 10000;
constexpr EntryId kWindow = 50;  // keyframes in a repeat's localisation window

/// Sorted image files of a shared data folder (empty when the data is absent).
std::vector<fs::path> images_in(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const auto ext = e.path().extension();
    if (ext == ".png" || ext == ".jpg") out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

/// Descriptors of real images: RTAB-Map's hand-held sequence and both GRIEF seasons (the
/// database and queries), KITTI (vocabulary training, so that no query image is trained on).
struct RealData {
  std::vector<std::vector<Descriptor>> places, training;
};

const RealData& real_data() {
  static const RealData d = [] {
    const fs::path root = RETRACE_SHARED_DATA;
    Frontend fe;  // the default configuration, as teach and repeat use it
    RealData r;
    const auto extract = [&](const fs::path& dir, std::vector<std::vector<Descriptor>>& out) {
      for (const auto& f : images_in(dir)) {
        const cv::Mat img = cv::imread(f.string(), cv::IMREAD_GRAYSCALE);
        if (!img.empty()) out.push_back(fe.extract(img).descriptors);
      }
    };
    extract(root / "rtabmap-loops", r.places);
    extract(root / "grief-seasons" / "season_00", r.places);
    extract(root / "grief-seasons" / "season_01", r.places);
    extract(root / "kitti-stereo-seq1" / "image_l", r.training);
    return r;
  }();
  return d;
}

bool have_data(benchmark::State& state) {
  if (!real_data().places.empty() && !real_data().training.empty()) return true;
  state.SkipWithError("shared real images missing (../shared/data)");
  return false;
}

/// Vocabulary 0: the shipped one (simulated images, 9,951 words); 1: k = 10, L = 5 trained on
/// KITTI's real descriptors.
const Vocabulary& vocabulary(int which) {
  static const Vocabulary shipped =
      Vocabulary::load(fs::path(RETRACE_SOURCE_DIR) / "data" / "vocab" / "default.rvoc");
  if (which == 0) return shipped;
  static const Vocabulary kitti = Vocabulary::train(real_data().training, VocabularyParams{});
  return kitti;
}

/// A copy of an image's descriptors as a revisit would see them: a fifth of the features lost,
/// a few bits of each remaining descriptor flipped.
std::vector<Descriptor> perturbed(const std::vector<Descriptor>& img, std::mt19937_64& rng) {
  std::vector<Descriptor> out;
  for (Descriptor d : img) {
    if (rng() % 5 == 0) continue;
    for (int b = 0; b < 8; ++b) d[rng() % 4] ^= uint64_t{1} << (rng() % 64);
    out.push_back(d);
  }
  return out;
}

/// 10,000 entries: each real image, then perturbed copies of them in turn.
const BowDatabase& database(int which) {
  static BowDatabase dbs[2];
  BowDatabase& db = dbs[which];
  if (db.size() > 0) return db;
  const Vocabulary& voc = vocabulary(which);
  const auto& places = real_data().places;
  std::mt19937_64 rng(12);
  for (size_t i = 0; i < kEntries; ++i) {
    const auto& img = places[i % places.size()];
    db.add(voc.transform(i < places.size() ? img : perturbed(img, rng)));
  }
  return db;
}

/// A query: a perturbed copy of the image behind entry `e`.
BowVector query_for(int which, EntryId e) {
  std::mt19937_64 rng(99 + e);
  const auto& places = real_data().places;
  return vocabulary(which).transform(perturbed(places[e % places.size()], rng));
}

}  // namespace

static void BM_RealBowTransform(benchmark::State& state) {
  if (!have_data(state)) return;
  const int which = static_cast<int>(state.range(0));
  const Vocabulary& voc = vocabulary(which);
  const auto& d = real_data().places.front();
  for (auto _ : state) benchmark::DoNotOptimize(voc.transform(d));
  state.counters["words"] = static_cast<double>(voc.size());
  state.counters["descriptors"] = static_cast<double>(d.size());
}
BENCHMARK(BM_RealBowTransform)->ArgName("kitti_voc")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

static void BM_RealBowQueryFull(benchmark::State& state) {
  if (!have_data(state)) return;
  const int which = static_cast<int>(state.range(0));
  const BowDatabase& db = database(which);
  const BowVector q = query_for(which, kEntries / 2);
  for (auto _ : state) benchmark::DoNotOptimize(db.query(q));
  state.counters["entries"] = static_cast<double>(db.size());
}
BENCHMARK(BM_RealBowQueryFull)->ArgName("kitti_voc")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

/// A 50-entry window at the database's start, middle or end (range(1) = 0, 1, 2): the cost must
/// not depend on where the window is nor on how many entries lie outside it.
static void BM_RealBowQueryWindow50(benchmark::State& state) {
  if (!have_data(state)) return;
  const int which = static_cast<int>(state.range(0));
  const BowDatabase& db = database(which);
  const EntryId lo = static_cast<EntryId>(state.range(1) * (kEntries - kWindow) / 2);
  const BowVector q = query_for(which, lo + kWindow / 2);
  QueryOptions opt;
  opt.min_id = lo, opt.max_id = lo + kWindow - 1;
  for (auto _ : state) benchmark::DoNotOptimize(db.query(q, opt));
  state.counters["entries"] = static_cast<double>(db.size());
  state.counters["query_words"] = static_cast<double>(q.entries.size());
}
BENCHMARK(BM_RealBowQueryWindow50)
    ->ArgNames({"kitti_voc", "at"})
    ->ArgsProduct({{0, 1}, {0, 1, 2}})
    ->Unit(benchmark::kMicrosecond);
