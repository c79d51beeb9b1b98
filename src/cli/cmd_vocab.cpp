// `retrace vocab train`: a bag-of-binary-words vocabulary from images.
#include "cli/commands.hpp"
#include "cli/defaults.hpp"
#include "cli/progress.hpp"
#include "retrace/bow/vocabulary.hpp"
#include "retrace/common/binary_io.hpp"
#include "retrace/common/input_file.hpp"
#include "retrace/common/log.hpp"
#include "retrace/common/output_path.hpp"
#include "retrace/features/frontend.hpp"
#include "retrace/io/images.hpp"

#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <memory>

namespace retrace::cli {
namespace {

struct VocabArgs {
  std::vector<std::string> inputs;
  std::string out;
  int k = 10, L = 5, every = 1, features = 1000;
  uint64_t seed = 1;
  std::string descriptor = "brief";
};

int run_train(const VocabArgs& a) {
  std::vector<std::filesystem::path> in(a.inputs.begin(), a.inputs.end());
  std::vector<InputPath> inputs;
  for (const auto& p : in) inputs.push_back({p, "input image or folder"});
  PendingOutput out(a.out, OutputKind::VocabularyFile, "output vocabulary",
                    inputs);  // before the training
  auto files = list_images(in);
  std::vector<std::filesystem::path> used;
  for (size_t i = 0; i < files.size(); i += std::max(1, a.every)) used.push_back(files[i]);
  FrontendConfig fc;
  fc.max_features = a.features;
  const auto type = parse_descriptor_type(a.descriptor);
  if (!type) throw InputError("--descriptor must be brief or orb, not '" + a.descriptor + "'");
  fc.descriptor = *type;
  Frontend fe(fc);
  std::vector<std::vector<Descriptor>> images;
  ProgressBar bar("features");
  LimitedWarnings warnings("unreadable images");
  for (size_t i = 0; i < used.size(); ++i) {
    cv::Mat img;
    try {
      img = read_image(used[i], cv::IMREAD_GRAYSCALE);  // header checked against the caps first
    } catch (const ImageSizeError&) {
      throw;
    } catch (const InputError& e) {
      warnings.warn("skipping: " + std::string(e.what()));
      continue;
    }
    images.push_back(fe.extract(img).descriptors);
    bar.update(static_cast<double>(i + 1) / used.size());
  }
  bar.finish();
  warnings.summary();
  size_t n = 0;
  for (const auto& d : images) n += d.size();
  log().info("training k={} L={} on {} descriptors from {} images", a.k, a.L, n, images.size());
  const auto t0 = std::chrono::steady_clock::now();
  VocabularyParams p;
  p.branching = a.k;
  p.depth = a.L;
  p.seed = a.seed;
  const Vocabulary voc = Vocabulary::train(images, p, fe.descriptor_type());
  voc.save(out.temp());
  out.commit();
  std::printf("vocabulary %s: %zu words, %zu nodes, k=%d L=%d, trained in %.1f s on %zu images\n",
              a.out.c_str(), voc.size(), voc.nodes(), a.k, a.L,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
              images.size());
  return 0;
}

}  // namespace

void register_vocab(CLI::App& app) {
  auto* vocab = app.add_subcommand("vocab", "Bag-of-words vocabularies");
  vocab->require_subcommand(1);
  auto* train = vocab->add_subcommand("train", "Train a vocabulary from images (files or folders)");
  auto a = std::make_shared<VocabArgs>();
  train->add_option("images", a->inputs, "Image files or folders of images")->required();
  train->add_option("--out", a->out, "Output vocabulary file")->required();
  train->add_option("-k,--branching", a->k, "Branching factor k")->check(int_range(2, 64));
  train->add_option("-L,--depth", a->L, "Depth L")->check(int_range(1, 8));
  train->add_option("--every", a->every, "Use every n-th image")->check(int_range(1, 1000000));
  train->add_option("--features", a->features, "Features per image")->check(int_range(1, 1000000));
  train->add_option("--seed", a->seed, "Clustering seed")->check(seed_validator());
  train->add_option("--descriptor", a->descriptor, "brief or orb")
      ->check(CLI::IsMember({"brief", "orb"}));
  commands().push_back({train, [a] { return run_train(*a); }});
}

}  // namespace retrace::cli
