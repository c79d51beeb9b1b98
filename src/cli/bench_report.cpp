#ifdef RETRACE_WITH_SIM
#include "cli/bench_report.hpp"

#include "retrace/common/binary_io.hpp"
#include "retrace/common/config.hpp"
#include "retrace/common/log.hpp"
#include "retrace/common/stats.hpp"
#include "retrace/viz/canvas.hpp"
#include "sim/recorder.hpp"
#include "sim/scenario.hpp"

#include <fmt/ranges.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

namespace retrace::cli {
namespace {

double worst(const std::vector<double>& v) {
  return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
}

std::vector<const BenchRun*> runs_of(const std::vector<BenchRun>& runs, const std::string& scenario,
                                     const std::string& method) {
  std::vector<const BenchRun*> out;
  for (const auto& r : runs)
    if (r.scenario == scenario && r.method == method) out.push_back(&r);
  return out;
}

/// Localisations per metre driven in the repeat (0 when it did not move).
double localisations_per_metre(const nlohmann::json& j) {
  const double d = j.value("repeat_distance_m", 0.0);
  return d > 0 ? j.value("localizations", 0) / d : 0.0;
}

/// How a failed run ended: its status, with the distance when it arrived too far off.
std::string failure_description(const nlohmann::json& j) {
  const std::string status = j.value("status", std::string("error"));
  return status == "arrived" ? fmt::format("arrived {:.2f} m", j.value("endpoint_error_m", 0.0))
                             : status;
}

/// A colour per method, the same in every plot.
cv::Scalar method_colour(size_t index) {
  static const cv::Scalar palette[] = {{200, 80, 0},  {0, 0, 210},   {0, 150, 0}, {200, 0, 200},
                                       {0, 140, 255}, {120, 120, 0}, {80, 80, 80}};
  return palette[index % std::size(palette)];
}

std::string percent(size_t n, size_t of) {
  return of ? fmt::format("{}/{} ({:.0f} %)", n, of, 100.0 * n / of) : "0/0";
}

std::string end_errors(const std::vector<double>& err) {
  return fmt::format("end error median {:.3f} m, worst {:.3f} m", stats::median(err, 0),
                     worst(err));
}

}  // namespace

MissionResult::MissionResult(const nlohmann::json& j)
    : status(j.value("status", std::string("error"))),
      message(j.value("message", std::string())),
      end_error(j.value("endpoint_error_m", -1.0)),
      driven(j.value("repeat_distance_m", 0.0)),
      contacts(j.contains("contacts") && j["contacts"].is_array() ? j["contacts"].size() : 0) {
  const auto m = j.value("mission", nlohmann::json());
  if (!m.is_object()) return;
  from = m.value("from", std::string()), to = m.value("to", std::string());
  fix_after = m.value("located_after_s", -1.0), fix_error = m.value("located_error_m", -1.0);
}

std::string missions_table(const std::vector<BenchRun>& teach,
                           const std::vector<BenchRun>& missions) {
  size_t taught = 0;
  for (const auto& t : teach) taught += std::filesystem::exists(t.dir / "map.rmap");
  struct Tally {
    size_t runs = 0, reachable = 0, arrived = 0, refused = 0, located_10s = 0, lost = 0,
           contacts = 0, wrong = 0;
    double refused_moved = 0, lost_moved = 0;
    std::vector<double> err;
  };
  std::map<std::string, Tally> by;
  std::ostringstream rows;
  rows
      << "| network | seed | kind | from | to | status | end error (m) | fix after (s) | fix error "
         "(m) | driven (m) | contacts |\n"
      << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& r : missions) {
    const MissionResult m(r.report);
    Tally& t = by[r.kind];
    ++t.runs;
    t.contacts += m.contacts;
    t.wrong += m.wrong_fix();
    if (m.status == "refused") {
      ++t.refused;
      t.refused_moved = std::max(t.refused_moved, m.driven);
    } else {
      ++t.reachable;
    }
    t.arrived += m.arrived_within(0.10);
    if (m.status == "arrived") t.err.push_back(m.end_error);
    t.located_10s += m.fix_after >= 0 && m.fix_after <= 10;
    if (m.status == "lost") ++t.lost;
    if (r.kind == "off-map") t.lost_moved = std::max(t.lost_moved, m.driven);
    rows << fmt::format(
        "| {} | {} | {} | {} | {} | {} | {:.3f} | {:.1f} | {:.2f} | {:.2f} | {} |\n", r.scenario,
        r.seed, r.kind, m.from, m.to, m.status, m.end_error, m.fix_after, m.fix_error, m.driven,
        m.contacts);
  }
  std::string md = fmt::format("{} of {} networks taught.\n\n", taught, teach.size());
  md += "| missions | runs | result | target |\n| --- | --- | --- | --- |\n";
  if (by.count("pair")) {
    const Tally& t = by["pair"];
    md += fmt::format(
        "| place to place | {} | {} reachable: arrived within 0.10 m {} ({}), {} contacts; {} "
        "refused before moving (moved at most {:.3f} m) | >= 95 % arrive, 0 contacts; refused "
        "ones unmoved |\n",
        t.runs, t.reachable, percent(t.arrived, t.reachable), end_errors(t.err), t.contacts,
        t.refused, t.refused_moved);
  }
  if (by.count("along")) {
    const Tally& t = by["along"];
    md += fmt::format(
        "| starts along the routes | {} | localised within 10 s {}, arrived within 0.10 m {} ({}), "
        "{} contacts | >= 95 % localise and arrive, 0 contacts |\n",
        t.runs, percent(t.located_10s, t.runs), percent(t.arrived, t.runs), end_errors(t.err),
        t.contacts);
  }
  if (by.count("off-map")) {
    const Tally& t = by["off-map"];
    md += fmt::format(
        "| starts off the routes | {} | ended `lost` {}, drove at most {:.3f} m, {} contacts | all "
        "`lost`, none driving more than 0.2 m |\n",
        t.runs, percent(t.lost, t.runs), t.lost_moved, t.contacts);
  }
  size_t wrong = 0;
  for (const auto& [kind, t] : by) wrong += t.wrong;
  md += fmt::format("| trusted fixes more than 0.5 m from the truth | {} | {} | 0 |\n\n",
                    missions.size(), wrong);
  return md + rows.str();
}

