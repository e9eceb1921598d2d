// Test helper: the seeded truth of the estimator's consistency tests (NEES/NIS over seeded
// runs): the filter's own process model (Eq. 9, RK4, 1 s, conductance k_ed / (Res_u + Res_i)
// with the truth's Res_i and k_ed) plus w ~ N(0, Q h) on every state, the sensor with
// v ~ N(0, R), the initial error drawn from P0; and the tuning that makes the process noise
// matter against the dynamics over a 3 h run. Written once for estimator_test.cpp (four states)
// and estimator_torque_scale_test.cpp (five, with k_ed); the draws are made in one fixed order
// (initial state, then per step the sample's two components, then the walk of each state).
#pragma once

#include <cstdint>
#include <random>

#include "common/params.hpp"
#include "common/physics.hpp"
#include "firmware/estimator.hpp"
#include "tests/firmware/estimator_loop.hpp"

namespace tether::fw::testing {

// Fig. 6's parameters with walks and initial sigmas large enough to matter over 3 h; the
// five-state filter (k_ed's walk and initial sigma too) when torque_scale.
inline Params seeded_truth_params(bool torque_scale) {
  Params p = fig6_params();
  p.estimator.rate_walk_rad_s_sqrt_s = 1e-7;
  p.estimator.bias_walk_rad_sqrt_s = 1e-6;
  p.estimator.res_i_walk_ohm_sqrt_s = 1e-2;
  p.estimator.init_bias_sigma_rad = 0.01;
  p.estimator.init_res_i_sigma_ohm = 2.0;
  if (torque_scale) {
    p.estimator.torque_scale = 1;
    p.estimator.torque_scale_walk_per_sqrt_s = 1e-5;
    p.estimator.init_torque_scale_sigma = 0.05;
  }
  return p;
}

// One run's random stream: a seeded generator and one N(0, 1) (which keeps the second value of
// each pair it draws, so a run uses one of each throughout).
struct SeededNoise {
  explicit SeededNoise(uint64_t seed) : rng(seed) {}
  double operator()() { return n01(rng); }
  std::mt19937_64 rng;
  std::normal_distribution<double> n01{0.0, 1.0};
};

struct SeededTruth {
  double theta = 0.0, rate = 0.0, bias = 0.0, res_i = 0.0, k_ed = 1.0;
  bool torque_scale = false;  // k_ed drawn and walked (else exactly 1)

  // The initial truth about the filter's x0 = [from, 0, 0, res_i0 (, 1)], drawn from P0.
  static SeededTruth draw(const EstimatorParams& e, double from_rad, double res_i0_ohm,
                          SeededNoise& n01) {
    SeededTruth t;
    t.torque_scale = e.torque_scale != 0;
    t.theta = from_rad + e.init_theta_sigma_rad * n01();
    t.rate = e.init_rate_sigma_rad_s * n01();
    t.bias = e.init_bias_sigma_rad * n01();
    t.res_i = res_i0_ohm + e.init_res_i_sigma_ohm * n01();
    if (t.torque_scale) t.k_ed = 1.0 + e.init_torque_scale_sigma * n01();
    return t;
  }
  TetherState state() const { return TetherState{theta, rate}; }
  // The sensor's sample of the truth (angle with bias, wrapped; rate unbiased).
  Measurement sample(const EstimatorParams& e, SeededNoise& n01) const {
    const double th = wrap_angle_rad(theta + bias) + e.theta_noise_rad * n01();
    return Measurement{th, rate + e.rate_noise_rad_s * n01()};
  }
  // One 1 s step at t_s with u held: the filter's process model with the truth's Res_i (and
  // k_ed), then each state's walk.
  void step(const Physics& ph, const EstimatorParams& e, double res_i0_ohm, double t_s,
            const ResistorInput& u, SeededNoise& n01) {
    ResistorInput ut = u;
    if (!ut.open_circuit) {
      ut.res_u_ohm = torque_scale ? (u.res_u_ohm + res_i) / k_ed - res_i0_ohm
                                  : u.res_u_ohm + (res_i - res_i0_ohm);
    }
    const TetherState xn = rk4_step(ph, t_s, state(), ut, 1.0);
    theta = xn.theta_rad + e.theta_walk_rad_sqrt_s * n01();
    rate = xn.rate_rad_s + e.rate_walk_rad_s_sqrt_s * n01();
    bias += e.bias_walk_rad_sqrt_s * n01();
    res_i += e.res_i_walk_ohm_sqrt_s * n01();
    if (torque_scale) k_ed += e.torque_scale_walk_per_sqrt_s * n01();
  }
};

}  // namespace tether::fw::testing
