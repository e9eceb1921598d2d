// The catalogue meets the protocol requirements (resolution, ranges, ids, E2E).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

#include "can/codec/catalogue.hpp"
#include "can/codec/signal_codec.hpp"

namespace tether::can {
namespace {

const SignalSpec& sig(FrameId f, std::string_view name) {
  for (const auto& s : frame_spec(f).signals)
    if (s.name == name) return s;
  ADD_FAILURE() << "no signal " << name;
  static SignalSpec none{};
  return none;
}

// Physical span the raw limits can actually carry.
double span_min(const SignalSpec& s) { return static_cast<double>(raw_min(s)) * s.factor + s.offset; }
double span_max(const SignalSpec& s) { return static_cast<double>(raw_max(s)) * s.factor + s.offset; }

TEST(Catalogue, ResistorSetpointHasCentiOhmResolutionOverHundredKiloOhmAndOpenCircuit) {
  const auto& r = sig(FrameId::ResistorSetpoint, "res_u_ohm");
  EXPECT_LE(r.factor, 0.01);
  EXPECT_LE(span_min(r), 0.0);
  EXPECT_GE(span_max(r), 100000.0);
  EXPECT_EQ(sig(FrameId::ResistorSetpoint, "open_circuit").bit_length, 1);
}

TEST(Catalogue, SensorThetaHasMicroradianResolutionOverTheWholeCircle) {
  const auto& t = sig(FrameId::SensorAngle, "theta_rad");
  EXPECT_LE(t.factor, 1e-6);
  EXPECT_LE(span_min(t), -std::numbers::pi + t.factor);  // the whole circle, to one step
  EXPECT_GE(span_max(t), std::numbers::pi - t.factor);
  EXPECT_GE(span_max(t) - span_min(t), 2 * std::numbers::pi - 2 * t.factor);
}

TEST(Catalogue, SensorRateHasTenNanoradianPerSecondResolutionOverFiveCentiradianPerSecond) {
  const auto& r = sig(FrameId::SensorRate, "rate_rad_s");
  EXPECT_LE(r.factor, 1e-8);
  EXPECT_LE(span_min(r), -0.05);
  EXPECT_GE(span_max(r), 0.05);
}

TEST(Catalogue, SensorFramesShareASampleCounter) {
  for (FrameId f : {FrameId::SensorAngle, FrameId::SensorRate, FrameId::SensorTime})
    EXPECT_EQ(sig(f, "sample_counter").bit_length, 16) << frame_spec(f).name;
  EXPECT_GE(span_max(sig(FrameId::SensorTime, "sim_time_s")), 400.0 * 86400.0);  // 400 days
  EXPECT_LE(sig(FrameId::SensorTime, "sim_time_s").factor, 1e-3);
}

TEST(Catalogue, IdentifiersAreClassicUniqueAndOrderedByCriticality) {
  std::set<uint32_t> ids;
  for (const auto& f : kCatalogue) {
    EXPECT_LE(f.can_id, 0x7FFu) << f.name;
    EXPECT_LE(f.dlc, 8) << f.name;
    EXPECT_TRUE(ids.insert(f.can_id).second) << f.name;
  }
  auto id = [](FrameId f) { return frame_spec(f).can_id; };
  // setpoint and sensor < step/commands < controller status < plant telemetry < heartbeats
  for (FrameId crit : {FrameId::ResistorSetpoint, FrameId::SensorAngle, FrameId::SensorRate, FrameId::SensorTime})
    for (FrameId cmd : {FrameId::SimStep, FrameId::OperatorCommand, FrameId::FaultInject}) EXPECT_LT(id(crit), id(cmd));
  for (FrameId cmd : {FrameId::SimStep, FrameId::OperatorCommand, FrameId::FaultInject})
    EXPECT_LT(id(cmd), id(FrameId::ControllerStatus));
  EXPECT_LT(id(FrameId::ControllerLoop), id(FrameId::PlantElectrical));
  EXPECT_LT(id(FrameId::PlantActuator), 0x700u);
  EXPECT_LT(id(FrameId::PlantActuator), id(FrameId::PlantThermal));
  EXPECT_EQ(id(FrameId::PlantThermal), 0x404u);
  EXPECT_LT(id(FrameId::PlantThermal), id(FrameId::ConfigDigest));
  // The operator's law command ranks with its commands, the estimate with the status frames.
  EXPECT_EQ(id(FrameId::OperatorLaw), 0x202u);
  EXPECT_LT(id(FrameId::OperatorCommand), id(FrameId::OperatorLaw));
  EXPECT_LT(id(FrameId::OperatorLaw), id(FrameId::ControllerStatus));
  EXPECT_EQ(id(FrameId::ControllerEstimate), 0x303u);
  EXPECT_LT(id(FrameId::ControllerLoop), id(FrameId::ControllerEstimate));
  EXPECT_LT(id(FrameId::ControllerEstimate), id(FrameId::PlantElectrical));
}

TEST(Catalogue, ControllerEstimateCoversTheEstimatorsRangesAndTheCoastBound) {
  EXPECT_EQ(frame_spec(FrameId::ControllerEstimate).sender, Node::Controller);
  EXPECT_EQ(frame_spec(FrameId::ControllerEstimate).cycle_ms, frame_spec(FrameId::ControllerStatus).cycle_ms);
  EXPECT_TRUE(frame_spec(FrameId::ControllerEstimate).e2e);
  // The estimator keeps |bias| <= 0.5 rad and Res_i within 10x the model's 43.6 Ohm (but the
  // frame shows up to 500 Ohm); 1-sigma well past the default coast bound (0.0175 rad).
  EXPECT_GE(span_max(sig(FrameId::ControllerEstimate, "bias_hat_rad")), 0.5);
  EXPECT_LE(sig(FrameId::ControllerEstimate, "bias_hat_rad").min, -0.5);
  EXPECT_GE(span_max(sig(FrameId::ControllerEstimate, "res_i_hat_ohm")), 436.0);
  EXPECT_GE(span_max(sig(FrameId::ControllerEstimate, "sigma_theta_rad")), 5 * 0.0175);
  EXPECT_LE(sig(FrameId::ControllerEstimate, "theta_hat_rad").factor, 1e-5);
  EXPECT_EQ(sig(FrameId::ControllerEstimate, "estimator_state").max, 3.0);
  EXPECT_EQ(frame_spec(FrameId::OperatorLaw).receivers, node_bit(Node::Controller));
  EXPECT_EQ(sig(FrameId::OperatorLaw, "law_request").max, 1.0) << "an undefined law is OUT_OF_RANGE";
}

TEST(Catalogue, HeartbeatOfEveryNodeIsAt0x700PlusNodeIdAndSentByIt) {
  for (Node n : kAllNodes) {
    const FrameSpec* f = find_frame(0x700u + static_cast<uint32_t>(n));
    ASSERT_NE(f, nullptr);
    EXPECT_EQ(f->sender, n);
  }
  EXPECT_EQ(frame_spec(FrameId::HeartbeatPlant).can_id, 0x720);
}

TEST(Catalogue, EveryFrameIsE2EProtectedWithAUniqueDataId) {
  std::set<uint16_t> data_ids;
  for (const auto& f : kCatalogue) {
    EXPECT_TRUE(f.e2e) << f.name;
    EXPECT_TRUE(data_ids.insert(f.data_id).second) << f.name;
    for (const auto& s : f.signals) EXPECT_GE(s.start_bit, 12) << f.name << "." << s.name;
  }
}

TEST(Catalogue, SignalsFitTheirBitsAndDoNotOverlap) {
  for (const auto& f : kCatalogue) {
    uint64_t used = 0xFFF;
    for (const auto& s : f.signals) {
      ASSERT_LE(s.start_bit + s.bit_length, f.dlc * 8) << f.name << "." << s.name;
      const uint64_t m = (s.bit_length == 64 ? ~0ull : ((1ull << s.bit_length) - 1)) << s.start_bit;
      EXPECT_EQ(used & m, 0u) << f.name << "." << s.name;
      used |= m;
      if (s.kind != SignalKind::Float32) {
        EXPECT_LE(raw_min(s), raw_max(s)) << s.name;
        // the carried range is inside [min, max] and loses less than one step at either end
        EXPECT_GE(span_min(s), s.min - 1e-12 * std::abs(s.min)) << f.name << "." << s.name;
        EXPECT_LE(span_max(s), s.max + 1e-12 * std::abs(s.max)) << f.name << "." << s.name;
        EXPECT_LT(span_min(s) - s.min, s.factor) << f.name << "." << s.name;
        EXPECT_LT(s.max - span_max(s), s.factor) << f.name << "." << s.name;
      }
    }
  }
}

TEST(Catalogue, TypedCodecMapsEveryCatalogueSignal) {
  for (std::size_t i = 0; i < kFrameCount; ++i)
    EXPECT_EQ(unmapped_signal_count(static_cast<FrameId>(i)), 0u) << kCatalogue[i].name;
}

TEST(Catalogue, FindFrameRejectsUnknownIdentifiers) {
  EXPECT_EQ(find_frame(0x000), nullptr);
  EXPECT_EQ(find_frame(0x7FF), nullptr);
  EXPECT_EQ(find_frame(0x100)->key, FrameId::ResistorSetpoint);
}

}  // namespace
}  // namespace tether::can
