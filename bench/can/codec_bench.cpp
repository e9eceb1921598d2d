// Encode + decode cost per frame for every message type (typed codec with E2E).
//   bench_can_codec --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// BM_EncodeDecode: one encode and one decode (with E2E check) per iteration = ns per frame.
// BM_Encode / BM_Decode: each half alone (decode of a pre-encoded frame stream).
#include <benchmark/benchmark.h>

#include <array>
#include <numbers>

#include "can/codec/endpoint.hpp"

namespace tether::can {
namespace {

template <class M> M sample();
template <> ResistorSetpoint sample() { return {false, 545.38, 1234}; }
template <> SensorAngle sample() { return {1234, -14.08 * std::numbers::pi / 180}; }
template <> SensorRate sample() { return {1234, 1.2345e-5}; }
template <> SensorTime sample() { return {1234, 52000.125}; }
template <> SimStep sample() { return {52000, 1.0}; }
template <> OperatorCommand sample() { return {ControllerMode::Maneuver, -0.2457, 1.7e-4, 1.0}; }
template <> FaultInject sample() { return {true, 3, 0.001}; }
template <> ControllerStatus sample() { return {ControllerMode::Maneuver, -0.2457, SaturationCode::None, 7, 0}; }
template <> ControllerResistance sample() { return {7, 545.38, 545.38}; }
template <> ControllerLoop sample() { return {7, 0, 850}; }
template <> PlantElectrical sample() { return {7, -1.0512, 572.9, false, false, false, false}; }
template <> PlantActuator sample() { return {7, 545.38, 623.4}; }
template <> Heartbeat sample() { return {Node::Plant, NodeState::Operational, 3600}; }
template <> OperatorLaw sample() { return {LawCode::MinTime, -0.2457}; }
template <> ControllerEstimate sample() { return {EstimatorMode::Estimating, -0.2457, 0.0012, 0.0349, 43.6}; }

template <class M> void BM_EncodeDecode(benchmark::State& state) {
  const M msg = sample<M>();
  E2ESenderState tx;
  E2EReceiverState rx;
  ::can_frame f{};
  M out{};
  uint64_t bad = 0;
  for (auto _ : state) {
    encode(msg, tx, f);
    benchmark::DoNotOptimize(f);
    bad += accepted(decode(f, rx, out)) ? 0 : 1;
    benchmark::DoNotOptimize(out);
  }
  if (bad != 0) state.SkipWithError("decode rejected a frame");
  state.SetItemsProcessed(state.iterations());
}

template <class M> void BM_Encode(benchmark::State& state) {
  const M msg = sample<M>();
  E2ESenderState tx;
  ::can_frame f{};
  for (auto _ : state) {
    encode(msg, tx, f);
    benchmark::DoNotOptimize(f);
  }
  state.SetItemsProcessed(state.iterations());
}

template <class M> void BM_Decode(benchmark::State& state) {
  const M msg = sample<M>();
  E2ESenderState tx;
  std::array<::can_frame, 16> frames{};  // one full alive-counter cycle: every decode is Ok
  for (auto& f : frames) encode(msg, tx, f);
  E2EReceiverState rx;
  M out{};
  std::size_t i = 0;
  uint64_t bad = 0;
  for (auto _ : state) {
    bad += accepted(decode(frames[i], rx, out)) ? 0 : 1;
    i = (i + 1) & 15u;
    benchmark::DoNotOptimize(out);
  }
  if (bad != 0) state.SkipWithError("decode rejected a frame");
  state.SetItemsProcessed(state.iterations());
}

void BM_ReceiverDispatch(benchmark::State& state) {
  Sender tx;
  std::array<::can_frame, 16 * 4> frames{};
  for (std::size_t i = 0; i < 16; ++i) {
    tx.encode(sample<SensorAngle>(), frames[4 * i]);
    tx.encode(sample<SensorRate>(), frames[4 * i + 1]);
    tx.encode(sample<SensorTime>(), frames[4 * i + 2]);
    tx.encode(sample<ResistorSetpoint>(), frames[4 * i + 3]);
  }
  Receiver rx;
  AnyMessage m;
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(rx.receive(frames[i], m));
    i = (i + 1) % frames.size();
  }
  if (rx.counters().rejected_total() != 0) state.SkipWithError("receiver rejected a frame");
  state.SetItemsProcessed(state.iterations());
}

#define TETHER_BENCH_MSG(M)                        \
  BENCHMARK_TEMPLATE(BM_EncodeDecode, M)->Name("EncodeDecode/" #M); \
  BENCHMARK_TEMPLATE(BM_Encode, M)->Name("Encode/" #M);             \
  BENCHMARK_TEMPLATE(BM_Decode, M)->Name("Decode/" #M);
TETHER_BENCH_MSG(ResistorSetpoint)
TETHER_BENCH_MSG(SensorAngle)
TETHER_BENCH_MSG(SensorRate)
TETHER_BENCH_MSG(SensorTime)
TETHER_BENCH_MSG(SimStep)
TETHER_BENCH_MSG(OperatorCommand)
TETHER_BENCH_MSG(FaultInject)
TETHER_BENCH_MSG(ControllerStatus)
TETHER_BENCH_MSG(ControllerResistance)
TETHER_BENCH_MSG(ControllerLoop)
TETHER_BENCH_MSG(PlantElectrical)
TETHER_BENCH_MSG(PlantActuator)
TETHER_BENCH_MSG(Heartbeat)
TETHER_BENCH_MSG(OperatorLaw)
TETHER_BENCH_MSG(ControllerEstimate)
BENCHMARK(BM_ReceiverDispatch)->Name("ReceiverDispatch/Sensor3+Setpoint");

}  // namespace
}  // namespace tether::can

BENCHMARK_MAIN();
