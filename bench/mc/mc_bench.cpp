// Monte Carlo throughput: one offline run of the Fig. 6 maneuver (25 h, 1 s period, the paper's
// law; the rig's Plant and Controller stepped in process, mc/run.hpp) against the baseline of a
// lone tether-sim maneuver integration (simulate_maneuver, as `tether-sim maneuver` runs it),
// and a campaign of dispersed runs on 1 and 2 threads (runs/s, wall time) for the parallel
// efficiency. scripts/bench-mc.sh runs it with repetitions and prints medians and ratios.
//
// What each includes, per 1-s control period of the 25-h run (90,000 periods):
//   BM_TetherSimManeuver             one RK4 step of the truth (common/physics.hpp rk4_step), the
//                                    law Eq. 13 (common/control.hpp control_law, model Physics) on
//                                    the TRUE state, the settle tracker. No sensor, no wire
//                                    rounding, no controller modes or checks, no estimator.
//   BM_McOfflineRun                  the rig's libraries: plant::Plant (sensor reading, actuator,
//                                    the same RK4 step), five values rounded as the frames carry
//                                    them (can/codec/wire_value.hpp), fw::Controller::step (fault
//                                    checks, mode machine, the estimator's predict and update and
//                                    the FDI -- estimator.enabled = 1, the default -- and Eq. 13
//                                    with the estimated Res_i), the settle tracker.
//   BM_McOfflineRunNoEstimator       the same with estimator.enabled = 0: the controller's law on
//                                    the sensed (rounded) sample, the like-for-like comparison
//                                    with the lone integration (which has no estimator).
#include <benchmark/benchmark.h>

#include <ctime>
#include <numeric>
#include <string>

#include "common/physics.hpp"
#include "common/simulate.hpp"
#include "mc/app.hpp"
#include "mc/campaign.hpp"
#include "mc/run.hpp"

namespace tether::mc {
namespace {

const std::string kFig6 = R"([campaign]
name = "bench-fig6"
runs = 10000
seed = 1
from_deg = -82.82
to_deg = -14.08
wn_rad_s = 1.7e-4
zeta = 1
hours = 25
[[dispersion]]
key = "tether.length_m"
dist = "truncated_normal"
rel_sigma = 0.02
rel_lo = -0.06
rel_hi = 0.06
[[dispersion]]
key = "tether.resistivity_ohm_m"
dist = "truncated_normal"
rel_sigma = 0.02
rel_lo = -0.06
rel_hi = 0.06
)";

Campaign campaign(const std::string& extra = "") {
  Campaign c;
  std::string err;
  if (!parse_campaign(kFig6 + extra, "bench", c, err)) std::abort();
  return c;
}

// Every truth-plant effect on main switched on (common/physics.hpp): corotating plasma, a tip
// mass, an elliptic orbit.
const std::string kAllTruthEffects = R"(
[params.field]
corotating_plasma = 1
[params.tether]
tip_mass_kg = 1.0
[params.orbit]
eccentricity = 0.01
)";

// Every truth-plant effect of the ladder at once (common/physics.hpp, common/thermal.hpp): the
// three above plus the tilted dipole with an offset, the OML current, the tether temperature and
// the resistor bank's heat.
const std::string kEveryTruthEffect = R"(
[params.field]
corotating_plasma = 1
tilted_dipole = 1
dipole_offset_x_m = 3.0e5
dipole_offset_y_m = -4.0e5
oml = 1
[params.tether]
tip_mass_kg = 1.0
thermal = 1
[params.orbit]
eccentricity = 0.01
[params.actuator]
bank_thermal = 1
)";

void BM_TetherSimManeuver(benchmark::State& state) {
  const Params p{};
  const Physics truth = truth_physics(p), model = model_physics(p);
  for (auto _ : state) {
    const ManeuverResult m =
        simulate_maneuver(truth, model, deg_to_rad(-82.82), deg_to_rad(-14.08),
                          ControlGains::from(1.0, 1.7e-4), 25 * 3600.0, 1.0, {});
    benchmark::DoNotOptimize(m);
  }
  state.counters["runs/s"] = benchmark::Counter(static_cast<double>(state.iterations()),
                                                benchmark::Counter::kIsRate);
}
BENCHMARK(BM_TetherSimManeuver)->Unit(benchmark::kMillisecond);

// Offline runs of campaign c, one draw after the other (runs/s counter).
void offline_runs(benchmark::State& state, const Campaign& c) {
  uint64_t i = 0;
  for (auto _ : state) {
    const RunResult r = run_offline(c, draw_run(c, i++));
    benchmark::DoNotOptimize(r);
  }
  state.counters["runs/s"] = benchmark::Counter(static_cast<double>(state.iterations()),
                                                benchmark::Counter::kIsRate);
}

void BM_McOfflineRun(benchmark::State& state) { offline_runs(state, campaign()); }
BENCHMARK(BM_McOfflineRun)->Unit(benchmark::kMillisecond);

const std::string kNoEstimator = R"(
[params.estimator]
enabled = 0
)";

void BM_McOfflineRunNoEstimator(benchmark::State& state) { offline_runs(state, campaign(kNoEstimator)); }
BENCHMARK(BM_McOfflineRunNoEstimator)->Unit(benchmark::kMillisecond);

void BM_McOfflineRunAllTruthEffects(benchmark::State& state) { offline_runs(state, campaign(kAllTruthEffects)); }
BENCHMARK(BM_McOfflineRunAllTruthEffects)->Unit(benchmark::kMillisecond);

void BM_McOfflineRunEveryTruthEffect(benchmark::State& state) { offline_runs(state, campaign(kEveryTruthEffect)); }
BENCHMARK(BM_McOfflineRunEveryTruthEffect)->Unit(benchmark::kMillisecond);

// CPU time of the whole process (every thread), s.
double process_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// A campaign of 40 dispersed runs on state.range(0) threads (wall time), through run_all (the
// thread pool, result slots, progress polling). cpu_ms/run: the process's CPU time (all threads)
// per run, the pool's overhead whatever the host's load (on an idle host wall-clock efficiency
// follows it; on a loaded one the wall-clock rates say more about the load).
void BM_McCampaign40(benchmark::State& state) {
  const Campaign c = campaign();
  std::vector<uint64_t> idx(40);
  std::iota(idx.begin(), idx.end(), uint64_t{0});
  double cpu_s = 0.0;
  for (auto _ : state) {
    const double t0 = process_cpu_s();
    const auto r = run_all(c, idx, static_cast<unsigned>(state.range(0)), true);
    cpu_s += process_cpu_s() - t0;
    benchmark::DoNotOptimize(r);
  }
  const auto runs = static_cast<double>(state.iterations() * 40);
  state.counters["runs/s"] = benchmark::Counter(runs, benchmark::Counter::kIsRate);
  state.counters["cpu_ms/run"] = benchmark::Counter(1e3 * cpu_s / runs);
}
BENCHMARK(BM_McCampaign40)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace tether::mc

BENCHMARK_MAIN();
