// Test helper: the SensedInput a closed-loop test hands Controller::step each cycle (a sample of
// the tether's state, and the actuator report of the resistance applied), written once for the
// tests that close the loop around the physics themselves.
#pragma once

#include <cstdint>

#include "firmware/controller.hpp"

namespace tether::fw::testing {

// Sample `counter` taken at t_s: the sensed state x (has_sample false: none arrived this cycle).
inline SensedInput sample_at(uint32_t counter, double t_s, const TetherState& x,
                             bool has_sample = true) {
  SensedInput in;
  in.has_sample = has_sample;
  in.sample_counter = counter;
  in.sample_time_s = t_s;
  in.x = x;
  return in;
}

// The actuator's report of the resistance applied (Res_u 0 with an open circuit, as the frame).
inline void report_applied(SensedInput& in, const ResistorInput& applied) {
  in.has_actuator = true;
  in.open_circuit = applied.open_circuit;
  in.res_applied_ohm = applied.open_circuit ? 0.0 : applied.res_u_ohm;
}

}  // namespace tether::fw::testing
