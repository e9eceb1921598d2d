// The fault schedule (plant/fault_schedule.hpp) without sockets: the --fault syntax and its
// errors, the round trip of format_fault_spec, the due rule, the one value check shared with
// FaultInject, and a lockstep PlantNode with a schedule and an initial rate against a Plant
// stepped directly with mc/run.cpp's fault rule.
#include "plant/fault_schedule.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "common/physics.hpp"
#include "plant/plant_node.hpp"

namespace tether::plant {
namespace {

namespace cc = tether::can;
constexpr double kResMax = 1e4;

ScheduledFault parsed(const std::string& text) {
  ScheduledFault f;
  std::string err;
  EXPECT_TRUE(parse_fault_spec(text, kResMax, f, err)) << text << ": " << err;
  return f;
}

TEST(FaultSchedule, ParsesKindValueStartAndDuration) {
  ScheduledFault f = parsed("dropout@21600+600");
  EXPECT_EQ(f.kind, cc::FaultKind::SensorDropout);
  EXPECT_EQ(f.value, 0.0);
  EXPECT_EQ(f.start_s, 21600.0);
  EXPECT_EQ(f.duration_s, 600.0);
  f = parsed("stuck:-0.5@3600");
  EXPECT_EQ(f.kind, cc::FaultKind::SensorStuckAt);
  EXPECT_EQ(f.value, -0.5);
  EXPECT_EQ(f.start_s, 3600.0);
  EXPECT_EQ(f.duration_s, 0.0);  // to the end
  f = parsed("res-stuck:300@1e+3+2.5e+1");  // an exponent's '+' is not the duration's
  EXPECT_EQ(f.kind, cc::FaultKind::ActuatorStuckAt);
  EXPECT_EQ(f.value, 300.0);
  EXPECT_EQ(f.start_s, 1000.0);
  EXPECT_EQ(f.duration_s, 25.0);
  EXPECT_EQ(parsed("res-open@0").kind, cc::FaultKind::ActuatorStuckOpen);
  EXPECT_EQ(parsed("drift:1e-5@5+0").kind, cc::FaultKind::SensorDrift);
}

TEST(FaultSchedule, FormatParsesBackBitForBit) {
  for (const ScheduledFault& f :
       {ScheduledFault{cc::FaultKind::SensorBiasStep, 0.034906585039886591, 12345.000000000002, 600.1},
        ScheduledFault{cc::FaultKind::SensorNoiseBurst, 0.01, 1e20, 1e-7},
        ScheduledFault{cc::FaultKind::SensorOutOfRange, -10.0, 0.0, 0.0},
        ScheduledFault{cc::FaultKind::SensorStuckHold, 0.0, 3.0 / 7.0, 2.0 / 3.0},
        ScheduledFault{cc::FaultKind::ActuatorStuckAt, 299.99999999999994, 7200.0, 0.0}}) {
    const std::string s = format_fault_spec(f);
    const ScheduledFault g = parsed(s);
    EXPECT_EQ(g.kind, f.kind) << s;
    EXPECT_EQ(std::memcmp(&g.value, &f.value, sizeof f.value), 0) << s;
    EXPECT_EQ(std::memcmp(&g.start_s, &f.start_s, sizeof f.start_s), 0) << s;
    EXPECT_EQ(std::memcmp(&g.duration_s, &f.duration_s, sizeof f.duration_s), 0) << s;
  }
  EXPECT_EQ(format_fault_spec({cc::FaultKind::SensorDropout, 0.0, 21600.0, 600.0}), "dropout@21600+600");
  EXPECT_EQ(format_fault_spec({cc::FaultKind::SensorStuckAt, -0.5, 3600.0, 0.0}), "stuck:-0.5@3600");
}

TEST(FaultSchedule, MalformedSpecsAreOneLineErrors) {
  for (const char* bad : {"", "@", "dropout", "dropout@", "dropout@x", "dropout@-1", "dropout@5+",
                          "dropout@5+-1", "dropout@5+nan", "dropout@inf", "dropout@5+3+4",
                          "nosuch@5", "all@5", "all:0@5", "stuck@5", "stuck:@5", "stuck:abc@5",
                          "stuck:4@5", "stuck:nan@5", "bias:-3.2@5", "noise:-0.1@5", "noise:2@5",
                          "range:inf@5", "drift:0.1@5", "res-stuck:-1@5", "res-stuck:1e5@5",
                          "hold:1@5", "res-open:0@5", "dropout@0x10", "dropout:@5"}) {
    ScheduledFault f{cc::FaultKind::SensorBiasStep, 1.0, 2.0, 3.0};
    std::string err;
    EXPECT_FALSE(parse_fault_spec(bad, kResMax, f, err)) << bad;
    EXPECT_NE(err.find("--fault '" + std::string(bad) + "'"), std::string::npos) << err;
    EXPECT_EQ(err.find('\n'), std::string::npos) << err;
    EXPECT_EQ(f.kind, cc::FaultKind::SensorBiasStep);  // untouched
    EXPECT_EQ(f.value, 1.0);
  }
}

TEST(FaultSchedule, EntriesAreAppliedOnceInListOrderWhenTheirStartIsReached) {
  FaultSchedule s({{cc::FaultKind::SensorBiasStep, 0.1, 20.0, 0.0},
                   {cc::FaultKind::SensorDropout, 0.0, 10.0, 5.0},
                   {cc::FaultKind::SensorStuckHold, 0.0, 20.0 - 0.5e-9, 0.0},
                   {cc::FaultKind::ActuatorStuckOpen, 0.0, 20.0 + 2e-9, 0.0}});
  std::vector<cc::FaultKind> got;
  auto take = [&](const ScheduledFault& f) { got.push_back(f.kind); };
  s.apply_due(9.999, take);
  EXPECT_TRUE(got.empty());
  s.apply_due(10.0, take);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], cc::FaultKind::SensorDropout);
  s.apply_due(15.0, take);
  EXPECT_EQ(got.size(), 1u);  // never twice
  s.apply_due(20.0 - 1e-10, take);  // within kFaultStartTolerance_s of 20: both, in list order
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[1], cc::FaultKind::SensorBiasStep);
  EXPECT_EQ(got[2], cc::FaultKind::SensorStuckHold);
  EXPECT_EQ(s.pending(), 1u);
  s.apply_due(20.0, take);  // 2e-9 late: not yet
  EXPECT_EQ(s.pending(), 1u);
  s.apply_due(21.0, take);
  EXPECT_EQ(s.pending(), 0u);
  EXPECT_EQ(s.applied(), 4u);
  EXPECT_EQ(got.back(), cc::FaultKind::ActuatorStuckOpen);
}

