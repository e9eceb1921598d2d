// can::wire_value (can/codec/wire_value.hpp) is bit for bit the codec's to_raw then from_raw, for
// every signal of every catalogue frame: at and around the limits, at the half-step points where
// the rounding decides (and their neighbouring doubles), over and beyond the range, at random.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <utility>
#include <vector>

#include "can/codec/signal_codec.hpp"
#include "can/codec/wire_value.hpp"

namespace tether::can {
namespace {

// What the receiver decodes for x through the codec proper.
double through_codec(FrameId id, std::size_t i, double x) {
  const SignalSpec& s = frame_spec(id).signals[i];
  const SignalLimits& l = signal_limits(id, i);
  bool clamped = false;
  double v = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(from_raw(s, l, to_raw(s, l, x, clamped), v)) << s.name << " x=" << x;
  return v;
}

// Probe values of signal s: limits, steps near them, half steps near the limits, zero and at
// random raw values, each with its neighbouring doubles; random values over 1.5x the range.
std::vector<double> probes(const SignalSpec& s, const SignalLimits& l, std::mt19937_64& rng) {
  std::vector<double> base{s.min, s.max, l.lo_x, l.hi_x, 0.0, -0.0, s.offset};
  const double span = s.max - s.min;
  base.push_back(s.min - 0.25 * span - 1.0);
  base.push_back(s.max + 0.25 * span + 1.0);
  base.push_back(-std::numeric_limits<double>::infinity());
  base.push_back(std::numeric_limits<double>::infinity());
  base.push_back(std::numeric_limits<double>::max());
  base.push_back(-std::numeric_limits<double>::max());
  base.push_back(std::numeric_limits<double>::denorm_min());
  if (s.kind == SignalKind::Float32) {
    std::uniform_real_distribution<double> e(-130.0, 130.0);
    for (int k = 0; k < 2000; ++k) {
      const double m = std::ldexp(1.0, static_cast<int>(e(rng)));
      base.push_back((k % 2 ? -1.0 : 1.0) * m * (1.0 + std::uniform_real_distribution<double>(0, 1)(rng)));
    }
  } else {
    std::vector<int64_t> raws{l.raw_lo, l.raw_hi, l.raw_lo + 1, l.raw_hi - 1, 0, 1, -1};
    std::uniform_int_distribution<int64_t> pick(l.raw_lo, l.raw_hi);
    for (int k = 0; k < 2000; ++k) raws.push_back(pick(rng));
    for (const int64_t r : raws) {
      const double on_grid = static_cast<double>(r) * s.factor + s.offset;
      base.push_back(on_grid);
      base.push_back((static_cast<double>(r) + 0.5) * s.factor + s.offset);
      base.push_back((static_cast<double>(r) - 0.5) * s.factor + s.offset);
      base.push_back(on_grid + 0.4999999 * s.factor);
      base.push_back(on_grid - 0.5000001 * s.factor);
    }
  }
  std::uniform_real_distribution<double> wide(s.min - 0.25 * span, s.max + 0.25 * span);
  for (int k = 0; k < 4000; ++k) base.push_back(wide(rng));
  std::vector<double> out;
  out.reserve(base.size() * 5);
  for (const double b : base) {
    out.push_back(b);
    double up = b, down = b;
    for (int n = 0; n < 2; ++n) {
      up = std::nextafter(up, std::numeric_limits<double>::infinity());
      down = std::nextafter(down, -std::numeric_limits<double>::infinity());
      out.push_back(up);
      out.push_back(down);
    }
  }
  return out;
}

template <FrameId Id, std::size_t I>
void check_signal(std::mt19937_64& rng, std::size_t& checked) {
  if constexpr (I < frame_spec(Id).signals.size()) {
    const SignalSpec& s = frame_spec(Id).signals[I];
    const SignalLimits& l = signal_limits(Id, I);
    std::size_t differ = 0;
    for (const double x : probes(s, l, rng)) {
      const double want = through_codec(Id, I, x);
      const double got = wire_value<Id, I>(x);
      if (std::bit_cast<uint64_t>(want) != std::bit_cast<uint64_t>(got)) {
        if (++differ <= 5) {
          ADD_FAILURE() << frame_spec(Id).name << "." << s.name << ": x = " << x << " codec "
                        << want << " wire_value " << got;
        }
      }
      ++checked;
    }
    EXPECT_EQ(differ, 0u) << frame_spec(Id).name << "." << s.name;
  }
}

template <FrameId Id, std::size_t... I>
void check_frame(std::mt19937_64& rng, std::size_t& checked, std::index_sequence<I...>) {
  (check_signal<Id, I>(rng, checked), ...);
}

template <std::size_t... F>
void check_catalogue(std::mt19937_64& rng, std::size_t& checked, std::index_sequence<F...>) {
  (check_frame<static_cast<FrameId>(F)>(rng, checked, std::make_index_sequence<kMaxSignals>{}), ...);
}

TEST(WireValue, EqualsCodecEncodeDecodeBitForBitOnEverySignalOfTheCatalogue) {
  std::mt19937_64 rng(20261217);
  std::size_t checked = 0;
  check_catalogue(rng, checked, std::make_index_sequence<kFrameCount>{});
  std::size_t signals = 0;
  for (const FrameSpec& f : kCatalogue) signals += f.signals.size();
  // every signal was probed (about 30,000 values each)
  EXPECT_GT(checked, signals * 20000);
}

TEST(WireValue, RoundsHalfAwayFromZeroAsLlround) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1e6, 1e6);
  std::vector<double> xs{0.5, -0.5, 1.5, -1.5, 2.5, -2.5, 0.49999999999999994,
                         -0.49999999999999994, 4503599627370495.5, -4503599627370495.5,
                         4503599627370497.0, 9.2e18, -9.2e18, 0.0, -0.0};
  for (int k = 0; k < 100000; ++k) {
    const double x = u(rng);
    xs.push_back(x);
    xs.push_back(std::floor(x) + 0.5);
    xs.push_back(std::nextafter(std::floor(x) + 0.5, 0.0));
  }
  for (const double x : xs) EXPECT_EQ(detail::round_half_away(x), std::llround(x)) << x;
}

