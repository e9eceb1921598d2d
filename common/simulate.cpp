#include "common/simulate.hpp"

// g++ 12 reports -Wmaybe-uninitialized inside Boost.Odeint's Fehlberg 7(8) stepper copy (a false
// positive in third-party code inlined here); silence exactly that one in this file.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#include <algorithm>
#include <array>
#include <boost/numeric/odeint/integrate/integrate_adaptive.hpp>
#include <boost/numeric/odeint/integrate/integrate_const.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta_fehlberg78.hpp>
#include <boost/numeric/odeint/stepper/generation.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta_dopri5.hpp>
#include <boost/numeric/odeint/stepper/bulirsch_stoer_dense_out.hpp>
#include <boost/numeric/odeint/stepper/controlled_runge_kutta.hpp>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "common/equilibria.hpp"
#include "common/settle.hpp"

namespace tether {

namespace {

constexpr double kCheckEverySeconds = 60.0;
const std::array<double, 3> kThresholdsRad = {deg_to_rad(5.0), deg_to_rad(1.0), deg_to_rad(0.1)};

void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(what);
}

Sample make_sample(const Physics& ph, double t, const TetherState& x, const ControlOutput& u) {
  return Sample{t, x, u, ph.electrical(t, x, u.command)};
}

}  // namespace

AdaptiveRun integrate_adaptive(const Physics& ph, const TetherState& x0, const ResistorInput& u,
                               double t0_s, double t1_s, double rtol, AdaptiveMethod method,
                               const std::function<void(double, const TetherState&)>& observer,
                               double observe_every_s) {
  require(t1_s > t0_s && std::isfinite(t1_s) && std::isfinite(t0_s),
          "integrate_adaptive: need t1 > t0");
  require(rtol >= 1e-14 && rtol <= 1e-2, "integrate_adaptive: rtol must be in [1e-14, 1e-2]");
  require(observe_every_s > 0.0, "integrate_adaptive: observe_every_s must be > 0");
  using State = std::array<double, 2>;
  namespace odeint = boost::numeric::odeint;
  const double w = ph.derived().omega_rad_s;
  auto sys = [&ph, &u, w](const State& y, State& dydt, double t) {
    const TetherState d = ph.derivatives(t, TetherState{y[0], y[1] * w}, u);
    dydt[0] = d.theta_rad;
    dydt[1] = d.rate_rad_s / w;
  };
  State y{x0.theta_rad, x0.rate_rad_s / w};
  long steps = 0;
  auto obs = [&](const State& s, double t) {
    ++steps;
    if (observer) observer(t, TetherState{s[0], s[1] * w});
  };
  // integrate_const with a controlled/dense stepper observes at the fixed grid and ends at t1
  // if t1 - t0 is a multiple of the grid; the remainder is integrated separately.
  const double n_full = std::floor((t1_s - t0_s) / observe_every_s * (1.0 + 1e-12));
  const double t_grid_end = t0_s + n_full * observe_every_s;
  long accepted = 0;
  if (method == AdaptiveMethod::Dopri5) {
    auto st = odeint::make_dense_output(rtol, rtol, odeint::runge_kutta_dopri5<State>());
    if (n_full >= 1.0) {
      accepted += static_cast<long>(
          odeint::integrate_const(st, sys, y, t0_s, t_grid_end, observe_every_s, obs));
    } else {
      obs(y, t0_s);
    }
    if (t1_s - t_grid_end > 1e-9 * observe_every_s) {
      auto st2 = odeint::make_controlled(rtol, rtol, odeint::runge_kutta_dopri5<State>());
      accepted += static_cast<long>(odeint::integrate_adaptive(
          st2, sys, y, t_grid_end, t1_s, std::min(observe_every_s, t1_s - t_grid_end)));
      obs(y, t1_s);
    }
  } else {
    auto st = odeint::make_controlled(rtol, rtol, odeint::runge_kutta_fehlberg78<State>());
    if (n_full >= 1.0) {
      accepted += static_cast<long>(
          odeint::integrate_const(st, sys, y, t0_s, t_grid_end, observe_every_s, obs));
    } else {
      obs(y, t0_s);
    }
    if (t1_s - t_grid_end > 1e-9 * observe_every_s) {
      accepted += static_cast<long>(odeint::integrate_adaptive(
          st, sys, y, t_grid_end, t1_s, std::min(observe_every_s, t1_s - t_grid_end)));
      obs(y, t1_s);
    }
  }
  (void)steps;
  return AdaptiveRun{TetherState{y[0], y[1] * w}, accepted};
}

