// Test harness: the truth plant (plant::Plant, its own sensor model and fault hooks) closed
// through the estimator (firmware/estimator.hpp), the fault monitor (firmware/fdi.hpp) and the
// paper's Eq. 13 law (common/control.hpp, called directly), 1 s lockstep-style cycles: sample k
// at t_k -> FDI -> update -> law -> setpoint applied by the plant over [t_k, t_k + 1 s] -> predict.
// In SAFE (FDI decision) the command is the target's equilibrium resistance. A "frozen plant"
// window delivers no samples and no setpoints (the plant holds its last one), as a stopped
// plant process does.
#pragma once

#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include "common/control.hpp"
#include "common/physics.hpp"
#include "firmware/estimator.hpp"
#include "firmware/fdi.hpp"
#include "plant/plant.hpp"

namespace tether::fw::testing {

struct LoopConfig {
  Params p;                       // truth, model, sensor, estimator tuning
  double from_deg = -82.82;
  double duration_s = 25 * 3600.0;
  bool law_on_estimate = true;    // false: the law acts on the true state (a fixed trajectory)
  bool use_fdi = true;            // false: every sample goes to update() (still gated)
  bool correct_res_i = false;     // the law subtracts the estimated Res_i instead of the model's
  // With p.estimator.torque_scale = 1: Eq. 13's total resistance times the estimated k_ed
  // (firmware/controller.hpp), Res_i the estimate's when correct_res_i, else the model's.
  bool have_x0 = false;           // else the estimator starts from the first sample
  EstimatorState x0{};
  // Called at the start of every cycle (fault injection).
  std::function<void(plant::Plant&, double t_s)> inject;
  double freeze_from_s = -1.0, freeze_to_s = -1.0;  // frozen plant: [from, to)
};

struct LoopRecord {
  std::vector<double> t_s, theta_true, rate_true, theta_hat, rate_hat, sigma_theta, bias_hat,
      res_i_hat, cmd_ohm, k_hat, sigma_k;
  std::vector<FdiDecision> decision;
  std::vector<SensorHealth> health;
  std::vector<double> theta_err;   // wrap(theta_hat - theta_true)
  double settle_s = 0.0;           // last time with |theta_true - target| > 0.1 deg
  double min_cmd = std::numeric_limits<double>::infinity(), max_cmd = 0.0;
  double saturated_s = 0.0;
  EstimatorCounters est{};
  FdiCounters fdi{};
  bool diverged = false;
};

inline Params fig6_params() {
  Params p;
  p.controller.target_deg = -14.08;
  p.controller.wn_rad_s = 1.7e-4;
  p.controller.zeta = 1.0;
  p.controller.period_s = 1.0;
  // The sensor as noisy as the filter assumes it is.
  p.sensor.theta_noise_rad = p.estimator.theta_noise_rad;
  p.sensor.rate_noise_rad_s = p.estimator.rate_noise_rad_s;
  return p;
}

// The model's Physics with its Res_i replaced by res_i_ohm (through the resistivity).
inline Physics model_with_res_i(const Params& p, double res_i_ohm) {
  Params m = model_params(p);
  m.tether.resistivity_ohm_m = res_i_ohm * m.tether.area_m2 / m.tether.length_m;
  return Physics(m);
}

inline LoopRecord run_loop(const LoopConfig& cfg) {
  const Params& p = cfg.p;
  const Physics model = model_physics(p);
  const Physics truth = truth_physics(p);
  const double from = deg_to_rad(cfg.from_deg);
  const double target = deg_to_rad(p.controller.target_deg);
  const ControlGains gains = ControlGains::from(p.controller.zeta, p.controller.wn_rad_s);
  const ResistorInput safe_cmd = plant::equilibrium_input(model, target);
  plant::Plant plant(p, from, plant::equilibrium_input(truth, from));
  FaultMonitor fdi(p.estimator);
  Estimator est(model, p.estimator, 0.0, cfg.x0);
  bool started = cfg.have_x0;
  LoopRecord rec;
  const auto n = static_cast<long>(std::llround(cfg.duration_s));
  for (long k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k);
    if (cfg.inject) cfg.inject(plant, t);
    const bool frozen = t >= cfg.freeze_from_s && t < cfg.freeze_to_s;
    Measurement z;
    if (!frozen) {
      if (const auto r = plant.sense()) z = Measurement{r->theta_rad, r->rate_rad_s};
    }
    if (!started) {
      if (!std::isfinite(z.theta_rad)) {  // no first sample yet: hold, wait
        plant.step(1.0);
        continue;
      }
      est = Estimator(model, p.estimator, t, Estimator::initial_state(model, z));
      started = true;
    }
    FdiDecision decision = FdiDecision::Estimate;
    if (cfg.use_fdi) {
      const FdiOutput o = fdi.step(est.test(z), est.sigma_theta_rad());
      if (o.reacquire) est.reacquire(z);
      if (o.use_sample) est.update(z);
      decision = o.decision;
      rec.health.push_back(o.health);
    } else {
      est.update(z);
      rec.health.push_back(SensorHealth::Trusted);
    }
    const TetherState x_law = cfg.law_on_estimate ? est.estimate() : plant.state().x;
    ResistorInput cmd;
    if (decision == FdiDecision::Safe) {
      cmd = safe_cmd;
    } else {
      ControlOutput u =
          cfg.correct_res_i && !est.torque_scale_estimated()
              ? control_law(model_with_res_i(p, est.res_i_ohm()), t, x_law, target, gains)
              : control_law(model, t, x_law, target, gains);
      if (est.torque_scale_estimated() && std::isfinite(u.res_u_unclamped_ohm)) {
        const double ri_model = model.derived().res_i_ohm;
        map_total_resistance(est.torque_scale() * (u.res_u_unclamped_ohm + ri_model),
                             cfg.correct_res_i ? est.res_i_ohm() : ri_model,
                             p.actuator.res_u_max_ohm, u);
      }
      cmd = u.command;
      if (u.saturation != Saturation::None) rec.saturated_s += 1.0;
    }
    const TetherState xt = plant.state().x;
    rec.t_s.push_back(t);
    rec.theta_true.push_back(xt.theta_rad);
    rec.rate_true.push_back(xt.rate_rad_s);
    rec.theta_hat.push_back(est.estimate().theta_rad);
    rec.rate_hat.push_back(est.estimate().rate_rad_s);
    rec.theta_err.push_back(wrap_angle_rad(est.estimate().theta_rad - xt.theta_rad));
    rec.sigma_theta.push_back(est.sigma_theta_rad());
    rec.bias_hat.push_back(est.bias_rad());
    rec.res_i_hat.push_back(est.res_i_ohm());
    rec.k_hat.push_back(est.torque_scale());
    rec.sigma_k.push_back(est.sigma_torque_scale());
    rec.decision.push_back(decision);
    rec.cmd_ohm.push_back(cmd.open_circuit ? std::numeric_limits<double>::infinity()
                                           : cmd.res_u_ohm);
    if (!cmd.open_circuit) {
      rec.min_cmd = std::fmin(rec.min_cmd, cmd.res_u_ohm);
      rec.max_cmd = std::fmax(rec.max_cmd, cmd.res_u_ohm);
    }
    if (std::fabs(wrap_angle_rad(xt.theta_rad - target)) > deg_to_rad(0.1)) rec.settle_s = t;
    if (k == n) break;
    if (!frozen) plant.command(cmd);
    plant.step(1.0);
    est.predict(1.0, cmd);
  }
  rec.est = est.counters();
  rec.fdi = fdi.counters();
  rec.diverged = est.diverged();
  return rec;
}

// Largest |theta_a - theta_b| (deg) over the common times.
inline double max_deviation_deg(const LoopRecord& a, const LoopRecord& b) {
  double worst = 0.0;
  const size_t n = std::min(a.theta_true.size(), b.theta_true.size());
  for (size_t i = 0; i < n; ++i) {
    worst = std::fmax(worst, std::fabs(wrap_angle_rad(a.theta_true[i] - b.theta_true[i])));
  }
  return rad_to_deg(worst);
}

// First index at or after `from` where pred holds, or -1.
template <class Pred>
long first_index(const LoopRecord& r, long from, Pred pred) {
  for (long i = from; i < static_cast<long>(r.t_s.size()); ++i) {
    if (pred(i)) return i;
  }
  return -1;
}

}  // namespace tether::fw::testing
