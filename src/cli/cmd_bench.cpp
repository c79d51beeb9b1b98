// `retrace bench`: the scenario suite x methods x seeds in closed loop, as a table and JSON; or
// `--random N` generated worlds. Each run is a `retrace sim` process of its own writing its
// report.json, so runs go in parallel (--jobs) and a finished run is never recomputed.
#ifdef RETRACE_WITH_SIM
#include "cli/bench_report.hpp"
#include "cli/commands.hpp"
#include "cli/defaults.hpp"
#include "retrace/common/binary_io.hpp"
#include "retrace/common/log.hpp"
#include "sim/closed_loop.hpp"
#include "sim/generator.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>

namespace retrace::cli {
namespace {

struct BenchArgs {
  std::vector<std::string> scenarios{"office", "office-obstacle", "corridor", "office-changed"};
  std::vector<std::string> methods{"ours"};
  int seeds = 10;
  uint64_t first_seed = 1;
  int random = 0;  ///< > 0: that many generated worlds instead of the scenarios
  int jobs = 1;
  std::string out = "out/bench", vocab;
  int width = 0, height = 0;
  bool quick = false;
};

/// `--quick`: the paper's office experiments and a detour, our method beside single-goal and
/// BVTR with our planner, one seed at 320x240 on two processes; options given explicitly win.
void apply_quick(BenchArgs& a, const CLI::App& b) {
  if (!b.count("--scenarios")) a.scenarios = {"office", "office-obstacle", "office-detour"};
  if (!b.count("--methods")) a.methods = {"ours", "single-goal", "bvtr-planner"};
  if (!b.count("--seeds")) a.seeds = 1;
  if (!b.count("--jobs")) a.jobs = 2;
  if (!b.count("--width")) a.width = 320;
  if (!b.count("--height")) a.height = 240;
  if (!b.count("--out")) a.out = "out/bench-quick";
}

/// results.md's table and the plots beside it (scenario suite only).
void write_suite_outputs(const std::vector<BenchRun>& runs, const BenchArgs& a,
                         const std::string& table) {
  const std::filesystem::path out(a.out);
  plot_end_errors(runs, a.scenarios, a.methods, out / "end_error.png");
  std::string md = "# Bench results\n\n" + table + "\n![end error per run](end_error.png)\n";
  for (const auto& name : a.scenarios) {
    const std::string png = "paths-" + std::filesystem::path(name).stem().string() + ".png";
    plot_paths(runs, name, a.methods, out / png);
    md += "\n![" + name + ": repeat paths](" + png + ")\n";
  }
  write_text_file(out / "results.md", md);
}

using Run = BenchRun;

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

/// Runs one closed loop as a child process unless its report exists already (resumable).
void execute(Run& r, const BenchArgs& a) {
  const auto report = r.dir / "report.json";
  if (!std::filesystem::exists(report)) {
    std::filesystem::create_directories(r.dir);
    std::string cmd = shell_quote(std::filesystem::read_symlink("/proc/self/exe").string()) +
                      " -q sim " + shell_quote(r.scenario) + " --method " + r.method + " --seed " +
                      std::to_string(r.seed) + " --out " + shell_quote(r.dir.string());
    if (!a.vocab.empty()) cmd += " --vocab " + shell_quote(a.vocab);
    if (a.width > 0) cmd += " --width " + std::to_string(a.width);
    if (a.height > 0) cmd += " --height " + std::to_string(a.height);
    cmd += " > " + shell_quote((r.dir / "log.txt").string()) + " 2>&1";
    const int rc = std::system(cmd.c_str());
    (void)rc;  // a failed repeat exits 1 and still writes its report
  }
  std::ifstream in(report);
  if (in) {
    try {
      in >> r.report;
    } catch (const std::exception&) {
      r.report = nullptr;
    }
  }
  if (r.report.is_null())
    r.report = {{"scenario", r.scenario}, {"method", r.method},
                {"seed", r.seed},         {"status", "error"},
                {"success", false},       {"error", "no report; see log.txt"}};
}

void run_all(std::vector<Run>& runs, const BenchArgs& a) {
  std::atomic<size_t> next{0}, done{0};
  std::mutex print;
  const auto t0 = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (size_t i; (i = next++) < runs.size();) {
      execute(runs[i], a);
      const size_t n = ++done;
      const double el =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::lock_guard<std::mutex> lock(print);
      const auto& j = runs[i].report;
      std::printf(
          "[%zu/%zu, ETA %.0f min] %s %s seed %llu: %s, %s, end error %.3f m, %zu contacts\n", n,
          runs.size(), el / n * (runs.size() - n) / 60, runs[i].scenario.c_str(),
          runs[i].method.c_str(), static_cast<unsigned long long>(runs[i].seed),
          j.value("success", false) ? "success" : "FAILURE",
          j.value("status", std::string("?")).c_str(), j.value("endpoint_error_m", -1.0),
          j.contains("contacts") ? j["contacts"].size() : size_t{0});
      std::fflush(stdout);
    }
  };
  std::vector<std::thread> pool;
  for (int k = 0; k < std::max(1, a.jobs); ++k) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
}

std::string random_table(const std::vector<Run>& runs) {
  // Passable worlds should be arrived at; wholly blocked ones should end `blocked`.
  int passable = 0, arrived = 0, blocked_worlds = 0, blocked_ok = 0;
  size_t contacts = 0;
  std::vector<double> err;
  std::ostringstream rows;
  rows << "| seed | world | expected | status | end error (m) | contacts | detours | waits |\n"
       << "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& r : runs) {
    const auto& j = r.report;
    const bool expect_blocked = j.value("expected", std::string("arrive")) == "blocked";
    const std::string status = j.value("status", std::string("?"));
    const size_t c = j.contains("contacts") ? j["contacts"].size() : 0;
    contacts += c;
    if (expect_blocked) {
      ++blocked_worlds;
      blocked_ok += status == "blocked";
    } else {
      ++passable;
      arrived += j.value("success", false);
      if (status == "arrived") err.push_back(j.value("endpoint_error_m", 0.0));
    }
    char row[512];
    std::snprintf(row, sizeof row, "| %llu | %s | %s | %s | %.3f | %zu | %d | %d |\n",
                  static_cast<unsigned long long>(r.seed), j.value("scenario", r.scenario).c_str(),
                  expect_blocked ? "blocked" : "arrive", status.c_str(),
                  j.value("endpoint_error_m", -1.0), c, j.value("detours", 0), j.value("waits", 0));
    rows << row;
  }
  char head[512];
  std::snprintf(head, sizeof head,
                "Arrived %d/%d passable worlds (%.0f %%), blocked correctly %d/%d, %zu contacts; "
                "end error median %.3f m, worst %.3f m\n\n",
                arrived, passable, passable ? 100.0 * arrived / passable : 0.0, blocked_ok,
                blocked_worlds, contacts, median(err),
                err.empty() ? 0.0 : *std::max_element(err.begin(), err.end()));
  return head + rows.str();
}

