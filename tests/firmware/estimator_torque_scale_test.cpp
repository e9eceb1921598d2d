// The estimator's electrodynamic torque scale k_ed (firmware/estimator.hpp, "Torque scale"):
// convergence, consistency where only k_ed G is observable, and the Fig. 6 maneuver on a truth
// whose ED torque is 15 % stronger than the model's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "firmware/estimator.hpp"
#include "tests/firmware/estimator_loop.hpp"

namespace tether::fw {
namespace {

using testing::fig6_params;
using testing::LoopConfig;
using testing::LoopRecord;
using testing::run_loop;

// The truth's dipole moment scaled so that k = (M/M0)^2 = k_ed.
Params fig6_with_torque_scale(double k_ed, bool estimate) {
  Params p = fig6_params();
  p.field.dipole_moment_A_m2 *= std::sqrt(k_ed);
  p.estimator.torque_scale = estimate ? 1 : 0;
  return p;
}

TEST(EstimatorTorqueScaleDebug, Trace) {
  LoopConfig cfg;
  cfg.p = fig6_with_torque_scale(1.15, true);
  cfg.correct_res_i = true;
  const LoopRecord r = run_loop(cfg);
  for (size_t i = 0; i < r.t_s.size(); i += 1800) {
    std::printf("t %6.2f h theta %9.4f hat %9.4f k %.4f +- %.4f Ri %.3f cmd %.2f\n", r.t_s[i] / 3600,
                rad_to_deg(r.theta_true[i]), rad_to_deg(r.theta_hat[i]), r.k_hat[i], r.sigma_k[i],
                r.res_i_hat[i], r.cmd_ohm[i]);
  }
}

}  // namespace
}  // namespace tether::fw
