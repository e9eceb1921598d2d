#include "firmware/estimator.hpp"

#include "firmware/psd_check.hpp"

#include <algorithm>
#include <boost/math/special_functions/erf.hpp>
#include <cmath>
#include <limits>
#include <numbers>
#include <type_traits>

namespace tether::fw {

namespace {
constexpr double kRateMax = 0.13;   // rad/s, the SensorRate signal's range
constexpr double kBiasMax = 0.5;    // rad, sensor.theta_bias_rad's range
constexpr double kThetaStep = 1e-6;  // rad, Jacobian differences
constexpr double kRateStep = 1e-7;   // rad/s
constexpr double kPsdTol = 1e-12;    // LDLT pivots of the correlation matrix accepted as >= 0

bool valid_input(const ResistorInput& u) {
  return u.open_circuit || (std::isfinite(u.res_u_ohm) && u.res_u_ohm >= 0.0);
}
}  // namespace

const char* to_string(UpdateStatus s) {
  switch (s) {
    case UpdateStatus::NoData: return "no_data";
    case UpdateStatus::Accepted: return "accepted";
    case UpdateStatus::Gated: return "gated";
  }
  return "?";
}

Estimator::Estimator(const Physics& model, const EstimatorParams& tuning, double t0_s,
                     const EstimatorState& x0)
    : ph_(model), tune_(tuning), res_i_model_ohm_(model.derived().res_i_ohm), t_s_(t0_s),
      ks_(tuning.torque_scale != 0) {
  r_theta_ = tune_.theta_noise_rad * tune_.theta_noise_rad;
  r_rate_ = tune_.rate_noise_rad_s * tune_.rate_noise_rad_s;
  // Upper-tail chi-square quantiles: 2 dof in closed form, 1 dof = (sqrt(2) erfc^-1(p))^2.
  const double p = tune_.gate_false_alarm;
  gate2_ = -2.0 * std::log(p);
  const double z = boost::math::erfc_inv(p);
  gate1_ = 2.0 * z * z;
  visit([&](auto& f) { init(f, x0); });
}

template <int N>
void Estimator::init(Filter<N>& f, const EstimatorState& x0) {
  f.x(0) = wrap_angle_rad(x0.theta_rad);
  f.x(1) = x0.rate_rad_s;
  f.x(2) = x0.bias_rad;
  f.x(3) = x0.res_i_ohm;
  f.P(0, 0) = tune_.init_theta_sigma_rad * tune_.init_theta_sigma_rad;
  f.P(1, 1) = tune_.init_rate_sigma_rad_s * tune_.init_rate_sigma_rad_s;
  f.P(2, 2) = tune_.init_bias_sigma_rad * tune_.init_bias_sigma_rad;
  f.P(3, 3) = tune_.init_res_i_sigma_ohm * tune_.init_res_i_sigma_ohm;
  f.q(0) = tune_.theta_walk_rad_sqrt_s * tune_.theta_walk_rad_sqrt_s;
  f.q(1) = tune_.rate_walk_rad_s_sqrt_s * tune_.rate_walk_rad_s_sqrt_s;
  f.q(2) = tune_.bias_walk_rad_sqrt_s * tune_.bias_walk_rad_sqrt_s;
  f.q(3) = tune_.res_i_walk_ohm_sqrt_s * tune_.res_i_walk_ohm_sqrt_s;
  const double rmax = 10.0 * res_i_model_ohm_;
  f.pmax(0) = std::numbers::pi * std::numbers::pi;
  f.pmax(1) = 1e-4;
  f.pmax(2) = kBiasMax * kBiasMax;
  f.pmax(3) = rmax * rmax;
  if constexpr (N == 5) {
    f.x(4) = x0.torque_scale;
    f.P(4, 4) = tune_.init_torque_scale_sigma * tune_.init_torque_scale_sigma;
    f.q(4) = tune_.torque_scale_walk_per_sqrt_s * tune_.torque_scale_walk_per_sqrt_s;
    f.pmax(4) = 4.0;
  }
  condition<N>(f);
}

EstimatorState Estimator::initial_state(const Physics& model, const Measurement& first) {
  EstimatorState s;
  s.theta_rad = wrap_angle_rad(first.theta_rad);
  s.rate_rad_s = std::isfinite(first.rate_rad_s) ? first.rate_rad_s : 0.0;
  s.bias_rad = 0.0;
  s.res_i_ohm = model.derived().res_i_ohm;
  s.torque_scale = 1.0;
  return s;
}

EstimatorState Estimator::state() const {
  return visit([](const auto& f) { return EstimatorState{f.x(0), f.x(1), f.x(2), f.x(3), ked(f)}; });
}

Estimator::Mat5 Estimator::covariance5() const {
  return visit([](const auto& f) {
    constexpr int n = std::decay_t<decltype(f)>::kStates;
    Mat5 P = Mat5::Zero();
    P.template topLeftCorner<n, n>() = f.P;
    return P;
  });
}

template <int N>
bool Estimator::repair_psd(Mat<N>& P) {
  // The common case, proven on P before C is formed (firmware/psd_check.hpp).
  if (covariance_surely_pd<N>(P)) return false;
  Vec<N> sd, inv;
  for (int i = 0; i < N; ++i) {
    sd(i) = std::sqrt(std::max(P(i, i), 0.0));
    inv(i) = sd(i) > 0.0 ? 1.0 / sd(i) : 0.0;
  }
  Mat<N> C = inv.asDiagonal() * P * inv.asDiagonal();
  if (correlation_surely_pd(C) || correlation_pivots_ok(C, kPsdTol)) return false;
  const Eigen::SelfAdjointEigenSolver<Mat<N>> es(C);
  C = es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).asDiagonal() *
      es.eigenvectors().transpose();
  Vec<N> e;
  for (int i = 0; i < N; ++i) e(i) = C(i, i) > 0.0 ? 1.0 / std::sqrt(C(i, i)) : 0.0;
  P = sd.asDiagonal() * (e.asDiagonal() * C * e.asDiagonal()) * sd.asDiagonal();
  P = (0.5 * (P + P.transpose())).eval();
  ++c_.psd_repairs;
  return true;
}

