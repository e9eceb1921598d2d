// Settle time, computed once for every program (tether-sim, tether-plant, the rig scripts read it
// from their JSON): the time of the last sample at which the angle was farther than tol_rad from
// the target (angles wrapped to (-pi, pi]); 0 when no sample was outside. Samples before a target
// is known count as outside (the plant learns the target from the controller's status).
//
//   SettleTracker s(deg_to_rad(0.1));
//   s.add(t_s, theta_rad, target_rad);     // every sample, in time order
//   s.settle_time_s(); s.within(final_theta_rad, target_rad);
#pragma once

#include <cmath>

#include "common/physics.hpp"

namespace tether {

inline constexpr double kSettleTolRad = 0.1 * 3.14159265358979323846 / 180.0;  // 0.1 deg

class SettleTracker {
 public:
  explicit SettleTracker(double tol_rad = kSettleTolRad) : tol_rad_(tol_rad) {}
  bool outside(double theta_rad, double target_rad) const {
    return std::abs(wrap_angle_rad(theta_rad - target_rad)) > tol_rad_;
  }
  // A sample at t_s with a known target.
  void add(double t_s, double theta_rad, double target_rad) {
    if (outside(theta_rad, target_rad)) last_outside_s_ = t_s;
  }
  // A sample at t_s before any target is known: counts as outside.
  void add_without_target(double t_s) { last_outside_s_ = t_s; }
  double settle_time_s() const { return last_outside_s_; }
  double tol_rad() const { return tol_rad_; }

 private:
  double tol_rad_;
  double last_outside_s_ = 0.0;
};

}  // namespace tether
