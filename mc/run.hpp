// One Monte Carlo run offline: the rig's plant (plant::Plant, truth parameters) and controller
// (fw::Controller, the model's Physics) stepped in process exactly as the lockstep rig steps
// them, without a bus:
//   for k = 0, 1, ...: the plant's sample k at t_k (Plant::sense) and its telemetry go to the
//   controller as the CAN frames carry them (each value rounded to its catalogue signal's step
//   by can::wire_value, bit for bit the codec's to_raw/from_raw; a NaN or out-of-range angle is an OUT_OF_RANGE frame,
//   i.e. SensedInput::invalid_frames and no sample; a dropout sends nothing); Controller::step
//   with dt = controller.period_s; its setpoint (rounded as ResistorSetpoint carries it) is
//   commanded to the plant; stop after the cycle at t_k >= duration (the lockstep driver's rule);
//   else Plant::step(dt) (RK4 substeps of plant.step_s).
// The tether starts at from_rad moving at from_rate_rad_s (at rest unless [initial] disperses
// or sets the rate) holding the equilibrium input of the truth at from_rad (as tether-plant does); the controller starts in MANEUVER (through its BOOT/STANDBY lead-in).
// Faults are applied through the Plant's hooks at the start of the step whose time reaches them.
//
// Figures: settle_time_s (common/settle.hpp, every sample of the true angle, tolerance
// settle_tol), final_theta/error, min/max of the commanded Res_u (open circuit counts as max),
// saturated_s / safe_s = control periods with Saturation != None / mode SAFE.
// ok = |final error| <= settle_tol && settle_time <= max_settle && parameters valid; reason
// says which failed ("" when ok).
#pragma once

#include <string>

#include "mc/campaign.hpp"

namespace tether::mc {

struct RunResult {
  uint64_t index = 0;
  uint64_t seed = 0;
  std::vector<double> values;
  std::vector<std::pair<std::string, double>> faults;  // kind, time (s)
  double from_deg = 0.0;
  double from_rate_deg_s = 0.0;
  double settle_time_h = 0.0;
  double final_theta_deg = 0.0;
  double final_error_deg = 0.0;
  double min_res_u_ohm = 0.0;
  double max_res_u_ohm = 0.0;
  double saturated_s = 0.0;
  double safe_s = 0.0;
  bool ok = false;
  std::string reason;
};

// The true angle of a run every every_s seconds of simulation time (t = 0 included), for plots.
struct Trajectory {
  double every_s = 60.0;
  std::vector<double> t_s, theta_rad;
};

// trace (optional): filled with the run's trajectory; the results are the same with or without.
RunResult run_offline(const Campaign& c, const RunSetup& s, Trajectory* trace = nullptr);

}  // namespace tether::mc