int run_bench(BenchArgs a) {
  if (!a.vocab.empty()) Vocabulary::load(a.vocab);  // a bad vocabulary fails now, not per run
  check_writable_dir(a.out, "output folder");
  sim::SimConfig sim_cfg;
  if (a.width > 0) sim_cfg.width = a.width;
  if (a.height > 0) sim_cfg.height = a.height;
  std::vector<Run> runs;
  if (a.random > 0) {
    for (int k = 0; k < a.random; ++k) {
      const uint64_t seed = a.first_seed + static_cast<uint64_t>(k);
      const std::string name = "random:" + std::to_string(seed);
      for (const auto& method : a.methods)
        runs.push_back({name, method, seed,
                        std::filesystem::path(a.out) / ("random-" + std::to_string(seed)) / method,
                        nullptr});
    }
  } else {
    for (const auto& name : a.scenarios) {
      // Every scenario is loaded and checked before the first (long) run.
      sim::Simulator::check_drive_bounds(sim::load_scenario(name), sim_cfg);
      for (const auto& method : a.methods)
        for (int k = 0; k < a.seeds; ++k) {
          const uint64_t seed = a.first_seed + static_cast<uint64_t>(k);
          runs.push_back({name, method, seed,
                          std::filesystem::path(a.out) / std::filesystem::path(name).stem() /
                              method / ("seed" + std::to_string(seed)),
                          nullptr});
        }
    }
  }
  run_all(runs, a);
  nlohmann::json all = nlohmann::json::array();
  for (const auto& r : runs) all.push_back(r.report);
  const std::string table =
      a.random > 0 ? random_table(runs) : suite_table(runs, a.scenarios, a.methods);
  write_text_file(std::filesystem::path(a.out) / "results.json", all.dump(2) + "\n");
  if (a.random > 0)
    write_text_file(std::filesystem::path(a.out) / "results.md", table);
  else
    write_suite_outputs(runs, a, table);
  std::printf("\n%s", table.c_str());
  return 0;
}

}  // namespace

void register_bench(CLI::App& app) {
  auto* b = app.add_subcommand(
      "bench", "Run scenarios x methods x seeds (or generated worlds) in closed loop; table, JSON");
  auto a = std::make_shared<BenchArgs>();
  b->add_option("--scenarios", a->scenarios, "Scenarios (names or files)")->delimiter(',');
  b->add_option("--methods", a->methods,
                "Methods: ours, single-goal, no-clustering, bvtr, bvtr-planner")
      ->delimiter(',')
      ->check(CLI::IsMember(sim::closed_loop_methods()));
  b->add_option("--seeds", a->seeds, "Seeds per scenario and method")->check(CLI::PositiveNumber);
  b->add_option("--first-seed", a->first_seed, "First seed (of the worlds, with --random)")
      ->check(seed_validator());
  b->add_option("--random", a->random,
                "Run this many generated worlds (seeds first-seed, first-seed + 1, ...)")
      ->check(CLI::PositiveNumber);
  b->add_option("--jobs", a->jobs, "Runs in parallel (processes)")->check(CLI::Range(1, 64));
  b->add_option("--out", a->out, "Output folder (default out/bench); finished runs are kept");
  b->add_option("--vocab", a->vocab, "Vocabulary file");
  b->add_option("--width", a->width, "Image width (default 640)")
      ->check(CLI::Range(16, sim::kMaxImageSide));
  b->add_option("--height", a->height, "Image height (default 480)")
      ->check(CLI::Range(16, sim::kMaxImageSide));
  b->add_flag("--quick", a->quick,
              "A subset in minutes: office, office-obstacle, office-detour x ours, single-goal, "
              "bvtr-planner, 1 seed, 320x240, 2 jobs, out/bench-quick (explicit options win)");
  commands().push_back({b, [a, b] {
                          if (a->quick) apply_quick(*a, *b);
                          return run_bench(*a);
                        }});
}

}  // namespace retrace::cli
#endif  // RETRACE_WITH_SIM
