// The operator-facing frames of FwNode without a bus (frames in through on_frame, outbox out):
// OperatorLaw (0x202) queued and translated, its law rule in the controller (accepted in HOLD or
// with a new target, a law change alone refused during a maneuver and counted), the status
// frame's law bit, and ControllerEstimate (0x303) sent with the status frames.
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <vector>

#include "can/codec/messages.hpp"
#include "can/codec/signal_codec.hpp"
#include "common/physics.hpp"
#include "firmware/fw_node.hpp"
#include "firmware/wire_map.hpp"

namespace tether::fw {
namespace {

const double kLawFromRad = deg_to_rad(-82.82);

::can_frame law_frame(can::LawCode law, std::optional<double> target_deg, can::E2ESenderState& tx) {
  const can::OperatorLaw m = to_law_command(static_cast<Law>(static_cast<uint8_t>(law)), target_deg.has_value(),
                                            target_deg ? deg_to_rad(*target_deg) : 0.0);
  ::can_frame f{};
  EXPECT_EQ(can::encode(m, tx, f), can::EncodeStatus::Ok);
  return f;
}

// A controller behind its node, fed a healthy sample at rest at -82.82 deg every cycle.
// Sample k (angle theta_rad at rest, time k s) into the node, one frame of each part.
void feed_sample(FwNode& node, uint16_t k, double theta_rad, can::E2ESenderState& angle,
                 can::E2ESenderState& rate, can::E2ESenderState& time) {
  ::can_frame f{};
  can::encode(can::SensorAngle{k, theta_rad}, angle, f);
  node.on_frame(f, 0);
  can::encode(can::SensorRate{k, 0.0}, rate, f);
  node.on_frame(f, 0);
  can::encode(can::SensorTime{k, static_cast<double>(k)}, time, f);
  node.on_frame(f, 0);
}

struct LawRig {
  FwNode node{NodeConfig{}, 0};
  Physics ph{Params{}};
  Controller ctl;
  can::E2ESenderState angle, rate, time, op;
  uint16_t k = 0;
  std::vector<RequestResult> results;
  can::ControllerStatus status{};
  can::ControllerEstimate estimate{};
  int estimate_frames = 0;

  explicit LawRig(ModeRequest initial) : ctl(ph, SafetyParams{}, initial) {}

