#pragma once
// `retrace bench`'s outputs beyond the raw reports: the per-scenario table and its plots.
#ifdef RETRACE_WITH_SIM
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace retrace::cli {

struct BenchRun {
  std::string scenario, method;
  uint64_t seed;
  std::filesystem::path dir;  ///< the run's folder: report.json, path.csv, log.txt
  nlohmann::json report;
  std::vector<std::string> extra_args;  ///< given to `retrace sim` after the usual ones
  std::string kind;                     ///< a mission's kind (sim/mission_cases.hpp), or ""
};

/// Per scenario and method: success rate, end error median and worst, path RMS, localisations
/// per metre driven, per-frame step time and its localisation share, contacts.
std::string suite_table(const std::vector<BenchRun>& runs,
                        const std::vector<std::string>& scenarios,
                        const std::vector<std::string>& methods);

/// A mission's numbers from its report (absent ones as -1): for the table and the progress line.
struct MissionResult {
  std::string status, from, to, message;
  double end_error = -1, fix_after = -1, fix_error = -1, driven = 0;
  size_t contacts = 0;
  explicit MissionResult(const nlohmann::json& report);
  bool arrived_within(double metres) const {
    return status == "arrived" && end_error <= metres && contacts == 0;
  }
  bool wrong_fix() const { return fix_error > 0.5; }
};

/// `bench --missions`: per kind of mission (place pairs, starts along the routes, starts off
/// them) what the route-network acceptance asks, then one row per run. `teach` are the runs that
/// taught each network (their own mission is not counted), `missions` the rest.
std::string missions_table(const std::vector<BenchRun>& teach,
                           const std::vector<BenchRun>& missions);

/// End error of every run (one dot per seed, hollow = failure, a bar at the median) per
/// scenario and method, on a log axis; the 0.5 m success limit dashed.
void plot_end_errors(const std::vector<BenchRun>& runs, const std::vector<std::string>& scenarios,
                     const std::vector<std::string>& methods, const std::filesystem::path& file);

/// The world of `scenario` with its taught path and every method's repeat path (lowest seed).
void plot_paths(const std::vector<BenchRun>& runs, const std::string& scenario,
                const std::vector<std::string>& methods, const std::filesystem::path& file);

}  // namespace retrace::cli
#endif  // RETRACE_WITH_SIM
