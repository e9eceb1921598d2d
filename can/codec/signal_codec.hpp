// Generic, table-driven signal packing: the only code that touches bit positions and scaling.
// Driven entirely by a FrameSpec (catalogue.hpp); the typed codec (messages.hpp) maps struct
// fields to signal values and calls these.
//
//   raw limits:  [ceil((min - offset) / factor), floor((max - offset) / factor)] intersected with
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
// floor/ceil for |v| < 2^62, tolerant of a relative 1e-9 representation error in v.
constexpr int64_t floor_tol(double v) {
  v += 1e-9 * (v < 0 ? -v : v) + 1e-12;
  const auto t = static_cast<int64_t>(v);
  return static_cast<double>(t) > v ? t - 1 : t;
}
constexpr int64_t ceil_tol(double v) {
  v -= 1e-9 * (v < 0 ? -v : v) + 1e-12;
  const auto t = static_cast<int64_t>(v);
  return static_cast<double>(t) < v ? t + 1 : t;
}
constexpr int64_t bits_min(const SignalSpec& s) {
  return s.kind == SignalKind::Signed ? -(int64_t{1} << (s.bit_length - 1)) : 0;
}
constexpr int64_t bits_max(const SignalSpec& s) {
  if (s.kind == SignalKind::Signed) return (int64_t{1} << (s.bit_length - 1)) - 1;
  return s.bit_length >= 63 ? INT64_MAX : (int64_t{1} << s.bit_length) - 1;
}
}  // namespace detail

// Raw limits: the steps that lie inside [min, max] (so a decoded value never leaves the range),
// intersected with what bit_length bits can hold.
constexpr int64_t raw_min(const SignalSpec& s) {
  const int64_t r = detail::ceil_tol((s.min - s.offset) / s.factor);
  return r < detail::bits_min(s) ? detail::bits_min(s) : r;
}
constexpr int64_t raw_max(const SignalSpec& s) {
  const int64_t r = detail::floor_tol((s.max - s.offset) / s.factor);
  return r > detail::bits_max(s) ? detail::bits_max(s) : r;
}

// Encode/decode limits of one signal, as to_raw/from_raw use them: the physical clamp range
// (Float32: min/max as binary32), the raw limits above and the bit mask. Computed once per
// catalogue signal at compile time (signal_limits(FrameId, i)); for any other SignalSpec
// signal_limits(s) computes them (the same arithmetic, so the results are bit for bit equal).
struct SignalLimits {
  double lo_x = 0.0, hi_x = 0.0;
  int64_t raw_lo = 0, raw_hi = 0;
  uint64_t mask = 0;
};
constexpr SignalLimits signal_limits(const SignalSpec& s) {
  SignalLimits l;
  const bool is_float = s.kind == SignalKind::Float32;
  l.lo_x = is_float ? static_cast<double>(static_cast<float>(s.min)) : s.min;
  l.hi_x = is_float ? static_cast<double>(static_cast<float>(s.max)) : s.max;
  if (!is_float) {
    l.raw_lo = raw_min(s);
    l.raw_hi = raw_max(s);
  }
  l.mask = s.bit_length >= 64 ? ~uint64_t{0} : ((uint64_t{1} << s.bit_length) - 1);
  return l;
}

namespace detail {
using FrameLimits = std::array<SignalLimits, kMaxSignals>;
constexpr std::array<FrameLimits, kFrameCount> make_catalogue_limits() {
  std::array<FrameLimits, kFrameCount> t{};
  for (std::size_t i = 0; i < kFrameCount; ++i)
    for (std::size_t j = 0; j < kCatalogue[i].signals.size(); ++j)
      t[i][j] = signal_limits(kCatalogue[i].signals[j]);
  return t;
}
inline constexpr std::array<FrameLimits, kFrameCount> kCatalogueLimits = make_catalogue_limits();
}  // namespace detail

// The limits of signal i of catalogue frame id (precomputed). Precondition: i < its signal count.
constexpr const SignalLimits& signal_limits(FrameId id, std::size_t i) {
  return detail::kCatalogueLimits[static_cast<std::size_t>(id)][i];
}

// Bits of the payload that carry something (E2E fields and every signal).
constexpr uint64_t used_bits(const FrameSpec& f) {
  uint64_t m = f.e2e ? 0xFFFull : 0;
  for (const auto& s : f.signals) m |= (s.bit_length >= 64 ? ~0ull : ((1ull << s.bit_length) - 1)) << s.start_bit;
  return m;
}

// Little-endian bit field access within 8 bytes (start_bit + bit_length <= 64).
uint64_t get_bits(std::span<const uint8_t, 8> data, unsigned start_bit, unsigned bit_length);
void set_bits(std::span<uint8_t, 8> data, unsigned start_bit, unsigned bit_length, uint64_t value);

// Physical value -> raw bit pattern (bit_length bits). `clamped` is set when x was out of range.
// Precondition: x is not NaN.
uint64_t to_raw(const SignalSpec& s, double x, bool& clamped);
// Raw bit pattern -> physical value; false when out of range.
bool from_raw(const SignalSpec& s, uint64_t raw_bits, double& x);
// The same with the limits given (l must be signal_limits(s), e.g. the catalogue's table).
uint64_t to_raw(const SignalSpec& s, const SignalLimits& l, double x, bool& clamped);
bool from_raw(const SignalSpec& s, const SignalLimits& l, uint64_t raw_bits, double& x);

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
