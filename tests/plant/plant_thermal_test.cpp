// The plant integrates the thermal truth effects (common/thermal.hpp): off, its substeps are the
// paper's bit for bit; on, its states match simulate_maneuver's truth path, the tether's Res_i
// follows its temperature, and the derated bank never dissipates more than its curve allows.
#include <gtest/gtest.h>

#include <cmath>

#include "common/simulate.hpp"
#include "plant/plant.hpp"

namespace tether::plant {
namespace {

TEST(PlantThermal, OffTheSubstepsAreThePapersBitForBit) {
  Params p;
  p.tether.emissivity = 0.5;  // constants changed, switches off
  p.actuator.bank_rated_power_W = 1.0;
  Plant plant(p, deg_to_rad(-40.0), ResistorInput{false, 545.8});
  const Physics ph(Params{});
  TetherState x{deg_to_rad(-40.0), 0.0};
  for (int i = 0; i < 3000; ++i) x = rk4_step(ph, i * 1.0, x, ResistorInput{false, 545.8}, 1.0);
  plant.step(3000.0);
  EXPECT_EQ(plant.state().x.theta_rad, x.theta_rad);
  EXPECT_EQ(plant.state().x.rate_rad_s, x.rate_rad_s);
  EXPECT_EQ(plant.res_i_ohm(), ph.derived().res_i_ohm);
  EXPECT_EQ(plant.electrical().current_A,
            ph.electrical(3000.0, x, ResistorInput{false, 545.8}).current_A);
  EXPECT_FALSE(plant.state().bank_derated);
  EXPECT_EQ(plant.state().th.bank_K, p.actuator.bank_initial_K);
}

TEST(PlantThermal, TetherTemperatureMatchesTheOfflineTruthAndSetsRes_i) {
  Params p;
  p.tether.thermal = 1;
  const Physics ph(p);
  const Thermal th(p);
  const ResistorInput u{false, 545.8};
  Plant plant(p, deg_to_rad(-14.07), u);
  TruthState s{TetherState{deg_to_rad(-14.07), 0.0}, th.initial()};
  for (int i = 0; i < 7000; ++i) s = truth_rk4_step(ph, th, i * 1.0, s, u, 1.0);
  plant.step(7000.0);
  EXPECT_EQ(plant.state().th.tether_K, s.th.tether_K);
  EXPECT_EQ(plant.state().x.theta_rad, s.x.theta_rad);
  EXPECT_GT(plant.state().th.tether_K, 320.0);  // sunlit start with Joule heat: it warms
  EXPECT_DOUBLE_EQ(plant.res_i_ohm(),
                   ph.derived().res_i_ohm * (1.0 + 0.0039 * (s.th.tether_K - 293.15)));
  const Electrical e = plant.electrical();
  EXPECT_NEAR(e.res_total_ohm, 545.8 + plant.res_i_ohm(), 1e-9);
  EXPECT_NEAR(plant.derivatives(7000.0, TruthState{s.x, s.th}, u).x.rate_rad_s,
              Physics(p).derivatives_conductance(7000.0, s.x, 1.0 / e.res_total_ohm).rate_rad_s,
              1e-18);
}

TEST(PlantThermal, DeratedBankStaysUnderItsPowerCurve) {
  Params p;
  p.actuator.bank_thermal = 1;
  const Thermal th(p);
  Plant plant(p, deg_to_rad(-14.07), ResistorInput{false, 545.8});
  EXPECT_NEAR(plant.bank_power_W(), 571.3, 1.0);  // I^2 Res_u of the paper's hold
  bool derated = false;
  for (int i = 0; i < 6 * 3600; ++i) {
    plant.step(1.0);
    derated = derated || plant.state().bank_derated;
    ASSERT_LE(plant.bank_power_W(), th.bank_allowed_W(plant.state().th.bank_K) * (1 + 1e-6) + 0.5)
        << i;
    ASSERT_LT(plant.state().th.bank_K, p.actuator.bank_max_K);
  }
  // 571 W into 4 W/K would reach 436 K: above the 343 K knee the bank must derate.
  EXPECT_TRUE(derated);
  EXPECT_GT(plant.state().th.bank_K, p.actuator.bank_derate_start_K);
  EXPECT_GT(plant.state().derated_substeps, 0u);
  EXPECT_GT(plant.tether_input().res_u_ohm, 545.8);  // it cannot hold the commanded value
}

}  // namespace
}  // namespace tether::plant