namespace {

using NaturalState = std::array<double, 2>;  // (theta, rate / omega)

// Dense output for Runge-Kutta-Fehlberg 7(8) in Boost.Odeint's controlled stepper, which has
// none of its own: quintic Hermite interpolation of theta between the step ends from theta,
// theta' = f[0] and theta'' = omega f[1] at both ends (exact there), and the rate from that
// polynomial's derivative. The last step is shortened to end exactly at t_max.
class Fehlberg78Dense {
 public:
  using Controlled = boost::numeric::odeint::controlled_runge_kutta<
      boost::numeric::odeint::runge_kutta_fehlberg78<NaturalState>>;

  Fehlberg78Dense(double rtol, double omega_rad_s, double t_max_s)
      : ctrl_(Controlled::error_checker_type(rtol, rtol)), w_(omega_rad_s), t_max_(t_max_s) {}

  void initialize(const NaturalState& x0, double t0, double dt0) {
    x_ = x0;
    t_ = t0;
    dt_ = dt0;
    have_f_ = false;
  }
  double current_time() const { return t_; }

  template <class System>
  std::pair<double, double> do_step(System sys) {
    namespace odeint = boost::numeric::odeint;
    if (!have_f_) {
      sys(x_, f_, t_);
      have_f_ = true;
    }
    x0_ = x_;
    f0_ = f_;
    t0_ = t_;
    for (int fails = 0;; ++fails) {
      if (fails > 500) throw std::runtime_error("simulate_natural: step size underflow");
      const bool last = t_ + dt_ >= t_max_;
      double dt = last ? t_max_ - t_ : dt_;
      double t = t_;
      const bool ok = ctrl_.try_step(sys, x0_, f0_, t, x_, dt) == odeint::success;
      dt_ = dt;  // the controller's next step size (after a failure: the retry's)
      if (ok) {
        t_ = last ? t_max_ : t;
        break;
      }
    }
    sys(x_, f_, t_);
    // theta(t0 + s h) = sum c_k s^k: the quintic Hermite polynomial through theta, h theta' and
    // h^2 theta'' at s = 0 and s = 1, in monomial form.
    const double h = t_ - t0_;
    const double dp = x_[0] - x0_[0];
    const double m0 = f0_[0] * h, m1 = f_[0] * h;
    const double a0 = w_ * f0_[1] * h * h, a1 = w_ * f_[1] * h * h;
    c_[0] = x0_[0];
    c_[1] = m0;
    c_[2] = 0.5 * a0;
    c_[3] = 10.0 * dp - 6.0 * m0 - 4.0 * m1 - 1.5 * a0 + 0.5 * a1;
    c_[4] = -15.0 * dp + 8.0 * m0 + 7.0 * m1 + 1.5 * a0 - a1;
    c_[5] = 6.0 * dp - 3.0 * m0 - 3.0 * m1 - 0.5 * a0 + 0.5 * a1;
    inv_h_ = 1.0 / h;
    rate_scale_ = 1.0 / (h * w_);  // y[1] = (dtheta/ds) / (h omega)
    return {t0_, t_};
  }