std::string suite_table(const std::vector<BenchRun>& runs,
                        const std::vector<std::string>& scenarios,
                        const std::vector<std::string>& methods) {
  std::ostringstream table;
  table << "| scenario | method | seeds | success | end error median (m) | worst (m) "
           "| path RMS median (m) | localisations / m | step median (ms) | localise median (ms) "
           "| contacts | how the failures ended |\n"
        << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& name : scenarios)
    for (const auto& method : methods) {
      std::vector<double> err, rms, per_m, step, loc;
      std::vector<std::string> failures;
      int ok = 0;
      size_t contacts = 0;
      const auto mine = runs_of(runs, name, method);
      for (const BenchRun* r : mine) {
        const auto& j = r->report;
        ok += j.value("success", false);
        err.push_back(j.value("endpoint_error_m", 0.0));
        rms.push_back(j.value("path_rms_m", 0.0));
        per_m.push_back(localisations_per_metre(j));
        step.push_back(j.value("step_ms_median", 0.0));
        if (j.contains("step_breakdown_ms_median"))
          loc.push_back(j["step_breakdown_ms_median"].value("localize", 0.0));
        if (j.contains("contacts")) contacts += j["contacts"].size();
        if (!j.value("success", false)) failures.push_back(failure_description(j));
      }
      // Each way of failing once, in seed order ("arrived" ones keep their distance).
      std::vector<std::string> ways;
      for (const auto& f : failures)
        if (std::find(ways.begin(), ways.end(), f) == ways.end()) ways.push_back(f);
      table << fmt::format(
          "| {} | {} | {} | {}/{} | {:.3f} | {:.3f} | {:.3f} | {:.1f} | {:.1f} | {:.2f} | {} | {} "
          "|\n",
          name, method, mine.size(), ok, mine.size(), stats::median(err, 0), worst(err),
          stats::median(rms, 0), stats::median(per_m, 0), stats::median(step, 0),
          stats::median(loc, 0), contacts, fmt::join(ways, ", "));
    }
  return table.str();
}

