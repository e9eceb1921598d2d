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
      "safety.recover_cycles", "safety.jump_check_max_cycles", "safety.actuator_mismatch_cycles",
      "field.corotating_plasma",  // and the truth effects' on/off switches
      "tether.thermal", "actuator.bank_thermal", "field.tilted_dipole", "field.oml",
      "safety.time_jump_confirm_samples", "controller.law",
      "estimator.fdi_persist_samples", "estimator.fdi_recover_samples", "estimator.enabled",
      "controller.track_hold_comp", "estimator.law_res_i", "estimator.torque_scale",
      "controller.track_blind_cycles", "controller.rt_spin_us"};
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

TEST(ModelParams, EveryModelKeyMirrorsATruthKeyWithItsUnitRangeAndDefault) {
  const Params p;
  const auto pairs = model_pairs(p);
  ASSERT_EQ(pairs.size(), 9u);  // orbit 3, tether 5, field: the dipole moment
  for (const ModelMismatch& m : pairs) {
    const ParamSpec* model = find_param(m.model_key);
    const ParamSpec* truth = find_param(m.truth_key);
    ASSERT_NE(model, nullptr) << m.model_key;
    ASSERT_NE(truth, nullptr) << m.truth_key;
    EXPECT_EQ(model->unit, truth->unit) << m.model_key;
    EXPECT_EQ(model->min, truth->min) << m.model_key;
    EXPECT_EQ(model->max, truth->max) << m.model_key;
    EXPECT_EQ(model->kind, truth->kind) << m.model_key;
    EXPECT_EQ(m.model, m.truth) << m.model_key << ": the paper's value on both sides";
  }
  EXPECT_EQ(pairs[3].model_key, "model.tether_length_m");
  EXPECT_EQ(pairs[3].truth_key, "tether.length_m");
  EXPECT_TRUE(model_mismatch(p).empty());
}

TEST(ModelParams, ChangingTheTruthLeavesTheModelAndViceVersa) {
  Params p;
  find_param("tether.length_m")->set(p, 5500.0);
  EXPECT_EQ(p.model.tether.length_m, 5000.0);
  auto mm = model_mismatch(p);
  ASSERT_EQ(mm.size(), 1u);
  EXPECT_EQ(mm[0].truth_key, "tether.length_m");
  EXPECT_EQ(mm[0].model, 5000.0);
  EXPECT_EQ(mm[0].truth, 5500.0);

  Params q;
  find_param("model.tether_resistivity_ohm_m")->set(q, 1.2 * 27.4e-9);
  EXPECT_EQ(q.tether.resistivity_ohm_m, 27.4e-9);
  mm = model_mismatch(q);
  ASSERT_EQ(mm.size(), 1u);
  EXPECT_EQ(mm[0].truth_key, "tether.resistivity_ohm_m");
  EXPECT_EQ(mm[0].model_key, "model.tether_resistivity_ohm_m");
}

TEST(ModelParams, ModelParamsSwapsOnlyThePhysicalSections) {
  Params p;
  p.tether.length_m = 5500.0;
  p.model.orbit.eccentricity = 0.01;
  p.controller.wn_rad_s = 3e-4;
  p.actuator.res_u_max_ohm = 5e4;
  const Params m = model_params(p);
  EXPECT_EQ(m.tether.length_m, 5000.0);
  EXPECT_EQ(m.orbit.eccentricity, 0.01);
  EXPECT_EQ(m.controller.wn_rad_s, 3e-4) << "the controller's own sections stay";
  EXPECT_EQ(m.actuator.res_u_max_ohm, 5e4);
  EXPECT_NEAR(derive(m).res_i_ohm, derive(Params{}).res_i_ohm, 0.0);
}

TEST(ModelParams, ModelAndTruthPhysicsAreTheSameByDefault) {
  const Params p;
  const Physics model = model_physics(p);
  const Physics truth = truth_physics(p);
  for (double deg : {-165.93, -82.82, -14.08, 30.0}) {
    const TetherState x{deg_to_rad(deg), 2e-5};
    const ResistorInput u{false, 545.8};
    EXPECT_EQ(model.derivatives(100.0, x, u).rate_rad_s, truth.derivatives(100.0, x, u).rate_rad_s);
    EXPECT_EQ(model.derivatives(100.0, x, u).rate_rad_s,
              Physics(p).derivatives(100.0, x, u).rate_rad_s);
  }
}

TEST(ModelParams, ModelPhysicsFollowsTheModelAndTruthPhysicsTheTruth) {
  Params p;
  p.tether.length_m = 5500.0;
  p.model.tether.resistivity_ohm_m = 1.2 * 27.4e-9;
  EXPECT_EQ(truth_physics(p).params().tether.length_m, 5500.0);
  EXPECT_EQ(model_physics(p).params().tether.length_m, 5000.0);
  EXPECT_NEAR(model_physics(p).derived().res_i_ohm, 1.2 * 43.6085, 1e-3);
  EXPECT_NEAR(truth_physics(p).derived().res_i_ohm, 1.1 * 43.6085, 1e-3);
}

}  // namespace
}  // namespace tether
