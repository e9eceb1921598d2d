// Offline runs: the Fig. 6 maneuver reproduced through the rig's Plant and Controller, the
// model/truth split (a 10 % longer true tether), faults reaching the controller, and the
// statistics of the summary (Wilson interval, nearest-rank percentiles, criteria, JUnit).
#include <gtest/gtest.h>

#include <cmath>

#include "common/physics.hpp"
#include "common/simulate.hpp"
#include "mc/campaign.hpp"
#include "mc/run.hpp"
#include "mc/summary.hpp"

namespace tether::mc {
namespace {

Campaign fig6(const std::string& extra = "", double hours = 25) {
  Campaign c;
  std::string err;
  const std::string text = "[campaign]\nname = \"fig6\"\nruns = 10\nseed = 3\nfrom_deg = -82.82\n"
                           "to_deg = -14.08\nwn_rad_s = 1.7e-4\nzeta = 1\nhours = " +
                           std::to_string(hours) + "\ncriteria = [\"ok_fraction >= 0.9\"]\n" + extra;
  EXPECT_TRUE(parse_campaign(text, "fig6.toml", c, err)) << err;
  c.path = "fig6.toml";
  return c;
}

TEST(RunOffline, ReproducesTheFig6ManeuverOfThePaper) {
  const Campaign c = fig6();
  const RunResult r = run_offline(c, draw_run(c, 0));
  EXPECT_TRUE(r.ok) << r.reason;
  EXPECT_NEAR(r.settle_time_h, 14.54, 0.01);  // README table, 1 s sampling
  EXPECT_LT(r.final_error_deg, 0.1);
  EXPECT_NEAR(r.min_res_u_ohm, 106.5, 0.1);
  EXPECT_NEAR(r.max_res_u_ohm, 545.4, 0.1);
  EXPECT_EQ(r.saturated_s, 0.0);
  EXPECT_EQ(r.safe_s, 0.0);
  // the same plant and law as tether-sim maneuver, up to the controller's BOOT/STANDBY lead-in
  // and the wire's rounding
  const Physics ph(c.nominal);
  const ManeuverResult m = simulate_maneuver(ph, deg_to_rad(-82.82), deg_to_rad(-14.08),
                                             ControlGains::from(1.0, 1.7e-4), c.duration_s, 1.0, {});
  EXPECT_NEAR(r.final_theta_deg, rad_to_deg(m.final_theta_rad), 1e-3);
}

TEST(RunOffline, WithoutDispersionsEveryRunIsTheSame) {
  const Campaign c = fig6("", 2);
  const RunResult a = run_offline(c, draw_run(c, 0)), b = run_offline(c, draw_run(c, 7));
  EXPECT_NE(a.seed, b.seed);
  EXPECT_EQ(a.final_theta_deg, b.final_theta_deg);
  EXPECT_EQ(a.settle_time_h, b.settle_time_h);
}

TEST(RunOffline, ALongerTrueTetherThanTheModelMissesTheTarget) {
  // README (Model errors): a 10 % longer true tether ends at -9.65 deg under the paper's law
  // (Eq. 13 subtracting the model's Res_i: estimator.law_res_i = 0)
  const Campaign c = fig6("[params.tether]\nlength_m = 5500\n[params.estimator]\nlaw_res_i = 0\n");
  const RunResult r = run_offline(c, draw_run(c, 0));
  EXPECT_FALSE(r.ok);
  EXPECT_NEAR(r.final_theta_deg, -9.65, 0.05);
  EXPECT_EQ(r.reason, "final error above the settle tolerance");
}

TEST(RunOffline, ALongerTrueTetherSettlesWithTheLawOnTheEstimatedResI) {
  // With the estimator on, Eq. 13 subtracts its Res_i by default (firmware/controller.hpp).
  const Campaign c = fig6("[params.tether]\nlength_m = 5500\n[params.estimator]\nenabled = 1\n");
  const RunResult r = run_offline(c, draw_run(c, 0));
  EXPECT_TRUE(r.ok) << r.reason << " final " << r.final_theta_deg;
  EXPECT_NEAR(r.final_theta_deg, -14.08, 0.1);
}

TEST(RunOffline, ASensorDropoutSendsTheControllerToSafeAndItRecovers) {
  // The raw-sample controller (with the estimator, the default, the dropout is coasted through).
  const Campaign c = fig6("[[fault]]\nkind = \"sensor.dropout\"\nduration_s = 60\nprobability = 1\n"
                          "t_min_h = 1\nt_max_h = 1\n[params.estimator]\nenabled = 0\n");
  const RunSetup s = draw_run(c, 0);
  ASSERT_EQ(s.faults.size(), 1u);
  EXPECT_EQ(s.faults[0].t_s, 3600.0);
  const RunResult r = run_offline(c, s);
  EXPECT_GT(r.safe_s, 60.0);   // stale after 3 cycles, 10 healthy ones to leave
  EXPECT_LT(r.safe_s, 200.0);
  EXPECT_TRUE(r.ok) << r.reason << " final error " << r.final_error_deg;
}

TEST(RunOffline, AnInitialRateChangesTheTransientAndTheLawStillSettles) {
  const Campaign rest = fig6();
  const Campaign moving = fig6("[initial]\nrate_deg_s = 2e-3\n");
  const RunSetup s = draw_run(moving, 0);
  EXPECT_EQ(s.from_rate_deg_s, 2e-3);
  const RunResult a = run_offline(rest, draw_run(rest, 0)), b = run_offline(moving, s);
  EXPECT_EQ(b.from_rate_deg_s, 2e-3);
  EXPECT_TRUE(b.ok) << b.reason;
  EXPECT_NE(a.settle_time_h, b.settle_time_h);
  // a rate towards the target (from -82.82 up to -14.08 deg) arrives earlier
  EXPECT_LT(b.settle_time_h, a.settle_time_h);
}

TEST(Summary, WilsonIntervalMatchesTheClosedForm) {
  const Interval a = wilson95(0, 10);
  EXPECT_NEAR(a.lo, 0.0, 1e-12);
  EXPECT_NEAR(a.hi, 0.27753, 1e-5);
  const Interval b = wilson95(5, 10);
  EXPECT_NEAR(b.lo, 0.23659, 1e-5);
  EXPECT_NEAR(b.hi, 0.76341, 1e-5);
  const Interval d = wilson95(990, 1000);
  EXPECT_LT(d.lo, 0.99);
  EXPECT_GT(d.hi, 0.99);
  EXPECT_NEAR(d.lo, 0.981691, 1e-6);  // computed independently (Python)
}

TEST(Summary, PercentilesAreNearestRank) {
  std::vector<double> v;
  for (int i = 100; i >= 1; --i) v.push_back(i);
  EXPECT_EQ(percentile_nearest_rank(v, 0.5), 50.0);
  EXPECT_EQ(percentile_nearest_rank(v, 0.9), 90.0);
  EXPECT_EQ(percentile_nearest_rank(v, 0.99), 99.0);
  EXPECT_EQ(percentile_nearest_rank({3.0}, 0.99), 3.0);
  EXPECT_EQ(percentile_nearest_rank({1.0, 2.0, 3.0}, 0.5), 2.0);
}

TEST(Summary, CriteriaPassOrFailAndJUnitSaysWhich) {
  const Campaign c = fig6("", 2);
  std::vector<RunResult> runs(10);
  for (size_t i = 0; i < runs.size(); ++i) {
    runs[i].index = i;
    runs[i].ok = i != 3;
    runs[i].final_error_deg = i == 3 ? 5.0 : 0.01;
    runs[i].reason = i == 3 ? "final error above the settle tolerance" : "";
  }
  Json s = summarize(c, runs, true);
  EXPECT_EQ(s["ok"], 9);
  EXPECT_EQ(s["ok_fraction"], 0.9);
  EXPECT_TRUE(summary_passed(s));
  EXPECT_EQ(s["worst"][0]["index"], 3);
  EXPECT_EQ(s["worst"][0]["rerun"], "tether-mc run fig6.toml --only 3 --out rerun-3");
  EXPECT_EQ(junit_xml(c, s).find("<failure"), std::string::npos);
  runs[4].ok = false;
  s = summarize(c, runs, true);
  EXPECT_FALSE(summary_passed(s));
  EXPECT_NE(junit_xml(c, s).find("<failure message=\"ok_fraction &gt;= 0.9: value 0.8\""), std::string::npos)
      << junit_xml(c, s);
  // a shard's summary evaluates nothing
  s = summarize(c, runs, false);
  EXPECT_TRUE(s["pass"].is_null());
}

TEST(Summary, RunRecordsRoundTripExactly) {
  const Campaign c = fig6("[[dispersion]]\nkey = \"tether.length_m\"\ndist = \"normal\"\nrel_sigma = 0.01\n", 0.5);
  const RunResult r = run_offline(c, draw_run(c, 4));
  RunResult back;
  std::string err;
  ASSERT_TRUE(run_from_json(c, Json::parse(json_line(run_json(c, r))), back, err)) << err;
  EXPECT_EQ(json_line(run_json(c, back)), json_line(run_json(c, r)));
  EXPECT_EQ(back.values, r.values);
  EXPECT_EQ(back.final_theta_deg, r.final_theta_deg);
}

// tether-plant takes --rate-deg-s in [-1, 1]: a campaign whose initial-rate draws (mean +
// sigma z, |z| <= kNormalAbsMax) can leave it is not rig-capable, with the reason, and the
// summary's rig re-run is null; one whose draws all stay inside is.
TEST(Summary, RigCapableOnlyWhenTheInitialRateDrawsStayInThePlantsRange) {
  Campaign c = fig6("[initial]\nrate_deg_s = 0.1\nrate_sigma_deg_s = 0.1\n");  // reach 0.966 deg/s
  std::string why;
  EXPECT_TRUE(rig_capable(c, &why)) << why;
  c.rate_mean_rad_s = deg_to_rad(-1.0);  // exactly the bound, no dispersion
  c.rate_sigma_rad_s = 0.0;
  EXPECT_TRUE(rig_capable(c, &why)) << why;
  c.rate_mean_rad_s = deg_to_rad(1.5);
  EXPECT_FALSE(rig_capable(c, &why));
  EXPECT_NE(why.find("[1.5, 1.5] deg/s"), std::string::npos) << why;
  c.rate_mean_rad_s = deg_to_rad(0.5);
  c.rate_sigma_rad_s = deg_to_rad(0.1);  // 0.5 + 8.66 x 0.1 > 1
  why.clear();
  EXPECT_FALSE(rig_capable(c, &why));
  EXPECT_NE(why.find("initial rate draws can reach"), std::string::npos) << why;
  EXPECT_NE(why.find("--rate-deg-s range [-1, 1] deg/s"), std::string::npos) << why;
  EXPECT_EQ(why.find('\n'), std::string::npos) << why;
  EXPECT_FALSE(rig_capable(c));  // without a reason asked for
  const RunResult r = run_offline(fig6("", 0.05), draw_run(fig6("", 0.05), 0));
  const Json s = summarize(c, {r}, false);
  ASSERT_FALSE(s["worst"].empty());
  EXPECT_TRUE(s["worst"][0]["rerun_rig"].is_null()) << s["worst"][0].dump();
}

}  // namespace
}  // namespace tether::mc