  // theta alone: bit for bit calc_state's y[0].
  double calc_theta(double t) const {
    const double s = (t - t0_) * inv_h_;
    return c_[0] + s * (c_[1] + s * (c_[2] + s * (c_[3] + s * (c_[4] + s * c_[5]))));
  }
  // Bounds of theta over the last step: the quintic on s in [0, 1] lies in the convex hull of
  // its Bernstein coefficients b_j = sum_{k <= j} C(j, k) / C(5, k) c_k.
  void theta_hull(double& lo, double& hi) const {
    const double b0 = c_[0];
    const double b1 = c_[0] + c_[1] * 0.2;
    const double b2 = c_[0] + c_[1] * 0.4 + c_[2] * 0.1;
    const double b3 = c_[0] + c_[1] * 0.6 + c_[2] * 0.3 + c_[3] * 0.1;
    const double b4 = c_[0] + c_[1] * 0.8 + c_[2] * 0.6 + c_[3] * 0.4 + c_[4] * 0.2;
    const double b5 = c_[0] + c_[1] + c_[2] + c_[3] + c_[4] + c_[5];
    lo = std::min({b0, b1, b2, b3, b4, b5});
    hi = std::max({b0, b1, b2, b3, b4, b5});
  }

  void calc_state(double t, NaturalState& y) const {
    const double s = (t - t0_) * inv_h_;
    y[0] = c_[0] + s * (c_[1] + s * (c_[2] + s * (c_[3] + s * (c_[4] + s * c_[5]))));
    y[1] = (c_[1] + s * (2.0 * c_[2] + s * (3.0 * c_[3] + s * (4.0 * c_[4] + s * 5.0 * c_[5])))) *
           rate_scale_;
  }

