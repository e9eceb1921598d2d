// End-to-end protection in the manner of AUTOSAR E2E Profile 1 (CRC-8 SAE J1850 + 4-bit counter).
//
// Layout of a protected frame of length n (2 <= n <= 8):
//   byte 0        CRC = crc8_sae_j1850( data_id & 0xFF, data_id >> 8, byte 1, ..., byte n-1 )
//                 (Profile 1 DATAID_BOTH: both bytes of the 16-bit data ID, low byte first)
//   bits 8..11    alive counter, 0..15, +1 (mod 16) on every frame the sender sends
//   bits 12..     payload (catalogue.hpp)
// CRC-8 SAE J1850: polynomial 0x1D, initial value 0xFF, final XOR 0xFF, no reflection.
// Check values: "123456789" -> 0x4B; 00 00 00 00 -> 0x59; F2 01 83 -> 0x37.
//
// Receiver check (pure function of the state and the receive event):
//   CRC mismatch                         -> WrongCrc        (state unchanged)
//   first frame / after timeout() or resync -> Initial      (counter taken)
//   delta = (counter - last) mod 16:
//     0                                  -> Repeated        (state unchanged), unless the
//                                           frame continues a candidate run (resync below)
//     1                                  -> Ok
//     2..max_delta_counter               -> OkSomeLost      (lost_frames = delta - 1)
//     > max_delta_counter                -> WrongSequence   (state unchanged: the reference
//                                           stays on the last accepted counter, so the sender's
//                                           next in-sequence frame is still Ok; see resync)
//   resync: an out-of-sequence frame does NOT resynchronise at once. It starts a candidate run;
//   each further frame whose counter is the candidate's + 1 extends the run (still
//   WrongSequence); the frame that makes the run resync_frames long (default 2: the
//   out-of-sequence frame and one consecutive frame) is taken as the new reference and reported
//   Initial. Any frame accepted against the old reference ends the run. So one injected or
//   replayed frame never disturbs a live sender, a replayed sequence interleaved with a live
//   sender is never accepted (unless its counters happen to fit within max_delta_counter, which
//   no 4-bit counter can tell), and a restarted sender is followed after resync_frames frames
//   (the last of them accepted), as a timeout would have.
//   timeout(): called by the caller when ITS deadline for this frame passed without an accepted
//   frame (its own time base; nothing here reads a clock) -> Timeout, and the next valid frame is
//   Initial.
// Differences from Profile 1: the counter wraps at 16 (Profile 1: at 15) and resynchronisation
// after WrongSequence takes resync_frames consecutive frames (Profile 1: MaxDeltaCounter grows).
// This is a check against accidents; against an attacker (the data IDs are public) see
// secoc.hpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace tether::can {

// CRC-8 SAE J1850 over `bytes`, continuing from `crc_in` (pass 0xFF and XOR 0xFF at the end,
// or use crc8_sae_j1850()).
uint8_t crc8_j1850_update(uint8_t crc_in, std::span<const uint8_t> bytes);
uint8_t crc8_sae_j1850(std::span<const uint8_t> bytes);

// The Profile-1-style CRC of a protected frame: data ID (low, high) then data[1..].
uint8_t e2e_crc(uint16_t data_id, std::span<const uint8_t> data);

enum class E2EStatus : uint8_t { Ok, OkSomeLost, Initial, Repeated, WrongSequence, WrongCrc, Timeout };
std::string_view to_string(E2EStatus s);

struct E2EConfig {
  uint16_t data_id = 0;
  uint8_t max_delta_counter = 3;  // largest accepted counter jump (1..15): up to 2 lost frames
};
inline constexpr uint8_t kDefaultMaxDeltaCounter = 3;
inline constexpr uint8_t kDefaultResyncFrames = 2;  // consecutive frames to follow a counter jump

// Sender side: the alive counter of one frame.
struct E2ESenderState {
  uint8_t counter = 0;  // value written into the next frame
};

// Writes counter (bits 8..11) and CRC (byte 0) into data (size >= 2) and advances the counter.
// Bits 12..15 of byte 1 and bytes 2.. must already hold the payload.
void e2e_protect(const E2EConfig& cfg, E2ESenderState& tx, std::span<uint8_t> data);

// Receiver side: state of the check of one frame.
struct E2EReceiverState {
  uint8_t max_delta_counter = kDefaultMaxDeltaCounter;  // what the typed codec passes in E2EConfig
  bool wait_for_first = true;
  uint8_t last_counter = 0;
  uint8_t lost_frames = 0;  // frames lost before the last OkSomeLost
  // Consecutive out-of-sequence frames needed to take a new reference (values < 2 act as 2).
  uint8_t resync_frames = kDefaultResyncFrames;
  uint8_t candidate_counter = 0;  // counter of the newest frame of the candidate run
  uint8_t candidate_run = 0;      // length of the candidate run, 0 = none

  // The caller's deadline for this frame passed: reports Timeout, next valid frame is Initial.
  E2EStatus timeout() {
    wait_for_first = true;
    candidate_run = 0;
    return E2EStatus::Timeout;
  }
};

// Checks CRC and counter of a received frame (size >= 2) and updates rx.
E2EStatus e2e_check(const E2EConfig& cfg, E2EReceiverState& rx, std::span<const uint8_t> data);

}  // namespace tether::can
