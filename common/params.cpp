#include "common/params.hpp"

#include <array>
#include <cmath>
#include <string>
#include <iomanip>
#include <sstream>
#include <string_view>
#include <type_traits>

#include "can/codec/catalogue.hpp"

namespace tether {

Derived derive(const Params& p) {
  Derived d{};
  d.mass_kg = p.tether.density_kg_m3 * p.tether.area_m2 * p.tether.length_m;
  d.lc_m = p.tether.lc_fraction * p.tether.length_m;
  if (p.tether.tip_mass_kg > 0.0) {  // centre of mass of tether + tip mass
    d.lc_m = (d.mass_kg * d.lc_m + p.tether.tip_mass_kg * p.tether.length_m) /
             (d.mass_kg + p.tether.tip_mass_kg);
  }
  d.res_i_ohm = p.tether.resistivity_ohm_m * p.tether.length_m / p.tether.area_m2;
  const double r = p.orbit.radius_m;
  d.field_T = p.field.mu0_over_4pi_T_m_A * p.field.dipole_moment_A_m2 / (r * r * r);
  d.omega_rad_s = std::sqrt(p.orbit.gm_m3_s2 / (r * r * r));
  d.critical_res_ohm =
      d.field_T * d.field_T * p.tether.length_m * r / (2.0 * d.mass_kg * d.omega_rad_s);
  d.orbit_period_s = 2.0 * std::numbers::pi / d.omega_rad_s;
  return d;
}

const char* to_string(ParamKind k) {
  switch (k) {
    case ParamKind::Real: return "real";
    case ParamKind::Integer: return "integer";
  }
  return "?";
}

namespace {

// The field's C++ type must fit its kind: Real in a floating-point field; Integer in an integer
// field (or, for sensor.seed only, the double the plant seeds its generator from).
template <class Field>
constexpr bool fits_kind(ParamKind kind) {
  return kind == ParamKind::Real ? std::is_floating_point_v<Field>
                                 : std::is_integral_v<Field> || std::is_same_v<Field, double>;
}

// The largest value a signal of the frame catalogue carries: parameters that travel on the wire
// take their upper limit from there (one source), so no accepted value is clamped on the way.
constexpr double wire_max(can::FrameId id, std::string_view signal) {
  for (const auto& s : can::frame_spec(id).signals)
    if (s.name == signal) return s.max;
  throw "signal name not in the catalogue";
}
constexpr double kWireWnMax = wire_max(can::FrameId::OperatorCommand, "wn_rad_s");
constexpr double kWireZetaMax = wire_max(can::FrameId::OperatorCommand, "zeta");
constexpr double kWireResUMax = wire_max(can::FrameId::ResistorSetpoint, "res_u_ohm");
constexpr double kWireStepMax = wire_max(can::FrameId::SimStep, "dt_s");

}  // namespace

#define TETHER_PARAM_OF_KIND(kind, section, name, unit, lo, hi, desc)                     \
  ParamSpec {                                                                           \
    #section "." #name, unit, kind, lo, hi, desc,                                       \
        [](const Params& p) {                                                           \
          static_assert(fits_kind<decltype(p.section.name)>(kind), #section "." #name); \
          return static_cast<double>(p.section.name);                                   \
        },                                                                              \
        [](Params& p, double v) { p.section.name = static_cast<decltype(p.section.name)>(v); } \
  }
#define TETHER_PARAM(section, name, unit, lo, hi, desc) \
  TETHER_PARAM_OF_KIND(ParamKind::Real, section, name, unit, lo, hi, desc)
// The controller's model of a physical parameter: key "model.<section>_<name>", field
// p.model.<section>.<name>.
#define TETHER_MODEL_PARAM(section, name, unit, lo, hi, desc)                               \
  ParamSpec {                                                                             \
    "model." #section "_" #name, unit, ParamKind::Real, lo, hi, desc,                     \
        [](const Params& p) { return p.model.section.name; },                              \
        [](Params& p, double v) { p.model.section.name = v; }                             \
  }
#define TETHER_INT_PARAM(section, name, unit, lo, hi, desc) \
  TETHER_PARAM_OF_KIND(ParamKind::Integer, section, name, unit, lo, hi, desc)

namespace {
const std::array kTable{
    TETHER_PARAM(orbit, radius_m, "m", 6.5e6, 5.0e7, "orbit radius (semi-major axis)"),
    TETHER_PARAM(orbit, eccentricity, "-", 0.0, 0.5, "orbit eccentricity, 0 = circular"),
    TETHER_PARAM(orbit, gm_m3_s2, "m^3/s^2", 1.0e13, 1.0e15, "gravitational parameter"),
    TETHER_PARAM(orbit, earth_radius_m, "m", 1.0e6, 6.5e6, "truth thermal: Earth radius (shadow cylinder, view factor)"),
    TETHER_PARAM(orbit, sun_longitude_deg, "deg", -180.0, 180.0, "truth thermal: sun direction in the orbit plane from theta1 = 0"),
    TETHER_PARAM(orbit, sun_declination_deg, "deg", -90.0, 90.0, "truth thermal: sun direction out of the orbit plane"),
    TETHER_PARAM(orbit, solar_constant_W_m2, "W/m^2", 0.0, 1.0e4, "truth thermal: solar constant"),
    TETHER_PARAM(orbit, albedo, "-", 0.0, 1.0, "truth thermal: Earth albedo"),
    TETHER_PARAM(orbit, earth_ir_W_m2, "W/m^2", 0.0, 1.0e3, "truth thermal: Earth infrared emission"),
    TETHER_PARAM(tether, length_m, "m", 10.0, 1.0e5, "tether length L"),
    TETHER_PARAM(tether, area_m2, "m^2", 1.0e-9, 1.0e-3, "conductor cross-section A"),
    TETHER_PARAM(tether, resistivity_ohm_m, "ohm m", 1.0e-9, 1.0e-5, "conductor resistivity"),
    TETHER_PARAM(tether, density_kg_m3, "kg/m^3", 100.0, 2.5e4, "tether density"),
    TETHER_PARAM(tether, lc_fraction, "-", 0.5, 0.5, "l_c / L, fixed: uniform tether (Eq. 9)"),
    TETHER_PARAM(tether, tip_mass_kg, "kg", 0.0, 1.0e4, "truth: point mass at the tether's free end"),
    TETHER_INT_PARAM(tether, thermal, "-", 0.0, 1.0, "truth: lumped tether temperature, Res_i(T), 1 = on"),
    TETHER_PARAM(tether, absorptivity, "-", 0.0, 1.0, "truth thermal: solar absorptivity"),
    TETHER_PARAM(tether, emissivity, "-", 0.01, 1.0, "truth thermal: infrared emissivity"),
    TETHER_PARAM(tether, specific_heat_J_kg_K, "J/(kg K)", 10.0, 1.0e4, "truth thermal: specific heat"),
    TETHER_PARAM(tether, resistivity_temp_coeff_per_K, "1/K", 0.0, 0.01, "truth thermal: resistivity temperature coefficient alpha_T"),
    TETHER_PARAM(tether, resistivity_ref_K, "K", 1.0, 1000.0, "truth thermal: T0, where resistivity_ohm_m holds"),
    TETHER_PARAM(tether, initial_temp_K, "K", 3.0, 1000.0, "truth thermal: tether temperature at t = 0"),
    TETHER_PARAM(field, dipole_moment_A_m2, "A m^2", 1.0e20, 1.0e24, "Earth dipole moment"),
    TETHER_PARAM(field, mu0_over_4pi_T_m_A, "T m/A", 1.0e-7, 1.0e-7, "mu0 / 4 pi (fixed)"),
    TETHER_INT_PARAM(field, corotating_plasma, "-", 0.0, 1.0, "truth: emf relative to the corotating plasma, 1 = on"),
    TETHER_PARAM(field, earth_rotation_rad_s, "rad/s", 0.0, 1.0e-4, "truth: Earth's rotation rate omega_E"),
    TETHER_INT_PARAM(field, tilted_dipole, "-", 0.0, 1.0, "truth: tilted (offset) dipole turning with the Earth, 1 = on"),
    TETHER_PARAM(field, dipole_tilt_deg, "deg", 0.0, 90.0, "truth: dipole tilt to the spin axis (IGRF-14 2025)"),
    TETHER_PARAM(field, dipole_longitude_deg, "deg", -180.0, 180.0, "truth: north geomagnetic pole east longitude (IGRF-14 2025)"),
    TETHER_PARAM(field, greenwich_angle_deg, "deg", -180.0, 180.0, "truth: Greenwich inertial longitude at t = 0 from theta1 = 0"),
    TETHER_PARAM(field, dipole_offset_x_m, "m", -2.0e6, 2.0e6, "truth: dipole centre offset, Earth-fixed x (Greenwich)"),
    TETHER_PARAM(field, dipole_offset_y_m, "m", -2.0e6, 2.0e6, "truth: dipole centre offset, Earth-fixed y (90 E)"),
    TETHER_PARAM(field, dipole_offset_z_m, "m", -2.0e6, 2.0e6, "truth: dipole centre offset, Earth-fixed z (north)"),
    TETHER_INT_PARAM(field, oml, "-", 0.0, 1.0, "truth: bare-tether OML current limited by the ionosphere, 1 = on"),
    TETHER_PARAM(field, ne_day_m3, "1/m^3", 1.0e6, 1.0e20, "truth: dayside electron density (OML)"),
    TETHER_PARAM(field, ne_night_m3, "1/m^3", 1.0e6, 1.0e20, "truth: nightside electron density (OML)"),
    TETHER_PARAM(field, terminator_width, "-", 1.0e-3, 10.0, "truth: day/night terminator width in cos(zenith angle)"),
    TETHER_PARAM(field, sun_longitude_deg, "deg", -180.0, 180.0, "truth: the Sun's inertial longitude from theta1 = 0"),
    TETHER_MODEL_PARAM(orbit, radius_m, "m", 6.5e6, 5.0e7, "controller's model: orbit radius"),
    TETHER_MODEL_PARAM(orbit, eccentricity, "-", 0.0, 0.5, "controller's model: eccentricity"),
    TETHER_MODEL_PARAM(orbit, gm_m3_s2, "m^3/s^2", 1.0e13, 1.0e15, "controller's model: GM"),
    TETHER_MODEL_PARAM(tether, length_m, "m", 10.0, 1.0e5, "controller's model: tether length"),
    TETHER_MODEL_PARAM(tether, area_m2, "m^2", 1.0e-9, 1.0e-3, "controller's model: cross-section"),
    TETHER_MODEL_PARAM(tether, resistivity_ohm_m, "ohm m", 1.0e-9, 1.0e-5, "controller's model: resistivity"),
    TETHER_MODEL_PARAM(tether, density_kg_m3, "kg/m^3", 100.0, 2.5e4, "controller's model: density"),
    TETHER_MODEL_PARAM(tether, lc_fraction, "-", 0.5, 0.5, "controller's model: l_c / L (fixed)"),
    TETHER_MODEL_PARAM(field, dipole_moment_A_m2, "A m^2", 1.0e20, 1.0e24, "controller's model: dipole moment"),
    TETHER_PARAM(actuator, res_u_max_ohm, "ohm", 1.0, kWireResUMax, "variable resistor maximum"),
    TETHER_PARAM(actuator, quantization_ohm, "ohm", 0.0, 1.0e3, "resistor step, 0 = none"),
    TETHER_PARAM(actuator, slew_ohm_per_s, "ohm/s", 0.0, 1.0e6, "slew limit, 0 = none"),
    TETHER_PARAM(actuator, setpoint_timeout_s, "s", 0.1, 1.0e5, "setpoint loss timeout"),
    TETHER_INT_PARAM(actuator, bank_thermal, "-", 0.0, 1.0, "truth: resistor-bank heat and derating, 1 = on"),
    TETHER_PARAM(actuator, bank_heat_capacity_J_K, "J/K", 1.0, 1.0e8, "bank heat: heat capacity"),
    TETHER_PARAM(actuator, bank_conductance_W_K, "W/K", 1.0e-3, 1.0e5, "bank heat: conductance to the sink"),
    TETHER_PARAM(actuator, bank_sink_K, "K", 3.0, 1000.0, "bank heat: sink temperature"),
    TETHER_PARAM(actuator, bank_initial_K, "K", 3.0, 1000.0, "bank heat: bank temperature at t = 0"),
    TETHER_PARAM(actuator, bank_rated_power_W, "W", 0.0, 1.0e6, "bank heat: rated power below the derating knee"),
    TETHER_PARAM(actuator, bank_derate_start_K, "K", 3.0, 1500.0, "bank heat: derating knee (full power below)"),
    TETHER_PARAM(actuator, bank_max_K, "K", 4.0, 2000.0, "bank heat: no power allowed above"),
    TETHER_PARAM(sensor, theta_noise_rad, "rad", 0.0, 0.1, "theta2 noise 1-sigma"),
    TETHER_PARAM(sensor, rate_noise_rad_s, "rad/s", 0.0, 1.0e-3, "theta2-dot noise 1-sigma"),
    TETHER_PARAM(sensor, theta_bias_rad, "rad", -0.5, 0.5, "theta2 bias"),
    TETHER_PARAM(sensor, rate_bias_rad_s, "rad/s", -1.0e-3, 1.0e-3, "theta2-dot bias"),
    TETHER_PARAM(sensor, theta_quantization_rad, "rad", 0.0, 0.1, "theta2 quantization"),
    TETHER_PARAM(sensor, rate_quantization_rad_s, "rad/s", 0.0, 1.0e-3, "rate quantization"),
    TETHER_PARAM(sensor, period_s, "s", 0.01, 3600.0, "sensor publication period"),
    TETHER_INT_PARAM(sensor, seed, "-", 0.0, 4.0e9, "sensor noise seed"),
    TETHER_PARAM(controller, wn_rad_s, "rad/s", 1.0e-6, kWireWnMax, "closed-loop natural frequency"),
    TETHER_PARAM(controller, zeta, "-", 0.05, kWireZetaMax, "closed-loop damping ratio"),
    TETHER_PARAM(controller, target_deg, "deg", -180.0, 180.0, "target angle theta2f"),
    TETHER_PARAM(controller, period_s, "s", 0.001, kWireStepMax, "control period (the lockstep step)"),
    TETHER_INT_PARAM(controller, law, "-", 0.0, 1.0, "law in MANEUVER: 0 = Eq. 13, 1 = minimum-time plan"),
    TETHER_PARAM(controller, plan_authority, "-", 0.05, 1.0, "minimum-time plan: fraction of the conductance range"),
    TETHER_PARAM(controller, track_wn_rad_s, "rad/s", 1.0e-4, 0.05, "minimum-time tracking natural frequency"),
    TETHER_PARAM(controller, replan_deg, "deg", 0.1, 90.0, "minimum-time: re-plan when the error exceeds"),
    TETHER_PARAM(controller, track_wi_rad_s, "rad/s", 0.0, 0.05, "minimum-time tracking integral pole (0 = none)"),
    TETHER_PARAM(controller, track_scale_tol, "-", 0.0, 0.5, "minimum-time: re-plan when the ED scale seen differs by more (0 = never)"),
    TETHER_INT_PARAM(controller, track_hold_comp, "-", 0.0, 1.0, "minimum-time: 1 = compensate the command latency and hold, 0 = law at the sample"),
    TETHER_PARAM(controller, track_error_filter_s, "s", 0.0, 600.0, "minimum-time: angle-error filter time constant (0 = none)"),
    TETHER_INT_PARAM(controller, track_blind_cycles, "cycles", 1.0, 1.0e5, "minimum-time: periods without an actuator report before the law repeats its last command"),
    TETHER_PARAM(controller, track_detumble_energy_rad2_s2, "rad^2/s^2", 1.0e-12, 1.0e-4, "minimum-time: detumble an unreachable state only with at least this energy about the target"),
    TETHER_PARAM(controller, track_detumble_drift_deg, "deg", 0.1, 180.0, "minimum-time: a failed re-plan after a larger drift drops the plan (detumble)"),
    TETHER_PARAM(controller, track_scale_window_s, "s", 1.0, 3600.0, "minimum-time: window of the ED scale estimate (model correction)"),
    TETHER_INT_PARAM(controller, rt_spin_us, "us", 0.0, 100000.0, "tether-fw --rt: spin (poll the clock) this long before each deadline, wall time, if the period is >= 10x it (0 = off)"),
    TETHER_PARAM(safety, rate_limit_rad_s, "rad/s", 1.0e-4, 1.0, "rate above: invalid reading"),
    TETHER_PARAM(safety, jump_tol_rad, "rad", 1.0e-4, 3.2, "angle jump tolerance"),
    TETHER_INT_PARAM(safety, stale_cycles, "cycles", 1.0, 1.0e5, "no healthy sample: stale"),
    TETHER_INT_PARAM(safety, time_jump_cycles, "cycles", 1.0, 1.0e5, "sample time ahead: time fault"),
    TETHER_INT_PARAM(safety, jump_check_max_cycles, "cycles", 1.0, 1.0e5, "jump check span"),
    TETHER_INT_PARAM(safety, recover_cycles, "cycles", 1.0, 1.0e5, "healthy samples to leave SAFE"),
    TETHER_PARAM(safety, actuator_tol_ohm, "ohm", 0.0, 1.0e5, "actuator check tolerance"),
    TETHER_PARAM(safety, actuator_tol_frac, "-", 0.0, 1.0, "actuator check relative tolerance"),
    TETHER_INT_PARAM(safety, actuator_mismatch_cycles, "cycles", 1.0, 1.0e5, "disagreeing reports: actuator fault"),
    TETHER_PARAM(safety, frozen_theta_eps_rad, "rad", 0.0, 1.0e-3, "frozen: angle moved less"),
    TETHER_PARAM(safety, frozen_min_motion_rad, "rad", 1.0e-9, 1.0, "frozen: while the rates say this"),
    TETHER_PARAM(safety, resume_theta_min_deg, "deg", -180.0, -90.0, "resume set lower end"),
    TETHER_PARAM(safety, resume_theta_max_deg, "deg", -90.0, 0.0, "resume set upper end"),
    TETHER_PARAM(safety, resume_wn_max_factor, "-", 1.0, 100.0, "resume reference wn up to this * wn"),
    TETHER_PARAM(safety, resume_rate_max_rad_s, "rad/s", 1.0e-7, 1.0, "no resume while faster"),
    TETHER_PARAM(safety, safe_damping_per_s, "1/s", 0.0, 1.0, "SAFE damping gain, 0 = none"),
    TETHER_INT_PARAM(safety, time_jump_confirm_samples, "samples", 1.0, 1.0e5, "samples that confirm a clock ahead"),
    TETHER_PARAM(plant, step_s, "s", 1.0e-3, 600.0, "plant RK4 step"),
    TETHER_PARAM(estimator, theta_walk_rad_sqrt_s, "rad/sqrt(s)", 0.0, 1.0e-2, "estimator: theta2 process noise"),
    TETHER_PARAM(estimator, rate_walk_rad_s_sqrt_s, "rad/s/sqrt(s)", 0.0, 1.0e-4, "estimator: theta2-dot process noise"),
    TETHER_PARAM(estimator, bias_walk_rad_sqrt_s, "rad/sqrt(s)", 0.0, 1.0e-2, "estimator: angle bias drift"),
    TETHER_PARAM(estimator, res_i_walk_ohm_sqrt_s, "ohm/sqrt(s)", 0.0, 10.0, "estimator: Res_i drift"),
    TETHER_PARAM(estimator, theta_noise_rad, "rad", 1.0e-8, 0.5, "estimator: sensed angle 1-sigma"),
    TETHER_PARAM(estimator, rate_noise_rad_s, "rad/s", 1.0e-11, 1.0e-2, "estimator: sensed rate 1-sigma"),
    TETHER_PARAM(estimator, init_theta_sigma_rad, "rad", 1.0e-8, 3.2, "estimator: initial theta2 1-sigma"),
    TETHER_PARAM(estimator, init_rate_sigma_rad_s, "rad/s", 1.0e-11, 1.0e-2, "estimator: initial rate 1-sigma"),
    TETHER_PARAM(estimator, init_bias_sigma_rad, "rad", 1.0e-8, 0.5, "estimator: initial bias 1-sigma"),
    TETHER_PARAM(estimator, init_res_i_sigma_ohm, "ohm", 1.0e-6, 1.0e3, "estimator: initial Res_i 1-sigma"),
    TETHER_PARAM(estimator, gate_false_alarm, "-", 1.0e-12, 0.1, "estimator: gate probability for a good sample"),
    TETHER_INT_PARAM(estimator, fdi_persist_samples, "samples", 1.0, 1.0e5, "FDI: gated or missing samples: isolated"),
    TETHER_INT_PARAM(estimator, fdi_recover_samples, "samples", 1.0, 1.0e5, "FDI: consistent samples: trusted again"),
    TETHER_PARAM(estimator, fdi_coast_sigma_theta_rad, "rad", 1.0e-6, 3.2, "FDI: coast while sigma(theta2) below, then SAFE"),
    TETHER_INT_PARAM(estimator, enabled, "-", 0.0, 1.0, "1: the controller acts on the estimate, 0: on the raw sample"),
    TETHER_INT_PARAM(estimator, law_res_i, "-", 0.0, 1.0, "1: the law subtracts the estimated Res_i, 0: the model's"),
    TETHER_INT_PARAM(estimator, torque_scale, "-", 0.0, 1.0, "1: estimate the ED torque scale k_ed (law uses it), 0: k_ed = 1"),
    TETHER_PARAM(estimator, torque_scale_walk_per_sqrt_s, "1/sqrt(s)", 0.0, 1.0e-2, "estimator: k_ed drift"),
    TETHER_PARAM(estimator, init_torque_scale_sigma, "-", 1.0e-6, 2.0, "estimator: initial k_ed 1-sigma"),
};
}  // namespace

#undef TETHER_INT_PARAM
#undef TETHER_MODEL_PARAM
#undef TETHER_PARAM
#undef TETHER_PARAM_OF_KIND

std::span<const ParamSpec> param_table() { return kTable; }

bool check_lockstep_period(double period_s, std::string& err) {
  const double ms = period_s * 1e3;
  if (std::isfinite(ms) && ms >= 1.0 && std::fabs(ms - std::round(ms)) <= 1e-6) return true;
  std::ostringstream os;
  os << std::setprecision(12) << "controller.period_s " << period_s
     << " s is not a whole number of milliseconds (SimStep carries dt in 1 ms steps; the "
        "controller's and the plant's step counts would drift apart)";
  err = os.str();
  return false;
}

const ParamSpec* find_param(std::string_view key) {
  for (const auto& spec : kTable) {
    if (spec.key == key) return &spec;
  }
  return nullptr;
}

Params model_params(const Params& p) {
  Params m = p;
  m.orbit = p.model.orbit;
  m.tether = p.model.tether;
  m.field = p.model.field;
  m.field.mu0_over_4pi_T_m_A = p.field.mu0_over_4pi_T_m_A;  // a constant, not modelled
  m.actuator.bank_thermal = 0;  // the bank's heat is a truth effect (common/thermal.hpp)
  return m;
}

namespace {
// Each model key with the truth key it mirrors: "model.tether_length_m" -> "tether.length_m"
// (the section is the name up to its first '_'). Built once from the table.
struct KeyPair {
  const ParamSpec* model;
  const ParamSpec* truth;
};
const std::vector<KeyPair>& model_key_pairs() {
  static const std::vector<KeyPair> pairs = [] {
    std::vector<KeyPair> out;
    constexpr std::string_view kPrefix = "model.";
    for (const auto& spec : kTable) {
      if (spec.key.substr(0, kPrefix.size()) != kPrefix) continue;
      std::string t(spec.key.substr(kPrefix.size()));
      t[t.find('_')] = '.';
      out.push_back(KeyPair{&spec, find_param(t)});
    }
    return out;
  }();
  return pairs;
}
}  // namespace

std::vector<ModelMismatch> model_pairs(const Params& p) {
  std::vector<ModelMismatch> out;
  for (const KeyPair& k : model_key_pairs()) {
    out.push_back(ModelMismatch{k.truth->key, k.model->key, k.model->get(p), k.truth->get(p)});
  }
  return out;
}

std::vector<ModelMismatch> model_mismatch(const Params& p) {
  std::vector<ModelMismatch> out;
  for (const ModelMismatch& m : model_pairs(p)) {
    if (m.model != m.truth) out.push_back(m);
  }
  return out;
}

}  // namespace tether
