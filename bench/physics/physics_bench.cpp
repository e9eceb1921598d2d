// Speed of the physics core. Goals: <= 100 ns per fixed-step RK4 plant step; the
// 400-day natural-damping run (BM_Natural400DaysFehlberg78, Runge-Kutta-Fehlberg 7(8)) >= 200x
// faster than SciPy's solve_ivp DOP853 at the same tolerance (scripts/bench-physics.sh runs both
// and computes that ratio in the same run; the Dormand-Prince 5(4) and Bulirsch-Stoer runs
// beside it).
#include <benchmark/benchmark.h>

#include <cmath>

#include "common/control.hpp"
#include "common/equilibria.hpp"
#include "common/physics.hpp"
#include "common/simulate.hpp"

namespace tether {
namespace {

void BM_Rk4PlantStep(benchmark::State& state) {
  const Physics ph(Params{});
  const ResistorInput u{false, 545.8};
  TetherState x{deg_to_rad(-82.6), 0.0};
  double t = 0.0;
  for (auto _ : state) {
    x = rk4_step(ph, t, x, u, 1.0);
    t += 1.0;
    benchmark::DoNotOptimize(x);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Rk4PlantStep);

void BM_Rk4PlantStepElliptic(benchmark::State& state) {
  Params p;
  p.orbit.eccentricity = 0.01;
  const Physics ph(p);
  const ResistorInput u{false, 545.8};
  TetherState x{deg_to_rad(-82.6), 0.0};
  double t = 0.0;
  for (auto _ : state) {
    x = rk4_step(ph, t, x, u, 1.0);
    t += 1.0;
    benchmark::DoNotOptimize(x);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Rk4PlantStepElliptic);

void BM_ControlLaw(benchmark::State& state) {
  const Physics ph(Params{});
  const ControlGains g = ControlGains::from(1.0, 1.7e-4);
  TetherState x{deg_to_rad(-60.0), 1e-5};
  for (auto _ : state) {
    benchmark::DoNotOptimize(control_law(ph, 0.0, x, deg_to_rad(-14.08), g));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_ControlLaw);

void BM_Equilibria(benchmark::State& state) {
  const Physics ph(Params{});
  for (auto _ : state) benchmark::DoNotOptimize(equilibria(ph, 545.8));
}
BENCHMARK(BM_Equilibria);

// Fig. 4: 400 days, rtol = atol = 1e-10 (arg: -log10 rtol). BM_Natural400Days is
// Dormand-Prince 5(4), the method SciPy's RK45 uses; BM_Natural400DaysBulirschStoer is the
// default integrator of simulate_natural; BM_Natural400DaysFehlberg78 (`tether-sim natural
// --integrator rkf78`) is the speed goal's run against SciPy's DOP853.
void natural_400_days(benchmark::State& state, NaturalMethod method) {
  const Physics ph(Params{});
  const double from = equilibria(ph, 101.2)[2].theta_rad;
  const double rtol = std::pow(10.0, -static_cast<double>(state.range(0)));
  NaturalResult r{};
  for (auto _ : state) {
    r = simulate_natural(ph, from, 545.8, 400 * 86400.0, rtol, {}, 86400.0, method);
    benchmark::DoNotOptimize(r);
  }
  state.counters["steps"] = static_cast<double>(r.steps);
  state.counters["last_above_5deg_days"] = r.last_above_5deg_s / 86400.0;
  state.counters["last_above_1deg_days"] = r.last_above_1deg_s / 86400.0;
  state.counters["max_theta_deg"] = rad_to_deg(r.max_theta_rad);
  state.counters["final_theta_deg"] = rad_to_deg(r.final_theta_rad);
}
void BM_Natural400Days(benchmark::State& state) { natural_400_days(state, NaturalMethod::Dopri5); }
BENCHMARK(BM_Natural400Days)->Arg(10)->Unit(benchmark::kMillisecond);
void BM_Natural400DaysBulirschStoer(benchmark::State& state) {
  natural_400_days(state, NaturalMethod::BulirschStoer);
}
BENCHMARK(BM_Natural400DaysBulirschStoer)->Arg(10)->Unit(benchmark::kMillisecond);
void BM_Natural400DaysFehlberg78(benchmark::State& state) {
  natural_400_days(state, NaturalMethod::Fehlberg78);
}
BENCHMARK(BM_Natural400DaysFehlberg78)->Arg(10)->Unit(benchmark::kMillisecond);

// Fig. 6: 25 h at the rig's 1 s step, Eq. 13 sampled and held every step.
void BM_Maneuver25Hours(benchmark::State& state) {
  const Physics ph(Params{});
  ManeuverResult m{};
  for (auto _ : state) {
    m = simulate_maneuver(ph, deg_to_rad(-82.82), deg_to_rad(-14.08),
                          ControlGains::from(1.0, 1.7e-4), 25 * 3600.0, 1.0, {});
    benchmark::DoNotOptimize(m);
  }
  state.counters["steps"] = static_cast<double>(m.steps);
  state.counters["settle_h"] = m.settle_time_s / 3600.0;
}
BENCHMARK(BM_Maneuver25Hours)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace tether

BENCHMARK_MAIN();
