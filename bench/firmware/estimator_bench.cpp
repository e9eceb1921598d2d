// Cost of the state estimator's step (firmware/estimator.hpp): ns per predict (1 s, one RK4
// substep with its Jacobian and covariance propagation), per update (2-component Kalman update)
// and per control cycle (test + fault monitor + update + predict), beside the RK4 plant step
// and the Eq. 13 law measured in the same run as baselines; a 10 s predict with one input and
// with a switch between two (Estimator::predict_switch, real time). The *TorqueScale variants:
// the same with estimator.torque_scale = 1 (the five-state filter with k_ed).
#include <benchmark/benchmark.h>

#include <cstdint>

#include "common/control.hpp"
#include "common/physics.hpp"
#include "firmware/estimator.hpp"
#include "firmware/fdi.hpp"

namespace tether::fw {
namespace {

Estimator make(const Physics& ph, bool torque_scale = false) {
  EstimatorParams e;
  e.torque_scale = torque_scale ? 1 : 0;
  return Estimator(ph, e, 0.0,
                   EstimatorState{deg_to_rad(-60.0), 3e-5, 0.0, ph.derived().res_i_ohm});
}

void BM_Rk4PlantStepBaseline(benchmark::State& state) {
  const Physics ph(Params{});
  const ResistorInput u{false, 300.0};
  TetherState x{deg_to_rad(-60.0), 3e-5};
  double t = 0.0;
  for (auto _ : state) {
    x = rk4_step(ph, t, x, u, 1.0);
    t += 1.0;
    benchmark::DoNotOptimize(x);
  }
}
BENCHMARK(BM_Rk4PlantStepBaseline);

void BM_EstimatorPredict(benchmark::State& state) {
  const Physics ph(Params{});
  Estimator est = make(ph);
  const ResistorInput u{false, 300.0};
  for (auto _ : state) {
    benchmark::DoNotOptimize(est.predict(1.0, u));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_EstimatorPredict);

// A 10 s cycle (the campaign's): one input held (lockstep), and the real-time interval whose
// input switched at an unknown instant (predict_switch: two halves plus the input noise).
void BM_EstimatorPredict10s(benchmark::State& state) {
  const Physics ph(Params{});
  Estimator est = make(ph);
  const ResistorInput u{false, 300.0};
  for (auto _ : state) {
    benchmark::DoNotOptimize(est.predict(10.0, u));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_EstimatorPredict10s);

void BM_EstimatorPredictSwitch10s(benchmark::State& state) {
  const Physics ph(Params{});
  Estimator est = make(ph);
  const ResistorInput a{false, 300.0}, b{false, 310.0};
  for (auto _ : state) {
    benchmark::DoNotOptimize(est.predict_switch(10.0, a, b));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_EstimatorPredictSwitch10s);

void BM_EstimatorUpdate(benchmark::State& state) {
  const Physics ph(Params{});
  Estimator est = make(ph);
  const Measurement z{deg_to_rad(-60.0), 3e-5};
  for (auto _ : state) {
    benchmark::DoNotOptimize(est.update(z));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_EstimatorUpdate);

// One control cycle of the estimator: innovation test, fault monitor, update, predict.
void run_cycle(benchmark::State& state, bool torque_scale) {
  const Physics ph(Params{});
  Estimator est = make(ph, torque_scale);
  FaultMonitor fdi{EstimatorParams{}};
  const ResistorInput u{false, 300.0};
  uint64_t used = 0;
  for (auto _ : state) {
    // The sample: the prediction itself plus a small offset (always consistent, always used).
    const EstimatorState s = est.state();
    const Measurement z{s.theta_rad + s.bias_rad + 1e-5, s.rate_rad_s + 1e-8};
    const FdiOutput o = fdi.step(est.test(z), est.sigma_theta_rad());
    if (o.use_sample) {
      benchmark::DoNotOptimize(est.update(z));
      ++used;
    }
    benchmark::DoNotOptimize(est.predict(1.0, u));
  }
  state.counters["used_fraction"] =
      static_cast<double>(used) / static_cast<double>(state.iterations());
}

void BM_EstimatorPredictUpdateCycle(benchmark::State& state) { run_cycle(state, false); }
BENCHMARK(BM_EstimatorPredictUpdateCycle);

void BM_EstimatorPredictTorqueScale(benchmark::State& state) {
  const Physics ph(Params{});
  Estimator est = make(ph, true);
  const ResistorInput u{false, 300.0};
  for (auto _ : state) {
    benchmark::DoNotOptimize(est.predict(1.0, u));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_EstimatorPredictTorqueScale);

void BM_EstimatorUpdateTorqueScale(benchmark::State& state) {
  const Physics ph(Params{});
  Estimator est = make(ph, true);
  const Measurement z{deg_to_rad(-60.0), 3e-5};
  for (auto _ : state) {
    benchmark::DoNotOptimize(est.update(z));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_EstimatorUpdateTorqueScale);

void BM_EstimatorPredictUpdateCycleTorqueScale(benchmark::State& state) { run_cycle(state, true); }
BENCHMARK(BM_EstimatorPredictUpdateCycleTorqueScale);

void BM_ControlLawBaseline(benchmark::State& state) {
  const Physics ph(Params{});
  const ControlGains g = ControlGains::from(1.0, 1.7e-4);
  TetherState x{deg_to_rad(-60.0), 1e-5};
  for (auto _ : state) {
    benchmark::DoNotOptimize(control_law(ph, 0.0, x, deg_to_rad(-14.08), g));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_ControlLawBaseline);

}  // namespace
}  // namespace tether::fw

BENCHMARK_MAIN();
