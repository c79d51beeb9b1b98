#include "retrace/bow/database.hpp"
#include "retrace/bow/vocabulary.hpp"
#include "retrace/features/frontend.hpp"
#include "support/scratch.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <fstream>
#include <map>
#include <random>
#include <thread>

using namespace retrace;

namespace {

std::vector<std::vector<Descriptor>> random_images(int n, int per, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<std::vector<Descriptor>> out(n);
  for (auto& img : out)
    for (int i = 0; i < per; ++i) img.push_back({rng(), rng(), rng(), rng()});
  return out;
}

/// L1-normalised vectors of 20-120 distinct words out of `words`, random weights.
std::vector<BowVector> random_bow_vectors(int n, uint32_t words, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<uint32_t> word(0, words - 1);
  std::uniform_int_distribution<int> count(20, 120);
  std::uniform_real_distribution<float> weight(0.01f, 1.f);
  std::vector<BowVector> out(n);
  for (auto& v : out) {
    std::map<WordId, float> m;
    for (int i = count(rng); i > 0; --i) m[word(rng)] = weight(rng);
    float sum = 0;
    for (const auto& [w, x] : m) sum += x;
    for (const auto& [w, x] : m) v.entries.emplace_back(w, x / sum);
  }
  return out;
}

std::vector<uint8_t> file_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

}  // namespace

TEST(Bow, ScoreIsOneForIdenticalAndZeroForDisjoint) {
  BowVector a{{{1, 0.5f}, {4, 0.5f}}}, b{{{2, 0.5f}, {3, 0.5f}}};
  EXPECT_NEAR(bow_score(a, a), 1.0, 1e-6);
  EXPECT_NEAR(bow_score(a, b), 0.0, 1e-9);
  BowVector c{{{1, 0.25f}, {2, 0.75f}}};
  EXPECT_NEAR(bow_score(a, c), 0.25, 1e-6);  // 1 - 0.5 * (0.25 + 0.5 + 0.75)
}

TEST(Bow, TrainingIsDeterministicAndFileRoundTrips) {
  const auto imgs = random_images(20, 300, 5);
  VocabularyParams p;
  p.branching = 6, p.depth = 3, p.seed = 42;
  const Vocabulary a = Vocabulary::train(imgs, p), b = Vocabulary::train(imgs, p);
  const test::ScratchDir dir("test_vocab");
  a.save(dir / "a.rvoc");
  b.save(dir / "b.rvoc");
  EXPECT_EQ(file_bytes(dir / "a.rvoc"), file_bytes(dir / "b.rvoc"));
  const Vocabulary c = Vocabulary::load(dir / "a.rvoc");
  EXPECT_EQ(c.size(), a.size());
  EXPECT_EQ(c.checksum(), a.checksum());
  for (const auto& d : imgs[3]) EXPECT_EQ(a.word(d), c.word(d));
  // Every descriptor of a training image lands in a leaf; the vector is L1-normalised.
  const BowVector v = c.transform(imgs[0]);
  double sum = 0;
  for (const auto& e : v.entries) sum += e.second;
  EXPECT_NEAR(sum, 1.0, 1e-5);
}

