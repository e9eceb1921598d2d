// Campaign parsing (every error is one line naming the key) and the per-run draw: pure in the
// run index, dispersions inside their bounds with the asked moments, faults at whole steps.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "common/physics.hpp"
#include "mc/campaign.hpp"

namespace tether::mc {
namespace {

const std::string kBase = R"([campaign]
name = "t"
runs = 100
seed = 5
from_deg = -82.82
to_deg = -14.08
hours = 1
)";

Campaign parse_ok(const std::string& text) {
  Campaign c;
  std::string err;
  EXPECT_TRUE(parse_campaign(text, "t.toml", c, err)) << err;
  return c;
}

std::string parse_err(const std::string& text) {
  Campaign c;
  std::string err;
  EXPECT_FALSE(parse_campaign(text, "t.toml", c, err));
  EXPECT_EQ(err.find('\n'), std::string::npos) << err;
  EXPECT_EQ(err.rfind("t.toml", 0), 0u) << err;
  return err;
}

TEST(Campaign, ReadsTheCampaignSectionParamsAndCriteria) {
  const Campaign c = parse_ok(kBase + "wn_rad_s = 1.5e-4\ncriteria = [\"ok_fraction >= 0.99\", \"settle_time_h.p99 <= 20\"]\n"
                                      "[params.sensor]\ntheta_noise_rad = 1e-5\n");
  EXPECT_EQ(c.runs, 100u);
  EXPECT_EQ(c.seed, 5u);
  EXPECT_DOUBLE_EQ(c.nominal.controller.target_deg, -14.08);
  EXPECT_DOUBLE_EQ(c.nominal.controller.wn_rad_s, 1.5e-4);
  EXPECT_DOUBLE_EQ(c.nominal.sensor.theta_noise_rad, 1e-5);
  EXPECT_DOUBLE_EQ(c.duration_s, 3600.0);
  ASSERT_EQ(c.criteria.size(), 2u);
  EXPECT_EQ(c.criteria[1].metric, "settle_time_h.p99");
  EXPECT_EQ(c.criteria[1].op, CmpOp::Le);
  EXPECT_DOUBLE_EQ(c.criteria[1].value, 20.0);
}

TEST(Campaign, RejectsUnknownParametersAndDistributionsOutsideTheRange) {
  EXPECT_NE(parse_err(kBase + "[[dispersion]]\nkey = \"tether.bogus\"\ndist = \"normal\"\nrel_sigma = 0.1\n")
                .find("unknown parameter tether.bogus"),
            std::string::npos);
  EXPECT_NE(parse_err(kBase + "[[dispersion]]\nkey = \"tether.length_m\"\ndist = \"uniform\"\nlo = -1\nhi = 10\n")
                .find("leave the parameter's range"),
            std::string::npos);
  EXPECT_NE(parse_err(kBase + "[[dispersion]]\nkey = \"tether.lc_fraction\"\ndist = \"normal\"\nsigma = 0.2\n")
                .find("truncated_normal"),
            std::string::npos);
  parse_err(kBase + "[[dispersion]]\nkey = \"tether.length_m\"\ndist = \"normal\"\n");            // no sigma
  parse_err(kBase + "[[dispersion]]\nkey = \"tether.length_m\"\ndist = \"normal\"\nsigma = 0\n");  // sigma 0
  parse_err(kBase + "[[dispersion]]\nkey = \"sensor.seed\"\ndist = \"uniform\"\nlo = 1\nhi = 2\n");
  parse_err(kBase + "[[dispersion]]\nkey = \"tether.length_m\"\ndist = \"normal\"\nrel_sigma = 0.1\nextra = 1\n");
  parse_err(kBase + "[[dispersion]]\nkey = \"tether.length_m\"\ndist = \"truncated_normal\"\nsigma = 100\nlo = 4999\nhi = 5001\n");
  const std::string twice = "[[dispersion]]\nkey = \"tether.length_m\"\ndist = \"normal\"\nrel_sigma = 0.1\n";
  EXPECT_NE(parse_err(kBase + twice + twice).find("dispersed twice"), std::string::npos);
}

TEST(Campaign, RejectsMalformedFilesKeysFaultsAndCriteria) {
  parse_err("[campaign\n");
  parse_err("[nosuch]\n" + kBase);
  parse_err(kBase + "bogus = 1\n");
  parse_err(kBase + "criteria = [\"ok_fraction >> 1\"]\n");
  parse_err(kBase + "criteria = [\"nosuch.p50 <= 1\"]\n");
  parse_err(kBase + "[[fault]]\nkind = \"sensor.melted\"\n");
  parse_err(kBase + "[[fault]]\nkind = \"sensor.dropout\"\nprobability = 1.5\n");
  parse_err(kBase + "[[fault]]\nkind = \"sensor.dropout\"\nt_max_h = 2\n");  // after the end
  parse_err(kBase + "[params.tether]\nlength_m = -5\n");
  parse_err(R"([campaign]
name = "t"
runs = 0
seed = 5
from_deg = -82.82
to_deg = -14.08
hours = 1
)");
}

const std::string kDispersed = kBase + R"(
[initial]
theta_sigma_deg = 0.5
[[dispersion]]
key = "tether.length_m"
dist = "normal"
rel_sigma = 0.1
[[dispersion]]
key = "model.tether_resistivity_ohm_m"
dist = "uniform"
rel_lo = -0.2
rel_hi = 0.1
[[dispersion]]
key = "sensor.theta_bias_rad"
dist = "truncated_normal"
sigma = 1e-3
lo = -1e-3
hi = 2e-3
[[fault]]
kind = "sensor.stuck_hold"
duration_s = 60
probability = 0.25
t_min_h = 0.1
t_max_h = 0.9
)";

