// `retrace bench`: the scenario suite x methods x seeds in closed loop, as a table and JSON; or
// `--random N` generated worlds. Each run is a `retrace sim` process of its own writing its
// report.json, so runs go in parallel (--jobs) and a finished run is never recomputed. The
// folder records the settings (bench.json); resuming with other settings is refused.
#ifdef RETRACE_WITH_SIM
#include "cli/bench_report.hpp"
#include "cli/commands.hpp"
#include "cli/defaults.hpp"
#include "cli/loop_config.hpp"
#include "retrace/common/binary_io.hpp"
#include "retrace/common/input_file.hpp"
#include "retrace/common/log.hpp"
#include "retrace/common/output_path.hpp"
#include "retrace/common/stats.hpp"
#include "retrace/config/yaml.hpp"
#include "retrace/network/route_network.hpp"
#include "sim/closed_loop.hpp"
#include "sim/generator.hpp"
#include "sim/mission_cases.hpp"

#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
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
  std::string config;  ///< YAML given to every run (`retrace sim --config`)
  int width = 0, height = 0;
  bool quick = false;
  bool force = false;
  /// Missions over route networks instead of repeats: per network world and seed, one teach,
  /// then place pairs, starts along the routes and starts off them (sim/mission_cases.hpp).
  bool missions = false;
  sim::MissionCaseOptions cases;
};

namespace fs = std::filesystem;

/// What decides a bench's results (not --jobs), as bench.json records it in the bench folder.
/// `config_yaml`: the --config file's effect (to_yaml_string), empty without one.
nlohmann::json bench_settings(const BenchArgs& a, const sim::SimConfig& sim_cfg,
                              const std::string& config_yaml) {
  nlohmann::json j{{"format", 1}};
  if (a.random > 0) {
    j["random"] = a.random;
  } else {
    j["scenarios"] = a.scenarios;
    j["seeds"] = a.seeds;
  }
  j["methods"] = a.methods;
  j["first_seed"] = a.first_seed;
  if (a.missions)
    j["missions"] = {{"pairs", a.cases.pairs},
                     {"along_starts", a.cases.along_starts},
                     {"off_map_starts", a.cases.off_map_starts}};
  j["width"] = sim_cfg.width;
  j["height"] = sim_cfg.height;
  j["vocab"] = a.vocab;
  // The config's effect, not its file name: resuming with other contents is refused.
  if (!config_yaml.empty()) j["config"] = config_yaml;
  return j;
}

/// The first setting in which `here` and `there` differ ("--width 640 here, 320 there"), or "".
std::string settings_mismatch(const nlohmann::json& here, const nlohmann::json& there) {
  static const std::pair<const char*, const char*> keys[] = {
      {"format", "format"},       {"random", "--random"}, {"scenarios", "--scenarios"},
      {"methods", "--methods"},   {"seeds", "--seeds"},   {"first_seed", "--first-seed"},
      {"width", "--width"},       {"height", "--height"}, {"vocab", "--vocab"},
      {"missions", "--missions"}, {"config", "--config"}};
  const auto show = [](const nlohmann::json& j, const char* key) -> std::string {
    if (!j.contains(key)) return "none";
    const auto& v = j[key];
    if (v.is_string()) return v.get<std::string>().empty() ? "(default)" : v.get<std::string>();
    if (!v.is_array()) return v.dump();
    std::string out;
    for (const auto& e : v)
      out += (out.empty() ? "" : ",") + (e.is_string() ? e.get<std::string>() : e.dump());
    return out;
  };
  for (const auto& [key, option] : keys)
    if (here.value(key, nlohmann::json()) != there.value(key, nlohmann::json())) {
      if (std::string_view(key) == "config")  // a whole YAML: say which side has what
        return std::string("--config: ") + (here.contains(key) ? "a config" : "none") + " here, " +
               (there.contains(key) ? "another config" : "none") + " there";
      return std::string(option) + " " + show(here, key) + " here, " + show(there, key) + " there";
    }
  return {};
}

