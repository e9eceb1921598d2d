// Cost of the thermal truth effects (common/thermal.hpp) per plant substep, as Plant::step does
// it (bank_input, truth_rk4_step, Thermal::bank_after), against the paper's substep (rk4_step,
// Arg 0) in the same run. Registered into tether_bench_effects (its main is effects_bench.cpp).
#include <benchmark/benchmark.h>

#include "common/thermal.hpp"

namespace tether {
namespace {

// 0: none (rk4_step), 1: tether temperature, 2: bank heat, 3: both.
Params thermal_rung(int64_t k) {
  Params p;
  if (k == 1 || k == 3) p.tether.thermal = 1;
  if (k == 2 || k == 3) p.actuator.bank_thermal = 1;
  return p;
}

void BM_PlantSubstepThermal(benchmark::State& state) {
  const Params p = thermal_rung(state.range(0));
  const Physics ph(p);
  const Thermal th(p);
  const ResistorInput u{false, 545.8};
  TruthState s{TetherState{deg_to_rad(-82.6), 0.0}, th.initial()};
  double t = 0.0;
  for (auto _ : state) {
    if (th.any_on()) {
      const BankInput b = bank_input(ph, th, t, s, u);
      s = truth_rk4_step(ph, th, t, s, b.applied, 1.0);
      if (th.bank_on()) s.th.bank_K = th.bank_after(s.th.bank_K, b.power_W, 1.0);
    } else {
      s.x = rk4_step(ph, t, s.x, u, 1.0);
    }
    t += 1.0;
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PlantSubstepThermal)->ArgName("thermal")->DenseRange(0, 3);

}  // namespace
}  // namespace tether