template <int N>
void Estimator::condition(Filter<N>& f) const {
  Mat<N>& P = f.P;
  Vec<N>& x = f.x;
  Vec<N> d;
  for (int i = 0; i < N; ++i) {
    const double v = P(i, i);
    d(i) = v > f.pmax(i) ? std::sqrt(f.pmax(i) / v) : 1.0;
    if (v < 0.0) {  // rounding below zero on a degenerate axis: that axis is known exactly
      P.row(i).setZero();
      P.col(i).setZero();
    }
  }
  if ((d.array() < 1.0).any()) P = (d.asDiagonal() * P * d.asDiagonal()).eval();
  P = (0.5 * (P + P.transpose())).eval();
  x(0) = wrap_angle_rad(x(0));
  x(1) = std::clamp(x(1), -kRateMax, kRateMax);
  x(2) = std::clamp(x(2), -kBiasMax, kBiasMax);
  x(3) = std::clamp(x(3), 0.1 * res_i_model_ohm_, 10.0 * res_i_model_ohm_);
  if constexpr (N == 5) x(4) = std::clamp(x(4), kTorqueScaleMin, kTorqueScaleMax);
}

template <int N>
void Estimator::substep(Filter<N>& f, double h, const ResistorInput& applied) {
  Vec<N>& x = f.x;
  const double res_i = x(3);
  const bool open = applied.open_circuit;
  const double g = open ? 0.0 : 1.0 / (applied.res_u_ohm + res_i);
  double k_ed = 1.0;
  double g_eff = g;  // the conductance the ED terms see: k_ed G
  if constexpr (N == 5) {
    k_ed = x(4);
    g_eff = k_ed * g;
  }
  const TetherState xs{x(0), x(1)};
  // Jacobian of the continuous dynamics at the start of the substep.
  auto acc = [&](double th, double rate, double gg) {
    return ph_.derivatives_conductance(t_s_, TetherState{th, rate}, gg).rate_rad_s;
  };
  // The four evaluations at theta2 itself share one sin/cos (derivatives_conductance_sc: the
  // same Eq. 9 with sin/cos given, so the same bits).
  const double s0 = std::sin(xs.theta_rad);
  const double c0 = std::cos(xs.theta_rad);
  auto acc0 = [&](double rate, double gg) {
    return ph_.derivatives_conductance_sc(t_s_, TetherState{xs.theta_rad, rate}, s0, c0, gg)
        .rate_rad_s;
  };
  double a1[N] = {};  // row 1 of A (row 0 is e_1: d theta2 / dt = theta2dot)
  a1[0] = (acc(xs.theta_rad + kThetaStep, xs.rate_rad_s, g_eff) -
             acc(xs.theta_rad - kThetaStep, xs.rate_rad_s, g_eff)) / (2.0 * kThetaStep);
  a1[1] = (acc0(xs.rate_rad_s + kRateStep, g_eff) - acc0(xs.rate_rad_s - kRateStep, g_eff)) /
            (2.0 * kRateStep);
  if (!open) {
    const double f_g = acc0(xs.rate_rad_s, 1.0) - acc0(xs.rate_rad_s, 0.0);
    if constexpr (N == 4) {
      a1[3] = -g * g * f_g;
    } else {
      a1[3] = -k_ed * g * g * f_g;
      a1[4] = g * f_g;
    }
  }
  // The state: RK4 with conductance k_ed / (Res_u + Res_i) (Res_u shifted for rk4_step's model
  // Res_i).
  ResistorInput u = applied;
  if (!open) {
    if constexpr (N == 4) {
      u.res_u_ohm = applied.res_u_ohm + (res_i - res_i_model_ohm_);
    } else {
      u.res_u_ohm = (applied.res_u_ohm + res_i) / k_ed - res_i_model_ohm_;
    }
  }
  const TetherState xn = rk4_step(ph_, t_s_, xs, u, h);
  x(0) = xn.theta_rad;
  x(1) = xn.rate_rad_s;
  propagate_covariance<N>(f.P, a1, h, f.q);
  t_s_ += h;
  condition<N>(f);
}

