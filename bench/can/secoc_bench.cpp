// Cost of SecOC authentication per protected frame (can/codec/secoc.hpp), in ns.
//   bench_can_secoc --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// Cmac/18B        one AES-128-CMAC tag over an 18-byte MAC input (data ID + 8 bytes + FV)
// Sign/Setpoint   Signer::sign: authenticator for one ResistorSetpoint (MAC input + CMAC)
// Verify/Setpoint Verifier::on_frame for the frame and its authenticator (hold, reconstruct the
//                 freshness, one CMAC, release): the receiver's cost per protected frame
// SignVerify      both sides: the added cost per protected frame on the rig
// Replay/Setpoint a replayed pair (MAC verified, then stale): the cost of rejecting a replay
#include <benchmark/benchmark.h>

#include <array>
#include <vector>

#include "can/codec/endpoint.hpp"
#include "can/codec/secoc.hpp"

namespace tether::can::secoc {
namespace {

const Key kKey{0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x0a, 0x0b, 0x0c, 0x0d, 0x0e, 0x0f};
KeySet keys() {
  KeySet ks;
  for (auto& k : ks.keys) k = kKey;
  return ks;
}
constexpr uint64_t kT0 = 1'781'000'000'000'000ull;

::can_frame setpoint() {
  Sender enc;
  ::can_frame f{};
  enc.encode(ResistorSetpoint{false, 545.38, 1234}, f);
  return f;
}

void BM_Cmac(benchmark::State& state) {
  Cmac mac(kKey);
  std::array<uint8_t, 18> m{};
  Tag t{};
  for (auto _ : state) {
    m[17] = static_cast<uint8_t>(m[17] + 1);
    mac.tag(m, t);
    benchmark::DoNotOptimize(t);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_Sign(benchmark::State& state) {
  Signer s(keys());
  const ::can_frame f = setpoint();
  ::can_frame a{};
  uint64_t t = kT0;
  for (auto _ : state) {
    s.sign(f, ++t, a);
    benchmark::DoNotOptimize(a);
  }
  state.SetItemsProcessed(state.iterations());
}

// Pre-signed pairs so that only the receiver is timed.
void BM_Verify(benchmark::State& state) {
  constexpr std::size_t kPairs = 4096;
  Signer s(keys());
  const ::can_frame f = setpoint();
  std::vector<::can_frame> auth(kPairs);
  for (std::size_t i = 0; i < kPairs; ++i) s.sign(f, kT0 + i, auth[i]);
  Verifier v(keys());
  std::size_t i = 0;
  uint64_t released = 0, round = 0;
  for (auto _ : state) {
    if (i == kPairs) {  // start the sequence again on a fresh receiver (untimed)
      state.PauseTiming();
      v = Verifier(keys());
      i = 0;
      ++round;
      state.ResumeTiming();
    }
    v.on_frame(f, kT0 + i);
    released += v.on_frame(auth[i], kT0 + i) != nullptr;
    ++i;
  }
  if (released != static_cast<uint64_t>(state.iterations())) state.SkipWithError("verifier rejected a genuine frame");
  benchmark::DoNotOptimize(round);
  state.SetItemsProcessed(state.iterations());
}

void BM_SignVerify(benchmark::State& state) {
  Signer s(keys());
  Verifier v(keys());
  const ::can_frame f = setpoint();
  ::can_frame a{};
  uint64_t t = kT0, released = 0;
  for (auto _ : state) {
    s.sign(f, ++t, a);
    v.on_frame(f, t);
    released += v.on_frame(a, t) != nullptr;
  }
  if (released != static_cast<uint64_t>(state.iterations())) state.SkipWithError("verifier rejected a genuine frame");
  state.SetItemsProcessed(state.iterations());
}

void BM_Replay(benchmark::State& state) {
  Signer s(keys());
  Verifier v(keys());
  const ::can_frame f = setpoint();
  ::can_frame a{};
  s.sign(f, kT0, a);
  v.on_frame(f, kT0);
  v.on_frame(a, kT0);
  for (auto _ : state) {
    v.on_frame(f, kT0);
    benchmark::DoNotOptimize(v.on_frame(a, kT0));
  }
  if (v.counters().count(Reject::StaleFreshness) != static_cast<uint64_t>(state.iterations())) state.SkipWithError("replay not stale");
  state.SetItemsProcessed(state.iterations());
}

BENCHMARK(BM_Cmac)->Name("Cmac/18B");
BENCHMARK(BM_Sign)->Name("Sign/Setpoint");
BENCHMARK(BM_Verify)->Name("Verify/Setpoint");
BENCHMARK(BM_SignVerify)->Name("SignVerify/Setpoint");
BENCHMARK(BM_Replay)->Name("Replay/Setpoint");

}  // namespace
}  // namespace tether::can::secoc

BENCHMARK_MAIN();
