// Plots of a campaign (tether-mc plot DIR): a settle-time histogram of every run and the theta2
// envelope over time of a sample of runs with the worst runs drawn. Trajectories are not kept
// by `run`; the plotted runs are re-run by index (deterministic: draw_run + run_offline), and
// each re-run must end on its recorded final angle bit for bit, else the plot fails.
//
// plot_selection: the worst runs (the summary's order: failed first, then by final error; at
// most worst_n), the runs at the p50/p90/p99/max of settle_time_h (nearest rank), and up to
// sample_n runs evenly spaced over the sorted indices for the envelope; each index once, the
// first role it gets ("worst", "p50", "p90", "p99", "max", "sample").
// trace_csv: header "index,role,t_h,theta_deg", one row per trajectory point (theta wrapped to
// (-180, 180]).
#pragma once

#include <string>
#include <vector>

#include "mc/campaign.hpp"
#include "mc/run.hpp"

namespace tether::mc {

struct PlotRun {
  uint64_t index = 0;
  std::string role;
};

std::vector<PlotRun> plot_selection(const std::vector<RunResult>& runs, size_t worst_n,
                                    size_t sample_n);

// Sampling interval of the plotted trajectories: about 300 points, whole control periods.
double trace_every_s(const Campaign& c);

// Re-runs `sel` and returns the CSV; false with err when a re-run differs from `recorded`
// (runs by index as loaded from runs.jsonl).
bool trace_csv(const Campaign& c, const std::vector<PlotRun>& sel,
               const std::vector<RunResult>& recorded, std::string& csv, std::string& err);

}  // namespace tether::mc
