// Parameters of the tether-hil system: the one place where every tunable quantity lives,
// with its unit in its name, its default (from the AIAA Engineering Note where the paper gives
// one) and its admissible range.
//
// Contract:
//  - Plain structs, one per concern. Defaults reproduce the paper: circular magnetic-equatorial
//    orbit r = 7671 km, non-tilted centred dipole M = 7.788e22 A m^2, aluminium tether
//    L = 5 km, A = pi mm^2, resistivity 27.4 nOhm m, density 2700 kg/m^3, l_c = L/2.
//  - param_table() lists every parameter that a config file (`section.key = value`) or
//    `--set section.key=value` may change, with unit, kind, range and a description. Anything
//    not in the table is not configurable. Ranges are closed intervals [min, max].
//  - A parameter's kind is Real (a double) or Integer (a whole number: cycle counts, the seed).
//    Integer parameters are held in integer fields (uint32_t); the table still reads and writes
//    every value as a double, which holds each admissible integer exactly (all ranges < 2^32).
//  - derive() computes the constants that follow from the parameters (m_c, Res_i, B, omega).
//  - Truth and model: orbit.*, tether.* and field.* are the plant's truth, the physics the plant
//    (tether-plant, the simulated plant of tether-sim) integrates. model.* is the controller's
//    own copy of the same physical parameters, the values its control law (Eq. 13) and target
//    checks are computed from, keyed model.<section>_<name> ("model.tether_length_m" mirrors
//    "tether.length_m"), with the same unit, range and the paper's defaults. Changing one side
//    leaves the other alone, so a truth that differs from the model is one --set away.
//    model_params() is the Params the controller's Physics is built from (common/physics.hpp:
//    model_physics, truth_physics); model_mismatch() lists every mirrored pair that differs.
#pragma once

#include <cstdint>
#include <numbers>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace tether {

struct OrbitParams {
  double radius_m = 7671.0e3;        // semi-major axis; the radius of a circular orbit
  double eccentricity = 0.0;         // 0: circular (Eq. 10); > 0: Keplerian ellipse (Eq. 9)
  double gm_m3_s2 = 3.986004418e14;  // Earth's gravitational parameter
  // Thermal environment of truth-plant effect 4 (common/thermal.hpp cites each value): the
  // Earth's shadow cylinder, the sun direction (fixed in inertial space over a run), the solar
  // constant, the Earth's albedo and infrared emission.
  double earth_radius_m = 6378137.0;
  double sun_longitude_deg = 0.0;    // sun direction in the orbit plane, from theta1 = 0
  double sun_declination_deg = 0.0;  // sun direction out of the orbit plane
  double solar_constant_W_m2 = 1361.0;
  double albedo = 0.3;
  double earth_ir_W_m2 = 237.0;
};

struct TetherParams {
  double length_m = 5000.0;
  double area_m2 = std::numbers::pi * 1.0e-6;  // pi mm^2
  double resistivity_ohm_m = 27.4e-9;          // aluminium
  double density_kg_m3 = 2700.0;               // aluminium
  double lc_fraction = 0.5;                    // l_c / L; fixed at 0.5 (uniform tether, Eq. 9)
  // Truth-plant effect 7 (common/physics.hpp): a point mass at the tether's free end. 0 = the
  // paper's uniform tether. The satellite end sits on the prescribed orbit and needs no mass.
  double tip_mass_kg = 0.0;
  // Truth-plant effect 4 (common/thermal.hpp): a lumped tether temperature, Res_i(T) =
  // resistivity (1 + alpha_T (T - T0)) L / A (kind Integer: 0 off, 1 on).
  uint32_t thermal = 0;
  double absorptivity = 0.15;                     // solar, bare aluminium
  double emissivity = 0.05;                       // infrared, bare aluminium
  double specific_heat_J_kg_K = 897.0;            // aluminium
  double resistivity_temp_coeff_per_K = 0.0039;   // alpha_T, aluminium at 20 C
  double resistivity_ref_K = 293.15;              // T0: resistivity_ohm_m holds at T0
  double initial_temp_K = 293.15;
};

