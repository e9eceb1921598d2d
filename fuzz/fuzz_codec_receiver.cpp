// libFuzzer target: the Receiver dispatcher over a stream of frames (input as in codec_fuzz.hpp).
// Oracles: every frame is counted exactly once; an accepted frame yields its message type and
// re-encodes to the same bits; a rejected one leaves the output empty. The accepted sensor parts
// also feed a SensorJoiner (assembler.hpp): every completed sample is either new or a
// re-publication (never of the sample delivered just before), a new one is pending until taken
// or superseded, a taken one is the newest.
// fuzz-link: tether_can_codec
#include <variant>

#include "can/codec/assembler.hpp"

#include "fuzz/codec_fuzz.hpp"

using namespace tether::can;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const bool reseal = data[0] & 1u;
  Receiver rx;
  SensorJoiner join;
  uint64_t frames = 0, news = 0, taken = 0;
  for (std::size_t off = 1; off + fuzz::kRecord <= size; off += fuzz::kRecord) {
    const ::can_frame f = fuzz::frame_from(data + off, reseal);
    AnyMessage m;
    const DecodeStatus st = rx.receive(f, m);
    ++frames;
    fuzz::require(static_cast<std::size_t>(st) < kDecodeStatusCount);
    fuzz::require(accepted(st) != std::holds_alternative<std::monostate>(m));
    std::visit(
        [&](const auto& msg) {
          if constexpr (!std::is_same_v<std::decay_t<decltype(msg)>, std::monostate>) fuzz::check_inverse(f, msg);
        },
        m);
    std::visit(
        [&](const auto& msg) {
          using M = std::decay_t<decltype(msg)>;
          if constexpr (std::is_same_v<M, SensorAngle> || std::is_same_v<M, SensorRate> ||
                        std::is_same_v<M, SensorTime>) {
            const bool had = join.delivered_any();
            const uint16_t before = join.newest().sample_counter;
            const SensorJoiner::Result r = join.add(msg);
            if (r == SensorJoiner::Result::New) fuzz::require(!had || msg.sample_counter != before);
            if (r == SensorJoiner::Result::New) {
              ++news;
              fuzz::require(join.pending() && join.newest().sample_counter == msg.sample_counter);
            }
            if (r == SensorJoiner::Result::Republished) fuzz::require(join.delivered_any());
          }
        },
        m);
    fuzz::require(join.counters().complete == news + join.counters().republished);
    fuzz::require(join.counters().superseded + taken + (join.pending() ? 1u : 0u) == news);
    if ((data[0] & 4u) && off % 2 == 0) {
      SensorState s;
      if (join.take(s)) {
        ++taken;
        fuzz::require(s.sample_counter == join.newest().sample_counter);
      }
      fuzz::require(!join.pending());
    }
    if ((data[0] & 2u) && off % 3 == 0) rx.timeout(static_cast<FrameId>(data[off] % kFrameCount));
  }
  fuzz::require(rx.counters().total() == frames);
  return 0;
}
