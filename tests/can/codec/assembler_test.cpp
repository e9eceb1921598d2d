// Multi-frame samples: split on the sender, joined by counter on the receiver.
#include <gtest/gtest.h>

#include "can/codec/assembler.hpp"

#include <cmath>
#include <limits>
#include <vector>
#include "can/codec/endpoint.hpp"

namespace tether::can {
namespace {

TEST(Assembler, SensorSampleSurvivesSplitEncodeDecodeJoin) {
  const SensorState s{513, 3600.25, -0.2457, 1.2e-5};
  const SensorFrames parts = split(s);
  Sender tx;
  Receiver rx;
  SensorAssembler join;
  std::array<::can_frame, 3> frames{};
  tx.encode(parts.angle, frames[0]);
  tx.encode(parts.rate, frames[1]);
  tx.encode(parts.time, frames[2]);
  int complete = 0;
  for (const auto& f : frames) {
    AnyMessage m;
    ASSERT_TRUE(accepted(rx.receive(f, m)));
    std::visit(
        [&](const auto& msg) {
          using T = std::decay_t<decltype(msg)>;
          if constexpr (std::is_same_v<T, SensorAngle> || std::is_same_v<T, SensorRate> ||
                        std::is_same_v<T, SensorTime>)
            complete += join.add(msg) ? 1 : 0;
        },
        m);
  }
  ASSERT_EQ(complete, 1);
  EXPECT_EQ(join.sample().sample_counter, 513);
  EXPECT_NEAR(join.sample().sim_time_s, 3600.25, 5e-4);
  EXPECT_NEAR(join.sample().theta_rad, -0.2457, 5e-8);
  EXPECT_NEAR(join.sample().rate_rad_s, 1.2e-5, 5e-10);
}

TEST(Assembler, PartsOfDifferentSamplesDoNotMixAndTheLossIsCounted) {
  SensorAssembler join;
  EXPECT_FALSE(join.add(SensorAngle{1, 0.1}));
  EXPECT_FALSE(join.add(SensorRate{1, 0.01}));
  EXPECT_FALSE(join.add(SensorAngle{2, 0.2}));  // sample 1 never completes
  EXPECT_EQ(join.tracker().incomplete(), 1u);
  EXPECT_FALSE(join.add(SensorTime{2, 2.0}));
  EXPECT_TRUE(join.add(SensorRate{2, 0.02}));
  EXPECT_EQ(join.sample().sample_counter, 2);
  EXPECT_EQ(join.sample().theta_rad, 0.2);
  EXPECT_EQ(join.sample().rate_rad_s, 0.02);
  EXPECT_EQ(join.sample().sim_time_s, 2.0);
  EXPECT_EQ(join.tracker().complete(), 1u);
}

TEST(Assembler, RepeatedPartDoesNotCompleteASample) {
  SensorAssembler join;
  EXPECT_FALSE(join.add(SensorAngle{5, 0.1}));
  EXPECT_FALSE(join.add(SensorAngle{5, 0.1}));
  EXPECT_FALSE(join.add(SensorRate{5, 0.1}));
  EXPECT_TRUE(join.add(SensorTime{5, 0.1}));
}

TEST(Assembler, TelemetryAndControllerReportRoundTripThroughSplitAndJoin) {
  const PlantTelemetry t{9, -1.25, 570.5, 712.0, 545.38, true, false, true, false};
  const auto tp = split(t);
  TelemetryAssembler tj;
  EXPECT_FALSE(tj.add(tp.actuator));
  ASSERT_TRUE(tj.add(tp.electrical));
  EXPECT_EQ(tj.sample().current_A, -1.25);
  EXPECT_EQ(tj.sample().power_W, 712.0);
  EXPECT_EQ(tj.sample().res_applied_ohm, 545.38);
  EXPECT_TRUE(tj.sample().setpoint_lost);
  EXPECT_TRUE(tj.sample().fault_active);

  const ControllerReport r{4, ControllerMode::Maneuver, -0.25, SaturationCode::Low, 3, 0.0, -1169.0, 2, 850};
  const auto rp = split(r);
  ReportAssembler rj;
  EXPECT_FALSE(rj.add(rp.loop));
  EXPECT_FALSE(rj.add(rp.status));
  ASSERT_TRUE(rj.add(rp.resistance));
  EXPECT_EQ(rj.sample().mode, ControllerMode::Maneuver);
  EXPECT_EQ(rj.sample().saturation, SaturationCode::Low);
  EXPECT_EQ(rj.sample().res_u_unclamped_ohm, -1169.0);
  EXPECT_EQ(rj.sample().worst_exec_us, 850u);
  EXPECT_EQ(rj.sample().fault_flags, 3);
}

}  // namespace
}  // namespace tether::can