 private:
  Controlled ctrl_;
  double w_, t_max_;
  NaturalState x_{}, f_{}, x0_{}, f0_{};
  double t_ = 0, dt_ = 1, t0_ = 0, inv_h_ = 1, rate_scale_ = 1;
  std::array<double, 6> c_{};
  bool have_f_ = false;
};

// The body of simulate_natural for one dense-output stepper type.
template <class DenseStepper>
NaturalResult run_natural(DenseStepper stepper, const Physics& ph, double from_rad,
                          double res_u_ohm, double duration_s,
                          const std::function<void(const Sample&)>& on_sample,
                          double sample_every_s, bool series_trig = false,
                          bool skip_unchanged_steps = true) {
  const ResistorInput u{std::isinf(res_u_ohm), std::isinf(res_u_ohm) ? 0.0 : res_u_ohm};
  ControlOutput held{};
  held.command = u;
  held.res_u_unclamped_ohm = res_u_ohm;
  held.saturation = Saturation::None;

  // Candidate end points: equilibria that are not unstable.
  std::vector<double> cand;
  for (const Equilibrium& e : equilibria(ph, res_u_ohm)) {
    if (e.stability != Stability::Unstable) cand.push_back(e.theta_rad);
  }
  if (cand.empty()) {
    for (const Equilibrium& e : equilibria(ph, res_u_ohm)) cand.push_back(e.theta_rad);
  }
  // last_above[c][k]: last time |err| > threshold k for candidate c; above[c][k]: state at the
  // previous check point.
  std::vector<std::array<double, 3>> last_above(cand.size(), {0.0, 0.0, 0.0});
  std::vector<std::array<bool, 3>> above(cand.size(), {false, false, false});

  using State = NaturalState;
  const double w = ph.derived().omega_rad_s;
  // derivatives() with its conductance 1/(Res_u + Res_i) formed once (the same value).
  const double g = u.open_circuit ? 0.0 : 1.0 / (u.res_u_ohm + ph.derived().res_i_ohm);
  // series_trig (the Fehlberg 7(8) run): sin/cos of a stage angle within 0.25 rad of the last
  // exactly evaluated one by the addition theorem and the Taylor series of the difference
  // (terms to d^13 / d^14: truncation below 1e-21), a libm sincos only beyond.
  double th_ref = std::numeric_limits<double>::quiet_NaN(), s_ref = 0.0, c_ref = 1.0;
  const double inv_w = 1.0 / w;
  auto sys = [&ph, g, w, inv_w, series_trig, &th_ref, &s_ref, &c_ref](
                 const State& y, State& dydt, double t) __attribute__((always_inline)) {
    TetherState d;
    if (series_trig) {
      const double dt = y[0] - th_ref;
      double s;
      double c;
      if (std::abs(dt) < 0.25) {
        // sin d = d P_s(q), cos d = P_c(q), q = d^2: the Taylor polynomials to d^13 and d^14
        // (truncation below 1e-21 for |d| < 0.25) in Estrin's form (a short dependency chain).
        constexpr double s1 = -1.0 / 6.0, s2 = 1.0 / 120.0, s3 = -1.0 / 5040.0,
                         s4 = 1.0 / 362880.0, s5 = -1.0 / 39916800.0, s6 = 1.0 / 6227020800.0;
        constexpr double c1 = -1.0 / 2.0, c2 = 1.0 / 24.0, c3 = -1.0 / 720.0, c4 = 1.0 / 40320.0,
                         c5 = -1.0 / 3628800.0, c6 = 1.0 / 479001600.0,
                         c7 = -1.0 / 87178291200.0;
        const double q = dt * dt;
        const double q2 = q * q;
        const double q4 = q2 * q2;
        const double sd = dt * ((1.0 + s1 * q) + q2 * (s2 + s3 * q) + q4 * ((s4 + s5 * q) + q2 * s6));
        const double cd =
            (1.0 + c1 * q) + q2 * (c2 + c3 * q) + q4 * ((c4 + c5 * q) + q2 * (c6 + c7 * q));
        s = s_ref * cd + c_ref * sd;
        c = c_ref * cd - s_ref * sd;
      } else {
        th_ref = y[0];
        s = s_ref = std::sin(th_ref);
        c = c_ref = std::cos(th_ref);
      }
      d = ph.derivatives_conductance_sc(t, TetherState{y[0], y[1] * w}, s, c, g);
    } else {
      d = ph.derivatives_conductance(t, TetherState{y[0], y[1] * w}, g);
    }
    dydt[0] = d.theta_rad;
    dydt[1] = series_trig ? d.rate_rad_s * inv_w : d.rate_rad_s / w;
  };
  stepper.initialize(State{from_rad, 0.0}, 0.0, 1.0);

  NaturalResult res{};
  res.max_theta_rad = from_rad;
  res.min_theta_rad = from_rad;
  auto check = [&](double t, const State& y) {
    for (std::size_t c = 0; c < cand.size(); ++c) {
      const double err = std::abs(wrap_angle_rad(y[0] - cand[c]));
      for (std::size_t k = 0; k < kThresholdsRad.size(); ++k) {
        const bool now = err > kThresholdsRad[k];
        if (now) last_above[c][k] = t;
        above[c][k] = now;
      }
    }
    res.max_theta_rad = std::max(res.max_theta_rad, y[0]);
    res.min_theta_rad = std::min(res.min_theta_rad, y[0]);
  };
  // theta on the dense output (the rate is not needed by the checks).
  auto theta_at = [&stepper](double t) {
    if constexpr (requires(const DenseStepper& st) { st.calc_theta(0.0); }) {
      return stepper.calc_theta(t);
    } else {
      State ys{};
      stepper.calc_state(t, ys);
      return ys[0];
    }
  };
  // Refine a crossing above -> below inside the current step by bisection on the dense output.
  auto refine = [&](double ta, double tb, double target, double thr) {
    for (int i = 0; i < 60 && tb - ta > 1e-3; ++i) {
      const double tm = 0.5 * (ta + tb);
      if (std::abs(wrap_angle_rad(theta_at(tm) - target)) > thr) ta = tm; else tb = tm;
    }
    return ta;
  };

  State y0{from_rad, 0.0};
  check(0.0, y0);
  double next_sample = 0.0;
  if (on_sample) {
    on_sample(make_sample(ph, 0.0, TetherState{from_rad, 0.0}, held));
    next_sample = sample_every_s;
  }
  double t_prev_check = 0.0;
  double next_check = kCheckEverySeconds;
  // Steppers with theta_hull() (Fehlberg 7(8)): when theta's bounds over the step show that
  // no check point in it can change a threshold's state or the running max/min (a margin of
  // kHullMarginRad covers the rounding of the bounds and of the polynomial's evaluation), the
  // visits would change nothing but last_above (= the step end where above): that is done
  // without evaluating the dense output. The results are the same bit for bit.
  constexpr bool kHasHull = requires(const DenseStepper& st, double& a, double& b) {
    st.theta_hull(a, b);
  };
  constexpr double kHullMarginRad = 1e-9;
  auto unchanged_over_step = [&]() {
    if constexpr (kHasHull) {
      if (!skip_unchanged_steps) return false;
      double lo = 0.0;
      double hi = 0.0;
      stepper.theta_hull(lo, hi);
      if (!(lo - kHullMarginRad >= res.min_theta_rad && hi + kHullMarginRad <= res.max_theta_rad)) {
        return false;
      }
      const double mid = 0.5 * (lo + hi);
      const double half = 0.5 * (hi - lo) + kHullMarginRad;
      for (std::size_t c = 0; c < cand.size(); ++c) {
        // |wrap(.)| is the distance to the nearest multiple of 2 pi: 1-Lipschitz.
        const double em = std::abs(wrap_angle_rad(mid - cand[c]));
        for (std::size_t k = 0; k < kThresholdsRad.size(); ++k) {
          const bool all_above = em - half > kThresholdsRad[k];
          const bool all_below = em + half < kThresholdsRad[k];
          if (above[c][k] ? !all_above : !all_below) return false;
        }
      }
      return true;
    } else {
      return false;
    }
  };
  State y{};
  auto visit = [&](double t) {
    y[0] = theta_at(t);
    // crossings: previously above, now below
    for (std::size_t c = 0; c < cand.size(); ++c) {
      const double err = std::abs(wrap_angle_rad(y[0] - cand[c]));
      for (std::size_t k = 0; k < kThresholdsRad.size(); ++k) {
        if (above[c][k] && !(err > kThresholdsRad[k])) {
          last_above[c][k] = refine(t_prev_check, t, cand[c], kThresholdsRad[k]);
        }
      }
    }
    check(t, y);
    t_prev_check = t;
  };
  while (stepper.current_time() < duration_s) {
    const auto span = stepper.do_step(sys);
    ++res.steps;
    const double t_end = std::min(span.second, duration_s);
    if (unchanged_over_step()) {
      while (next_check < t_end) next_check += kCheckEverySeconds;
      for (std::size_t c = 0; c < cand.size(); ++c) {
        for (std::size_t k = 0; k < kThresholdsRad.size(); ++k) {
          if (above[c][k]) last_above[c][k] = t_end;
        }
      }
      t_prev_check = t_end;
      if (span.second >= duration_s) y[0] = theta_at(t_end);
    } else {
      while (next_check < t_end) {
        visit(next_check);
        next_check += kCheckEverySeconds;
      }
      visit(t_end);
    }
    if (on_sample) {
      while (next_sample <= t_end) {
        State ys{};
        stepper.calc_state(next_sample, ys);
        on_sample(make_sample(ph, next_sample, TetherState{ys[0], ys[1] * w}, held));
        next_sample += sample_every_s;
      }
    }
    if (span.second >= duration_s) {
      res.final_theta_rad = y[0];
      break;
    }
  }

  std::size_t best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (std::size_t c = 0; c < cand.size(); ++c) {
    const double dd = std::abs(wrap_angle_rad(res.final_theta_rad - cand[c]));
    if (dd < best_d) {
      best_d = dd;
      best = c;
    }
  }
  res.target_theta_rad = cand.empty() ? std::numeric_limits<double>::quiet_NaN() : cand[best];
  if (!cand.empty()) {
    res.last_above_5deg_s = last_above[best][0];
    res.last_above_1deg_s = last_above[best][1];
    res.last_above_0p1deg_s = last_above[best][2];
  }
  return res;
}

}  // namespace

