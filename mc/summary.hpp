// Per-run JSON lines, the campaign summary, pass criteria and JUnit.
//
// run_json: one object per run: index, seed, from_deg, the dispersed values by key, faults
//   ([{kind, t_s}]), settle_time_h, final_theta_deg, final_error_deg, min_res_u_ohm,
//   max_res_u_ohm, saturated_s, safe_s, ok, reason, from_rate_deg_s. run_from_json reads it back exactly
//   (doubles round-trip through nlohmann's shortest representation), so a merge of shards
//   summarizes the very numbers a single run would.
// summarize (runs sorted by index, each index once): campaign, campaign_digest, runs, ok,
//   ok_fraction and its 95 % Wilson score interval
//     p = k/n, z = 1.959964: (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n),
//   min/p50/p90/p99/max of each metric (nearest rank: the ceil(q n)-th smallest), the worst
//   runs (failed first, then by final error; at most 10) with seed and the commands that re-run
//   each alone offline and on the rig (null unless rig_capable: --rig refuses those; the rig
//   re-run passes the run's faults and initial rate to tether-plant, rig_plant_args),
//   and, when `complete` (every index of the campaign present), each criterion with
//   its value and pass, and pass = all passed. Nothing in it depends on wall time, threads or
//   shards.
#pragma once

#include <string>
#include <vector>

#include "common/json.hpp"
#include "mc/campaign.hpp"
#include "mc/run.hpp"

namespace tether::mc {

Json run_json(const Campaign& c, const RunResult& r);
bool run_from_json(const Campaign& c, const Json& j, RunResult& r, std::string& err);

double percentile_nearest_rank(std::vector<double> v, double q);  // q in (0, 1]; v non-empty
struct Interval {
  double lo, hi;
};
Interval wilson95(uint64_t ok, uint64_t n);

// false when the campaign needs what tether-plant cannot do: a [[fault]] value outside what
// the plant accepts (plant::fault_value_valid, e.g. a sensor stuck_at beyond pi rad), or an
// initial-rate distribution whose draws can leave --rate-deg-s's range
// (|rate| <= plant::Plant::kInitialRateMaxDegS = 1 deg/s): mean +- kNormalAbsMax sigma, the
// largest normal draw (mc/rng.hpp); `why` says which. --rig refuses it and the summary's
// rerun_rig is null. Faults and initial rates are passed to tether-plant (rig_plant_args).
bool rig_capable(const Campaign& c, std::string* why = nullptr);
std::string rerun_command(const Campaign& c, uint64_t index, bool rig);
// The tether-plant options that give a rig run the offline run's drawn faults (--fault, at
// their drawn times, with value and duration, in draw order: plant/fault_schedule.hpp) and
// initial rate (--rate-deg-s, when not 0); numbers in %.17g (round_trip_text: they parse back
// bit for bit).
std::vector<std::string> rig_plant_args(const RunSetup& s);

Json summarize(const Campaign& c, const std::vector<RunResult>& runs, bool complete);
// true when every criterion of the summary passed (or none was evaluated).
bool summary_passed(const Json& summary);
// JUnit XML: one testcase per criterion (failure with the value when it fails).
std::string junit_xml(const Campaign& c, const Json& summary);

}  // namespace tether::mc
