// Generic, table-driven signal packing: the only code that touches bit positions and scaling.
// Driven entirely by a FrameSpec (catalogue.hpp); the typed codec (messages.hpp) maps struct
// fields to signal values and calls these.
//
//   raw limits:  [round((min - offset) / factor), round((max - offset) / factor)] intersected with
//                what bit_length bits can hold (two's complement for Signed)
//   encode:      NaN -> refused; x clamped to [min, max] (reported); raw = round((x - offset) / factor),
//                kept within the raw limits; Float32: IEEE-754 binary32 bit pattern
//   decode:      raw outside the raw limits (Float32: NaN, inf, outside [min, max]) -> OutOfRange;
//                x = raw * factor + offset
#pragma once

#include <linux/can.h>

#include <array>
#include <cstdint>
#include <span>

#include "can/codec/catalogue.hpp"
#include "can/codec/e2e.hpp"
#include "can/codec/messages.hpp"

namespace tether::can {

using SignalValues = std::array<double, kMaxSignals>;

namespace detail {
constexpr int64_t round_to_int(double v) { return static_cast<int64_t>(v >= 0 ? v + 0.5 : v - 0.5); }
constexpr int64_t bits_min(const SignalSpec& s) {
  return s.kind == SignalKind::Signed ? -(int64_t{1} << (s.bit_length - 1)) : 0;
}
constexpr int64_t bits_max(const SignalSpec& s) {
  if (s.kind == SignalKind::Signed) return (int64_t{1} << (s.bit_length - 1)) - 1;
  return s.bit_length >= 63 ? INT64_MAX : (int64_t{1} << s.bit_length) - 1;
}
}  // namespace detail

constexpr int64_t raw_min(const SignalSpec& s) {
  const int64_t r = detail::round_to_int((s.min - s.offset) / s.factor);
  return r < detail::bits_min(s) ? detail::bits_min(s) : r;
}
constexpr int64_t raw_max(const SignalSpec& s) {
  const int64_t r = detail::round_to_int((s.max - s.offset) / s.factor);
  return r > detail::bits_max(s) ? detail::bits_max(s) : r;
}

// Little-endian bit field access within 8 bytes (start_bit + bit_length <= 64).
uint64_t get_bits(std::span<const uint8_t, 8> data, unsigned start_bit, unsigned bit_length);
void set_bits(std::span<uint8_t, 8> data, unsigned start_bit, unsigned bit_length, uint64_t value);

// Physical value -> raw bit pattern (bit_length bits). `clamped` is set when x was out of range.
// Precondition: x is not NaN.
uint64_t to_raw(const SignalSpec& s, double x, bool& clamped);
// Raw bit pattern -> physical value; false when out of range.
bool from_raw(const SignalSpec& s, uint64_t raw_bits, double& x);

// Whole frame: values[i] belongs to f.signals[i]. Writes id, len, payload, E2E.
EncodeStatus pack_frame(const FrameSpec& f, std::span<const double> values, E2ESenderState& tx,
                        ::can_frame& out);
// Whole frame with every check (see messages.hpp). values written only when accepted.
DecodeStatus unpack_frame(const FrameSpec& f, const ::can_frame& in, E2EReceiverState& rx,
                          std::span<double> values);

DecodeStatus from_e2e(E2EStatus s);

}  // namespace tether::can

namespace tether::can {
// Number of f.signals that the typed encoder of frame `id` leaves unwritten (0 when every
// catalogue signal is mapped to a struct field). Tested for every frame.
std::size_t unmapped_signal_count(FrameId id);
}  // namespace tether::can