  void sample() {
    feed_sample(node, k, kLawFromRad, angle, rate, time);
    ++k;
  }
  // One cycle as tether-fw runs it: sample, input, operator law commands, step, status out.
  ControllerOutput cycle() {
    sample();
    const SensedInput in = node.take_input(0);
    can::OperatorLaw l;
    while (node.pop_law(l)) results.push_back(ctl.request(to_request(l)));
    const ControllerOutput o = ctl.step(in, 1.0);
    node.clear_outbox();
    EXPECT_TRUE(node.send_status(o, 0, 0));
    estimate_frames = 0;
    for (const ::can_frame& f : node.outbox()) {
      can::E2EReceiverState rx;
      if (f.can_id == can::frame_spec(can::FrameId::ControllerStatus).can_id) {
        EXPECT_TRUE(can::accepted(can::decode(f, rx, status)));
      }
      if (f.can_id == can::frame_spec(can::FrameId::ControllerEstimate).can_id) {
        EXPECT_TRUE(can::accepted(can::decode(f, rx, estimate)));
        ++estimate_frames;
      }
    }
    return o;
  }
  void send_law(can::LawCode law, std::optional<double> target_deg = std::nullopt) {
    node.on_frame(law_frame(law, target_deg, op), 0);
  }
};

TEST(FwNodeLaw, OperatorLawFramesAreQueuedAndTranslatedWithTheUnchangedTargetMarker) {
  FwNode node(NodeConfig{}, 0);
  can::E2ESenderState tx;
  node.on_frame(law_frame(can::LawCode::MinTime, std::nullopt, tx), 0);
  node.on_frame(law_frame(can::LawCode::Eq13, -20.0, tx), 0);
  can::OperatorLaw l;
  ASSERT_TRUE(node.pop_law(l));
  OperatorRequest r = to_request(l);
  EXPECT_TRUE(r.set_law);
  EXPECT_EQ(r.law, Law::MinTime);
  EXPECT_FALSE(r.set_target) << "-pi: target unchanged";
  EXPECT_EQ(r.mode, ModeRequest::None);
  EXPECT_FALSE(r.set_gains);
  ASSERT_TRUE(node.pop_law(l));
  r = to_request(l);
  EXPECT_EQ(r.law, Law::Eq13);
  ASSERT_TRUE(r.set_target);
  EXPECT_NEAR(r.target_rad, deg_to_rad(-20.0), 1e-6);
  EXPECT_FALSE(node.pop_law(l));
  can::OperatorCommand c;
  EXPECT_FALSE(node.pop_operator(c)) << "law frames do not enter the command queue";

  node.take_input(0);  // a new tether-cmd run: its alive counter starts afresh
  can::E2ESenderState burst;
  for (int i = 0; i < 10; ++i) node.on_frame(law_frame(can::LawCode::MinTime, std::nullopt, burst), 0);
  int n = 0;
  while (node.pop_law(l)) ++n;
  EXPECT_EQ(n, 8);
  EXPECT_EQ(node.counters().op_queue_overflow, 2u);
  EXPECT_EQ(node.counters().op.rejected(), 0u);
}

TEST(FwNodeLaw, MalformedLawFramesAreCountedRejectionsAndNeverQueued) {
  FwNode node(NodeConfig{}, 0);
  can::E2ESenderState tx;
  ::can_frame bad_law = law_frame(can::LawCode::MinTime, std::nullopt, tx);
  std::span<uint8_t, 8> d(bad_law.data, 8);
  can::set_bits(d, 12, 4, 9);  // no law 9
  bad_law.data[0] = can::e2e_crc(can::frame_spec(can::FrameId::OperatorLaw).data_id,
                                 std::span<const uint8_t>(bad_law.data, bad_law.len));
  node.on_frame(bad_law, 0);
  ::can_frame short_frame = law_frame(can::LawCode::MinTime, std::nullopt, tx);
  short_frame.len = 5;
  node.on_frame(short_frame, 0);
  ::can_frame bad_crc = law_frame(can::LawCode::MinTime, std::nullopt, tx);
  bad_crc.data[4] ^= 0x01;
  node.on_frame(bad_crc, 0);
  can::OperatorLaw l;
  EXPECT_FALSE(node.pop_law(l));
  const DecodeCounts& op = node.counters().op;
  EXPECT_EQ(op.by_status[static_cast<size_t>(can::DecodeStatus::OutOfRange)], 1u);
  EXPECT_EQ(op.by_status[static_cast<size_t>(can::DecodeStatus::WrongLength)], 1u);
  EXPECT_EQ(op.by_status[static_cast<size_t>(can::DecodeStatus::WrongCrc)], 1u);
  EXPECT_EQ(op.rejected(), 3u);
}

TEST(FwNodeLaw, LawChosenInHoldIsActiveAndTheStatusBitReportsIt) {
  LawRig r(ModeRequest::Hold);
  for (int i = 0; i < 3; ++i) r.cycle();
  ASSERT_EQ(r.ctl.mode(), Mode::Hold);
  EXPECT_EQ(r.status.law, 0) << "eq13 by default";
  r.send_law(can::LawCode::MinTime);
  const ControllerOutput o = r.cycle();
  ASSERT_EQ(r.results.size(), 1u);
  EXPECT_EQ(r.results[0], RequestResult::Accepted);
  EXPECT_EQ(o.law, Law::MinTime);
  EXPECT_EQ(r.status.law, 1);
  EXPECT_EQ(r.status.mode, can::ControllerMode::Hold) << "the law alone changes no mode";
  r.send_law(can::LawCode::Eq13);
  r.cycle();
  EXPECT_EQ(r.results.back(), RequestResult::Accepted);
  EXPECT_EQ(r.status.law, 0);
  EXPECT_EQ(r.ctl.counters().law_requests_refused, 0u);
}

TEST(FwNodeLaw, LawChangeAloneDuringAManeuverIsRefusedAndCountedWithANewTargetItIsApplied) {
  LawRig r(ModeRequest::Maneuver);
  for (int i = 0; i < 4; ++i) r.cycle();
  ASSERT_EQ(r.ctl.mode(), Mode::Maneuver);
  const uint64_t rejected_before = r.ctl.counters().requests_rejected;
  r.send_law(can::LawCode::MinTime);
  r.cycle();
  ASSERT_EQ(r.results.size(), 1u);
  EXPECT_EQ(r.results[0], RequestResult::LawInManeuver);
  EXPECT_EQ(r.ctl.law(), Law::Eq13);
  EXPECT_EQ(r.status.law, 0) << "the maneuver keeps its law";
  EXPECT_EQ(r.status.mode, can::ControllerMode::Maneuver);
  EXPECT_EQ(r.ctl.counters().law_requests_refused, 1u);
  EXPECT_EQ(r.ctl.counters().requests_rejected, rejected_before + 1);
  r.send_law(can::LawCode::Eq13);  // the active law: nothing to change, accepted
  r.cycle();
  EXPECT_EQ(r.results.back(), RequestResult::Accepted);
  EXPECT_EQ(r.ctl.counters().law_requests_refused, 1u);

  r.send_law(can::LawCode::MinTime, -20.0);  // a new maneuver: law and target together
  r.cycle();
  EXPECT_EQ(r.results.back(), RequestResult::Accepted);
  EXPECT_EQ(r.ctl.law(), Law::MinTime);
  EXPECT_EQ(r.status.law, 1);
  EXPECT_NEAR(r.status.target_rad, deg_to_rad(-20.0), 2e-6);
  EXPECT_EQ(r.status.mode, can::ControllerMode::Maneuver);
}

TEST(FwNodeLaw, EstimateFrameGoesOutWithTheStatusFramesAndCarriesTheOutputsEstimate) {
  FwNode node(NodeConfig{}, 0);
  ControllerOutput o;
  o.mode = Mode::Maneuver;
  ASSERT_TRUE(node.send_status(o, 0, 0));
  ASSERT_EQ(node.outbox().size(), 4u) << "ControllerStatus, Resistance, Loop, Estimate";
  EXPECT_EQ(node.outbox()[3].can_id, 0x303u);
  can::E2EReceiverState rx;
  can::ControllerEstimate e{can::EstimatorMode::Coasting, 9, 9, 9, 9};
  ASSERT_TRUE(can::accepted(can::decode(node.outbox()[3], rx, e)));
  EXPECT_EQ(e.state, can::EstimatorMode::Off) << "estimator off: state off, all 0";
  EXPECT_EQ(e.theta_hat_rad, 0.0);
  EXPECT_EQ(e.res_i_hat_ohm, 0.0);

  o.estimator_running = true;
  o.coasting = true;
  o.theta_hat_rad = deg_to_rad(-50.0);
  o.sigma_theta_rad = 0.004;
  o.bias_hat_rad = deg_to_rad(2.0);
  o.res_i_hat_ohm = 44.1;
  node.clear_outbox();
  ASSERT_TRUE(node.send_status(o, 0, 0));
  ASSERT_TRUE(can::accepted(can::decode(node.outbox()[3], rx, e)));
  EXPECT_EQ(e.state, can::EstimatorMode::Coasting);
  EXPECT_NEAR(e.theta_hat_rad, deg_to_rad(-50.0), 5e-6);
  EXPECT_NEAR(e.sigma_theta_rad, 0.004, 1e-4);
  EXPECT_NEAR(e.bias_hat_rad, deg_to_rad(2.0), 2.5e-4);
  EXPECT_NEAR(e.res_i_hat_ohm, 44.1, 0.25);

  // Which estimator state each output shows.
  ControllerOutput s;
  EXPECT_EQ(estimator_mode(s), can::EstimatorMode::Off);
  s.estimator_running = true;
  EXPECT_EQ(estimator_mode(s), can::EstimatorMode::FailedSafe) << "running, neither estimating nor coasting";
  s.estimating = true;
  EXPECT_EQ(estimator_mode(s), can::EstimatorMode::Estimating);
  s.estimating = false;
  s.coasting = true;
  EXPECT_EQ(estimator_mode(s), can::EstimatorMode::Coasting);
}

TEST(FwNodeLaw, ControllerWithTheEstimatorOnReportsItsRunningEstimate) {
  Params p;
  p.estimator.enabled = 1;
  const Physics ph{p};
  SafetyParams lim{};
  Controller ctl(ph, lim, ModeRequest::Hold, false);
  FwNode node(NodeConfig{}, 0);
  can::E2ESenderState a, rt, t;
  ControllerOutput o;
  const double rest = deg_to_rad(-14.08);  // HOLD's target: at rest there, a consistent stream
  for (uint16_t k = 0; k < 20; ++k) {
    feed_sample(node, k, rest, a, rt, t);
    o = ctl.step(node.take_input(0), 1.0);
  }
  ASSERT_TRUE(ctl.estimator() != nullptr) << "the estimator started from the first sample";
  node.clear_outbox();
  ASSERT_TRUE(node.send_status(o, 0, 0));
  can::E2EReceiverState rx;
  can::ControllerEstimate e;
  ASSERT_TRUE(can::accepted(can::decode(node.outbox()[3], rx, e)));
  EXPECT_EQ(e.state, can::EstimatorMode::Estimating);
  EXPECT_NEAR(e.theta_hat_rad, rest, 1e-3) << "at rest the estimate is the sample";
  EXPECT_NEAR(e.theta_hat_rad, ctl.estimator()->state().theta_rad, 1e-5) << "theta2, bias removed";
  EXPECT_NEAR(e.sigma_theta_rad, ctl.estimator()->sigma_theta_rad(), 1e-4);
  EXPECT_NEAR(e.res_i_hat_ohm, ctl.estimator()->state().res_i_ohm, 0.25);
  EXPECT_NEAR(e.res_i_hat_ohm, 43.6085, 1.0) << "Res_i starts at the model's";
}

}  // namespace
}  // namespace tether::fw
