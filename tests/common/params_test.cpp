// Derived constants against ../shared/notes/reference-values.md.
#include <gtest/gtest.h>

#include <cmath>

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

}  // namespace
}  // namespace tether