/// Refuses a non-empty bench folder that holds no bench.json or one of other settings.
void check_resumable(const fs::path& dir, const std::string& shown,
                     const nlohmann::json& settings) {
  const fs::path file = dir / "bench.json";
  if (!fs::exists(file))
    throw InputError("output folder " + shown +
                     " is not empty and has no bench.json (the settings of the bench results "
                     "in it); choose another --out, or pass --force to replace it");
  nlohmann::json there;
  const std::string text = read_text_file(file, "bench settings", kMaxConfigBytes);
  try {
    there = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw InputError("bench settings " + file.string() + " are not valid JSON (" +
                     describe_exception(e) +
                     "); choose another --out, or pass --force to replace the folder");
  }
  if (!there.is_object())
    throw InputError("bench settings " + file.string() +
                     " are not a JSON object; choose another --out, or pass --force");
  const std::string diff = settings_mismatch(settings, there);
  if (!diff.empty())
    throw InputError("output folder " + shown + " holds bench results of other settings (" + diff +
                     ", " + file.string() +
                     "); choose another --out, or pass --force to replace them");
}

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
                         const std::string& table, const std::filesystem::path& out) {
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

/// Runs `args` (args[0] the executable) with stdout and stderr into `log` and waits. The child
/// dies with the thread that started it (PR_SET_PDEATHSIG), also when bench is killed, so that no
/// orphan goes on writing into the bench folder.
int run_child(const std::vector<std::string>& args, const fs::path& log) {
  std::vector<char*> argv;
  for (const auto& s : args) argv.push_back(const_cast<char*>(s.c_str()));
  argv.push_back(nullptr);
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError("cannot write " + log.string() + ": " + std::strerror(errno));
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid == 0) {  // only async-signal-safe calls until exec
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);  // the parent died before prctl
    ::dup2(fd, STDOUT_FILENO);
    ::dup2(fd, STDERR_FILENO);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  const int err = errno;
  ::close(fd);
  if (pid < 0) throw InputError(std::string("cannot start a run: ") + std::strerror(err));
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return status;
}

/// Runs one closed loop as a child process unless its report exists already (resumable). The
/// run's folder, log included, appears whole or not at all: the child writes into a temporary
/// folder of bench's, the log is moved in, and the folder is committed (a run that failed, its
/// log there but no report, is replaced by the next try).
void execute(Run& r, const BenchArgs& a) {
  const auto report = r.dir / "report.json";
  if (!fs::exists(report)) {
    try {
      PendingOutput out(r.dir, OutputKind::Folder, "bench run folder", {}, true);
      std::vector<std::string> args{fs::read_symlink("/proc/self/exe").string(),
                                    "-q",
                                    "sim",
                                    r.scenario,
                                    "--method",
                                    r.method,
                                    "--seed",
                                    std::to_string(r.seed),
                                    "--out",
                                    out.temp().string()};
      if (!a.vocab.empty()) args.insert(args.end(), {"--vocab", a.vocab});
      if (!a.config.empty()) args.insert(args.end(), {"--config", fs::absolute(a.config).string()});
      if (a.width > 0) args.insert(args.end(), {"--width", std::to_string(a.width)});
      if (a.height > 0) args.insert(args.end(), {"--height", std::to_string(a.height)});
      args.insert(args.end(), r.extra_args.begin(), r.extra_args.end());
      const fs::path log =
          temporary_sibling(r.dir.parent_path() / (r.dir.filename().string() + ".log"));
      run_child(args, log);  // a failed repeat exits 1 and still writes its report
      std::error_code ec;
      fs::rename(log, out.temp() / "log.txt", ec);
      if (ec) {
        fs::remove(log, ec);
        throw InputError("cannot move the log of " + r.dir.string() + " into place");
      }
      out.commit();
    } catch (const std::exception& e) {
      log().error("{}: {}", r.dir.string(), name_outputs_in(e.what()));
    }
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
      if (!runs[i].kind.empty()) {
        const MissionResult m(j);
        std::printf(
            "[%zu/%zu, ETA %.0f min] %s seed %llu %s %s -> %s: %s, end error %.3f m, fix "
            "error %.2f m, %zu contacts\n",
            n, runs.size(), el / n * (runs.size() - n) / 60, runs[i].scenario.c_str(),
            static_cast<unsigned long long>(runs[i].seed), runs[i].kind.c_str(), m.from.c_str(),
            m.to.c_str(), m.status.c_str(), m.end_error, m.fix_error, m.contacts);
        std::fflush(stdout);
        continue;
      }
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
                blocked_worlds, contacts, stats::median(err, 0),
                err.empty() ? 0.0 : *std::max_element(err.begin(), err.end()));
  return head + rows.str();
}