const char* to_string(NaturalMethod m) {
  switch (m) {
    case NaturalMethod::BulirschStoer: return "bulirsch_stoer";
    case NaturalMethod::Dopri5: return "dopri5";
    case NaturalMethod::Fehlberg78: return "rkf78";
  }
  return "?";
}

NaturalResult simulate_natural(const Physics& ph, double from_rad, double res_u_ohm,
                               double duration_s, double rtol,
                               const std::function<void(const Sample&)>& on_sample,
                               double sample_every_s, NaturalMethod method) {
  require(duration_s > 0.0 && std::isfinite(duration_s), "simulate_natural: duration must be > 0");
  require(rtol >= 1e-14 && rtol <= 1e-2, "simulate_natural: rtol must be in [1e-14, 1e-2]");
  require(sample_every_s > 0.0, "simulate_natural: sample_every_s must be > 0");
  require(std::isfinite(from_rad), "simulate_natural: start angle must be finite");
  require(!std::isnan(res_u_ohm) && res_u_ohm + ph.derived().res_i_ohm > 0.0,
          "simulate_natural: Res_u + Res_i must be > 0");

  using State = std::array<double, 2>;
  namespace odeint = boost::numeric::odeint;
  if (method == NaturalMethod::Fehlberg78) {
    return run_natural(Fehlberg78Dense(rtol, ph.derived().omega_rad_s, duration_s), ph, from_rad,
                       res_u_ohm, duration_s, on_sample, sample_every_s, true);
  }
  if (method == NaturalMethod::Dopri5) {
    return run_natural(odeint::make_dense_output(rtol, rtol, odeint::runge_kutta_dopri5<State>()),
                       ph, from_rad, res_u_ohm, duration_s, on_sample, sample_every_s);
  }
  // control_interpolation: the dense output (checks, samples, the end point) is held to the
  // tolerance too, not only the step ends.
  return run_natural(odeint::bulirsch_stoer_dense_out<State>(rtol, rtol, 1.0, 1.0, 0.0, true), ph,
                     from_rad, res_u_ohm, duration_s, on_sample, sample_every_s);
}

