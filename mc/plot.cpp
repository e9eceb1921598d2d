#include "mc/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>

#include "common/physics.hpp"
#include "common/round_trip.hpp"

namespace tether::mc {

std::vector<PlotRun> plot_selection(const std::vector<RunResult>& runs, size_t worst_n,
                                    size_t sample_n) {
  std::vector<PlotRun> sel;
  if (runs.empty()) return sel;
  auto add = [&](uint64_t index, const char* role) {
    for (const PlotRun& p : sel)
      if (p.index == index) return;
    sel.push_back({index, role});
  };
  std::vector<size_t> order(runs.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    if (runs[a].ok != runs[b].ok) return !runs[a].ok;
    return runs[a].final_error_deg > runs[b].final_error_deg;
  });
  for (size_t i = 0; i < order.size() && i < worst_n; ++i) add(runs[order[i]].index, "worst");
  std::vector<size_t> by_settle(runs.size());
  std::iota(by_settle.begin(), by_settle.end(), size_t{0});
  std::stable_sort(by_settle.begin(), by_settle.end(),
                   [&](size_t a, size_t b) { return runs[a].settle_time_h < runs[b].settle_time_h; });
  const auto n = static_cast<double>(runs.size());
  for (const auto& [q, role] : {std::pair{0.50, "p50"}, {0.90, "p90"}, {0.99, "p99"}, {1.0, "max"}}) {
    auto rank = static_cast<size_t>(std::ceil(q * n - 1e-9));
    rank = std::clamp<size_t>(rank, 1, runs.size());
    add(runs[by_settle[rank - 1]].index, role);
  }
  std::vector<uint64_t> idx;
  for (const RunResult& r : runs) idx.push_back(r.index);
  std::sort(idx.begin(), idx.end());
  const size_t k = std::min(sample_n, idx.size());
  for (size_t i = 0; i < k; ++i) add(idx[i * idx.size() / k], "sample");
  return sel;
}

double trace_every_s(const Campaign& c) {
  const double dt = c.nominal.controller.period_s;
  return std::max(dt, std::round(c.duration_s / 300.0 / dt) * dt);
}

bool trace_csv(const Campaign& c, const std::vector<PlotRun>& sel,
               const std::vector<RunResult>& recorded, std::string& csv, std::string& err) {
  std::map<uint64_t, const RunResult*> by_index;
  for (const RunResult& r : recorded) by_index[r.index] = &r;
  csv = "index,role,t_h,theta_deg\n";
  char b[96];
  for (const PlotRun& p : sel) {
    const auto it = by_index.find(p.index);
    if (it == by_index.end()) {
      err = "run " + std::to_string(p.index) + " is not in runs.jsonl";
      return false;
    }
    Trajectory tr;
    tr.every_s = trace_every_s(c);
    const RunResult r = run_offline(c, draw_run(c, p.index), &tr);
    if (r.final_theta_deg != it->second->final_theta_deg) {
      err = "run " + std::to_string(p.index) + " re-ran to a different final angle (" +
            round_trip_text(r.final_theta_deg) + " deg, recorded " + round_trip_text(it->second->final_theta_deg) +
            " deg): the campaign file or the programs changed since the run";
      return false;
    }
    for (size_t i = 0; i < tr.t_s.size(); ++i) {
      std::snprintf(b, sizeof b, ",%.6f,%.9g\n", tr.t_s[i] / 3600.0,
                    rad_to_deg(wrap_angle_rad(tr.theta_rad[i])));
      csv += std::to_string(p.index) + "," + p.role + b;
    }
  }
  return true;
}

}  // namespace tether::mc