TEST(Bow, CorruptVocabularyFileIsRejected) {
  const auto imgs = random_images(5, 100, 1);
  VocabularyParams p;
  p.branching = 4, p.depth = 2;
  const test::ScratchDir dir("corrupt_vocab");
  const auto file = dir / "corrupt.rvoc";
  Vocabulary::train(imgs, p).save(file);
  auto bytes = file_bytes(file);
  bytes[bytes.size() / 2] ^= 0x40;
  std::ofstream(file, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  EXPECT_THROW(Vocabulary::load(file), InputError);
  std::ofstream(file, std::ios::binary) << "not a vocabulary at all";
  EXPECT_THROW(Vocabulary::load(file), InputError);
  EXPECT_THROW(Vocabulary::load(file.string() + ".missing"), InputError);
}

TEST(Bow, DatabaseQueryHonoursWindowsAndExclusions) {
  const auto imgs = random_images(30, 200, 8);
  VocabularyParams p;
  p.branching = 8, p.depth = 3;
  const Vocabulary voc = Vocabulary::train(imgs, p);
  BowDatabase db(&voc);
  for (const auto& img : imgs) db.add(voc.transform(img));
  const BowVector q = voc.transform(imgs[12]);
  auto r = db.query(q);
  ASSERT_FALSE(r.empty());
  EXPECT_EQ(r[0].entry, 12u);
  QueryOptions win;
  win.min_id = 20, win.max_id = 25;
  for (const auto& x : db.query(q, win)) EXPECT_TRUE(x.entry >= 20 && x.entry <= 25);
  QueryOptions recent;
  recent.exclude_recent = 20;  // entries 10..29 excluded
  for (const auto& x : db.query(q, recent)) EXPECT_LT(x.entry, 10u);
}

namespace {
struct Retrieval {
  int queries = 0, top1 = 0, top3 = 0;
};

/// rtabmap-loops: images 41-84 queried against the images before them, excluding the 10 just
/// before; a hit is a ground-truth revisit (samples_GT.bmp).
Retrieval rtabmap_retrieval(const std::filesystem::path& dir, const Vocabulary& voc,
                            const Frontend& fe) {
  const cv::Mat gt = cv::imread((dir / "samples_GT.bmp").string(), cv::IMREAD_GRAYSCALE);
  EXPECT_EQ(gt.rows, 84);
  BowDatabase db(&voc);
  for (int i = 1; i <= 84; ++i) {
    const cv::Mat img =
        cv::imread((dir / (std::to_string(i) + ".jpg")).string(), cv::IMREAD_GRAYSCALE);
    EXPECT_FALSE(img.empty());
    db.add(voc.transform(fe.extract(img).descriptors));
  }
  Retrieval r;
  for (int i = 41; i <= 84; ++i) {
    QueryOptions q;
    q.max_results = 3;
    q.max_id = static_cast<EntryId>(i - 12);  // images 1 .. i-11 (entries 0 .. i-12)
    bool any = false;
    for (int j = 0; j <= i - 12; ++j) any |= gt.at<uint8_t>(i - 1, j) > 0;
    if (!any) continue;
    ++r.queries;
    const auto res = db.query(db.vector(static_cast<EntryId>(i - 1)), q);
    for (size_t k = 0; k < res.size(); ++k)
      if (gt.at<uint8_t>(i - 1, static_cast<int>(res[k].entry)) > 0) {
        r.top1 += k == 0;
        ++r.top3;
        break;
      }
  }
  return r;
}
}  // namespace

// Place recognition on real images: vocabulary trained on KITTI driving, tested on RTAB-Map's
// hand-held loop sequence against its ground truth.
TEST(Bow, RtabmapLoopRetrievalWithKittiVocabulary) {
  RETRACE_REQUIRE_DATA("rtabmap-loops");
  const auto kitti_dir = test::shared_data() / "kitti-stereo-seq1";
  if (!std::filesystem::exists(kitti_dir)) GTEST_SKIP() << "kitti data missing";
  FrontendConfig fc;
  fc.max_features = 1000;
  fc.pyramid_levels = 8;  // a hand-held camera revisits places at other distances: ORB's pyramid
  Frontend fe(fc);
  const auto kitti = test::load_kitti(kitti_dir);
  std::vector<std::vector<Descriptor>> train;
  for (int i = 0; i < 51; ++i) train.push_back(fe.extract(kitti.left(i)).descriptors);
  VocabularyParams p;  // k = 10, L = 5
  const Vocabulary voc = Vocabulary::train(train, p);
  const Retrieval r = rtabmap_retrieval(data_dir, voc, fe);
  ASSERT_GT(r.queries, 30);
  std::printf(
      "rtabmap-loops, KITTI vocabulary (%zu words): rank-1 %.1f %%, top-3 %.1f %% of %d queries\n",
      voc.size(), 100.0 * r.top1 / r.queries, 100.0 * r.top3 / r.queries, r.queries);
  EXPECT_GE(static_cast<double>(r.top1) / r.queries, 0.93);
  EXPECT_GE(static_cast<double>(r.top3) / r.queries, 0.95);
}

// The shipped vocabulary is trained on simulated images only; it must still retrieve real places.
TEST(Bow, RtabmapLoopRetrievalWithTheShippedSimulatedVocabulary) {
  RETRACE_REQUIRE_DATA("rtabmap-loops");
  const Vocabulary voc =
      Vocabulary::load(std::string(RETRACE_SOURCE_DIR) + "/data/vocab/default.rvoc");
  FrontendConfig fc;
  fc.pyramid_levels = 8;
  const Retrieval r = rtabmap_retrieval(data_dir, voc, Frontend(fc));
  ASSERT_GT(r.queries, 30);
  std::printf(
      "rtabmap-loops, shipped simulated vocabulary (%zu words): rank-1 %.1f %%, top-3 %.1f %%\n",
      voc.size(), 100.0 * r.top1 / r.queries, 100.0 * r.top3 / r.queries);
  EXPECT_GE(static_cast<double>(r.top1) / r.queries, 0.85);
}

// The windowed query must return exactly what scoring every entry of the window would: each
// entry with a positive score, with that score, best first.
TEST(Bow, WindowedQueryEqualsBruteForceOverTheWindow) {
  const auto vectors = random_bow_vectors(3000, 2000, 21);
  BowDatabase db;
  for (const auto& v : vectors) db.add(v);
  const auto queries = random_bow_vectors(40, 2000, 22);
  std::mt19937_64 rng(23);
  for (const auto& q : queries) {
    const EntryId a = static_cast<EntryId>(rng() % vectors.size());
    const EntryId b = std::min<EntryId>(a + static_cast<EntryId>(rng() % 120), 2999);
    QueryOptions opt;
    opt.min_id = a, opt.max_id = b, opt.max_results = vectors.size();
    std::map<EntryId, double> expected;
    for (EntryId e = a; e <= b; ++e) {
      if (const double s = bow_score(q, vectors[e]); s > 1e-9) expected[e] = s;
    }
    const auto got = db.query(q, opt);
    ASSERT_EQ(got.size(), expected.size()) << "window " << a << ".." << b;
    for (size_t i = 0; i < got.size(); ++i) {
      ASSERT_TRUE(expected.count(got[i].entry)) << got[i].entry << " outside " << a << ".." << b;
      EXPECT_NEAR(got[i].score, expected[got[i].entry], 1e-5);
      if (i > 0) {
        EXPECT_GE(got[i - 1].score, got[i].score);
      }
    }
    // A short list is the head of the full one.
    opt.max_results = 3;
    const auto top = db.query(q, opt);
    ASSERT_EQ(top.size(), std::min<size_t>(3, got.size()));
    for (size_t i = 0; i < top.size(); ++i) EXPECT_EQ(top[i].entry, got[i].entry);
  }
}

TEST(Bow, WindowAndExclusionCombine) {
  const auto vectors = random_bow_vectors(100, 300, 31);
  BowDatabase db;
  for (const auto& v : vectors) db.add(v);
  QueryOptions opt;
  opt.min_id = 50, opt.exclude_recent = 40, opt.max_results = 100;  // ids 50..59 remain
  const auto r = db.query(vectors[55], opt);
  ASSERT_FALSE(r.empty());
  EXPECT_EQ(r[0].entry, 55u);
  for (const auto& x : r) EXPECT_TRUE(x.entry >= 50 && x.entry <= 59) << x.entry;
  opt.min_id = 70;  // window entirely excluded
  EXPECT_TRUE(db.query(vectors[75], opt).empty());
  opt = {};
  opt.min_id = 200;  // beyond the newest entry
  EXPECT_TRUE(db.query(vectors[5], opt).empty());
}

// Two threads querying one database get what one thread gets (no shared scratch state).
TEST(Bow, ConcurrentQueriesMatchSequentialOnes) {
  const auto vectors = random_bow_vectors(2000, 1500, 41);
  BowDatabase db;
  for (const auto& v : vectors) db.add(v);
  const auto queries = random_bow_vectors(200, 1500, 42);
  const auto run = [&](size_t first, size_t step, std::vector<std::vector<QueryResult>>& out) {
    for (size_t i = first; i < queries.size(); i += step) {
      QueryOptions opt;
      opt.max_results = 10;
      if (i % 2) opt.min_id = static_cast<EntryId>(i * 7), opt.max_id = opt.min_id.value() + 50;
      out[i] = db.query(queries[i], opt);
    }
  };
  std::vector<std::vector<QueryResult>> sequential(queries.size()), parallel(queries.size());
  run(0, 1, sequential);
  std::thread t0([&] { run(0, 2, parallel); });
  std::thread t1([&] { run(1, 2, parallel); });
  t0.join();
  t1.join();
  for (size_t i = 0; i < queries.size(); ++i) {
    ASSERT_EQ(parallel[i].size(), sequential[i].size()) << "query " << i;
    for (size_t j = 0; j < sequential[i].size(); ++j) {
      EXPECT_EQ(parallel[i][j].entry, sequential[i][j].entry);
      EXPECT_EQ(parallel[i][j].score, sequential[i][j].score);
    }
  }
}
