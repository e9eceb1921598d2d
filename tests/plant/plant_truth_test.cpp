// The plant integrates the truth with its effects (common/physics.hpp) while the controller's
// model keeps the paper's physics: Plant::derivatives is the truth's, and the plant's default
// initial input holds the truth's equilibrium, not the model's.
#include <gtest/gtest.h>

#include <cmath>

#include "common/equilibria.hpp"
#include "plant/plant.hpp"

namespace tether::plant {
namespace {

Params truth_with_effects() {
  Params p;
  p.field.corotating_plasma = 1;
  p.tether.tip_mass_kg = 5.0;
  return p;
}

TEST(PlantTruth, DerivativesAreTheTruthsWithItsEffects) {
  const Params p = truth_with_effects();
  const Plant plant(p, deg_to_rad(-14.08), ResistorInput{false, 545.8});
  const Physics truth = truth_physics(p);
  const Physics model = model_physics(p);
  const TetherState x{deg_to_rad(-30.0), 1e-4};
  const ResistorInput u{false, 545.8};
  EXPECT_EQ(plant.derivatives(10.0, x, u).rate_rad_s, truth.derivatives(10.0, x, u).rate_rad_s);
  EXPECT_NE(plant.derivatives(10.0, x, u).rate_rad_s, model.derivatives(10.0, x, u).rate_rad_s);
  EXPECT_EQ(plant.physics().ed_rest_scale(), truth.ed_rest_scale());
}

TEST(PlantTruth, StaysAtTheTruthEquilibriumItsDefaultInputHolds) {
  const Params p = truth_with_effects();
  const double th = deg_to_rad(-14.08);
  const Physics truth = truth_physics(p);
  const ResistorInput u = equilibrium_input(truth, th);
  ASSERT_FALSE(u.open_circuit);
  const double model_res = equilibrium_resistance(model_physics(p), th).res_u_ohm;
  EXPECT_LT(u.res_u_ohm, model_res - 100.0);  // the truth needs much less than the model thinks
  Plant plant(p, th, u);
  plant.step(6.0 * 3600.0);
  EXPECT_NEAR(plant.state().x.theta_rad, th, 1e-9);
  // Held at the model's resistance instead, the truth drifts away from the target.
  Plant wrong(p, th, ResistorInput{false, model_res});
  wrong.step(6.0 * 3600.0);
  EXPECT_GT(std::abs(wrong.state().x.theta_rad - th), deg_to_rad(1.0));
}

}  // namespace
}  // namespace tether::plant
