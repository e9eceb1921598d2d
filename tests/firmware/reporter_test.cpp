// Reporter and StallWatch with synthetic wall times and a logger writing into a string: the
// telemetry row keeps the newest sample, the commanded range, throttled warnings counted and
// summarised, progress lines, operator outcomes and stalls.
#include <gtest/gtest.h>

#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <string>

#include "common/physics.hpp"
#include "firmware/reporter.hpp"

namespace tether::fw {
namespace {

constexpr int64_t kReporterS = 1'000'000'000;

struct Captured {
  std::ostringstream text;
  std::shared_ptr<spdlog::logger> log;
  Captured() {
    auto sink = std::make_shared<spdlog::sinks::ostream_sink_st>(text);
    log = std::make_shared<spdlog::logger>("test", sink);
    log->set_pattern("%l %v");
    log->set_level(spdlog::level::trace);
  }
  std::string take() {
    log->flush();
    std::string s = text.str();
    text.str("");
    return s;
  }
};

int lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

SensedInput sample(uint16_t k, double t_s, double theta_rad) {
  SensedInput in;
  in.has_sample = true;
  in.sample_counter = k;
  in.sample_time_s = t_s;
  in.x = TetherState{theta_rad, 0.0};
  return in;
}

// The controller's output of a cycle whose sample (if any) it accepted (used) or not.
ControllerOutput output(Mode m, double res_u_ohm, bool valid = true, bool sample_used = true) {
  ControllerOutput o;
  o.mode = m;
  o.setpoint_valid = valid;
  o.command = ResistorInput{false, res_u_ohm};
  o.sample_used = sample_used;
  o.sample_time_plausible = sample_used;
  return o;
}

TEST(Reporter, RowsKeepTheNewestSampleWhenACycleHasNone) {
  Captured c;
  Reporter r(*c.log, 0);
  const ControllerCounters cc;
  EXPECT_EQ(r.setpoint_counter(), 0u);
  TelemetryRow row = r.cycle(sample(4, 4.0, deg_to_rad(-80.0)), output(Mode::Hold, 500.0), cc, 2, 1500, 0);
  EXPECT_EQ(row.sample, 4u);
  EXPECT_DOUBLE_EQ(row.t_s, 4.0);
  EXPECT_NEAR(row.theta_deg, -80.0, 1e-12);
  EXPECT_EQ(row.cycle_slips, 2u);
  EXPECT_EQ(row.exec_ns, 1500);
  row = r.cycle(SensedInput{}, output(Mode::Hold, 510.0), cc, 2, 0, 1);
  EXPECT_EQ(row.sample, 4u) << "the last sample";
  EXPECT_EQ(r.setpoint_counter(), 4u);
  EXPECT_DOUBLE_EQ(r.last_sample_time_s(), 4.0);
}

TEST(Reporter, RejectedSamplesAreNeitherInTheRowsNorInTheFinalTime) {
  // A forged far-future SensorTime (the controller rejects it: time fault, not used) and an
  // invalid reading must not show as the run's time, sample or angle.
  Captured c;
  Reporter r(*c.log, 0);
  const ControllerCounters cc;
  r.cycle(sample(7, 70.0, deg_to_rad(-60.0)), output(Mode::Maneuver, 500.0), cc, 0, 0, 0);
  ControllerOutput rejected = output(Mode::Safe, 545.0, true, false);
  TelemetryRow row = r.cycle(sample(8, 6.0e7, deg_to_rad(-60.1)), rejected, cc, 0, 0, 1);
  EXPECT_DOUBLE_EQ(row.t_s, 70.0) << "the forged time is not reported";
  EXPECT_EQ(row.sample, 7u);
  EXPECT_NEAR(row.theta_deg, -60.0, 1e-12);
  rejected.sample_time_plausible = true;  // a plausible time with a rejected reading: not reported either
  row = r.cycle(sample(9, 90.0, std::nan("")), rejected, cc, 0, 0, 2);
  EXPECT_DOUBLE_EQ(row.t_s, 70.0);
  EXPECT_NEAR(row.theta_deg, -60.0, 1e-12);
  EXPECT_DOUBLE_EQ(r.last_sample_time_s(), 70.0);
  EXPECT_NEAR(r.last_theta_rad(), deg_to_rad(-60.0), 1e-15);
  EXPECT_EQ(r.setpoint_counter(), 7u);
  EXPECT_EQ(r.samples_not_reported(), 2u);
  row = r.cycle(sample(10, 100.0, deg_to_rad(-60.2)), output(Mode::Safe, 545.0), cc, 0, 0, 3);
  EXPECT_DOUBLE_EQ(row.t_s, 100.0) << "the next accepted sample is reported";
  EXPECT_EQ(row.sample, 10u);
  EXPECT_DOUBLE_EQ(r.last_sample_time_s(), 100.0);
}

TEST(Reporter, RowsShowNoSampleBeforeTheFirstAcceptedOne) {
  Captured c;
  Reporter r(*c.log, 0);
  const ControllerCounters cc;
  const TelemetryRow row = r.cycle(sample(3, 6.0e7, 0.1), output(Mode::Boot, 0.0, false, false), cc, 0, 0, 0);
  EXPECT_FALSE(r.have_sample());
  EXPECT_EQ(row.t_s, 0.0);
  EXPECT_EQ(row.sample, 0u);
  EXPECT_EQ(r.last_sample_time_s(), 0.0);
}

TEST(Reporter, CommandedRangeCountsOnlyValidClosedCircuitSetpoints) {
  Captured c;
  Reporter r(*c.log, 0);
  const ControllerCounters cc;
  EXPECT_EQ(r.min_cmd_ohm(), 0.0) << "none commanded";
  EXPECT_EQ(r.max_cmd_ohm(), 0.0);
  r.cycle(SensedInput{}, output(Mode::Boot, 9999.0, false), cc, 0, 0, 0);
  ControllerOutput open = output(Mode::Safe, 8888.0);
  open.command.open_circuit = true;
  r.cycle(SensedInput{}, open, cc, 0, 0, 0);
  EXPECT_EQ(r.max_cmd_ohm(), 0.0);
  r.cycle(SensedInput{}, output(Mode::Maneuver, 700.0), cc, 0, 0, 0);
  r.cycle(SensedInput{}, output(Mode::Maneuver, 300.0), cc, 0, 0, 0);
  r.cycle(SensedInput{}, output(Mode::Maneuver, 450.0), cc, 0, 0, 0);
  EXPECT_EQ(r.min_cmd_ohm(), 300.0);
  EXPECT_EQ(r.max_cmd_ohm(), 700.0);
}

TEST(Reporter, ModeChangesAreThrottledAndTheNextLineSaysHowManyThereWere) {
  Captured c;
  Reporter r(*c.log, 0);
  const ControllerCounters cc;
  r.cycle(SensedInput{}, output(Mode::Standby, 1.0), cc, 0, 0, 0);
  std::string s = c.take();
  EXPECT_EQ(lines(s), 1) << s;
  EXPECT_NE(s.find("mode boot -> standby"), std::string::npos) << s;
  // Three more changes within the second: not logged.
  r.cycle(SensedInput{}, output(Mode::Hold, 1.0), cc, 0, 0, kReporterS / 4);
  r.cycle(SensedInput{}, output(Mode::Safe, 1.0), cc, 0, 0, kReporterS / 2);
  r.cycle(SensedInput{}, output(Mode::Hold, 1.0), cc, 0, 0, 3 * kReporterS / 4);
  EXPECT_EQ(c.take(), "");
  r.cycle(SensedInput{}, output(Mode::Maneuver, 1.0), cc, 0, 0, kReporterS);
  s = c.take();
  EXPECT_NE(s.find("mode hold -> maneuver"), std::string::npos) << s;
  EXPECT_NE(s.find("[4 mode changes in the last second]"), std::string::npos) << s;
}

TEST(Reporter, SensorRejectionWarningsAreThrottledTo5s) {
  Captured c;
  Reporter r(*c.log, 0);
  ControllerCounters cc;
  cc.e2e_rejected_frames = 3;
  SensedInput bad;
  bad.e2e_rejected = 1;
  int warned = 0;
  for (int64_t t = 0; t < 10 * kReporterS; t += kReporterS / 10) {
    r.cycle(bad, output(Mode::Hold, 1.0), cc, 0, 0, t);
    const std::string s = c.take();
    if (s.find("warning sensor frames rejected by E2E") != std::string::npos) ++warned;
  }
  EXPECT_EQ(warned, 2) << "at 0 s and 5 s";
}

TEST(Reporter, ProgressLineEveryTenSecondsOfWallTime) {
  Captured c;
  Reporter r(*c.log, 0);
  const ControllerCounters cc;
  int progress = 0;
  for (int64_t t = 0; t <= 35 * kReporterS; t += kReporterS) {
    r.cycle(sample(1, 3600.0, deg_to_rad(-14.08)), output(Mode::Hold, 545.38), cc, 0, 0, t);
    const std::string s = c.take();
    if (s.find("t = 3600 s (1.00 h) theta = -14.080 deg res_u = 545.38 Ohm mode hold") !=
        std::string::npos) {
      ++progress;
    }
  }
  EXPECT_EQ(progress, 3) << "at 10, 20 and 30 s";
}

TEST(Reporter, OperatorOutcomesAreLoggedAndCounted) {
  Captured c;
  Reporter r(*c.log, 0);
  OperatorRequest q;
  q.mode = ModeRequest::Maneuver;
  r.operator_request(q, RequestResult::Accepted, Mode::Maneuver, deg_to_rad(-20.0), 0, 0);
  std::string s = c.take();
  EXPECT_NE(s.find("info operator: mode maneuver target kept gains kept -> accepted (mode maneuver, "
                   "target -20.000 deg)"),
            std::string::npos)
      << s;
  r.operator_request(q, RequestResult::BadTarget, Mode::Maneuver, 0.0, 1, 2 * kReporterS);
  s = c.take();
  EXPECT_NE(s.find("warning operator command rejected: bad target (rejected so far: 1)"),
            std::string::npos)
      << s;
  EXPECT_EQ(r.requests(RequestResult::Accepted), 1u);
  EXPECT_EQ(r.requests(RequestResult::BadTarget), 1u);
}

TEST(Reporter, RowsCarryTheEstimateAndTheLawInColumnsAfterTheOriginalOnes) {
  Captured c;
  Reporter r(*c.log, 0);
  const ControllerCounters cc;
  ControllerOutput o = output(Mode::Maneuver, 300.0);
  o.law = Law::MinTime;
  TelemetryRow row = r.cycle(sample(1, 1.0, deg_to_rad(-50.0)), o, cc, 0, 0, 0);
  EXPECT_EQ(row.est_state, can::EstimatorMode::Off);
  EXPECT_EQ(row.theta_hat_deg, 0.0) << "estimator off: 0";
  EXPECT_EQ(row.law, Law::MinTime);
  o.estimator_running = true;
  o.coasting = true;
  o.theta_hat_rad = deg_to_rad(-49.5);
  o.sigma_theta_rad = deg_to_rad(0.25);
  o.bias_hat_rad = deg_to_rad(2.0);
  o.res_i_hat_ohm = 45.25;
  row = r.cycle(sample(2, 2.0, deg_to_rad(-50.0)), o, cc, 0, 0, 1);
  EXPECT_EQ(row.est_state, can::EstimatorMode::Coasting);
  EXPECT_NEAR(row.theta_hat_deg, -49.5, 1e-12) << "full precision, not the frame's";
  EXPECT_NEAR(row.sigma_theta_deg, 0.25, 1e-12);
  EXPECT_NEAR(row.bias_hat_deg, 2.0, 1e-12);
  EXPECT_EQ(row.res_i_hat_ohm, 45.25);

  const std::string header = telemetry_csv_header();
  EXPECT_EQ(header.rfind("t_s,ctrl_time_s,sample,theta_deg,", 0), 0u) << "the original columns first";
  const std::string tail = ",exec_us,est_state,theta_hat_deg,sigma_theta_deg,bias_hat_deg,res_i_hat_ohm,law";
  ASSERT_GE(header.size(), tail.size());
  EXPECT_EQ(header.substr(header.size() - tail.size()), tail);
  char buf[512];
  const int n = format_telemetry_row(row, buf, sizeof buf);
  ASSERT_GT(n, 0);
  const std::string line(buf, static_cast<size_t>(n));
  EXPECT_EQ(std::count(line.begin(), line.end(), ','), std::count(header.begin(), header.end(), ',')) << line;
  EXPECT_NE(line.find(",coasting,-49.500000000,0.250000000,2.000000000,45.250000,mintime"), std::string::npos)
      << line;
}

TEST(Reporter, RefusedLawRequestsAreCountedByTheirReason) {
  Captured c;
  Reporter r(*c.log, 0);
  OperatorRequest q;
  q.set_law = true;
  q.law = Law::MinTime;
  r.operator_request(q, RequestResult::LawInManeuver, Mode::Maneuver, 0.0, 1, 0);
  const std::string s = c.take();
  EXPECT_NE(s.find("warning operator command rejected: law change during a maneuver"), std::string::npos) << s;
  EXPECT_EQ(r.requests(RequestResult::LawInManeuver), 1u);
  EXPECT_EQ(r.requests(RequestResult::Accepted), 0u);
  r.operator_request(q, RequestResult::Accepted, Mode::Hold, deg_to_rad(-14.08), 1, 2 * kReporterS);
  const std::string a = c.take();
  EXPECT_NE(a.find("-> accepted (mode hold, target -14.080 deg), law mintime"), std::string::npos) << a;
}

TEST(StallWatch, AGapLongerThanTheLimitIsAStallReportedOnce) {
  Captured c;
  StallWatch w(*c.log, kReporterS);
  w.tick(1);
  w.tick(kReporterS);
  EXPECT_FALSE(w.take_pending());
  w.tick(kReporterS + 3 * kReporterS / 2);
  EXPECT_TRUE(w.take_pending());
  EXPECT_FALSE(w.take_pending()) << "handed to one cycle";
  EXPECT_EQ(w.stalls(), 1u);
  EXPECT_EQ(w.longest_ns(), 3 * kReporterS / 2);
  EXPECT_NE(c.take().find("stalled for 1.500 s"), std::string::npos);
}

}  // namespace
}  // namespace tether::fw