struct FieldParams {
  double dipole_moment_A_m2 = 7.788e22;  // IGRF-2000, non-tilted centred dipole
  double mu0_over_4pi_T_m_A = 1.0e-7;
  // Truth-plant effect 2 (common/physics.hpp): the emf from the velocity relative to the plasma
  // corotating with the Earth, v - omega_E x r (kind Integer: 0 off, 1 on).
  uint32_t corotating_plasma = 0;
  double earth_rotation_rad_s = 7.2921150e-5;  // omega_E, sidereal (IERS Conventions 2010)
  // Truth-plant effect 3 (common/field.hpp): a tilted, optionally offset dipole turning with the
  // Earth beneath the equatorial orbit (kind Integer: 0 off, 1 on). Tilt and pole longitude
  // default to IGRF-14's centred dipole at epoch 2025.0; the offset (Earth-fixed) to 0.
  uint32_t tilted_dipole = 0;
  double dipole_tilt_deg = 9.210639266265757;        // colatitude of the north geomagnetic pole
  double dipole_longitude_deg = -72.76282255384733;  // its east longitude, Earth-fixed
  double greenwich_angle_deg = 0.0;  // Greenwich's inertial longitude at t = 0 (from theta1 = 0)
  double dipole_offset_x_m = 0.0;    // dipole centre, Earth-fixed: x to Greenwich
  double dipole_offset_y_m = 0.0;    // y to 90 deg E
  double dipole_offset_z_m = 0.0;    // z north
  // Truth-plant effect 5 (common/oml.hpp): the current collected by the bare tether at the OML
  // rate from an electron density with a day/night variation (kind Integer: 0 off, 1 on).
  uint32_t oml = 0;
  double ne_day_m3 = 1.0e11;          // dayside electron density at the orbit
  double ne_night_m3 = 1.0e10;        // nightside
  double terminator_width = 0.1;      // tanh width in cos(solar zenith angle)
  double sun_longitude_deg = 0.0;     // the Sun's inertial longitude from theta1 = 0 (fixed)
};

struct ActuatorParams {
  double res_u_max_ohm = 100.0e3;     // variable resistor range is [0, res_u_max_ohm]
  double quantization_ohm = 0.0;      // 0: continuous
  double slew_ohm_per_s = 0.0;        // 0: no slew limit
  double setpoint_timeout_s = 30.0;   // simulation seconds without a setpoint -> flagged
  // Truth-plant effect 6 (common/thermal.hpp): the resistor bank's heat, a lumped bank
  // temperature and the linear power-derating curve (kind Integer: 0 off, 1 on).
  uint32_t bank_thermal = 0;
  double bank_heat_capacity_J_K = 5000.0;
  double bank_conductance_W_K = 4.0;     // to the sink (radiator)
  double bank_sink_K = 293.15;
  double bank_initial_K = 293.15;
  double bank_rated_power_W = 1000.0;
  double bank_derate_start_K = 343.15;   // 70 C: full rated power up to here
  double bank_max_K = 473.15;            // 200 C: allowed power falls linearly to 0 here
};

struct SensorParams {
  double theta_noise_rad = 0.0;        // 1-sigma white noise on theta2
  double rate_noise_rad_s = 0.0;       // 1-sigma white noise on theta2-dot
  double theta_bias_rad = 0.0;
  double rate_bias_rad_s = 0.0;
  double theta_quantization_rad = 0.0;  // 0: none (the CAN frame still quantizes)
  double rate_quantization_rad_s = 0.0;
  double period_s = 1.0;               // publication period, simulation seconds
  // Noise seed, kind Integer (a whole number in [0, 4e9]). Held as a double because the plant
  // emulator seeds its generator from a double (plant/plant.cpp); the table checks the kind.
  double seed = 1.0;
};

