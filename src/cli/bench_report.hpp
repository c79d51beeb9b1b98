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
};

/// Per scenario and method: success rate, end error median and worst, path RMS, localisations
/// per metre driven, per-frame step time and its localisation share, contacts.
std::string suite_table(const std::vector<BenchRun>& runs,
                        const std::vector<std::string>& scenarios,
                        const std::vector<std::string>& methods);

/// End error of every run (one dot per seed, hollow = failure, a bar at the median) per
/// scenario and method, on a log axis; the 0.5 m success limit dashed.
void plot_end_errors(const std::vector<BenchRun>& runs, const std::vector<std::string>& scenarios,
                     const std::vector<std::string>& methods, const std::filesystem::path& file);

/// The world of `scenario` with its taught path and every method's repeat path (lowest seed).
void plot_paths(const std::vector<BenchRun>& runs, const std::string& scenario,
                const std::vector<std::string>& methods, const std::filesystem::path& file);

}  // namespace retrace::cli
#endif  // RETRACE_WITH_SIM