bool Estimator::predict(double dt_s, const ResistorInput& applied) {
  return visit([&](auto& f) { return predict_n(f, dt_s, applied); });
}

template <int N>
bool Estimator::predict_n(Filter<N>& f, double dt_s, const ResistorInput& applied) {
  if (!(dt_s >= 0.0 && dt_s <= kMaxPredictS) || !valid_input(applied)) {
    ++c_.predicts_rejected;
    return false;
  }
  ++c_.predicts;
  if (dt_s == 0.0) return true;
  Vec<N>& x = f.x;
  Mat<N>& P = f.P;
  const Vec<N> x0 = x;
  const Mat<N> P0 = P;
  const double t0 = t_s_;
  const int n = std::max(1, static_cast<int>(std::ceil(dt_s / kSubstepS - 1e-9)));
  const double h = dt_s / n;
  for (int i = 0; i < n; ++i) substep<N>(f, h, applied);
  t_s_ = t0 + dt_s;
  // Finite, and still finite after a repair (P unrepaired is P unchanged).
  if (!(finite(f) && (!repair_psd<N>(P) || finite(f)))) {
    x = x0;
    P = P0;
    t_s_ = t0;
    ++c_.numeric_faults;
    diverged_ = true;
    return false;
  }
  return true;
}

bool Estimator::predict_switch(double dt_s, const ResistorInput& before, const ResistorInput& after) {
  return visit([&](auto& f) { return predict_switch_n(f, dt_s, 0.5 * dt_s, dt_s * dt_s / 12.0, before, after); });
}