struct ControllerParams {
  double wn_rad_s = 1.7e-4;    // natural frequency of the closed loop (Eq. 15)
  double zeta = 1.0;           // damping ratio (Eq. 15)
  double target_deg = -14.08;  // theta2f
  double period_s = 1.0;       // control period, simulation seconds
  // Law in MANEUVER, kind Integer: 0 = Eq. 13 (the paper's), 1 = minimum-time plan tracking
  // (common/plan.hpp). The minimum-time law's plan authority (fraction of the conductance range
  // the plan may use), its tracking natural frequency and its re-plan threshold.
  uint32_t law = 0;
  double plan_authority = 0.9;
  double track_wn_rad_s = 5.0e-3;
  double replan_deg = 2.0;
  // The minimum-time tracking law's integral pole (rad/s; 0 = no integral action), against a
  // truth that differs from the model (common/plan.hpp, tracking_law).
  double track_wi_rad_s = 5.0e-3;
  // The minimum-time law's model correction: re-plan with the electrodynamic scale the truth
  // shows when it differs from the one in use by more than this fraction (0 = never;
  // common/plan.hpp, MinTimeConfig).
  double track_scale_tol = 0.03;
  // The minimum-time law's sampled-data compensation, kind Integer: 1 = predict the state to
  // where the command applies (the sample's age) and track over the hold of one control period;
  // 0 = the law of the sample instant (common/plan.hpp, MinTimeConfig::hold_s).
  uint32_t track_hold_comp = 1;
  // The minimum-time law's angle-error filter: the law acts on the angle error about the plan
  // low-pass filtered with this time constant (s; 0 = unfiltered; common/plan.hpp,
  // MinTimeConfig::error_filter_s).
  double track_error_filter_s = 20.0;
  // The minimum-time law's blind hold, kind Integer: after this many control periods without an
  // actuator report the law repeats its last command (firmware/controller.hpp, "Blind hold").
  uint32_t track_blind_cycles = 30;
  // The minimum-time law's detumble (common/plan.hpp, "Detumble phase"): a state no plan reaches
  // detumbles only when its energy about the target is at least this ((rad/s)^2 per unit
  // inertia; the default is the energy of 1e-4 rad/s on the target), and a re-plan that finds no
  // plan drops the old plan (and detumbles) only after a drift of more than this (deg).
  double track_detumble_energy_rad2_s2 = 0.5 * 1.0e-4 * 1.0e-4;
  double track_detumble_drift_deg = 10.0;
  // The minimum-time law's model correction: the window of its least-squares estimate of the
  // electrodynamic scale (s; common/plan.hpp, "Model correction").
  double track_scale_window_s = 60.0;
  // tether-fw in real time with --rt: the hybrid wake-up's spin, wall us (firmware/rate_loop.hpp,
  // choose_spin_ns): the loop sleeps to deadline - rt_spin_us and polls the clock to the
  // deadline, used when the wall period is at least 10 x it (500 us: at 100 Hz, not at 1 kHz);
  // kind Integer, 0 = off. tether-fw --spin-us N overrides it in any real-time run.
  uint32_t rt_spin_us = 500;
};

// The controller's fault detection and recovery limits, used by the controller as they are
// (firmware/controller.hpp documents each check). Cycle counts are nominal control periods of
// simulation time, kind Integer. A Controller needs values that pass validate() (every cycle
// count >= 1).
struct SafetyParams {
  double rate_limit_rad_s = 0.01;       // |rate| above: invalid reading (~9 omega; a tumbling
                                        // tether reaches ~3 omega)
  double jump_tol_rad = 0.0873;         // 5 deg beyond what the rates explain: a jump
  uint32_t stale_cycles = 3;            // no healthy sample for this many periods: stale
  uint32_t time_jump_cycles = 30;       // sample time ahead of the controller's by more: time
  uint32_t jump_check_max_cycles = 60;  // the jump check spans at most this many periods
  uint32_t recover_cycles = 10;         // consecutive healthy samples to leave auto SAFE
  double actuator_tol_ohm = 1.0;        // applied vs commanded: max(tol_ohm, tol_frac * cmd)
  double actuator_tol_frac = 0.01;
  uint32_t actuator_mismatch_cycles = 2;  // consecutive disagreeing reports: actuator fault
  double frozen_theta_eps_rad = 5e-8;     // "did not move": half the SensorAngle LSB
  double frozen_min_motion_rad = 1e-6;    // ... while the rates say it moved 10 LSB
  // Resume set for SAFE -> MANEUVER: the tether must be inside [resume_theta_min_deg,
  // resume_theta_max_deg] and a resume reference must exist that stays inside it with a natural
  // frequency <= resume_wn_max_factor * wn; and the rate must be below resume_rate_max_rad_s:
  // faster, Eq. 13 saturates before it can brake and the tether tumbles.
  double resume_theta_min_deg = -175.0;
  double resume_theta_max_deg = -5.0;
  double resume_wn_max_factor = 8.0;      // resume reference frequency up to this * wn
  double resume_rate_max_rad_s = 3e-4;    // no resume while faster (4x the maneuver peak)
  double safe_damping_per_s = 2e-3;       // SAFE damping gain; 0 = plain Res_u*
  uint32_t time_jump_confirm_samples = 10;  // a sample time ahead by more than time_jump_cycles
                                            // becomes the new time reference only after this
                                            // many consecutive samples agree with it
};