/// `--missions`: one teach per network world and seed (its folder's map.rmap is the network the
/// missions run on). Every world is loaded and checked to be a network before the first run.
std::vector<Run> network_teach_runs(const BenchArgs& a, const sim::SimConfig& sim_cfg,
                                    std::vector<InputPath>& inputs) {
  if (a.methods != std::vector<std::string>{"ours"})
    throw InputError("--missions runs our method only (route networks are ours); drop --methods");
  std::vector<std::pair<std::string, uint64_t>> worlds;  // (scenario, seed)
  if (a.random > 0) {
    for (int k = 0; k < a.random; ++k) {
      const uint64_t seed = a.first_seed + static_cast<uint64_t>(k);
      worlds.emplace_back("random-network:" + std::to_string(seed), seed);
    }
  } else {
    for (const auto& name : a.scenarios)
      for (int k = 0; k < a.seeds; ++k)
        worlds.emplace_back(name, a.first_seed + static_cast<uint64_t>(k));
  }
  std::vector<Run> runs;
  for (const auto& [name, seed] : worlds) {
    const sim::Scenario s = sim::load_scenario(name);
    if (!s.is_network())
      throw InputError("scenario " + name +
                       " is one route with no place to go: --missions needs a route network "
                       "(office-network, a file with teach.routes, or --random N for generated "
                       "ones)");
    sim::Simulator::check_drive_bounds(s, sim_cfg);
    std::error_code ec;
    if (fs::is_regular_file(name, ec)) inputs.push_back({name, "input scenario file"});
    std::string stem = fs::path(name).stem().string();
    std::replace(stem.begin(), stem.end(), ':', '-');
    runs.push_back({name,
                    "ours",
                    seed,
                    fs::path(stem) / ("seed" + std::to_string(seed)) / "teach",
                    nullptr,
                    {},
                    "teach"});
  }
  return runs;
}

/// The missions on each taught network (sim/mission_cases.hpp), beside its teach folder.
std::vector<Run> mission_runs(const std::vector<Run>& teach, const BenchArgs& a) {
  std::vector<Run> out;
  for (const Run& t : teach) {
    const fs::path map = fs::absolute(t.dir / "map.rmap");
    if (!fs::exists(map)) {
      log().error("{}: no network was taught (see {}); no missions on it", t.scenario,
                  (t.dir / "log.txt").string());
      continue;
    }
    std::vector<std::string> places;
    const RouteNetwork net = RouteNetwork::load(map);
    for (const Place& p : net.places()) places.push_back(p.name);
    sim::MissionCaseOptions opt = a.cases;
    opt.seed = t.seed;
    const auto cases = sim::mission_cases(sim::load_scenario(t.scenario), places, opt);
    std::map<std::string, int> count;
    for (const auto& c : cases)
      out.push_back({t.scenario,
                     "ours",
                     t.seed,
                     t.dir.parent_path() / (c.kind + "-" + std::to_string(count[c.kind]++)),
                     nullptr,
                     {"--map", map.string(), "--from", c.from, "--to", c.to},
                     c.kind});
  }
  return out;
}

