// The minimum-time law in Monte Carlo campaigns: the law comes from the campaign's
// [params.controller] law = 1 like any parameter; the shipped *_mintime.toml campaigns are the
// paper's-law findings campaigns (same seed, truths and sensor) with the law switched and the
// estimator told the sensor's noise with its torque scale on; and on dispersed truths that
// configuration is what makes the law settle (the filter's default noise, or no torque scale,
// isolates the sensor and the law flies the rest of the run on the model's prediction).
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "mc/campaign.hpp"
#include "mc/run.hpp"

namespace tether::mc {
namespace {

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string example(const std::string& name) {
  return std::string(TETHER_EXAMPLES_MC_DIR) + "/" + name;
}

Campaign parse(const std::string& text, const std::string& source) {
  Campaign c;
  std::string err;
  EXPECT_TRUE(parse_campaign(text, source, c, err)) << err;
  c.path = source;
  return c;
}

TEST(MinTimeCampaign, TheShippedCampaignsAreThePaperLawsWithTheLawAndTheFilterConfigured) {
  for (const char* fig : {"fig5", "fig6", "fig7"}) {
    for (const char* pct : {"5pct", "10pct"}) {
      const std::string base = std::string(fig) + "_truth_" + pct + "_noise";
      SCOPED_TRACE(base);
      Campaign m, e;
      std::string err;
      ASSERT_TRUE(load_campaign(example(base + "_mintime.toml"), m, err)) << err;
      ASSERT_TRUE(load_campaign(example(base + ".toml"), e, err)) << err;
      EXPECT_EQ(m.nominal.controller.law, 1);
      EXPECT_EQ(e.nominal.controller.law, 0);
      EXPECT_EQ(m.nominal.estimator.torque_scale, 1);
      EXPECT_EQ(m.nominal.estimator.theta_noise_rad, m.nominal.sensor.theta_noise_rad);
      EXPECT_EQ(m.nominal.estimator.rate_noise_rad_s, m.nominal.sensor.rate_noise_rad_s);
      EXPECT_EQ(m.nominal.sensor.theta_noise_rad, e.nominal.sensor.theta_noise_rad);
      EXPECT_EQ(m.nominal.sensor.rate_noise_rad_s, e.nominal.sensor.rate_noise_rad_s);
      EXPECT_EQ(m.seed, e.seed);
      EXPECT_EQ(m.runs, e.runs);
      EXPECT_EQ(m.from_rad, e.from_rad);
      EXPECT_EQ(m.nominal.controller.target_deg, e.nominal.controller.target_deg);
      EXPECT_EQ(m.duration_s, e.duration_s);
      ASSERT_EQ(m.dispersions.size(), e.dispersions.size());
      for (size_t i = 0; i < m.dispersions.size(); ++i) {
        EXPECT_EQ(m.dispersions[i].key, e.dispersions[i].key);
        EXPECT_EQ(m.dispersions[i].sigma, e.dispersions[i].sigma);
        EXPECT_EQ(m.dispersions[i].lo, e.dispersions[i].lo);
        EXPECT_EQ(m.dispersions[i].hi, e.dispersions[i].hi);
      }
      for (uint64_t k = 0; k < 10; ++k) {  // the same truths run by run
        const RunSetup a = draw_run(m, k), b = draw_run(e, k);
        EXPECT_EQ(a.values, b.values);
        EXPECT_EQ(a.p.sensor.seed, b.p.sensor.seed);
      }
    }
  }
}

TEST(MinTimeCampaign, TheLawFromTheCampaignFliesThePlanOnTheNominalTether) {
  const std::string head =
      "[campaign]\nname = \"fig6\"\nruns = 1\nseed = 3\nfrom_deg = -82.82\nto_deg = -14.08\n"
      "wn_rad_s = 1.7e-4\nzeta = 1\nhours = 20\n";
  const Campaign mt = parse(head + "[params.controller]\nlaw = 1\n", "mt.toml");
  const Campaign eq = parse(head, "eq.toml");
  const RunResult a = run_offline(mt, draw_run(mt, 0)), b = run_offline(eq, draw_run(eq, 0));
  ASSERT_TRUE(a.ok) << a.reason;
  ASSERT_TRUE(b.ok) << b.reason;
  // README "Minimum-time maneuvers": the plan takes 0.634 h (authority 0.9), within 0.1 deg
  // at 0.628 h offline; Eq. 13 14.54 h. The law cannot beat the full-authority minimum time.
  EXPECT_GT(a.settle_time_h, 0.578);
  EXPECT_LT(a.settle_time_h, 0.66);
  EXPECT_NEAR(b.settle_time_h, 14.54, 0.01);
  EXPECT_LT(a.final_error_deg, 1e-3);
  EXPECT_EQ(a.saturated_s, 0.0);
  EXPECT_EQ(a.safe_s, 0.0);
}

// Fig. 6, 5 %, runs 1 and 2 of the shipped campaign: truths with dipole moment +9.3 % (k = 1.35)
// and area +10 % (k = 0.89). Only the estimator told the sensor's noise and estimating the
// torque scale lets the minimum-time law settle: with the filter's default noise the sensor is
// isolated within 5 s; with the noise but four states, on the brake (the truth's torque absorbed
// into Res_i, wrong where Res_u is near 0); the law then flies the rest of the run on the
// prediction and ends degrees off (README, Monte Carlo "Findings").
TEST(MinTimeCampaign, DispersedTruthsSettleOnlyWhenTheFilterKnowsTheSensorAndTheTorqueScale) {
  const std::string path = example("fig6_truth_5pct_noise_mintime.toml");
  const std::string text = read_text(path);
  ASSERT_NE(text.find("[params.estimator]\ntorque_scale = 1\n"), std::string::npos);
  const std::regex est_block(R"(\[params\.estimator\]\n(?:[^\n\[]+\n)*)");
  const Campaign best = parse(text, path);
  const Campaign default_filter = parse(std::regex_replace(text, est_block, ""), "default.toml");
  const Campaign four_states =
      parse(std::regex_replace(text, std::regex("torque_scale = 1\n"), ""), "four.toml");
  EXPECT_EQ(default_filter.nominal.controller.law, 1);
  EXPECT_EQ(default_filter.nominal.estimator.torque_scale, 0);
  EXPECT_NE(default_filter.nominal.estimator.rate_noise_rad_s, best.nominal.sensor.rate_noise_rad_s);
  EXPECT_EQ(four_states.nominal.estimator.torque_scale, 0);
  EXPECT_EQ(four_states.nominal.estimator.rate_noise_rad_s, best.nominal.sensor.rate_noise_rad_s);
  for (uint64_t k : {1u, 2u}) {
    SCOPED_TRACE(k);
    const RunResult ok = run_offline(best, draw_run(best, k));
    EXPECT_TRUE(ok.ok) << ok.reason;
    EXPECT_LT(ok.final_error_deg, 0.01);
    EXPECT_LT(ok.settle_time_h, 2.0);
    EXPECT_EQ(ok.safe_s, 0.0);
  }
  const RunResult a = run_offline(default_filter, draw_run(default_filter, 1));
  EXPECT_FALSE(a.ok);
  EXPECT_GT(a.final_error_deg, 1.0);  // measured 8.62 deg
  const RunResult b = run_offline(four_states, draw_run(four_states, 2));
  EXPECT_FALSE(b.ok);
  EXPECT_GT(b.final_error_deg, 10.0);  // measured 70.1 deg
}

}  // namespace
}  // namespace tether::mc