namespace tether::can {
namespace {

TEST(SenderMultiFrame, SensorSampleEncodesAllThreePartsOrNone) {
  Sender tx;
  std::array<::can_frame, 3> f{};
  ASSERT_EQ(tx.encode(SensorState{3, 10.0, 0.5, 1e-4}, f), EncodeStatus::Ok);
  EXPECT_EQ(f[0].can_id, 0x110u);
  EXPECT_EQ(f[1].can_id, 0x111u);
  EXPECT_EQ(f[2].can_id, 0x112u);
  std::array<::can_frame, 3> g{};
  EXPECT_EQ(tx.encode(SensorState{4, 11.0, 0.5, std::nan("")}, g), EncodeStatus::NotANumber);
  EXPECT_EQ(g[0].can_id, 0u);  // nothing written
  ASSERT_EQ(tx.encode(SensorState{5, 12.0, 0.5, 1.0}, g), EncodeStatus::Clamped);  // rate > 0.13
  for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(g[k].data[1] & 0x0F, 1) << k;  // the NaN sample moved no counter
  Receiver rx;
  SensorAssembler join;
  int complete = 0;
  for (const auto& fr : f) {
    AnyMessage m;
    ASSERT_TRUE(accepted(rx.receive(fr, m)));
    std::visit([&](const auto& msg) {
      if constexpr (requires { join.add(msg); }) complete += join.add(msg);
    }, m);
  }
  EXPECT_EQ(complete, 1);
  EXPECT_EQ(join.sample().sample_counter, 3);
}

TEST(SenderMultiFrame, TelemetryAndReportEncodeToTheirFrames) {
  Sender tx;
  std::array<::can_frame, 2> t{};
  ASSERT_EQ(tx.encode(PlantTelemetry{1, 1.0, 500.0, 600.0, 545.0, false, false, false, false}, t), EncodeStatus::Ok);
  EXPECT_EQ(t[0].can_id, 0x400u);
  EXPECT_EQ(t[1].can_id, 0x401u);
  std::array<::can_frame, 3> r{};
  ControllerReport rep{};
  rep.res_u_unclamped_ohm = -std::numeric_limits<double>::infinity();
  ASSERT_EQ(tx.encode(rep, r), EncodeStatus::Clamped);
  EXPECT_EQ(r[0].can_id, 0x300u);
  EXPECT_EQ(r[2].can_id, 0x302u);
}

// ---- SensorJoiner: the reorder-tolerant join -------------------------------------------------
using Join = SensorJoiner::Result;

void add_sample(SensorJoiner& j, uint16_t k, double t, std::vector<Join>* results = nullptr) {
  const Join a = j.add(SensorAngle{k, 0.01 * k});
  const Join b = j.add(SensorRate{k, 1e-4 * k});
  const Join c = j.add(SensorTime{k, t});
  if (results != nullptr) *results = {a, b, c};
}

TEST(SensorJoiner, PartsInAnyOrderCompleteOnceAndAreTakenOnce) {
  SensorJoiner j;
  EXPECT_EQ(j.add(SensorTime{7, 7.0}), Join::Partial);
  EXPECT_EQ(j.add(SensorRate{7, -2.5e-4}), Join::Partial);
  EXPECT_FALSE(j.pending());
  EXPECT_EQ(j.add(SensorAngle{7, -1.25}), Join::New);
  SensorState s;
  ASSERT_TRUE(j.take(s));
  EXPECT_EQ(s.sample_counter, 7);
  EXPECT_EQ(s.theta_rad, -1.25);
  EXPECT_EQ(s.rate_rad_s, -2.5e-4);
  EXPECT_EQ(s.sim_time_s, 7.0);
  EXPECT_FALSE(j.take(s)) << "handed over once";
  EXPECT_EQ(j.counters().complete, 1u);
}

TEST(SensorJoiner, InterleavedSamplesJoinByCounterAndTheNewestSupersedes) {
  SensorJoiner j;
  j.add(SensorAngle{1, 0.1});
  j.add(SensorAngle{2, 0.2});
  j.add(SensorRate{1, 1e-4});
  j.add(SensorRate{2, 2e-4});
  EXPECT_EQ(j.add(SensorTime{1, 1.0}), Join::New);
  EXPECT_EQ(j.add(SensorTime{2, 2.0}), Join::New);
  SensorState s;
  ASSERT_TRUE(j.take(s));
  EXPECT_EQ(s.sample_counter, 2);
  EXPECT_EQ(s.theta_rad, 0.2);
  EXPECT_EQ(j.counters().superseded, 1u);
  EXPECT_EQ(j.counters().complete, 2u);
  EXPECT_EQ(j.counters().incomplete, 0u);
}

TEST(SensorJoiner, RepublicationOfTheLastDeliveredSampleIsNotDeliveredAgain) {
  SensorJoiner j;
  add_sample(j, 5, 5.0);
  SensorState s;
  ASSERT_TRUE(j.take(s));
  std::vector<Join> r;
  add_sample(j, 5, 5.0, &r);
  EXPECT_EQ(r.back(), Join::Republished);
  EXPECT_FALSE(j.pending());
  EXPECT_EQ(j.counters().republished, 1u);
  add_sample(j, 6, 6.0, &r);
  EXPECT_EQ(r.back(), Join::New);
}

TEST(SensorJoiner, OlderPartialSamplesAreDroppedWhenANewerOneCompletes) {
  SensorJoiner j;
  j.add(SensorAngle{3, 0.3});  // sample 3 never completes
  j.add(SensorAngle{65535, 0.3});  // 16-bit serial arithmetic: 65535 is 5 before 4
  add_sample(j, 4, 4.0);
  EXPECT_EQ(j.counters().incomplete, 2u) << "3 and 65535 are older than 4";
  add_sample(j, 0, 65536.0);  // after the wrap: 0 is newer than 65535, older than 4
  EXPECT_EQ(j.counters().complete, 2u);
}

TEST(SensorJoiner, AFifthPartialSampleEvictsTheOldestSlot) {
  SensorJoiner j;
  for (uint16_t k = 10; k < 14; ++k) j.add(SensorAngle{k, 0.0});
  EXPECT_EQ(j.counters().incomplete, 0u);
  j.add(SensorRate{11, 0.0});  // 11 is now younger than 10
  j.add(SensorAngle{14, 0.0});  // evicts 10, the oldest
  EXPECT_EQ(j.counters().incomplete, 1u);
  j.add(SensorRate{10, 0.0});  // 10 starts afresh: evicts 12
  EXPECT_EQ(j.counters().incomplete, 2u);
  EXPECT_EQ(j.add(SensorTime{11, 11.0}), Join::New) << "11 kept its two parts";
  EXPECT_EQ(j.counters().incomplete, 3u) << "partial 10 is older than 11: dropped";
}

}  // namespace
}  // namespace tether::can