struct PlantParams {
  double step_s = 1.0;  // fixed RK4 step of the plant emulator, simulation seconds
};

// The controller's state estimator and its fault detection (firmware/estimator.hpp,
// firmware/fdi.hpp document the filter and each check). Process noise is given as the 1-sigma
// random walk each state receives per square root of a second (the discrete filter adds
// walk^2 * h to the state's variance over a step of h seconds); measurement noise as the 1-sigma
// of one sample. Sample counts are kind Integer.
struct EstimatorParams {
  double theta_walk_rad_sqrt_s = 1e-6;       // theta2 process noise
  double rate_walk_rad_s_sqrt_s = 1e-8;      // theta2-dot process noise (unmodelled acceleration)
  double bias_walk_rad_sqrt_s = 1e-7;        // sensor angle bias drift
  double res_i_walk_ohm_sqrt_s = 1e-4;       // tether resistance drift (temperature)
  double theta_noise_rad = 1e-4;             // sensed angle 1-sigma
  double rate_noise_rad_s = 1e-7;            // sensed rate 1-sigma
  double init_theta_sigma_rad = 0.01;        // initial 1-sigma of the estimate
  double init_rate_sigma_rad_s = 1e-5;
  double init_bias_sigma_rad = 0.05;
  double init_res_i_sigma_ohm = 10.0;
  double gate_false_alarm = 1e-4;            // per-sample probability that a good sample is gated
  uint32_t fdi_persist_samples = 3;          // consecutive gated or missing samples: isolated
  uint32_t fdi_recover_samples = 30;         // consecutive consistent samples: trusted again
  // Coast while sigma(theta2) stays below 8.7e-4 rad (0.05 deg). Why: while coasting the law
  // steers the prediction, and near -14 deg Eq. 13 turns a persistent estimate error d into about
  // 80 d of offset of the truth (tests/firmware/estimator_test.cpp), so the bound must be small.
  // 0.05 deg coasts the campaign's 50-minute outage (sigma(theta2) reaches ~0.02 deg there,
  // tests/firmware/fdi_test.cpp) and an endless dropout for 9.2 h on the Fig. 6 path at 10 s
  // cycles before SAFE (tests/firmware/controller_estimator_test.cpp); 1 deg (the first default)
  // never ends a coast within a 22-h run; <= 0.02 deg is below the filter's own sigma on that
  // path and sends to SAFE at the first isolation. This is the bound for Eq. 13; the minimum-time
  // tracker, whose loop is stiffer, gets it scaled by the laws' amplifications
  // (firmware/controller.hpp, "Coast bound per law": 4.3 deg at the defaults).
  double fdi_coast_sigma_theta_rad = 8.7e-4;
  uint32_t enabled = 1;                      // 1 (default): the controller's law, SAFE damping and FDI act
                                             // on the estimate (firmware/controller.hpp); 0: on the raw
                                             // sample, the threshold checks send to SAFE
  uint32_t law_res_i = 1;                    // 1 (default): with the estimator, Eq. 13, the resume
                                             // reference and SAFE subtract the estimated Res_i;
                                             // 0: the model's (resistivity L / A), as the paper
  // The electrodynamic torque scale k_ed (firmware/estimator.hpp, "Torque scale"): a fifth state
  // that multiplies the ED terms of the model's Eq. 9 (a truth whose dipole moment, tether
  // density or area differs from the model's scales them by (M/M0)^2 / ((rho/rho0)(A/A0))), and
  // Eq. 13's total resistance with it. 0 (default): not estimated (k_ed = 1, the four-state filter).
  uint32_t torque_scale = 0;
  double torque_scale_walk_per_sqrt_s = 1e-6;  // k_ed random walk (dimensionless per sqrt(s))
  double init_torque_scale_sigma = 0.3;        // initial 1-sigma of k_ed (dimensionless)
};