void plot_end_errors(const std::vector<BenchRun>& runs, const std::vector<std::string>& scenarios,
                     const std::vector<std::string>& methods, const std::filesystem::path& file) {
  // Log axis from 1 cm to 100 m: successes sit near 0.1 m, failures metres away.
  const int left = 70, top = 40, plot_h = 420,
            col_w = std::max(120, 40 * static_cast<int>(methods.size()));
  const int legend_w = 240, w = left + col_w * static_cast<int>(scenarios.size()) + legend_w;
  cv::Mat img(top + plot_h + 90, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const double lo = -2, hi = 2;  // log10 metres
  const auto y_of = [&](double m) {
    const double l = std::clamp(std::log10(std::max(m, 1e-3)), lo, hi);
    return top + static_cast<int>(plot_h * (hi - l) / (hi - lo));
  };
  const auto text = [&](const std::string& s, cv::Point p, double scale = 0.45) {
    cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  };
  const int right = left + col_w * static_cast<int>(scenarios.size());
  for (const double m : {0.01, 0.1, 1.0, 10.0, 100.0}) {
    cv::line(img, {left, y_of(m)}, {right, y_of(m)}, cv::Scalar(228, 228, 228), 1);
    text(fmt::format("{:g} m", m), {5, y_of(m) + 4});
  }
  for (int x = left; x < right; x += 12)  // the success limit
    cv::line(img, {x, y_of(0.5)}, {std::min(x + 6, right), y_of(0.5)}, cv::Scalar(0, 0, 160), 1);
  cv::rectangle(img, {left, top}, {right, top + plot_h}, cv::Scalar(0, 0, 0), 1);
  for (size_t si = 0; si < scenarios.size(); ++si) {
    const int x0 = left + col_w * static_cast<int>(si);
    text(scenarios[si], {x0 + 5, top + plot_h + 20 + 16 * static_cast<int>(si % 2)});
    for (size_t mi = 0; mi < methods.size(); ++mi) {
      const int x = x0 + col_w * static_cast<int>(mi + 1) / static_cast<int>(methods.size() + 1);
      std::vector<double> err;
      for (const BenchRun* r : runs_of(runs, scenarios[si], methods[mi])) {
        const double e = r->report.value("endpoint_error_m", 0.0);
        err.push_back(e);
        cv::circle(img, {x, y_of(e)}, 4, method_colour(mi),
                   r->report.value("success", false) ? cv::FILLED : 1, cv::LINE_AA);
      }
      if (!err.empty())
        cv::line(img, {x - 10, y_of(stats::median(err, 0))}, {x + 10, y_of(stats::median(err, 0))},
                 method_colour(mi), 2);
    }
  }
  for (size_t mi = 0; mi < methods.size(); ++mi) {
    const cv::Point p(right + 15, top + 10 + 20 * static_cast<int>(mi));
    cv::circle(img, p, 5, method_colour(mi), cv::FILLED, cv::LINE_AA);
    text(methods[mi], p + cv::Point(12, 5));
  }
  text("end error per run (filled: success, hollow: failure, bar: median; dashed: 0.5 m)",
       {left, 25});
  std::vector<uint8_t> png;
  if (!cv::imencode(".png", img, png)) throw InputError("cannot encode plot " + file.string());
  atomic_write(file, png);
}

namespace {

/// The `phase` rows (teach or repeat) of a run's path.csv; empty when it has none.
std::vector<Vec2> read_path(const std::filesystem::path& file, const std::string& phase) {
  std::vector<Vec2> out;
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string ph, x, y;
    if (!std::getline(row, ph, ',') || ph != phase || !std::getline(row, x, ',') ||
        !std::getline(row, y))
      continue;
    try {
      out.emplace_back(std::stod(x), std::stod(y));
    } catch (const std::exception&) {
      return {};  // a damaged file draws nothing rather than a wrong path
    }
  }
  return out;
}

}  // namespace

void plot_paths(const std::vector<BenchRun>& runs, const std::string& scenario,
                const std::vector<std::string>& methods, const std::filesystem::path& file) {
  const sim::Scenario s = sim::load_scenario(scenario);
  std::vector<std::pair<size_t, std::vector<Vec2>>> repeats;
  std::vector<Vec2> taught;
  for (size_t mi = 0; mi < methods.size(); ++mi) {
    const auto mine = runs_of(runs, scenario, methods[mi]);
    if (mine.empty()) continue;
    const BenchRun* first =
        *std::min_element(mine.begin(), mine.end(),
                          [](const BenchRun* a, const BenchRun* b) { return a->seed < b->seed; });
    auto path = read_path(first->dir / "path.csv", "repeat");
    if (taught.empty()) taught = read_path(first->dir / "path.csv", "teach");
    if (!path.empty()) repeats.emplace_back(mi, std::move(path));
  }
  auto pts = sim::world_outline_points(s);
  for (const auto& [mi, p] : repeats) pts.insert(pts.end(), p.begin(), p.end());
  const auto [lo, hi] = TopDownCanvas::bounds(pts, 0.5);
  TopDownCanvas c(lo, hi, 40);
  c.grid_and_scale_bar();
  sim::draw_world(c, s, true);
  c.polyline(taught, cv::Scalar(160, 160, 160), 5);
  c.legend("taught path", cv::Scalar(160, 160, 160));
  for (const auto& [mi, p] : repeats) {
    c.polyline(p, method_colour(mi), 2);
    c.dot(p.back(), method_colour(mi), 5);
    c.legend(methods[mi] + " repeat", method_colour(mi));
  }
  c.title(scenario + ": repeat paths of every method (lowest seed); dot = where it stopped");
  c.save(file);
}

}  // namespace retrace::cli
#endif  // RETRACE_WITH_SIM
