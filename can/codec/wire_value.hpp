// The value a receiver decodes for a physical value sent in one catalogue signal, without the
// frame: what an in-process run that skips the bus (tether-mc's offline runs, mc/run.hpp) must
// feed the controller so that it sees exactly what the rig's frames carry.
//
// wire_value<Id, I>(x) for signal I of catalogue frame Id is, bit for bit, the codec's encode
// then decode through the one frame table (signal_codec.hpp):
//     bool clamped; double v; from_raw(s, l, to_raw(s, l, x, clamped), v); return v;
// with s = frame_spec(Id).signals[I], l = signal_limits(Id, I), for every x that is not NaN.
// The signal's factor, offset and limits are compile-time constants taken from kCatalogue and
// kCatalogueLimits, and the rounding is inline instead of the out-of-line to_raw/from_raw and
// libm's llround:
//   x clamped to [l.lo_x, l.hi_x];
//   Float32 signals: double(float(x)) (from_raw's range check always passes: float(x) of a
//     clamped x stays within the binary32 limits, rounding being monotone);
//   integer signals: v = (x - offset) / factor; r = llround(v), i.e. round half away from zero,
//     formed exactly as t = trunc(v) (an int64 conversion; |v| < 2^62 for every catalogue
//     signal, checked at compile time) plus sign(v) when |v - t| >= 0.5 (v - t is exact: the
//     fraction of a double is representable), with v taken as (x - offset) * (1 / factor)
//     except within 8 u |v| of a half-integer, where the division decides (round_quotient
//     below: the same integer); r clamped to [l.raw_lo, l.raw_hi];
//     result = double(r) * factor + offset (from_raw's expression).
//   The bit mask of to_raw and the sign extension of from_raw are the identity on
//   [raw_lo, raw_hi] (those limits fit the signal's bits), and from_raw's range check passes
//   there, so neither is needed.
// NaN (which the codec refuses to encode, pack_frame: NotANumber) gives NaN.
// Tested against to_raw/from_raw over every integer signal of the catalogue (the limits, their
// neighbours, the half-step points and their neighbours, random values over and beyond the range).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "can/codec/catalogue.hpp"
#include "can/codec/signal_codec.hpp"

namespace tether::can {

namespace detail {
// llround(v) for |v| < 2^63 without libm: trunc, then half away from zero (exact). Without
// branches: the fraction is as likely above a half as below, so a branch would be mispredicted
// every other value.
[[gnu::always_inline]] inline int64_t round_half_away(double v) {
  const auto t = static_cast<int64_t>(v);
  const double f = v - static_cast<double>(t);
  return t + static_cast<int64_t>(f >= 0.5) - static_cast<int64_t>(f <= -0.5);
}
// llround(xo / factor) (xo / factor correctly rounded, as the codec divides), with a product by
// the reciprocal instead of the division (a third of its latency). q = xo * RN(1 / factor) is
// within 3.01 u |q| of the quotient v (u = 2^-53: two roundings in q, one in v), so round half
// away from zero gives the same integer for q and v unless a half-integer lies within that
// distance of q (integer points do not matter: just below n rounds to n like just above). Where
// q is within 8 u |q| of a half-integer the division is done (about 1 value in 10^7 at the
// catalogue's scales).
// inv_factor must be 1.0 / factor (both compile-time constants in wire_value, folded after
// inlining).
[[gnu::always_inline]] inline int64_t round_quotient(double xo, double factor, double inv_factor) {
  constexpr double kGuard = 8.0 * 0x1p-53;
  const double q = xo * inv_factor;
  const auto t = static_cast<int64_t>(q);
  const double f = q - static_cast<double>(t);  // exact
  if (std::abs(std::abs(f) - 0.5) <= kGuard * std::abs(q)) [[unlikely]] {
    return round_half_away(xo / factor);
  }
  return t + static_cast<int64_t>(f >= 0.5) - static_cast<int64_t>(f <= -0.5);
}
constexpr double abs_max_raw(const SignalSpec& s, const SignalLimits& l) {
  const double a = (l.lo_x - s.offset) / s.factor;
  const double b = (l.hi_x - s.offset) / s.factor;
  return (a < 0 ? -a : a) > (b < 0 ? -b : b) ? (a < 0 ? -a : a) : (b < 0 ? -b : b);
}
}  // namespace detail

template <FrameId Id, std::size_t I>
[[gnu::always_inline]] inline double wire_value(double x) {
  static_assert(I < frame_spec(Id).signals.size(), "signal index outside the frame");
  constexpr SignalSpec s = frame_spec(Id).signals[I];
  constexpr SignalLimits l = signal_limits(Id, I);
  if (std::isnan(x)) return x;
  if (x < l.lo_x) {
    x = l.lo_x;
  } else if (x > l.hi_x) {
    x = l.hi_x;
  }
  if constexpr (s.kind == SignalKind::Float32) {
    return static_cast<double>(static_cast<float>(x));
  } else {
    static_assert(detail::abs_max_raw(s, l) < 4.0e18, "raw value outside the int64 rounding range");
    const double xo = x - s.offset;
    constexpr double kInv = 1.0 / s.factor;
    int64_t r = detail::round_quotient(xo, s.factor, kInv);
    r = r < l.raw_lo ? l.raw_lo : (r > l.raw_hi ? l.raw_hi : r);
    return static_cast<double>(r) * s.factor + s.offset;
  }
}

}  // namespace tether::can
