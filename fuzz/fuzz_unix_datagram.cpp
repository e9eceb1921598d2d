// libFuzzer target: parse_unix_datagram (can/bus/unix_bus.hpp), the check every datagram received
// on the unix bus passes: single frame, batch and timed batch datagrams.
// Input: byte 0 bit 0 = the kernel's MSG_TRUNC flag, the rest is the datagram (at most the
// receiver's buffer, kUnixBusMaxDatagramBytes + 16). Oracles: a rejected datagram delivers nothing
// and counts one malformed; every delivered frame is valid (can_dlc <= 8, batch entries with zero
// reserved bytes, timed entries with time > 0, others with time 0); delivered + malformed entries
// never exceed the header's count; a datagram whose every entry was valid packs back (pack_unix_batch
// / pack_unix_timed_batch) to the same bytes; the one-argument callback sees the same frames.
// fuzz-link: tether_can_bus
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "can/bus/unix_bus.hpp"

namespace {

using namespace tether::can;

void check(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const bool truncated = (data[0] & 1) != 0;
  const std::size_t bytes = std::min(size - 1, kUnixBusMaxDatagramBytes + 16);
  const unsigned char* dg = data + 1;

  TimedFrame got[kUnixBusMaxFramesPerDatagram];
  std::size_t n = 0;
  bool overflow = false;
  const UnixDatagramCheck c = parse_unix_datagram(dg, bytes, truncated, [&](const ::can_frame& f, int64_t t) {
    if (n == kUnixBusMaxFramesPerDatagram) {
      overflow = true;
      return;
    }
    got[n++] = TimedFrame{t, f};
  });
  check(!overflow);
  check(c.frames == n);
  if (!c.datagram_ok) {
    check(n == 0 && c.malformed == 1);
    return 0;
  }
  check(!truncated);
  uint32_t magic = 0;
  uint16_t count = 1;
  if (bytes != kUnixBusFrameBytes) {
    std::memcpy(&magic, dg, 4);
    std::memcpy(&count, dg + 4, 2);
    check(magic == kUnixBusBatchMagic || magic == kUnixBusTimedBatchMagic);
  }
  check(c.frames + c.malformed == count);
  for (std::size_t i = 0; i < n; ++i) {
    check(got[i].frame.can_dlc <= CAN_MAX_DLEN);
    if (magic == kUnixBusTimedBatchMagic) {
      check(got[i].time_ns > 0);
    } else {
      check(got[i].time_ns == 0);
    }
    if (magic != 0) check(got[i].frame.__pad == 0 && got[i].frame.__res0 == 0);
  }
  std::size_t n1 = 0;
  parse_unix_datagram(dg, bytes, truncated, [&](const ::can_frame&) { ++n1; });
  check(n1 == n);
  if (c.malformed == 0 && magic != 0) {
    alignas(int64_t) unsigned char again[kUnixBusMaxDatagramBytes];
    std::size_t len = 0;
    if (magic == kUnixBusTimedBatchMagic) {
      len = pack_unix_timed_batch(std::span<const TimedFrame>(got, n), again);
    } else {
      ::can_frame frames[kUnixBusMaxFramesPerDatagram];
      for (std::size_t i = 0; i < n; ++i) frames[i] = got[i].frame;
      len = pack_unix_batch(std::span<const ::can_frame>(frames, n), again);
    }
    check(len == bytes && std::memcmp(again, dg, len) == 0);
  }
  return 0;
}
