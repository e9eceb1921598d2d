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
//     with v taken as q = (x - offset) * (1 / factor) except within 8 u |q| of a half-integer,
//     where the division decides (round_quotient below: the same integer). Away from a half
//     the nearest integer to q is formed in double arithmetic, n = (q + 1.5 * 2^52) - 1.5 * 2^52
//     (exact for |q| < 2^51, checked at compile time for every catalogue signal; no tie can
//     occur there, so round-to-nearest-even and half away from zero agree), with no int64
//     conversion; r = n clamped to [l.raw_lo, l.raw_hi] (integers, exact as doubles);
//     result = r * factor + offset (from_raw's expression: double(int64 r) is the same double).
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
// inlining). The result is an integer held in a double; |xo / factor| < 2^51.
// d = q - n is exact (n is the integer nearest to q, |d| <= 0.5), so |d| is q's distance to its
// nearest integer and 0.5 - |d| its distance to the nearest half-integer.
[[gnu::always_inline]] inline double round_quotient(double xo, double factor, double inv_factor) {
  constexpr double kGuard = 8.0 * 0x1p-53;
  constexpr double kShift = 0x1.8p52;  // 1.5 * 2^52: q + kShift rounds q to an integer
  const double q = xo * inv_factor;
  const double n = (q + kShift) - kShift;
  const double d = q - n;  // exact
  if (std::abs(0.5 - std::abs(d)) <= kGuard * std::abs(q)) [[unlikely]] {
    return static_cast<double>(round_half_away(xo / factor));
  }
  return n;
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
    static_assert(detail::abs_max_raw(s, l) < 0x1p50, "raw value outside the double rounding range");
    constexpr double kRawLo = static_cast<double>(l.raw_lo), kRawHi = static_cast<double>(l.raw_hi);
    static_assert(static_cast<int64_t>(kRawLo) == l.raw_lo && static_cast<int64_t>(kRawHi) == l.raw_hi,
                  "raw limits not exact as doubles");
    const double xo = x - s.offset;
    constexpr double kInv = 1.0 / s.factor;
    double r = detail::round_quotient(xo, s.factor, kInv);
    r = r < kRawLo ? kRawLo : (r > kRawHi ? kRawHi : r);
    return r * s.factor + s.offset;
  }
}

}  // namespace tether::can
