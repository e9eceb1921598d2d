// Shared harness of the codec decoder fuzzers.
//
// Input: byte 0 = mode (bit 0: reseal every frame with a valid E2E CRC, so the fuzzer gets past
// the CRC into the signal checks), then records of 11 bytes per frame:
//   id low byte, id high byte (bits 0-2 = id bits 8-10; bit 5 EFF, bit 6 RTR, bit 7 ERR flag),
//   len (any value 0..255: the decoder must check it), 8 data bytes.
// Oracles: the status is a valid enumerator; an accepted frame re-encodes (same alive counter) to
// EncodeStatus::Ok with identical signal and counter bits -- decode and encode are inverse.
#pragma once

#include <linux/can.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "can/codec/catalogue.hpp"
#include "can/codec/endpoint.hpp"
#include "can/codec/signal_codec.hpp"

namespace tether::can::fuzz {

inline constexpr std::size_t kRecord = 11;

inline ::can_frame frame_from(const uint8_t* r, bool reseal) {
  ::can_frame f{};
  f.can_id = static_cast<canid_t>(r[0] | ((r[1] & 0x07u) << 8));
  if (r[1] & 0x20u) f.can_id |= CAN_EFF_FLAG;
  if (r[1] & 0x40u) f.can_id |= CAN_RTR_FLAG;
  if (r[1] & 0x80u) f.can_id |= CAN_ERR_FLAG;
  f.len = r[2];
  std::memcpy(f.data, r + 3, 8);  // raw bytes into the byte array, as a bus delivers them
  const FrameSpec* spec = find_frame(f.can_id & CAN_SFF_MASK);
  if (reseal && spec != nullptr && f.len >= 2 && f.len <= 8)
    f.data[0] = e2e_crc(spec->data_id, std::span<const uint8_t>(f.data, f.len));
  return f;
}

inline uint64_t word(const ::can_frame& f) {
  uint64_t w = 0;
  for (int i = 0; i < 8; ++i) w |= uint64_t{f.data[i]} << (8 * i);
  return w;
}

inline void require(bool ok) {
  if (!ok) __builtin_trap();
}

template <class M> void check_inverse(const ::can_frame& in, const M& msg) {
  const FrameSpec* spec = find_frame(in.can_id & CAN_SFF_MASK);
  require(spec != nullptr);
  E2ESenderState tx{static_cast<uint8_t>(in.data[1] & 0x0Fu)};
  ::can_frame out{};
  require(encode(msg, tx, out) == EncodeStatus::Ok);
  require(out.can_id == in.can_id && out.len == in.len);
  const uint64_t payload_bits = used_bits(*spec) & ~uint64_t{0xFF};  // all but the CRC byte
  require(((word(out) ^ word(in)) & payload_bits) == 0);
}

template <class M> int fuzz_typed_decoder(const uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const bool reseal = data[0] & 1u;
  E2EReceiverState rx;
  for (std::size_t off = 1; off + kRecord <= size; off += kRecord) {
    const ::can_frame f = frame_from(data + off, reseal);
    M msg{};
    const DecodeStatus st = decode(f, rx, msg);
    require(static_cast<std::size_t>(st) < kDecodeStatusCount);
    if (accepted(st)) check_inverse(f, msg);
  }
  return 0;
}

}  // namespace tether::can::fuzz