namespace simulate_detail {
NaturalResult simulate_natural_rkf78_every_check(const Physics& ph, double from_rad,
                                                 double res_u_ohm, double duration_s, double rtol) {
  require(duration_s > 0.0 && std::isfinite(duration_s), "simulate_natural: duration must be > 0");
  require(rtol >= 1e-14 && rtol <= 1e-2, "simulate_natural: rtol must be in [1e-14, 1e-2]");
  return run_natural(Fehlberg78Dense(rtol, ph.derived().omega_rad_s, duration_s), ph, from_rad,
                     res_u_ohm, duration_s, {}, 1.0, true, false);
}
}  // namespace simulate_detail

void count_command(ManeuverResult& res, double cmd_ohm, const ControlOutput& u, double h_s) {
  res.min_res_u_ohm = std::min(res.min_res_u_ohm, cmd_ohm);
  res.max_res_u_ohm = std::max(res.max_res_u_ohm, cmd_ohm);
  if (std::isfinite(u.res_u_unclamped_ohm)) {
    res.min_res_u_unclamped_ohm = std::min(res.min_res_u_unclamped_ohm, u.res_u_unclamped_ohm);
    res.max_res_u_unclamped_ohm = std::max(res.max_res_u_unclamped_ohm, u.res_u_unclamped_ohm);
  }
  if (u.saturation != Saturation::None) {
    res.saturated_s += h_s;
    res.res_u_in_range = false;
  }
}

ManeuverResult simulate_maneuver(const Physics& ph, double from_rad, double to_rad,
                                 const ControlGains& g, double duration_s, double dt_s,
                                 const std::function<void(const Sample&)>& on_sample,
                                 double sample_every_s) {
  return simulate_maneuver(ph, ph, from_rad, to_rad, g, duration_s, dt_s, on_sample,
                           sample_every_s);
}