TEST(FaultSchedule, TheScheduleAndFaultInjectFramesShareOneValueCheck) {
  Params p;
  p.actuator.res_u_max_ohm = 5000.0;
  PlantNode n(p, NodeConfig{});
  for (const cc::FaultKindInfo& i : cc::kFaultKinds) {
    if (i.kind == cc::FaultKind::All) continue;
    for (double v : {-10.0, -4.0, -3.0, -0.01, 0.0, 1e-3, 0.02, 0.5, 1.0, 2.0, 4.0, 4999.0, 5001.0}) {
      const bool valid = fault_value_valid(i.kind, v, p.actuator.res_u_max_ohm);
      cc::FaultInject m;
      m.enable = true;
      m.fault_kind = static_cast<uint8_t>(i.kind);
      m.value = v;
      EXPECT_EQ(n.apply_fault(m), valid) << i.name << " " << v;
      if (!fault_takes_value(i.kind)) continue;
      char spec[80];
      std::snprintf(spec, sizeof spec, "%s:%.17g@1", i.name, v);
      ScheduledFault f;
      std::string err;
      EXPECT_EQ(parse_fault_spec(spec, p.actuator.res_u_max_ohm, f, err), valid) << spec << " " << err;
    }
  }
}

// The rig's plant with a schedule gives, sample for sample, what a Plant stepped directly gives
// with the offline run's rule (mc/run.cpp: faults due at the step's start, before the reading).
TEST(FaultSchedule, ALockstepPlantNodeAppliesTheScheduleAsTheOfflineLoopDoes) {
  Params p;
  p.sensor.theta_noise_rad = 2e-5;
  p.sensor.rate_noise_rad_s = 1e-8;
  const double from = deg_to_rad(-82.82), rate = deg_to_rad(0.003);
  const std::vector<ScheduledFault> sched{{cc::FaultKind::SensorDropout, 0.0, 10.0, 5.0},
                                          {cc::FaultKind::SensorStuckAt, -0.5, 20.0, 3.0},
                                          {cc::FaultKind::SensorNoiseBurst, 0.01, 30.0, 4.0},
                                          {cc::FaultKind::ActuatorStuckAt, 300.0, 25.0, 12.0},
                                          {cc::FaultKind::SensorStuckHold, 0.0, 40.0, 0.0}};
  NodeConfig cfg;
  cfg.lockstep = true;
  cfg.from_rad = from;
  cfg.from_rate_rad_s = rate;
  cfg.faults = sched;
  PlantNode n(p, cfg);
  cc::E2ESenderState sp_state, step_state;
  n.tick(0);
  Plant ref(p, from, equilibrium_input(Physics(p), from));
  ref.set_initial_rate(rate);
  std::vector<bool> applied(sched.size(), false);
  std::vector<TelemetryRow> rows;
  int faulted_rows = 0, dropouts = 0;
  for (uint32_t k = 0; k <= 60; ++k) {
    for (const TelemetryRow& r : n.rows()) rows.push_back(r);
    n.rows().clear();
    n.outbox().clear();
    const double t = ref.state().t_s;
    for (size_t i = 0; i < sched.size(); ++i) {
      if (applied[i] || sched[i].start_s > t + 1e-9) continue;
      const ScheduledFault& f = sched[i];
      if (sensor_fault_of(f.kind) != SensorFault::None) ref.set_sensor_fault(sensor_fault_of(f.kind), f.value, f.duration_s);
      else ref.set_actuator_fault(actuator_fault_of(f.kind), f.value, f.duration_s);
      applied[i] = true;
    }
    const auto rd = ref.sense();
    ASSERT_EQ(rows.size(), k + 1u);
    const TelemetryRow& r = rows.back();
    EXPECT_EQ(r.t_s, t);
    EXPECT_EQ(r.theta_rad, ref.state().x.theta_rad) << k;
    EXPECT_EQ(r.rate_rad_s, ref.state().x.rate_rad_s) << k;
    EXPECT_EQ(r.sensor_fault, ref.sensor_fault().kind) << k;
    EXPECT_EQ(r.actuator_fault, ref.actuator_fault().kind) << k;
    EXPECT_EQ(r.res_applied_ohm, ref.actuator().applied.res_u_ohm) << k;
    ASSERT_EQ(rd.has_value(), !std::isnan(r.sensed_theta_rad)) << k;
    if (rd) {
      EXPECT_EQ(r.sensed_theta_rad, rd->theta_rad) << k;
    }
    if (r.sensor_fault != SensorFault::None || r.actuator_fault != ActuatorFault::None) ++faulted_rows;
    if (r.sensor_fault == SensorFault::Dropout) ++dropouts;
    // The controller's side: a setpoint, then the step.
    const double ohm = 200.0 + 3.0 * k;
    ::can_frame f{};
    cc::ResistorSetpoint sp;
    sp.res_u_ohm = ohm;
    ASSERT_EQ(cc::encode(sp, sp_state, f), cc::EncodeStatus::Ok);
    n.on_frame(f, k);
    cc::SimStep st;
    st.step_index = k;
    st.dt_s = 1.0;
    ASSERT_EQ(cc::encode(st, step_state, f), cc::EncodeStatus::Ok);
    n.on_frame(f, k);
    ref.command(ResistorInput{false, ohm});
    ref.step(1.0);
  }
  EXPECT_EQ(n.counters().faults_scheduled, sched.size());
  EXPECT_EQ(n.fault_schedule().pending(), 0u);
  EXPECT_EQ(dropouts, 5);  // t = 10..14: the 5 s duration
  EXPECT_GT(faulted_rows, 30);
  EXPECT_EQ(rows[0].rate_rad_s, rate);
}

TEST(FaultSchedule, WithoutAScheduleOrRateTheNodeIsUnchanged) {
  const Params p;
  NodeConfig cfg;
  cfg.lockstep = true;
  cfg.from_rad = deg_to_rad(-82.82);
  PlantNode n(p, cfg);
  n.tick(0);
  EXPECT_EQ(n.plant().state().x.rate_rad_s, 0.0);
  EXPECT_EQ(n.fault_schedule().entries().size(), 0u);
  EXPECT_EQ(n.counters().faults_scheduled, 0u);
  EXPECT_EQ(n.plant().sensor_fault().kind, SensorFault::None);
}

}  // namespace
}  // namespace tether::plant
