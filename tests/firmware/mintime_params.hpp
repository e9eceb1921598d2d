// Test helper: the parameters of the closed-loop minimum-time tests (controller.law = 1), as
// the campaign's lockstep rig runs Fig. 6's maneuver (target -14.08 deg, wn 1.7e-4 rad/s,
// zeta 1) with 10 s control, sensor and plant steps; written once for the tests that fly it.
#pragma once

#include "common/params.hpp"
#include "firmware/controller.hpp"

namespace tether::fw::testing {

inline constexpr double kMinTimePeriodS = 10.0;  // control, sensor and plant step

inline Params mintime_params() {
  Params p;
  p.controller.target_deg = -14.08;
  p.controller.wn_rad_s = 1.7e-4;
  p.controller.zeta = 1.0;
  p.controller.period_s = kMinTimePeriodS;
  p.sensor.period_s = kMinTimePeriodS;
  p.plant.step_s = kMinTimePeriodS;
  p.controller.law = static_cast<uint32_t>(Law::MinTime);
  return p;
}

}  // namespace tether::fw::testing