// The controller's model of the physical parameters (see the contract above). field's
// mu0_over_4pi is a constant of nature and not mirrored (it stays at its fixed value).
struct ModelParams {
  OrbitParams orbit;
  TetherParams tether;
  FieldParams field;
};

struct Params {
  OrbitParams orbit;
  TetherParams tether;
  FieldParams field;
  ModelParams model;
  ActuatorParams actuator;
  SensorParams sensor;
  ControllerParams controller;
  SafetyParams safety;
  PlantParams plant;
  EstimatorParams estimator;
};

// Constants that follow from Params. On a circular orbit the paper's defaults give
// m_c = 42.4115 kg, Res_i = 43.6085 Ohm, B = 1.725321e-5 T, omega = 9.397036e-4 rad/s,
// critical resistance B^2 L r / (2 m_c omega) = 143.238 Ohm.
struct Derived {
  double mass_kg;              // m_c = density * area * L
  double lc_m;                 // l_c: centre of mass of tether (+ tip mass) from the pin
  double res_i_ohm;            // inherent resistance, resistivity * L / area
  double field_T;              // B at r = radius_m: mu0/4pi * M / r^3
  double omega_rad_s;          // mean motion sqrt(GM / a^3)
  double critical_res_ohm;     // B^2 L r / (2 m_c omega): Eq. 12's switch between branches
  double orbit_period_s;       // 2 pi / omega
};

Derived derive(const Params& p);

// What a parameter's values are: any finite double, or a whole number.
enum class ParamKind : uint8_t { Real, Integer };
const char* to_string(ParamKind k);  // "real", "integer"

// One configurable parameter. `get`/`set` reach the field inside a Params, as a double for
// either kind; `set` expects a value that passed check_param_value (common/config.hpp): finite,
// in range, and whole for an Integer parameter (it is converted to the field's integer type).
struct ParamSpec {
  std::string_view key;   // "section.name", e.g. "orbit.radius_m"
  std::string_view unit;  // "m", "ohm", "-", ...
  ParamKind kind;
  double min;
  double max;
  std::string_view description;
  double (*get)(const Params&);
  void (*set)(Params&, double);
};

// Lockstep periods: the SimStep frame carries dt_s in whole milliseconds, so a lockstep run
// needs a controller.period_s that is a whole number of them (else the controller's step index,
// from the exact period, and the plant's, from the wire's, drift apart and the run hangs).
// true when it is; else false and a one-line reason naming the value. Both programs check it.
bool check_lockstep_period(double period_s, std::string& err);

std::span<const ParamSpec> param_table();

// The spec for `key`, or nullptr when no such parameter exists.
const ParamSpec* find_param(std::string_view key);

// `p` with its truth (orbit, tether, field) replaced by the controller's model (p.model): the
// parameters the controller's Physics is built from. Every other section is p's own.
Params model_params(const Params& p);

// One mirrored parameter: the model's key ("model.tether_length_m") and the truth's key
// ("tether.length_m") it mirrors, with both values.
struct ModelMismatch {
  std::string_view truth_key;
  std::string_view model_key;
  double model;
  double truth;
};
// Every model.* parameter paired with its truth parameter, in table order.
std::vector<ModelMismatch> model_pairs(const Params& p);
// The pairs whose values differ (empty when the model is the truth).
std::vector<ModelMismatch> model_mismatch(const Params& p);

}  // namespace tether
