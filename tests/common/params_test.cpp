// Derived constants against the paper's reference values; the parameter table's kinds.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>

#include "common/params.hpp"
#include "common/physics.hpp"

namespace tether {
namespace {

TEST(DerivedConstants, MatchReferenceValues) {
  const Derived d = derive(Params{});
  EXPECT_NEAR(d.mass_kg, 42.4115, 1e-4);
  EXPECT_NEAR(d.res_i_ohm, 43.6085, 1e-4);
  EXPECT_NEAR(d.field_T, 1.725321e-5, 1e-11);
  EXPECT_NEAR(d.omega_rad_s, 9.397036e-4, 1e-10);
  EXPECT_NEAR(d.orbit_period_s / 3600.0, 1.8573, 1e-4);
  EXPECT_NEAR(d.critical_res_ohm, 143.238, 1e-3);
  EXPECT_DOUBLE_EQ(d.lc_m, 2500.0);
}

TEST(DerivedConstants, PaperInherentResistanceIs43p6Ohm) {
  EXPECT_NEAR(derive(Params{}).res_i_ohm, 43.6, 0.05);
}

TEST(DerivedConstants, FieldFollowsInverseCubeOfRadius) {
  Params p;
  const double b1 = derive(p).field_T;
  p.orbit.radius_m *= 2.0;
  EXPECT_NEAR(derive(p).field_T, b1 / 8.0, 1e-18);
}

TEST(ParamTable, LcFractionIsFixedForTheUniformTetherModel) {
  const ParamSpec* spec = find_param("tether.lc_fraction");
  ASSERT_NE(spec, nullptr);
  EXPECT_EQ(spec->min, 0.5);
  EXPECT_EQ(spec->max, 0.5);
}

TEST(ParamTable, EveryDefaultLiesInItsRange) {
  const Params p;
  for (const ParamSpec& s : param_table()) {
    const double v = s.get(p);
    EXPECT_GE(v, s.min) << s.key;
    EXPECT_LE(v, s.max) << s.key;
  }
}

TEST(ParamTable, CycleCountsAndTheSeedAreIntegersAndEverythingElseIsReal) {
  const std::set<std::string> integers{
      "sensor.seed",           "safety.stale_cycles",          "safety.time_jump_cycles",
      "safety.recover_cycles", "safety.jump_check_max_cycles", "safety.actuator_mismatch_cycles"};
  for (const ParamSpec& s : param_table()) {
    const bool want_integer = integers.count(std::string(s.key)) > 0;
    EXPECT_EQ(s.kind, want_integer ? ParamKind::Integer : ParamKind::Real) << s.key;
    if (s.kind == ParamKind::Integer) {
      EXPECT_EQ(s.min, std::floor(s.min)) << s.key;
      EXPECT_EQ(s.max, std::floor(s.max)) << s.key;
      EXPECT_LE(s.max, 4294967295.0) << s.key << ": held in a uint32_t";
    }
  }
  EXPECT_STREQ(to_string(ParamKind::Integer), "integer");
  EXPECT_STREQ(to_string(ParamKind::Real), "real");
}

TEST(ParamTable, IntegerParametersAreHeldAsIntegersAndReadBackExactly) {
  Params p;
  const ParamSpec* stale = find_param("safety.stale_cycles");
  ASSERT_NE(stale, nullptr);
  stale->set(p, 100000.0);
  EXPECT_EQ(p.safety.stale_cycles, 100000u);
  EXPECT_EQ(stale->get(p), 100000.0);
  const ParamSpec* seed = find_param("sensor.seed");
  ASSERT_NE(seed, nullptr);
  seed->set(p, 4.0e9);
  EXPECT_EQ(seed->get(p), 4.0e9);
}

}  // namespace
}  // namespace tether