bool Estimator::predict_switch_at(double dt_s, double switch_s, double switch_var_s2, const ResistorInput& before,
                                  const ResistorInput& after) {
  return visit([&](auto& f) { return predict_switch_n(f, dt_s, switch_s, switch_var_s2, before, after); });
}

template <int N>
bool Estimator::predict_switch_n(Filter<N>& f, double dt_s, double switch_s, double switch_var_s2,
                                 const ResistorInput& before, const ResistorInput& after) {
  if (!(dt_s >= 0.0 && dt_s <= kMaxPredictS) || !(switch_s >= 0.0 && switch_s <= dt_s) ||
      !(switch_var_s2 >= 0.0 && std::isfinite(switch_var_s2)) || !valid_input(before) || !valid_input(after)) {
    ++c_.predicts_rejected;
    return false;
  }
  if (dt_s == 0.0 || (before.open_circuit == after.open_circuit &&
                      (before.open_circuit || before.res_u_ohm == after.res_u_ohm))) {
    return predict_n<N>(f, dt_s, after);
  }
  Vec<N>& x = f.x;
  Mat<N>& P = f.P;
  const Vec<N> x0 = x;
  const Mat<N> P0 = P;
  const double t0 = t_s_;
  bool ok = predict_n<N>(f, switch_s, before);
  if (ok) {
    const auto acc = [&](const ResistorInput& u) {
      double g = u.open_circuit ? 0.0 : 1.0 / (u.res_u_ohm + x(3));
      if constexpr (N == 5) g *= x(4);
      return ph_.derivatives_conductance(t_s_, TetherState{x(0), x(1)}, g).rate_rad_s;
    };
    Vec<N> d = Vec<N>::Zero();
    d(1) = acc(before) - acc(after);
    const Mat<N> P_mid = P;
    P += switch_var_s2 * d * d.transpose();
    if (!finite(f)) P = P_mid;
    ok = predict_n<N>(f, dt_s - switch_s, after);
  }
  if (!ok) {  // predict() counted why; the whole interval is undone
    x = x0;
    P = P0;
    t_s_ = t0;
    return false;
  }
  --c_.predicts;  // one predict, not two
  ++c_.switch_predicts;
  return true;
}

InnovationTest Estimator::test(const Measurement& z) const {
  return visit([&](const auto& f) { return test_n(f, z); });
}

template <int N>
InnovationTest Estimator::test_n(const Filter<N>& f, const Measurement& z) const {
  const Vec<N>& x = f.x;
  const Mat<N>& P = f.P;
  InnovationTest r;
  const bool has_th = std::isfinite(z.theta_rad);
  const bool has_rt = std::isfinite(z.rate_rad_s);
  if (has_th) r.innovation_theta_rad = wrap_angle_rad(z.theta_rad - x(0) - x(2));
  if (has_rt) r.innovation_rate_rad_s = z.rate_rad_s - x(1);
  // S = H P H^T + R for H = [[1,0,1,0(,0)],[0,1,0,0(,0)]].
  const double s_tt = P(0, 0) + 2.0 * P(0, 2) + P(2, 2) + r_theta_;
  const double s_rr = P(1, 1) + r_rate_;
  const double s_tr = P(0, 1) + P(2, 1);
  if (has_th && has_rt) {
    r.dof = 2;
    const double det = s_tt * s_rr - s_tr * s_tr;
    const double a = r.innovation_theta_rad, b = r.innovation_rate_rad_s;
    // S is positive definite (R > 0); a determinant lost to rounding makes the test fail.
    r.nis = det > 0.0 ? (s_rr * a * a - 2.0 * s_tr * a * b + s_tt * b * b) / det
                      : std::numeric_limits<double>::infinity();
  } else if (has_th) {
    r.dof = 1;
    r.nis = r.innovation_theta_rad * r.innovation_theta_rad / s_tt;
  } else if (has_rt) {
    r.dof = 1;
    r.nis = r.innovation_rate_rad_s * r.innovation_rate_rad_s / s_rr;
  }
  r.bound = gate_bound(r.dof);
  r.consistent = r.dof > 0 && r.nis <= r.bound;  // NaN fails
  return r;
}

