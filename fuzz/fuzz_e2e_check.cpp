// libFuzzer target: the E2E receiver check (e2e.hpp) on arbitrary byte strings and timeouts.
// Input: data_id (2 bytes), max_delta_counter (1 byte), then operations: a byte n; n == 0xFF is a
// timeout, otherwise the next (n % 9) bytes are one received frame.
// Oracles: WrongCrc exactly when the CRC byte mismatches (or fewer than 2 bytes); WrongCrc and
// Repeated leave the state unchanged; accepted results take the frame's counter; Repeated means
// delta 0, Ok delta 1, OkSomeLost 2..max, WrongSequence > max or a run continued at delta 0
// (reference unchanged); Initial
// when waiting, or when the frame completes a run of resync_frames consecutive out-of-sequence
// frames.
// fuzz-link: tether_can_codec
#include <cstddef>
#include <cstdint>

#include "can/codec/e2e.hpp"

using namespace tether::can;

static void require(bool ok) {
  if (!ok) __builtin_trap();
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  if (size < 3) return 0;
  E2EConfig cfg{static_cast<uint16_t>(data[0] | (data[1] << 8)), data[2]};
  E2EReceiverState rx;
  rx.max_delta_counter = cfg.max_delta_counter;
  std::size_t off = 3;
  while (off < size) {
    const uint8_t n = data[off++];
    if (n == 0xFF) {
      require(rx.timeout() == E2EStatus::Timeout && rx.wait_for_first);
      continue;
    }
    const std::size_t len = n % 9u;
    if (off + len > size) break;
    const std::span<const uint8_t> frame(data + off, len);
    off += len;
    const E2EReceiverState before = rx;
    const E2EStatus st = e2e_check(cfg, rx, frame);
    const bool crc_ok = len >= 2 && e2e_crc(cfg.data_id, frame) == frame[0];
    require((st == E2EStatus::WrongCrc) == !crc_ok);
    if (!crc_ok) {
      require(rx.wait_for_first == before.wait_for_first && rx.last_counter == before.last_counter);
      continue;
    }
    const uint8_t counter = frame[1] & 0x0Fu;
    const uint8_t delta = static_cast<uint8_t>((counter - before.last_counter) & 0x0Fu);
    switch (st) {
      case E2EStatus::Initial:
        require(before.wait_for_first ||
                ((delta == 0 || delta > cfg.max_delta_counter) && before.candidate_run + 1 >= rx.resync_frames &&
                 counter == ((before.candidate_counter + 1u) & 0x0Fu)));
        break;
      case E2EStatus::Repeated: require(!before.wait_for_first && delta == 0); break;
      case E2EStatus::Ok: require(!before.wait_for_first && delta == 1); break;
      case E2EStatus::OkSomeLost:
        require(!before.wait_for_first && delta >= 2 && delta <= cfg.max_delta_counter && rx.lost_frames == delta - 1);
        break;
      case E2EStatus::WrongSequence:
        require(!before.wait_for_first && (delta > cfg.max_delta_counter || delta == 0));
        break;
      case E2EStatus::WrongCrc:
      case E2EStatus::Timeout: require(false); break;
    }
    if (st == E2EStatus::Repeated || st == E2EStatus::WrongSequence) require(rx.last_counter == before.last_counter);
    else require(rx.last_counter == counter && !rx.wait_for_first);
  }
  return 0;
}
