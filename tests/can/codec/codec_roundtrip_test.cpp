// Round trip of every frame over its full range and at its limits: min, max, one resolution step
// in from each limit, zero, random values; clamping outside the range; NaN refused.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>

#include "can/codec/endpoint.hpp"
#include "can/codec/signal_codec.hpp"

namespace tether::can {
namespace {

// Quantisation error allowed: half a step (Float32: relative float precision).
double tolerance(const SignalSpec& s, double x) {
  if (s.kind == SignalKind::Float32) return std::abs(x) * 6e-8 + 1e-45;
  return s.factor * 0.5 * (1 + 1e-9) + std::abs(x) * 1e-15;
}

// The value a signal can carry nearest to x: x clamped to the steps inside [min, max].
double carried(const SignalSpec& s, double x) {
  if (s.kind == SignalKind::Float32) return x < s.min ? s.min : x > s.max ? s.max : x;
  const double lo = static_cast<double>(raw_min(s)) * s.factor + s.offset;
  const double hi = static_cast<double>(raw_max(s)) * s.factor + s.offset;
  return x < lo ? lo : x > hi ? hi : x;
}

// Values one may send on signal s: inside [min, max], on the grid or not.
std::vector<double> probe_values(const SignalSpec& s, std::mt19937_64& rng) {
  std::vector<double> v{s.min, s.max};
  if (s.kind != SignalKind::Float32) {
    v.push_back(s.min + s.factor);
    v.push_back(s.max - s.factor);
    v.push_back(s.min + s.factor * 0.49);
  } else {
    v.push_back(1.5f);
    v.push_back(-1e-20f);
  }
  if (s.min <= 0 && s.max >= 0) v.push_back(0.0);
  std::uniform_real_distribution<double> u(s.min, s.max);
  for (int i = 0; i < 200; ++i) v.push_back(u(rng));
  return v;
}

class EveryFrame : public ::testing::TestWithParam<std::size_t> {
 protected:
  const FrameSpec& f() const { return kCatalogue[GetParam()]; }
};

TEST_P(EveryFrame, EverySignalRoundTripsOverItsRangeWithinHalfAStep) {
  std::mt19937_64 rng(1234 + GetParam());
  E2ESenderState tx;
  E2EReceiverState rx;
  for (std::size_t k = 0; k < f().signals.size(); ++k) {
    const SignalSpec& s = f().signals[k];
    for (double x : probe_values(s, rng)) {
      std::vector<double> in(f().signals.size());
      for (std::size_t j = 0; j < in.size(); ++j)  // other signals: their midpoint
        in[j] = j == k ? x : (f().signals[j].min + f().signals[j].max) / 2;
      ::can_frame fr{};
      ASSERT_EQ(pack_frame(f(), in, tx, fr), EncodeStatus::Ok) << s.name << " " << x;
      EXPECT_EQ(fr.can_id, f().can_id);
      EXPECT_EQ(fr.len, f().dlc);
      std::vector<double> out(in.size(), -12345);
      const DecodeStatus st = unpack_frame(f(), fr, rx, out);
      ASSERT_TRUE(accepted(st)) << f().name << "." << s.name << " " << x << " " << to_string(st);
      for (std::size_t j = 0; j < in.size(); ++j)
        EXPECT_NEAR(out[j], carried(f().signals[j], in[j]), tolerance(f().signals[j], in[j]))
            << f().name << "." << f().signals[j].name;
    }
  }
}

TEST_P(EveryFrame, ValuesOutsideTheRangeAreClampedAndReported) {
  E2ESenderState tx;
  for (std::size_t k = 0; k < f().signals.size(); ++k) {
    const SignalSpec& s = f().signals[k];
    const double span = s.max - s.min > 0 ? s.max - s.min : 1.0;
    const double inf = std::numeric_limits<double>::infinity();
    const double too_low[] = {s.min - span, s.min - std::max(s.factor, std::abs(s.min) * 1e-6), -inf};
    const double too_high[] = {s.max + span, s.max + std::max(s.factor, std::abs(s.max) * 1e-6), inf};
    for (int side = 0; side < 2; ++side) {
      for (double x : side == 0 ? std::span<const double>(too_low) : std::span<const double>(too_high)) {
        std::vector<double> in(f().signals.size());
        for (std::size_t j = 0; j < in.size(); ++j) in[j] = j == k ? x : f().signals[j].min;
        ::can_frame fr{};
        ASSERT_EQ(pack_frame(f(), in, tx, fr), EncodeStatus::Clamped) << s.name << " " << x;
        E2EReceiverState rx;
        std::vector<double> out(in.size());
        ASSERT_TRUE(accepted(unpack_frame(f(), fr, rx, out))) << s.name;
        const double limit = carried(s, side == 0 ? s.min : s.max);
        EXPECT_NEAR(out[k], limit, tolerance(s, limit)) << f().name << "." << s.name << " " << x;
      }
    }
  }
}

TEST_P(EveryFrame, NaNRefusesTheFrameAndDoesNotAdvanceTheCounter) {
  for (std::size_t k = 0; k < f().signals.size(); ++k) {
    E2ESenderState tx;
    std::vector<double> in(f().signals.size(), 0.0);
    for (std::size_t j = 0; j < in.size(); ++j) in[j] = f().signals[j].min;
    in[k] = std::numeric_limits<double>::quiet_NaN();
    ::can_frame fr{};
    fr.can_id = 0x7AB;
    EXPECT_EQ(pack_frame(f(), in, tx, fr), EncodeStatus::NotANumber) << f().signals[k].name;
    EXPECT_EQ(fr.can_id, 0x7ABu);  // untouched
    EXPECT_EQ(tx.counter, 0);
  }
}

TEST_P(EveryFrame, ResolutionStepsAreDistinguishable) {
  E2ESenderState tx;
  E2EReceiverState rx;
  for (std::size_t k = 0; k < f().signals.size(); ++k) {
    const SignalSpec& s = f().signals[k];
    if (s.kind == SignalKind::Float32 || s.min + 4 * s.factor > s.max) continue;
    std::vector<double> in(f().signals.size());
    for (std::size_t j = 0; j < in.size(); ++j) in[j] = f().signals[j].min;
    std::vector<double> a(in.size()), b(in.size());
    ::can_frame fr{};
    in[k] = s.min + 3 * s.factor;
    pack_frame(f(), in, tx, fr);
    ASSERT_TRUE(accepted(unpack_frame(f(), fr, rx, a)));
    in[k] = s.min + 4 * s.factor;
    pack_frame(f(), in, tx, fr);
    ASSERT_TRUE(accepted(unpack_frame(f(), fr, rx, b)));
    EXPECT_NEAR(b[k] - a[k], s.factor, s.factor * 1e-6) << f().name << "." << s.name;
  }
}

INSTANTIATE_TEST_SUITE_P(Catalogue, EveryFrame, ::testing::Range<std::size_t>(0, kFrameCount),
                         [](const auto& p) { return std::string(kCatalogue[p.param].name); });

// ---- typed messages: every field lands in its own signal ------------------------------------

template <class M> M round_trip(const M& m, DecodeStatus* status = nullptr) {
  E2ESenderState tx;
  E2EReceiverState rx;
  ::can_frame f{};
  EXPECT_EQ(encode(m, tx, f), EncodeStatus::Ok);
  M out{};
  const DecodeStatus st = decode(f, rx, out);
  if (status) *status = st;
  EXPECT_TRUE(accepted(st)) << to_string(st);
  return out;
}

TEST(TypedCodec, ResistorSetpointKeepsResistanceToAMilliohmAndTheOpenCircuitFlag) {
  for (double r : {0.0, 0.001, 545.38, 99999.999, 100000.0}) {
    const auto out = round_trip(ResistorSetpoint{false, r, 4321});
    EXPECT_NEAR(out.res_u_ohm, r, 0.0005);
    EXPECT_FALSE(out.open_circuit);
    EXPECT_EQ(out.sample_counter, 4321);
  }
  const auto oc = round_trip(ResistorSetpoint{true, 0.0, 65535});
  EXPECT_TRUE(oc.open_circuit);
  EXPECT_EQ(oc.sample_counter, 65535);
}

TEST(TypedCodec, SensorAngleWrapsInsteadOfClamping) {
  const double pi = std::numbers::pi;
  EXPECT_NEAR(round_trip(SensorAngle{1, -14.08 * pi / 180}).theta_rad, -14.08 * pi / 180, 5e-8);
  EXPECT_NEAR(round_trip(SensorAngle{1, 2 * pi + 0.25}).theta_rad, 0.25, 5e-8);
  EXPECT_NEAR(round_trip(SensorAngle{1, -3 * pi / 2}).theta_rad, pi / 2, 5e-8);
  E2ESenderState tx;
  ::can_frame f{};
  EXPECT_EQ(encode(SensorAngle{1, 1e9}, tx, f), EncodeStatus::Ok);  // wrapped, not clamped
  EXPECT_EQ(encode(SensorAngle{1, std::numeric_limits<double>::infinity()}, tx, f), EncodeStatus::Clamped);
  EXPECT_EQ(encode(SensorAngle{1, std::nan("")}, tx, f), EncodeStatus::NotANumber);
}

TEST(TypedCodec, SensorRateAndTimeKeepTheirResolution) {
  EXPECT_NEAR(round_trip(SensorRate{7, -0.05}).rate_rad_s, -0.05, 5e-10);
  EXPECT_NEAR(round_trip(SensorRate{7, 1.23456789e-5}).rate_rad_s, 1.23456789e-5, 5e-10);
  EXPECT_EQ(round_trip(SensorRate{65535, 0}).sample_counter, 65535);
  EXPECT_NEAR(round_trip(SensorTime{7, 400 * 86400.0 + 0.123}).sim_time_s, 400 * 86400.0 + 0.123, 5e-4);
}

TEST(TypedCodec, OperatorCommandCarriesModeTargetAndGains) {
  const auto out = round_trip(OperatorCommand{ControllerMode::Maneuver, -0.2457, 1.7e-4, 1.0});
  EXPECT_EQ(out.mode_request, ControllerMode::Maneuver);
  EXPECT_NEAR(out.target_rad, -0.2457, 5e-7);
  EXPECT_NEAR(out.wn_rad_s, 1.7e-4, 5e-8);
  EXPECT_NEAR(out.zeta, 1.0, 5e-3);
}

TEST(TypedCodec, ControllerFramesCarryEveryField) {
  const auto s = round_trip(ControllerStatus{ControllerMode::Safe, 1.5, SaturationCode::OpenCircuit, 200, 0x1F});
  EXPECT_EQ(s.mode, ControllerMode::Safe);
  EXPECT_NEAR(s.target_rad, 1.5, 5e-8);
  EXPECT_EQ(s.saturation, SaturationCode::OpenCircuit);
  EXPECT_EQ(s.cycle_counter, 200);
  EXPECT_EQ(s.fault_flags, 0x1F);
  EXPECT_EQ(s.law, 0);
  const auto sl = round_trip(ControllerStatus{ControllerMode::Maneuver, -0.2, SaturationCode::None, 7, 0, 1});
  EXPECT_EQ(sl.law, 1);
  EXPECT_EQ(sl.mode, ControllerMode::Maneuver);
  const auto r = round_trip(ControllerResistance{9, 545.38, -1169.4});
  EXPECT_NEAR(r.res_u_cmd_ohm, 545.38, 0.005);
  EXPECT_NEAR(r.res_u_unclamped_ohm, -1169.4, 0.5);
  EXPECT_EQ(r.cycle_counter, 9);
  const auto l = round_trip(ControllerLoop{3, 1048575, 16777215});
  EXPECT_EQ(l.cycle_slips, 1048575u);
  EXPECT_EQ(l.worst_exec_us, 16777215u);
  E2ESenderState tx;
  ::can_frame f{};
  EXPECT_EQ(encode(ControllerResistance{1, 0, std::numeric_limits<double>::infinity()}, tx, f), EncodeStatus::Clamped);
}

TEST(TypedCodec, PlantTelemetryCarriesEveryFieldAndFlag) {
  const auto e = round_trip(PlantElectrical{17, -13.1234, 572.91, true, false, true, false});
  EXPECT_NEAR(e.current_A, -13.1234, 5e-5);
  EXPECT_NEAR(e.emf_V, 572.91, 5e-3);
  EXPECT_TRUE(e.setpoint_lost);
  EXPECT_FALSE(e.open_circuit);
  EXPECT_TRUE(e.fault_active);
  EXPECT_FALSE(e.res_clamped);
  const auto e2 = round_trip(PlantElectrical{0, 0, 0, false, true, false, true});
  EXPECT_TRUE(e2.open_circuit);
  EXPECT_TRUE(e2.res_clamped);
  const auto a = round_trip(PlantActuator{255, 101.57, 7530.25});
  EXPECT_NEAR(a.res_applied_ohm, 101.57, 5e-3);
  EXPECT_NEAR(a.power_W, 7530.25, 0.025);
  EXPECT_EQ(a.sample_counter, 255);
}

TEST(TypedCodec, PlantThermalCarriesTemperaturesResistanceAndBankPower) {
  const auto t = round_trip(PlantThermal{17, 396.4, 61.27, 411.0, 571.3, true});
  EXPECT_EQ(t.sample_counter, 17);
  EXPECT_NEAR(t.tether_K, 396.4, 0.5);       // 1 K LSB
  EXPECT_NEAR(t.res_i_ohm, 61.27, 0.025);    // 0.05 Ohm LSB
  EXPECT_NEAR(t.bank_K, 411.0, 1.0);         // 2 K LSB
  EXPECT_NEAR(t.bank_power_W, 571.3, 0.5);   // 1 W LSB
  EXPECT_TRUE(t.bank_derated);
  const auto z = round_trip(PlantThermal{255, 1023.0, 204.75, 1022.0, 4095.0, false});
  EXPECT_EQ(z.tether_K, 1023.0);
  EXPECT_NEAR(z.res_i_ohm, 204.75, 1e-9);
  EXPECT_EQ(z.bank_K, 1022.0);
  EXPECT_EQ(z.bank_power_W, 4095.0);
  EXPECT_FALSE(z.bank_derated);
  // Above the signal range: clamped to it and reported, not wrapped.
  E2ESenderState tx;
  E2EReceiverState rx;
  ::can_frame f{};
  EXPECT_EQ(encode(PlantThermal{0, 2000.0, 43.6, 300.0, 9000.0, false}, tx, f), EncodeStatus::Clamped);
  PlantThermal back;
  ASSERT_TRUE(accepted(decode(f, rx, back)));
  EXPECT_EQ(back.tether_K, 1023.0);
  EXPECT_EQ(back.bank_power_W, 4095.0);
}

TEST(TypedCodec, ConfigDigestCarriesIndexCountAndTheFullHash) {
  const auto d = round_trip(ConfigDigest{3, 5, 0xFFFFFFFFu});
  EXPECT_EQ(d.item_index, 3);
  EXPECT_EQ(d.item_count, 5);
  EXPECT_EQ(d.item_hash, 0xFFFFFFFFu);
  const auto z = round_trip(ConfigDigest{255, 255, 0x80000001u});
  EXPECT_EQ(z.item_index, 255);
  EXPECT_EQ(z.item_count, 255);
  EXPECT_EQ(z.item_hash, 0x80000001u);
  E2ESenderState tx;
  ::can_frame f{};
  ASSERT_EQ(encode(ConfigDigest{0, 1, 0}, tx, f), EncodeStatus::Ok);
  EXPECT_EQ(f.can_id, 0x500u);
}

TEST(TypedCodec, SimStepFaultInjectAndHeartbeat) {
  const auto s = round_trip(SimStep{4294967295u, 1.0});
  EXPECT_EQ(s.step_index, 4294967295u);
  EXPECT_NEAR(s.dt_s, 1.0, 5e-4);
  const auto fi = round_trip(FaultInject{true, 7, 0.0012345});
  EXPECT_TRUE(fi.enable);
  EXPECT_EQ(fi.fault_kind, 7);
  EXPECT_NEAR(fi.value, 0.0012345, 1e-10);
  for (Node n : kAllNodes) {
    E2ESenderState tx;
    E2EReceiverState rx;
    ::can_frame f{};
    ASSERT_EQ(encode(Heartbeat{n, NodeState::Operational, 86400}, tx, f), EncodeStatus::Ok);
    EXPECT_EQ(f.can_id, 0x700u + static_cast<uint32_t>(n));
    Heartbeat out{};
    ASSERT_TRUE(accepted(decode(f, rx, out)));
    EXPECT_EQ(out.node, n);
    EXPECT_EQ(out.state, NodeState::Operational);
    EXPECT_EQ(out.uptime_s, 86400u);
  }
}

TEST(TypedCodec, ByteLayoutIsLittleEndianAsTheTableSays) {
  // res_u = 0x0A1B2C3 mOhm at bit 16 (27 bits), open_circuit at bit 12, counter 0xBEEF at bit 48.
  E2ESenderState tx;
  ::can_frame f{};
  ASSERT_EQ(encode(ResistorSetpoint{true, 0x0A1B2C3 * 0.001, 0xBEEF}, tx, f), EncodeStatus::Ok);
  EXPECT_EQ(f.can_id, 0x100u);
  EXPECT_EQ(f.len, 8);
  EXPECT_EQ(f.data[1], 0x10);  // counter 0, open_circuit bit 12 = bit 4 of byte 1
  EXPECT_EQ(f.data[2], 0xC3);
  EXPECT_EQ(f.data[3], 0xB2);
  EXPECT_EQ(f.data[4], 0xA1);
  EXPECT_EQ(f.data[5], 0x00);
  EXPECT_EQ(f.data[6], 0xEF);
  EXPECT_EQ(f.data[7], 0xBE);
  EXPECT_EQ(f.data[0], e2e_crc(0xE100, std::span<const uint8_t>(f.data, 8)));
}

TEST(TypedCodec, SenderAdvancesTheAliveCounterPerFrame) {
  Sender tx;
  ::can_frame f{};
  for (int i = 0; i < 18; ++i) {
    tx.encode(SensorRate{static_cast<uint16_t>(i), 0.0}, f);
    EXPECT_EQ(f.data[1] & 0x0F, i % 16);
  }
  tx.encode(SensorAngle{0, 0.0}, f);  // independent counter per frame
  EXPECT_EQ(f.data[1] & 0x0F, 0);
  tx.encode(SensorAngle{0, std::nan("")}, f);
  EXPECT_EQ(tx.counters().not_a_number, 1u);
  EXPECT_EQ(tx.counters().ok, 19u);
}

// The precomputed per-signal limits encode and decode exactly like limits computed at run time
// from a copy of the signal (outside the catalogue), over the range, beyond it and at its edges.
TEST(Codec, PrecomputedCatalogueLimitsEncodeAndDecodeBitForBitLikeComputedOnes) {
  std::mt19937_64 rng(7);
  std::size_t checked = 0;
  for (std::size_t fi = 0; fi < kFrameCount; ++fi) {
    const FrameId id = static_cast<FrameId>(fi);
    const FrameSpec& f = frame_spec(id);
    for (std::size_t i = 0; i < f.signals.size(); ++i) {
      const SignalSpec& s = f.signals[i];
      volatile double vmin = s.min;  // a run-time copy: its limits are computed per call
      SignalSpec copy = s;
      copy.min = vmin;
      const SignalLimits& l = signal_limits(id, i);
      const SignalLimits c = signal_limits(copy);
      EXPECT_EQ(l.lo_x, c.lo_x) << s.name;
      EXPECT_EQ(l.hi_x, c.hi_x) << s.name;
      EXPECT_EQ(l.raw_lo, c.raw_lo) << s.name;
      EXPECT_EQ(l.raw_hi, c.raw_hi) << s.name;
      EXPECT_EQ(l.mask, c.mask) << s.name;
      if (s.kind != SignalKind::Float32) {
        EXPECT_EQ(l.raw_lo, raw_min(copy)) << s.name;
        EXPECT_EQ(l.raw_hi, raw_max(copy)) << s.name;
      }
      std::vector<double> xs = probe_values(s, rng);
      const double span = s.max - s.min;
      for (double x : {s.min - 0.1 * span - 1.0, s.max + 0.1 * span + 1.0, 0.0}) xs.push_back(x);
      for (const double x : xs) {
        bool c1 = false, c2 = false;
        const uint64_t r1 = to_raw(s, l, x, c1), r2 = to_raw(copy, x, c2);
        EXPECT_EQ(r1, r2) << s.name << " x=" << x;
        EXPECT_EQ(c1, c2) << s.name << " x=" << x;
        double y1 = -1.0, y2 = -1.0;
        EXPECT_EQ(from_raw(s, l, r1, y1), from_raw(copy, r2, y2)) << s.name;
        EXPECT_EQ(y1, y2) << s.name << " x=" << x;
        ++checked;
      }
      for (const uint64_t raw : {uint64_t{0}, l.mask, l.mask >> 1, (l.mask >> 1) + 1}) {
        double y1 = -1.0, y2 = -1.0;
        EXPECT_EQ(from_raw(s, raw, y1), from_raw(copy, raw, y2)) << s.name << " raw=" << raw;
        EXPECT_EQ(y1, y2) << s.name << " raw=" << raw;
      }
    }
  }
  EXPECT_GT(checked, 100u);
}

}  // namespace
}  // namespace tether::can