// round_quotient(xo, F, 1 / F) == llround(xo / F): random quotients over the catalogue's raw ranges, and
// walks of 64 doubles either side of half-integer quotients (where the product and the division
// can round differently), for the scale factors of the catalogue.
void check_round_quotient(double F, std::mt19937_64& rng, double max_raw) {
  std::uniform_real_distribution<double> u(-max_raw, max_raw);
  std::size_t fallback_region = 0;
  for (int k = 0; k < 20000; ++k) {
    const double xo = u(rng) * F;
    ASSERT_EQ(detail::round_quotient(xo, F, 1.0 / F), std::llround(xo / F)) << "F=" << F << " xo=" << xo;
    double up = (std::floor(u(rng)) + 0.5) * F;
    double down = up;
    for (int n = 0; n < 64; ++n) {
      ASSERT_EQ(detail::round_quotient(up, F, 1.0 / F), std::llround(up / F)) << "F=" << F << " xo=" << up;
      ASSERT_EQ(detail::round_quotient(down, F, 1.0 / F), std::llround(down / F)) << "F=" << F << " xo=" << down;
      if (std::llround(up * (1.0 / F)) != std::llround(up / F)) ++fallback_region;
      up = std::nextafter(up, std::numeric_limits<double>::infinity());
      down = std::nextafter(down, -std::numeric_limits<double>::infinity());
    }
  }
  // the walks do reach values where a plain product by 1/F rounds differently (the guard matters)
  if (F != 1.0 && F != 0.5 && F != 2.0) {
    EXPECT_GT(fallback_region, 0u) << "F=" << F;
  }
}

TEST(WireValue, ProductByTheReciprocalRoundsAsTheDivisionForEveryCatalogueScale) {
  std::mt19937_64 rng(11);
  check_round_quotient(1e-7, rng, 3.2e7);
  check_round_quotient(1e-9, rng, 1.3e8);
  check_round_quotient(0.001, rng, 6.9e10);
  check_round_quotient(0.01, rng, 1e7);
  check_round_quotient(1e-6, rng, 3.2e6);
  check_round_quotient(1e-5, rng, 3.2e5);
  check_round_quotient(2e-4, rng, 600.0);
  check_round_quotient(5e-4, rng, 1000.0);
  check_round_quotient(0.05, rng, 1e6);
  check_round_quotient(0.5, rng, 1000.0);
  check_round_quotient(1.0, rng, 5e6);
  check_round_quotient(2.0, rng, 600.0);
}

TEST(WireValue, NotANumberStaysNotANumber) {
  EXPECT_TRUE(std::isnan((wire_value<FrameId::SensorRate, 1>(std::nan("")))));
  EXPECT_TRUE(std::isnan((wire_value<FrameId::FaultInject, 2>(std::nan("")))));
}

TEST(WireValue, RoundsToTheSignalStepAndClampsToTheRange) {
  // physics sanity beside the bit-for-bit check: a value lands on the step grid and in range
  EXPECT_EQ((wire_value<FrameId::SensorAngle, 1>(0.12345678)), 1234568 * 1e-7);
  EXPECT_LE((wire_value<FrameId::SensorAngle, 1>(4.0)), std::numbers::pi);
  EXPECT_GT((wire_value<FrameId::SensorAngle, 1>(4.0)), std::numbers::pi - 1e-7);
  EXPECT_EQ((wire_value<FrameId::ResistorSetpoint, 1>(-3.0)), 0.0);
  EXPECT_EQ((wire_value<FrameId::ResistorSetpoint, 1>(2e5)), 100000.0);
}

}  // namespace
}  // namespace tether::can