ManeuverResult simulate_maneuver(const Physics& ph, const Physics& model, double from_rad,
                                 double to_rad, const ControlGains& g, double duration_s,
                                 double dt_s, const std::function<void(const Sample&)>& on_sample,
                                 double sample_every_s) {
  require(duration_s > 0.0 && std::isfinite(duration_s), "simulate_maneuver: duration must be > 0");
  require(dt_s > 0.0 && std::isfinite(dt_s), "simulate_maneuver: dt must be > 0");
  require(sample_every_s >= 0.0, "simulate_maneuver: sample_every_s must be >= 0");
  require(std::isfinite(from_rad) && std::isfinite(to_rad),
          "simulate_maneuver: angles must be finite");

  ManeuverResult res{};
  res.min_res_u_ohm = std::numeric_limits<double>::infinity();
  res.max_res_u_ohm = -std::numeric_limits<double>::infinity();
  res.min_res_u_unclamped_ohm = std::numeric_limits<double>::infinity();
  res.max_res_u_unclamped_ohm = -std::numeric_limits<double>::infinity();
  const double max = model.params().actuator.res_u_max_ohm;
  SettleTracker settle;  // 0.1 deg

  TetherState x{from_rad, 0.0};
  const Thermal thermal(ph.params());
  ThermalState th = thermal.initial();
  res.min_tether_K = res.max_tether_K = th.tether_K;
  res.min_res_i_ohm = res.max_res_i_ohm = thermal.res_i_ohm(th.tether_K);
  res.max_bank_K = th.bank_K;
  auto track_thermal = [&](const ThermalState& s) {
    res.min_tether_K = std::min(res.min_tether_K, s.tether_K);
    res.max_tether_K = std::max(res.max_tether_K, s.tether_K);
    const double ri = thermal.res_i_ohm(s.tether_K);
    res.min_res_i_ohm = std::min(res.min_res_i_ohm, ri);
    res.max_res_i_ohm = std::max(res.max_res_i_ohm, ri);
    res.max_bank_K = std::max(res.max_bank_K, s.bank_K);
  };
  auto sample = [&](double ts, const TetherState& xs, const ControlOutput& us) {
    if (!thermal.any_on()) return make_sample(ph, ts, xs, us);
    const TruthState s{xs, th};
    const BankInput b = bank_input(ph, thermal, ts, s, us.command);
    return Sample{ts, xs, us, truth_electrical(ph, thermal, ts, s, b.applied), th};
  };
  double t = 0.0;
  double next_sample = 0.0;
  const long n = static_cast<long>(std::ceil(duration_s / dt_s - 1e-9));
  for (long i = 0; i < n; ++i) {
    const double h = std::min(dt_s, duration_s - t);
    settle.add(t, x.theta_rad, to_rad);
    const ControlOutput u = control_law(model, t, x, to_rad, g);
    const double cmd = u.command.open_circuit ? max : u.command.res_u_ohm;
    count_command(res, cmd, u, h);
    if (on_sample && (sample_every_s == 0.0 || t >= next_sample)) {
      on_sample(sample(t, x, u));
      next_sample += sample_every_s;
    }
    if (thermal.any_on()) {
      const TruthStep st = truth_step(ph, thermal, t, TruthState{x, th}, u.command, h);
      if (st.bank.derated) res.derated_s += h;
      res.max_bank_power_W = std::max(res.max_bank_power_W, st.bank.power_W);
      x = st.s.x;
      th = st.s.th;
      track_thermal(th);
    } else {
      x = rk4_step(ph, t, x, u.command, h);
    }
    t = (i + 1 == n) ? duration_s : t + h;
    ++res.steps;
  }
  settle.add(t, x.theta_rad, to_rad);
  res.settle_time_s = settle.settle_time_s();
  res.settled = !settle.outside(x.theta_rad, to_rad);
  res.final_theta_rad = x.theta_rad;
  if (on_sample) on_sample(sample(t, x, control_law(model, t, x, to_rad, g)));
  return res;
}

}  // namespace tether
