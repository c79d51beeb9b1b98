// `retrace bench`: the scenario suite x methods x seeds in closed loop, as a table and JSON.
#ifdef RETRACE_WITH_SIM
#include "cli/commands.hpp"
#include "cli/defaults.hpp"
#include "retrace/common/binary_io.hpp"
#include "retrace/common/log.hpp"
#include "sim/closed_loop.hpp"

#include <algorithm>
#include <memory>
#include <sstream>

namespace retrace::cli {
namespace {

struct BenchArgs {
  std::vector<std::string> scenarios{"office", "office-obstacle", "corridor", "office-changed"};
  std::vector<std::string> methods{"ours"};
  int seeds = 10;
  uint64_t first_seed = 1;
  std::string out = "out/bench", vocab;
  int width = 0, height = 0;
};

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

int run_bench(const BenchArgs& a) {
  const Vocabulary voc =
      Vocabulary::load(a.vocab.empty() ? default_vocabulary() : std::filesystem::path(a.vocab));
  check_writable_dir(a.out, "output folder");
  // Every scenario is loaded and checked before the first (long) run.
  std::vector<sim::Scenario> scenarios;
  for (const auto& name : a.scenarios) scenarios.push_back(sim::load_scenario(name));
  sim::SimConfig sim_cfg;
  if (a.width > 0) sim_cfg.width = a.width;
  if (a.height > 0) sim_cfg.height = a.height;
  for (const auto& s : scenarios) sim::Simulator::check_drive_bounds(s, sim_cfg);
  nlohmann::json all = nlohmann::json::array();
  std::ostringstream table;
  table << "| scenario | method | success | end error median (m) | worst (m) | path RMS median (m) "
           "| step median (ms) |\n"
        << "| --- | --- | --- | --- | --- | --- | --- |\n";
  for (size_t si = 0; si < scenarios.size(); ++si) {
    const sim::Scenario& s = scenarios[si];
    const std::string& name = a.scenarios[si];
    for (const auto& method : a.methods) {
      std::vector<double> err, rms, step;
      int ok = 0;
      for (int k = 0; k < a.seeds; ++k) {
        sim::ClosedLoopOptions opt;
        opt.method = method;
        opt.seed = a.first_seed + static_cast<uint64_t>(k);
        if (a.width > 0) opt.sim.width = a.width;
        if (a.height > 0) opt.sim.height = a.height;
        opt.out =
            std::filesystem::path(a.out) / name / method / ("seed" + std::to_string(opt.seed));
        const auto r = sim::run_closed_loop(s, voc, opt);
        ok += r.success;
        err.push_back(r.endpoint_error_m);
        rms.push_back(r.path_rms_m);
        step.push_back(r.step_ms_median);
        all.push_back(r.to_json());
        std::printf("%s %s seed %llu: %s, end error %.3f m, %s\n", name.c_str(), method.c_str(),
                    static_cast<unsigned long long>(opt.seed), r.success ? "success" : "FAILURE",
                    r.endpoint_error_m, r.status.c_str());
        std::fflush(stdout);
      }
      char row[512];
      std::snprintf(row, sizeof row, "| %s | %s | %d/%d | %.3f | %.3f | %.3f | %.1f |\n",
                    name.c_str(), method.c_str(), ok, a.seeds, median(err),
                    *std::max_element(err.begin(), err.end()), median(rms), median(step));
      table << row;
    }
  }
  write_text_file(std::filesystem::path(a.out) / "results.json", all.dump(2) + "\n");
  write_text_file(std::filesystem::path(a.out) / "results.md", table.str());
  std::printf("\n%s", table.str().c_str());
  return 0;
}

}  // namespace

void register_bench(CLI::App& app) {
  auto* b =
      app.add_subcommand("bench", "Run scenarios x methods x seeds in closed loop; table and JSON");
  auto a = std::make_shared<BenchArgs>();
  b->add_option("--scenarios", a->scenarios, "Scenarios (names or files)")->delimiter(',');
  b->add_option("--methods", a->methods, "Methods: ours, single-goal, no-clustering")
      ->delimiter(',')
      ->check(CLI::IsMember(sim::closed_loop_methods()));
  b->add_option("--seeds", a->seeds, "Seeds per scenario and method")->check(CLI::PositiveNumber);
  b->add_option("--first-seed", a->first_seed, "First seed")->check(seed_validator());
  b->add_option("--out", a->out, "Output folder (default out/bench)");
  b->add_option("--vocab", a->vocab, "Vocabulary file");
  b->add_option("--width", a->width, "Image width (default 640)")
      ->check(CLI::Range(16, sim::kMaxImageSide));
  b->add_option("--height", a->height, "Image height (default 480)")
      ->check(CLI::Range(16, sim::kMaxImageSide));
  commands().push_back({b, [a] { return run_bench(*a); }});
}

}  // namespace retrace::cli
#endif  // RETRACE_WITH_SIM
