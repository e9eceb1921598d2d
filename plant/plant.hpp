// Plant emulator core: the tether (Eq. 9 via common/physics.hpp), the variable resistor
// (actuator model) and the angle sensor (sensor model), with fault hooks. Pure: no clock, no
// sockets, no logging. Time is always an argument or the plant's own simulation time.
//
// Contracts
//  - Plant::derivatives(t, x, u) is exactly Physics::derivatives (Eq. 9; circular orbit, or a
//    Keplerian ellipse when orbit.eccentricity > 0, decided by Physics::orbit()) of the truth
//    (orbit.*, tether.*, field.*) with the effects it switches on (common/physics.hpp: the
//    corotating plasma, a tip mass), never of the controller's model.
//  - Effects 4 and 6 (tether.thermal, actuator.bank_thermal; common/thermal.hpp): with either
//    on, each substep holds the bank's protected input (bank_input, at the substep's start),
//    integrates (theta2, theta2dot, T_tether) by truth_rk4_step and advances the bank
//    temperature exactly at the held power (truth_step). With both off the substep is rk4_step on x, as
//    before, bit for bit.
//  - Plant::step(dt_s) advances simulation time by dt_s in fixed RK4 substeps of plant.step_s
//    (the last substep shortened when dt_s is not a multiple). The resistor input is held
//    constant over each substep (zero-order hold); the slew limit is applied per substep.
//  - Actuator: a setpoint is accepted when open_circuit is set, or when res_u_ohm is finite and
//    in [0, actuator.res_u_max_ohm]; a finite value above the maximum is clamped to it (a real
//    resistor saturates; counted and flagged `res_clamped` until the next in-range setpoint);
//    NaN, infinite and negative values are rejected, counted, and the last valid setpoint is held. The applied resistance is the setpoint rounded to
//    actuator.quantization_ohm (0 = continuous), approached at most actuator.slew_ohm_per_s
//    (0 = immediately; open circuit is a switch and is immediate). When no valid setpoint has
//    arrived for more than actuator.setpoint_timeout_s simulation seconds the plant raises
//    `setpoint_lost` and KEEPS HOLDING the last valid setpoint (a real resistor keeps its value;
//    the controller is expected to notice the loss through telemetry); the flag falls again with
//    the next valid setpoint. Before the first setpoint the initial input (construction
//    argument) is held, and the timeout counts from t = 0.
//  - Sensor: reading = quantize(theta + bias + n), n ~ N(0, sigma) from std::mt19937_64 seeded
//    with sensor.seed; every reading draws exactly two normal numbers (theta, then rate), so a
//    given seed gives the same sequence whatever the noise levels. theta is wrapped to (-pi, pi]
//    after bias and noise. While both sigmas are 0 (and no NoiseBurst is active) the draws
//    would be multiplied by 0: they are counted instead and drawn (discarded) before the next
//    reading that uses them, so the stream is the same as with every draw made.
//  - Faults (set_sensor_fault / set_actuator_fault) stay active until cleared or until their
//    duration (simulation seconds, 0 = until cleared) has elapsed:
//      sensor StuckAt: readings frozen at `value_rad` (theta; rate 0);
//      sensor StuckHold: readings frozen at the last healthy reading;
//      sensor BiasStep: `value_rad` added to theta;
//      sensor NoiseBurst: extra white noise of sigma `value_rad` on theta (and value/1000 on rate);
//      sensor NotANumber: theta reads NaN;  sensor OutOfRange: theta reads `value_rad` unwrapped
//      (callers pass e.g. 10 rad); sensor Dropout: no readings (SensorModel returns nullopt);
//      sensor Drift: a ramp, `value_rad` per second (rad/s) times the time since the fault was
//      set added to theta (a slowly drifting sensor zero; the rate channel is not affected);
//      actuator StuckAt: the resistor stays at `value_ohm` whatever is commanded;
//      actuator StuckOpen: the circuit is open whatever is commanded.
#pragma once

#include <cstdint>
#include <optional>
#include <random>

#include "common/params.hpp"
#include "common/physics.hpp"
#include "common/thermal.hpp"

namespace tether::plant {

enum class SensorFault : uint8_t { None, StuckAt, StuckHold, BiasStep, NoiseBurst, NotANumber, OutOfRange, Dropout, Drift };
enum class ActuatorFault : uint8_t { None, StuckAt, StuckOpen };

const char* to_string(SensorFault f);
const char* to_string(ActuatorFault f);

struct SensorFaultState {
  SensorFault kind = SensorFault::None;
  double value = 0.0;          // meaning per kind (rad; Drift: rad/s)
  double until_s = 0.0;        // simulation time when it ends; <= start: until cleared
  bool timed = false;
  double since_s = 0.0;        // simulation time when it was set (Drift's ramp starts there)
};

struct ActuatorFaultState {
  ActuatorFault kind = ActuatorFault::None;
  double value_ohm = 0.0;
  double until_s = 0.0;
  bool timed = false;
};

// One published sensor reading.
struct SensorReading {
  double t_s = 0.0;
  double theta_rad = 0.0;
  double rate_rad_s = 0.0;
  bool faulted = false;  // a sensor fault shaped this reading (truth for the logs only)
};

class SensorModel {
 public:
  explicit SensorModel(const SensorParams& p);
  // A reading of the true state x at t, or nullopt while a Dropout fault is active.
  std::optional<SensorReading> read(double t_s, const TetherState& x);
  void set_fault(const SensorFaultState& f) { fault_ = f; }
  const SensorFaultState& fault() const { return fault_; }
  void expire_faults(double t_s);