TEST(Draw, IsAPureFunctionOfTheRunIndex) {
  const Campaign c = parse_ok(kDispersed);
  const RunSetup a = draw_run(c, 17), b = draw_run(c, 17);
  EXPECT_EQ(a.values, b.values);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.from_deg, b.from_deg);
  EXPECT_EQ(a.p.tether.length_m, a.values[0]);
  EXPECT_EQ(a.p.model.tether.resistivity_ohm_m, a.values[1]);
  EXPECT_EQ(a.p.sensor.seed, static_cast<double>(a.seed % 4'000'000'000ull));
  EXPECT_NE(draw_run(c, 18).values, a.values);
  // the model's length is not dispersed: it stays the paper's
  EXPECT_EQ(a.p.model.tether.length_m, 5000.0);
}

TEST(Draw, DispersionsHaveTheirMomentsAndStayInsideTheirBounds) {
  const Campaign c = parse_ok(kDispersed);
  const int n = 20000;
  double s0 = 0, q0 = 0, s1 = 0, init = 0, faults = 0;
  double lo1 = 1, hi1 = 0;
  for (int i = 0; i < n; ++i) {
    const RunSetup r = draw_run(c, static_cast<uint64_t>(i));
    s0 += r.values[0];
    q0 += (r.values[0] - 5000) * (r.values[0] - 5000);
    s1 += r.values[1];
    lo1 = std::fmin(lo1, r.values[1]);
    hi1 = std::fmax(hi1, r.values[1]);
    ASSERT_GE(r.values[2], -1e-3);
    ASSERT_LE(r.values[2], 2e-3);
    init += (r.from_deg + 82.82) * (r.from_deg + 82.82);
    for (const InjectedFault& f : r.faults) {
      ASSERT_GE(f.t_s, 360.0);
      ASSERT_LE(f.t_s, 3240.0);
      ASSERT_EQ(f.t_s, std::floor(f.t_s));  // whole control steps of 1 s
      faults += 1;
    }
  }
  EXPECT_NEAR(s0 / n, 5000.0, 5 * 500 / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(q0 / n), 500.0, 5 * 500 / std::sqrt(2.0 * n));
  const double r0 = 27.4e-9;
  EXPECT_NEAR(s1 / n, r0 * 0.95, 5 * 0.3 * r0 / std::sqrt(12.0 * n));
  EXPECT_GE(lo1, r0 * 0.8);
  EXPECT_LE(hi1, r0 * 1.1);
  EXPECT_NEAR(std::sqrt(init / n), 0.5, 5 * 0.5 / std::sqrt(2.0 * n));
  EXPECT_NEAR(faults / n, 0.25, 5 * std::sqrt(0.25 * 0.75 / n));
}

const std::string kCorrelated = kBase + R"(
[initial]
rate_deg_s = 2e-3
rate_sigma_deg_s = 1e-3
[[dispersion]]
key = "tether.length_m"
dist = "normal"
rel_sigma = 0.1
[[dispersion]]
key = "tether.density_kg_m3"
dist = "uniform"
lo = 2000
hi = 3000
[[dispersion]]
key = "tether.resistivity_ohm_m"
dist = "normal"
rel_sigma = 0.05
[[correlation]]
keys = ["tether.length_m", "tether.resistivity_ohm_m"]
rho = -0.7
)";

// Sample mean, standard deviation and correlation of (x, y).
struct Moments {
  double mx, my, sx, sy, rho;
};
Moments moments(const std::vector<double>& x, const std::vector<double>& y) {
  const auto n = static_cast<double>(x.size());
  double mx = 0, my = 0;
  for (size_t i = 0; i < x.size(); ++i) mx += x[i], my += y[i];
  mx /= n;
  my /= n;
  double sxx = 0, syy = 0, sxy = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    sxx += (x[i] - mx) * (x[i] - mx);
    syy += (y[i] - my) * (y[i] - my);
    sxy += (x[i] - mx) * (y[i] - my);
  }
  return {mx, my, std::sqrt(sxx / n), std::sqrt(syy / n), sxy / std::sqrt(sxx * syy)};
}