namespace tether::can {
namespace {

TEST(TypedCodec, OperatorLawCarriesTheLawAndAnOptionalTarget) {
  const auto m = round_trip(OperatorLaw{LawCode::MinTime, -0.2457});
  EXPECT_EQ(m.law, LawCode::MinTime);
  EXPECT_NEAR(m.target_rad, -0.2457, 5e-7);
  const auto e = round_trip(OperatorLaw{LawCode::Eq13, -std::numbers::pi});
  EXPECT_EQ(e.law, LawCode::Eq13);
  EXPECT_NEAR(e.target_rad, -std::numbers::pi, 1e-6) << "the 'target unchanged' marker survives";
}

TEST(TypedCodec, ControllerEstimateCarriesEveryFieldAtItsDisplayResolution) {
  const double pi = std::numbers::pi;
  const auto m = round_trip(ControllerEstimate{EstimatorMode::Coasting, -14.08 * pi / 180, 0.0175, 0.0349, 47.3});
  EXPECT_EQ(m.state, EstimatorMode::Coasting);
  EXPECT_NEAR(m.theta_hat_rad, -14.08 * pi / 180, 5e-6);  // 1e-5 rad LSB
  EXPECT_NEAR(m.sigma_theta_rad, 0.0175, 1e-4);           // 2e-4 rad LSB
  EXPECT_NEAR(m.bias_hat_rad, 0.0349, 2.5e-4);            // 5e-4 rad LSB
  EXPECT_NEAR(m.res_i_hat_ohm, 47.3, 0.25);               // 0.5 Ohm LSB
  for (EstimatorMode s : {EstimatorMode::Off, EstimatorMode::Estimating, EstimatorMode::FailedSafe}) {
    EXPECT_EQ(round_trip(ControllerEstimate{s, 0, 0, 0, 0}).state, s);
  }
  const auto lim = round_trip(ControllerEstimate{EstimatorMode::Estimating, -pi + 1e-5, 0.1022, -0.5, 500.0});
  EXPECT_NEAR(lim.theta_hat_rad, -pi + 1e-5, 5e-6);
  EXPECT_NEAR(lim.sigma_theta_rad, 0.1022, 1e-9);
  EXPECT_NEAR(lim.bias_hat_rad, -0.5, 1e-9);
  EXPECT_NEAR(lim.res_i_hat_ohm, 500.0, 1e-9);
  // The angle is wrapped, never clamped.
  EXPECT_NEAR(round_trip(ControllerEstimate{EstimatorMode::Estimating, 2 * pi + 0.25, 0, 0, 43.6}).theta_hat_rad,
              0.25, 5e-6);
}

TEST(TypedCodec, ControllerEstimateOutsideItsRangesIsClampedAndReportedNaNRefused) {
  E2ESenderState tx;
  E2EReceiverState rx;
  ::can_frame f{};
  EXPECT_EQ(encode(ControllerEstimate{EstimatorMode::FailedSafe, 0.1, 0.9, -2.0, 4000.0}, tx, f), EncodeStatus::Clamped);
  ControllerEstimate back;
  ASSERT_TRUE(accepted(decode(f, rx, back)));
  EXPECT_EQ(back.state, EstimatorMode::FailedSafe);
  EXPECT_NEAR(back.sigma_theta_rad, 0.1022, 1e-9) << "a large 1-sigma saturates at the top of the range";
  EXPECT_NEAR(back.bias_hat_rad, -0.5, 1e-9);
  EXPECT_NEAR(back.res_i_hat_ohm, 500.0, 1e-9);
  ::can_frame g = f;
  EXPECT_EQ(encode(ControllerEstimate{EstimatorMode::Estimating, 0.1, std::nan(""), 0, 43.6}, tx, g),
            EncodeStatus::NotANumber);
  EXPECT_EQ(std::memcmp(g.data, f.data, 8), 0) << "a NaN leaves the frame untouched";
}

TEST(TypedCodec, NewFrameEnumerationsHaveTheirNames) {
  EXPECT_STREQ(to_string(EstimatorMode::Off), "off");
  EXPECT_STREQ(to_string(EstimatorMode::Estimating), "estimating");
  EXPECT_STREQ(to_string(EstimatorMode::Coasting), "coasting");
  EXPECT_STREQ(to_string(EstimatorMode::FailedSafe), "failed_safe");
  EXPECT_EQ(to_string(static_cast<EstimatorMode>(7)), nullptr);
}

}  // namespace
}  // namespace tether::can