 private:
  SensorParams p_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  uint64_t skipped_draws_ = 0;
  SensorFaultState fault_{};
  SensorReading last_healthy_{};
};

struct ActuatorStatus {
  ResistorInput commanded{};       // last valid setpoint (held)
  ResistorInput applied{};         // what the tether sees after quantization, slew and faults
  double last_setpoint_s = 0.0;    // simulation time of the last valid setpoint
  bool have_setpoint = false;      // a valid setpoint has arrived since construction
  bool setpoint_lost = false;      // no valid setpoint for more than setpoint_timeout_s
  bool res_clamped = false;        // the last accepted setpoint was above the maximum
  uint64_t accepted = 0;           // includes clamped
  uint64_t clamped = 0;
  uint64_t rejected = 0;           // NaN, infinite, negative
  uint64_t loss_events = 0;        // rising edges of setpoint_lost
};

class ActuatorModel {
 public:
  ActuatorModel(const ActuatorParams& p, const ResistorInput& initial);
  // Returns false (and counts) when the setpoint is rejected.
  bool command(const ResistorInput& sp, double t_s);
  // Advances the applied value over [t_s, t_s + dt_s] (slew) and evaluates the timeout at
  // t_s + dt_s. Returns the input to hold over that interval.
  ResistorInput advance(double t_s, double dt_s);
  // Timeout evaluation only (no slew).
  void check_timeout(double t_s);
  void set_fault(const ActuatorFaultState& f) { fault_ = f; }
  const ActuatorFaultState& fault() const { return fault_; }
  void expire_faults(double t_s);
  const ActuatorStatus& status() const { return s_; }
  double quantize(double res_ohm) const;

 private:
  ResistorInput effective_target() const;
  ActuatorParams p_;
  ActuatorStatus s_{};
  double slewed_ohm_ = 0.0;  // resistor value ignoring open circuit and faults
  ActuatorFaultState fault_{};
};

struct PlantState {
  double t_s = 0.0;
  TetherState x{};
  uint64_t substeps = 0;
  // Effects 4 and 6 (common/thermal.hpp): the thermal states (at their initial values while
  // the effects are off), the bank's derating at the last substep and the input it applied.
  ThermalState th{};
  bool bank_derated = false;
  ResistorInput bank_applied{};
  uint64_t derated_substeps = 0;
};

class Plant {
 public:
  // Starts at rest at theta0_rad at t = 0 with `initial` applied until a setpoint arrives.
  Plant(const Params& p, double theta0_rad, const ResistorInput& initial);

  TetherState derivatives(double t_s, const TetherState& x, const ResistorInput& u) const {
    return physics_.derivatives(t_s, x, u);
  }
  // With the thermal state (effect 4): Eq. 9 at Res_i(T) and the tether's dT/dt
  // (common/thermal.hpp truth_derivatives); equals derivatives() on x when effect 4 is off.
  TruthState derivatives(double t_s, const TruthState& s, const ResistorInput& u) const {
    return truth_derivatives(physics_, thermal_, t_s, s, u);
  }
  void step(double dt_s);

  bool command(const ResistorInput& sp) { return actuator_.command(sp, st_.t_s); }
  std::optional<SensorReading> sense() { return sensor_.read(st_.t_s, st_.x); }
  Electrical electrical() const {
    return truth_electrical(physics_, thermal_, st_.t_s, TruthState{st_.x, st_.th},
                            tether_input());
  }
  // The input the tether sees: the actuator's applied value, or the derated bank's (effect 6).
  ResistorInput tether_input() const {
    return st_.bank_derated ? st_.bank_applied : actuator_.status().applied;
  }
  // The tether's resistance Res_i(T) now (the fixed Derived::res_i_ohm with effect 4 off).
  double res_i_ohm() const { return thermal_.res_i_ohm(st_.th.tether_K); }
  // Power dissipated in the control resistor, I^2 Res_u, W (0 in open circuit).
  double bank_power_W() const {
    const ResistorInput u = tether_input();
    if (u.open_circuit) return 0.0;
    const double i = electrical().current_A;
    return i * i * u.res_u_ohm;
  }
  const Thermal& thermal() const { return thermal_; }

  void set_sensor_fault(SensorFault kind, double value, double duration_s);
  void set_actuator_fault(ActuatorFault kind, double value_ohm, double duration_s);
  // Initial rate: the tether starts at theta0_rad moving at rate_rad_s (before the first step).
  // tether-plant's --rate-deg-s accepts |rate| <= kInitialRateMaxDegS (mc's rig_capable checks
  // a campaign's rate draws against it).
  static constexpr double kInitialRateMaxDegS = 1.0;
  void set_initial_rate(double rate_rad_s) { st_.x.rate_rad_s = rate_rad_s; }

  const PlantState& state() const { return st_; }
  const ActuatorStatus& actuator() const { return actuator_.status(); }
  const SensorFaultState& sensor_fault() const { return sensor_.fault(); }
  const ActuatorFaultState& actuator_fault() const { return actuator_.fault(); }
  const Physics& physics() const { return physics_; }
  const Params& params() const { return params_; }

 private:
  Params params_;
  Physics physics_;
  Thermal thermal_;
  ActuatorModel actuator_;
  SensorModel sensor_;
  PlantState st_{};
};

// Resistance that makes theta_rad an equilibrium (Eq. 11 inverted); open circuit when none is
// feasible within [0, actuator.res_u_max_ohm]. The plant's default initial input.
ResistorInput equilibrium_input(const Physics& ph, double theta_rad);

}  // namespace tether::plant