TEST(Draw, ACorrelatedPairHasItsCorrelationAndKeepsItsMarginals) {
  const Campaign c = parse_ok(kCorrelated);
  ASSERT_EQ(c.correlations.size(), 1u);
  const int n = 20000;
  std::vector<double> len, res, inc, rate;
  for (int i = 0; i < n; ++i) {
    const RunSetup r = draw_run(c, static_cast<uint64_t>(i));
    len.push_back(r.values[0]);
    inc.push_back(r.values[1]);
    res.push_back(r.values[2]);
    rate.push_back(r.from_rate_deg_s);
    ASSERT_EQ(r.from_rate_rad_s, deg_to_rad(r.from_rate_deg_s));
  }
  const Moments m = moments(len, res);
  // sample correlation: standard error (1 - rho^2) / sqrt(n)
  EXPECT_NEAR(m.rho, -0.7, 5 * (1 - 0.49) / std::sqrt(n));
  EXPECT_NEAR(m.mx, 5000.0, 5 * 500 / std::sqrt(n));
  EXPECT_NEAR(m.sx, 500.0, 5 * 500 / std::sqrt(2.0 * n));
  const double r0 = 27.4e-9;
  EXPECT_NEAR(m.my, r0, 5 * 0.05 * r0 / std::sqrt(n));
  EXPECT_NEAR(m.sy, 0.05 * r0, 5 * 0.05 * r0 / std::sqrt(2.0 * n));
  // the uniform in between is untouched by the pair and uncorrelated with it
  EXPECT_NEAR(moments(len, inc).rho, 0.0, 5 / std::sqrt(n));
  EXPECT_NEAR(moments(res, inc).rho, 0.0, 5 / std::sqrt(n));
  // the initial rate: normal(2e-3, 1e-3) deg/s, independent of the parameters
  const Moments mr = moments(rate, len);
  EXPECT_NEAR(mr.mx, 2e-3, 5 * 1e-3 / std::sqrt(n));
  EXPECT_NEAR(mr.sx, 1e-3, 5 * 1e-3 / std::sqrt(2.0 * n));
  EXPECT_NEAR(mr.rho, 0.0, 5 / std::sqrt(n));
}

TEST(Draw, TheCorrelationLeavesTheFirstKeyOfThePairAsItWas) {
  std::string uncorrelated = kCorrelated.substr(0, kCorrelated.find("[[correlation]]"));
  const Campaign a = parse_ok(kCorrelated), b = parse_ok(uncorrelated);
  for (uint64_t i = 0; i < 50; ++i) {
    const RunSetup ra = draw_run(a, i), rb = draw_run(b, i);
    EXPECT_EQ(ra.values[0], rb.values[0]);
    EXPECT_EQ(ra.values[1], rb.values[1]);
    EXPECT_NE(ra.values[2], rb.values[2]);
    EXPECT_EQ(ra.from_rate_deg_s, rb.from_rate_deg_s);
  }
}

TEST(Campaign, RejectsBadCorrelationsAndInitialRates) {
  const std::string d = kBase + R"(
[[dispersion]]
key = "tether.length_m"
dist = "normal"
rel_sigma = 0.1
[[dispersion]]
key = "tether.resistivity_ohm_m"
dist = "uniform"
rel_lo = -0.1
rel_hi = 0.1
[[dispersion]]
key = "tether.density_kg_m3"
dist = "normal"
sigma = 10
)";
  EXPECT_NE(parse_err(d + "[[correlation]]\nkeys = [\"tether.length_m\", \"tether.density_kg_m3\"]\nrho = 1\n")
                .find("rho"), std::string::npos);
  EXPECT_NE(parse_err(d + "[[correlation]]\nkeys = [\"tether.length_m\", \"tether.resistivity_ohm_m\"]\nrho = 0.5\n")
                .find("normal"), std::string::npos);
  EXPECT_NE(parse_err(d + "[[correlation]]\nkeys = [\"tether.length_m\", \"field.nosuch\"]\nrho = 0.5\n")
                .find("not dispersed"), std::string::npos);
  parse_err(d + "[[correlation]]\nkeys = [\"tether.length_m\"]\nrho = 0.5\n");
  parse_err(d + "[[correlation]]\nkeys = [\"tether.length_m\", \"tether.length_m\"]\nrho = 0.5\n");
  parse_err(d + "[[correlation]]\nkeys = [\"tether.length_m\", \"tether.density_kg_m3\"]\n");
  parse_err(d + "[[correlation]]\nkeys = [\"tether.length_m\", \"tether.density_kg_m3\"]\nrho = 0.5\n"
                "[[correlation]]\nkeys = [\"tether.density_kg_m3\", \"tether.length_m\"]\nrho = 0.1\n");
  parse_err(d + "[[correlation]]\nkeys = [\"tether.length_m\", \"tether.density_kg_m3\"]\nrho = 0.5\nextra = 1\n");
  parse_err(kBase + "[initial]\nrate_sigma_deg_s = -1e-3\n");
  parse_err(kBase + "[initial]\nrate_deg_s = 5\n");
  parse_err(kBase + "[initial]\nrate_deg_s = \"fast\"\n");
}

}  // namespace
}  // namespace tether::mc
