// Cost of each truth-plant effect (common/physics.hpp) per fixed-step RK4 plant step, against
// the paper's physics measured in the same run (Arg 0). Report medians and ratios:
//   tether_bench_effects --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "common/field.hpp"
#include "common/physics.hpp"

namespace tether {
namespace {

// 0: none (the paper's), 1: corotating plasma, 2: tip mass, 3: both; 4: tilted centred dipole
// (IGRF-14), 5: tilted dipole with IGRF-14's eccentric offset (B_n from the vector field at every
// stage), 6: OML current (an OML profile solve at every stage).
Params rung(int64_t k) {
  Params p;
  if (k == 1 || k == 3) p.field.corotating_plasma = 1;
  if (k == 2 || k == 3) p.tether.tip_mass_kg = 1.0;
  if (k == 4 || k == 5) p.field.tilted_dipole = 1;
  if (k == 5) {
    const Vec3 d = igrf14_eccentric_offset_m();
    p.field.dipole_offset_x_m = d[0];
    p.field.dipole_offset_y_m = d[1];
    p.field.dipole_offset_z_m = d[2];
  }
  if (k == 6) p.field.oml = 1;
  return p;
}

void BM_Rk4StepEffect(benchmark::State& state) {
  const Physics ph(rung(state.range(0)));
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
BENCHMARK(BM_Rk4StepEffect)->ArgName("effect")->DenseRange(0, 6);

}  // namespace
}  // namespace tether

BENCHMARK_MAIN();
