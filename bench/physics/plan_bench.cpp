// Cost of one minimum-time plan (common/plan.hpp) for the paper's three maneuvers: the
// phase-plane brackets of the circular orbit (Arg 1) against the grid scan over the switch time
// that any other orbit uses (Arg 0: the same orbit with eccentricity 1e-12, measured in the same
// run; the plans agree to 1e-6 h). Report medians and ratios:
//   tether_bench_plan --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <memory>

#include "common/plan.hpp"

namespace tether {
namespace {

struct Case {
  double from_deg, to_deg;
};
constexpr Case kCases[] = {{-82.82, -14.08}, {-176.0, -100.0}, {-165.93, -14.08}};

void BM_PlanMinTime(benchmark::State& state) {
  Params p;
  if (state.range(0) == 0) p.orbit.eccentricity = 1e-12;
  const Physics ph(p);
  const Case c = kCases[state.range(1)];
  auto plan = std::make_unique<Plan>();
  for (auto _ : state) {
    *plan = plan_min_time(ph, 0.0, TetherState{deg_to_rad(c.from_deg), 0.0},
                          deg_to_rad(c.to_deg), 0.9);
    benchmark::DoNotOptimize(plan->duration_s);
  }
  if (!plan->ok) state.SkipWithError("no plan");
  state.counters["min_time_h"] = plan->duration_s / 3600.0;
}
BENCHMARK(BM_PlanMinTime)
    ->ArgNames({"phase_plane", "maneuver"})
    ->ArgsProduct({{0, 1}, {0, 1, 2}})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace tether

BENCHMARK_MAIN();