int run_bench(BenchArgs a) {
  if (!a.vocab.empty()) Vocabulary::load(a.vocab);  // a bad vocabulary fails now, not per run
  // A bad config fails now, not per run; its sim section sizes the images unless --width says.
  std::optional<LoopConfig> loop;
  if (!a.config.empty()) loop = load_config_file<LoopConfig>(a.config);
  sim::SimConfig sim_cfg = loop ? loop->sim : sim::SimConfig{};
  if (a.width > 0) sim_cfg.width = a.width;
  if (a.height > 0) sim_cfg.height = a.height;
  std::vector<InputPath> inputs{{a.vocab, "input vocabulary"}, {a.config, "input config"}};
  std::vector<Run> runs;  // folders relative to the bench folder until it is known
  if (a.missions) {
    runs = network_teach_runs(a, sim_cfg, inputs);
  } else if (a.random > 0) {
    for (int k = 0; k < a.random; ++k) {
      const uint64_t seed = a.first_seed + static_cast<uint64_t>(k);
      const std::string name = "random:" + std::to_string(seed);
      for (const auto& method : a.methods)
        runs.push_back({name,
                        method,
                        seed,
                        fs::path("random-" + std::to_string(seed)) / method,
                        nullptr,
                        {},
                        ""});
    }
  } else {
    for (const auto& name : a.scenarios) {
      // Every scenario is loaded and checked before the first (long) run.
      sim::Simulator::check_drive_bounds(sim::load_scenario(name), sim_cfg);
      std::error_code ec;
      if (fs::is_regular_file(name, ec)) inputs.push_back({name, "input scenario file"});
      for (const auto& method : a.methods)
        for (int k = 0; k < a.seeds; ++k) {
          const uint64_t seed = a.first_seed + static_cast<uint64_t>(k);
          runs.push_back({name,
                          method,
                          seed,
                          fs::path(name).stem() / method / ("seed" + std::to_string(seed)),
                          nullptr,
                          {},
                          ""});
        }
    }
  }
  // The bench folder: resumed in place when it holds runs of the same settings (each run is
  // written whole, so a killed bench leaves finished runs and nothing half-made); with --force a
  // fresh bench in a temporary folder that replaces the old one when complete.
  const nlohmann::json settings = bench_settings(a, sim_cfg, loop ? to_yaml_string(*loop) : "");
  std::optional<PendingOutput> fresh;
  fs::path dir;
  if (a.force) {
    fresh.emplace(a.out, OutputKind::Folder, "output folder", inputs, true);
    dir = fresh->temp();
  } else {
    const CheckedOutput c = check_output(a.out, OutputKind::Folder, "output folder", inputs);
    dir = c.path;
    if (c.exists && !c.empty_folder) check_resumable(dir, a.out, settings);
    fs::create_directories(dir);
    mark_as_retrace_output(dir, "output folder");  // as a fresh bench's folder is marked
  }
  if (!fs::exists(dir / "bench.json")) write_text_file(dir / "bench.json", settings.dump(2) + "\n");
  for (auto& r : runs) r.dir = dir / r.dir;
  run_all(runs, a);
  nlohmann::json all = nlohmann::json::array();
  for (const auto& r : runs) all.push_back(r.report);
  if (a.missions) {
    std::vector<Run> cases = mission_runs(runs, a);
    std::printf("%zu missions on %zu taught networks\n", cases.size(), runs.size());
    run_all(cases, a);
    for (const auto& r : cases) all.push_back(r.report);
    const std::string table = missions_table(runs, cases);
    write_text_file(dir / "results.json", all.dump(2) + "\n");
    write_text_file(dir / "results.md", "# Missions\n\n" + table);
    if (fresh) fresh->commit();
    std::printf("\n%s", table.c_str());
    return 0;
  }
  const std::string table =
      a.random > 0 ? random_table(runs) : suite_table(runs, a.scenarios, a.methods);
  write_text_file(dir / "results.json", all.dump(2) + "\n");
  if (a.random > 0)
    write_text_file(dir / "results.md", table);
  else
    write_suite_outputs(runs, a, table, dir);
  if (fresh) fresh->commit();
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
  b->add_option("--seeds", a->seeds, "Seeds per scenario and method")->check(int_range(1, 1000000));
  b->add_option("--first-seed", a->first_seed, "First seed (of the worlds, with --random)")
      ->check(seed_validator());
  b->add_option("--random", a->random,
                "Run this many generated worlds (seeds first-seed, first-seed + 1, ...)")
      ->check(int_range(1, 1000000));
  b->add_option("--jobs", a->jobs, "Runs in parallel (processes)")->check(int_range(1, 64));
  b->add_option("--out", a->out,
                "Output folder (default out/bench); finished runs of the same settings are kept");
  b->add_flag("--force", a->force,
              "Start afresh: replace the output folder (also one of other settings) once the new "
              "bench is complete");
  b->add_option("--vocab", a->vocab, "Vocabulary file");
  b->add_option("--config", a->config,
                "YAML with optional sections sim, teach, repeat, given to every run");
  b->add_option("--width", a->width, "Image width (default 640)")
      ->check(int_range(16, sim::kMaxImageSide));
  b->add_option("--height", a->height, "Image height (default 480)")
      ->check(int_range(16, sim::kMaxImageSide));
  b->add_flag("--missions", a->missions,
              "Missions over route networks (default scenario office-network; --random N: "
              "generated networks): per world and seed one teach, then place pairs, starts along "
              "the routes and starts off them");
  b->add_option("--pairs", a->cases.pairs,
                "--missions: ordered place pairs per network (default 0: every one)")
      ->check(int_range(0, 10000));
  b->add_option("--along-starts", a->cases.along_starts,
                "--missions: starts at random points along the taught routes per network "
                "(default 10)")
      ->check(int_range(0, 10000));
  b->add_option("--off-map-starts", a->cases.off_map_starts,
                "--missions: starts where nothing was taught that way, per network (default 4)")
      ->check(int_range(0, 10000));
  b->add_flag("--quick", a->quick,
              "A subset in minutes: office, office-obstacle, office-detour x ours, single-goal, "
              "bvtr-planner, 1 seed, 320x240, 2 jobs, out/bench-quick (explicit options win)");
  commands().push_back(
      {b, [a, b] {
         if (a->quick) apply_quick(*a, *b);
         if (a->missions && !b->count("--scenarios")) a->scenarios = {"office-network"};
         if (!a->missions &&
             (b->count("--pairs") || b->count("--along-starts") || b->count("--off-map-starts")))
           throw InputError("--pairs, --along-starts and --off-map-starts need --missions");
         return run_bench(*a);
       }});
}

}  // namespace retrace::cli
#endif  // RETRACE_WITH_SIM
