// libFuzzer target: the Receiver dispatcher over a stream of frames (input as in codec_fuzz.hpp).
// Oracles: every frame is counted exactly once; an accepted frame yields its message type and
// re-encodes to the same bits; a rejected one leaves the output empty.
// fuzz-link: tether_can_codec
#include <variant>

#include "fuzz/codec_fuzz.hpp"

using namespace tether::can;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const bool reseal = data[0] & 1u;
  Receiver rx;
  uint64_t frames = 0;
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
    if ((data[0] & 2u) && off % 3 == 0) rx.timeout(static_cast<FrameId>(data[off] % kFrameCount));
  }
  fuzz::require(rx.counters().total() == frames);
  return 0;
}