double Estimator::reacquire(const Measurement& z) {
  return visit([&](auto& f) { return reacquire_n(f, z); });
}

template <int N>
double Estimator::reacquire_n(Filter<N>& f, const Measurement& z) {
  Mat<N>& P = f.P;
  InnovationTest t = test_n<N>(f, z);
  if (t.dof == 0 || t.nis <= 0.5 * t.bound) return 1.0;
  const Mat<N> P0 = P;
  double s = 1.0;
  for (int j = 0; j < 200 && !(t.nis <= 0.5 * t.bound); ++j) {
    s *= 2.0;
    P = P0 * s;
    condition<N>(f);
    t = test_n<N>(f, z);
  }
  if (finite(f)) {
    repair_psd<N>(P);
    t = test_n<N>(f, z);
  }
  if (!finite(f)) {
    P = P0;
    ++c_.numeric_faults;
    diverged_ = true;
    return 1.0;
  }
  ++c_.reacquisitions;
  return s;
}

UpdateResult Estimator::update(const Measurement& z) {
  return visit([&](auto& f) { return update_n(f, z); });
}

template <int N>
UpdateResult Estimator::update_n(Filter<N>& f, const Measurement& z) {
  Vec<N>& x = f.x;
  Mat<N>& P = f.P;
  UpdateResult out;
  out.test = test_n<N>(f, z);
  if (out.test.dof == 0) {
    ++c_.no_data;
    return out;
  }
  if (!out.test.consistent) {
    ++c_.gated;
    out.status = UpdateStatus::Gated;
    return out;
  }
  const Vec<N> x0 = x;
  const Mat<N> P0 = P;
  auto apply = [&](const auto& H, const auto& R, const auto& nu) {
    const auto S = (H * P * H.transpose() + R).eval();
    const auto K = (P * H.transpose() * S.inverse()).eval();
    x += K * nu;
    const Mat<N> IKH = Mat<N>::Identity() - K * H;
    P = IKH * P * IKH.transpose() + K * R * K.transpose();
  };
  if (out.test.dof == 2) {
    Eigen::Matrix<double, 2, N> H;
    if constexpr (N == 4) {
      H << 1, 0, 1, 0, 0, 1, 0, 0;
    } else {
      H << 1, 0, 1, 0, 0, 0, 1, 0, 0, 0;
    }
    Eigen::Matrix2d R;
    R << r_theta_, 0, 0, r_rate_;
    const Eigen::Vector2d nu(out.test.innovation_theta_rad, out.test.innovation_rate_rad_s);
    apply(H, R, nu);
  } else {
    Eigen::Matrix<double, 1, N> H = Eigen::Matrix<double, 1, N>::Zero();
    Eigen::Matrix<double, 1, 1> R, nu;
    if (std::isfinite(out.test.innovation_theta_rad)) {
      H(0, 0) = 1;
      H(0, 2) = 1;
      R(0, 0) = r_theta_;
      nu(0, 0) = out.test.innovation_theta_rad;
    } else {
      H(0, 1) = 1;
      R(0, 0) = r_rate_;
      nu(0, 0) = out.test.innovation_rate_rad_s;
    }
    apply(H, R, nu);
  }
  condition<N>(f);
  if (!(finite(f) && (!repair_psd<N>(P) || finite(f)))) {
    x = x0;
    P = P0;
    ++c_.numeric_faults;
    diverged_ = true;
    out.status = UpdateStatus::Gated;
    return out;
  }
  ++c_.updates;
  out.status = UpdateStatus::Accepted;
  return out;
}

}  // namespace tether::fw
