// State estimator of the controller: an extended Kalman filter on the tether's libration, the
// angle sensor's bias and the tether's own resistance, propagated with the controller's model
// (Eq. 9 via common/physics.hpp) and the applied resistance as input. Pure: no clock, no I/O, no
// heap; the filter's time advances only by predict(dt_s, ...).
//
// State x = [theta2 (rad), theta2dot (rad/s), b (rad), Res_i (ohm)]:
//   theta2, theta2dot  the tether's libration (theta2 wrapped to (-pi, pi] after every step;
//                      wrapping changes nothing physical: the dynamics use sin/cos only);
//   b                  bias of the angle sensor (the rate channel is taken as unbiased);
//   Res_i              the tether's inherent resistance, which the model's Res_i = resistivity
//                      L / A approximates (it changes with temperature).
// Process model over one substep of h seconds (predict splits dt_s into n = ceil(dt_s / 1 s)
// equal substeps, the plant's step), input held constant (zero-order hold):
//   [theta2, theta2dot]_{k+1} = RK4 of Eq. 9 (model Physics) with the total conductance
//       G = 1 / (Res_u + Res_i)   (0 in open circuit),
//   b_{k+1} = b_k,  Res_i_{k+1} = Res_i_k,   plus white noise w_k ~ N(0, Q h),
//   Q = diag(theta_walk^2, rate_walk^2, bias_walk^2, res_i_walk^2) (estimator.* parameters).
// (The RK4 step is common/physics.hpp rk4_step with Res_u shifted by Res_i - model Res_i, so the
// conductance is 1 / (Res_u + Res_i); with Res_i = the model's it is the plant's own step.)
// Covariance: P <- F P F^T + Q h with F = I + A h + (A h)^2 / 2 + (A h)^3 / 6, A the Jacobian of the
// continuous dynamics at the start of the substep:
//   d theta2ddot / d theta2     central difference of Eq. 9 (step 1e-6 rad),
//   d theta2ddot / d theta2dot  central difference (Eq. 9 is affine in the rate),
//   d theta2ddot / d Res_i      = -G^2 (f(G = 1 S) - f(G = 0)) (Eq. 9 is affine in G; 0 when open).
// Measurement z = [theta_m, rate_m] = [wrap(theta2 + b) + v_theta, theta2dot + v_rate],
//   v ~ N(0, diag(theta_noise^2, rate_noise^2)), H = [[1, 0, 1, 0], [0, 1, 0, 0]].
//   Innovation nu = [wrap(theta_m - theta2 - b), rate_m - theta2dot], S = H P H^T + R,
//   NIS = nu^T S^-1 nu (chi-square with dof = the number of components present).
//   A component that is NaN or infinite is missing; a sample with none is predict only.
//   Gate: the update is applied only when NIS <= the chi-square bound for its dof at the
//   upper-tail probability estimator.gate_false_alarm (1e-4: 18.42 for 2 dof, 15.14 for 1);
//   a gated sample changes nothing.
//   Update (Joseph form, keeps P symmetric positive semi-definite):
//     K = P H^T S^-1, x += K nu, P = (I - K H) P (I - K H)^T + K R K^T.
// Guards (contracts):
//   - predict: dt_s NaN, infinite, < 0 or > kMaxPredictS, or an input that is neither open
//     circuit nor a finite Res_u >= 0: rejected (returns false, counted), nothing changes.
//     dt_s == 0 is accepted and changes nothing.
//   - After every predict/update: P symmetric; each state's variance capped (P <- D P D with a
//     diagonal D <= 1, which keeps P positive semi-definite) at (pi rad)^2, (0.01 rad/s)^2,
//     (0.5 rad)^2, (10 model Res_i)^2; the state clamped to |theta2dot| <= 0.13 rad/s (the wire's
//     range), |b| <= 0.5 rad (sensor.theta_bias_rad's range) and Res_i in [0.1, 10] x model Res_i.
//   - PSD repair, after every predict, update and reacquire: the Joseph form keeps P positive
//     semi-definite only in exact arithmetic; with variances 20 decades apart (theta noise 1e-8
//     rad beside Res_i variances of 1e5 ohm^2) rounding can leave a 2x2 block with |corr| > 1
//     at the 1e-16 scale, which reacquire()'s scaling would then lift to a visibly
//     indefinite P. The check is scale-free: C = S^-1 P S^-1 (S = diag sqrt P_ii, the unit-
//     diagonal correlation matrix) is LDLT-factored; a pivot below -1e-12 makes C's negative
//     eigenvalues 0, C is rescaled to a unit diagonal and P = S C S (variances unchanged),
//     counted in psd_repairs. Two sufficient conditions decide the common case first, so
//     the decision is always the LDLT's: a shifted Cholesky of P itself, then of C
//     (firmware/psd_check.hpp, with the proofs).
//   - Should a step still produce a non-finite state or covariance (it cannot with the guards
//     above; the fuzz target fuzz/fuzz_estimator_step.cpp checks it), the step is undone,
//     counted in numeric_faults and diverged() turns true.
// Torque scale (estimator.torque_scale = 1; default 0): a fifth state k_ed (dimensionless,
// random walk torque_scale_walk_per_sqrt_s, initial 1-sigma init_torque_scale_sigma, starting at
// 1) multiplies the electrodynamic terms of the model's Eq. 9. Per unit inertia on the circle
//   theta2ddot = -3 w^2 sin cos - k_ed (3 B^2 L / (2 m_c)) [w (r cos + L/2) + L/2 theta2dot] G,
//   G = 1 / (Res_u + Res_i),
// which is the truth's Eq. 9 exactly when only B^2 / (rho A) differs (dipole moment M, density
// rho, area A: k_ed = (M/M0)^2 / ((rho/rho0)(A/A0)); the area's Res_i part is Res_i's). The ED
// terms are linear in G, so the filter integrates with the effective conductance k_ed G (the RK4
// step with Res_u replaced by (Res_u + Res_i) / k_ed - model Res_i; an OML model, whose current is
// not linear in G, gets the same equivalent resistance: an approximation there), and
//   d theta2ddot / d Res_i = -k_ed G^2 f_G,   d theta2ddot / d k_ed = G f_G,
//   f_G = f(G = 1 S) - f(G = 0) at the substep's start. State clamp k_ed in [0.25, 4], variance cap 4.
// Observability (from the two partials): at one Res_u the measurement sees only the product
// k_ed G, whose gradient in (k_ed, Res_i) is G (1, -k_ed G); directions with
//   delta k_ed / k_ed = delta Res_i / (Res_u + Res_i)
// leave k_ed G unchanged and are unobservable. The direction of the gradient turns with Res_u
// (the law moves Res_u over a decade during a maneuver), so k_ed and Res_i are told apart where
// the current varies; at a hold only k_ed G is measured: the information the updates add about
// the pair enters through F's column pair (A(1,3), A(1,4)), proportional to that gradient, so
// the combination along it is learned and the other keeps its prior variance (plus the walk)
// up to what the small Res_u changes of the hold law tell: P stays consistent, the
// split's variance does not collapse (tests/firmware/estimator_torque_scale_test.cpp: NEES of
// the five states 4.85 at a hold, 5.06 on the maneuver; sigma of the split 0.028 at a hold,
// 0.020 on the maneuver after 3 h, from 0.051; of ln(k_ed G) 0.005). The law needs only k_ed G at the hold (Eq. 13's total resistance
// times k_ed, firmware/controller.hpp), so an unobservable split costs nothing there.
// With torque_scale = 0 the filter is the four-state one above, operation for operation.
// Cost: one RK4 step and six evaluations of Eq. 9 per substep, a 2x2 solve per update
// (bench/firmware/estimator_bench.cpp; the five-state filter: BM_Estimator*TorqueScale). F's
// rows 2.. are the identity's (A has entries in rows 0 and 1 only), so F P F^T is formed from
// F's first two rows (propagate_covariance below, the dense product's sums bit for bit); the
// PSD check (two sqrt/division chains per call, after every predict and update) is now the
// largest single cost of a cycle.
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include "common/params.hpp"
#include "common/physics.hpp"

namespace tether::fw {

// One sensor sample at the filter's current time. NaN (or inf) marks a missing component.
struct Measurement {
  double theta_rad = std::numeric_limits<double>::quiet_NaN();   // sensed theta2, with bias
  double rate_rad_s = std::numeric_limits<double>::quiet_NaN();  // sensed theta2-dot
};

// The innovation test of a sample against the current prediction (nothing is changed).
struct InnovationTest {
  int dof = 0;                 // components present: 0 (no data), 1 or 2
  double nis = 0.0;            // normalised innovation squared (0 when dof = 0)
  double bound = 0.0;          // chi-square gate for dof (0 when dof = 0)
  bool consistent = false;     // dof > 0 and nis <= bound
  double innovation_theta_rad = std::numeric_limits<double>::quiet_NaN();   // NaN if missing
  double innovation_rate_rad_s = std::numeric_limits<double>::quiet_NaN();
};

enum class UpdateStatus : uint8_t { NoData, Accepted, Gated };
const char* to_string(UpdateStatus s);  // "no_data", "accepted", "gated"

struct UpdateResult {
  UpdateStatus status = UpdateStatus::NoData;
  InnovationTest test{};
};

struct EstimatorState {
  double theta_rad = 0.0;
  double rate_rad_s = 0.0;
  double bias_rad = 0.0;
  double res_i_ohm = 0.0;
  double torque_scale = 1.0;  // k_ed (1 when the torque scale is not estimated)
};

struct EstimatorCounters {
  uint64_t predicts = 0;
  uint64_t predicts_rejected = 0;  // bad dt or input
  uint64_t updates = 0;            // samples applied
  uint64_t gated = 0;              // samples refused by the gate
  uint64_t no_data = 0;            // update() calls without any component
  uint64_t numeric_faults = 0;     // steps undone because they produced a non-finite value
  uint64_t reacquisitions = 0;     // reacquire() calls that widened P
  uint64_t psd_repairs = 0;        // covariances projected back to positive semi-definite
  uint64_t switch_predicts = 0;    // predict_switch() intervals with two different inputs
};

class Estimator {
  template <int N> using Vec = Eigen::Matrix<double, N, 1>;
  template <int N> using Mat = Eigen::Matrix<double, N, N>;
  // One filter's storage: N = 4, or N = 5 with k_ed last. The process noise intensities per
  // second (walk^2) and the variance caps are built once, in the constructor.
  template <int N> struct Filter {
    static constexpr int kStates = N;
    Vec<N> x = Vec<N>::Zero();
    Mat<N> P = Mat<N>::Zero();
    Vec<N> q = Vec<N>::Zero();
    Vec<N> pmax = Vec<N>::Zero();
  };
  // fn(the filter in use): the one place that chooses between the four and five states.
  template <class Fn> decltype(auto) visit(Fn&& fn) { return ks_ ? fn(f5_) : fn(f4_); }
  template <class Fn> decltype(auto) visit(Fn&& fn) const { return ks_ ? fn(f5_) : fn(f4_); }
  // k_ed of a filter and its variance (1 and 0 for the four states).
  template <int N> static double ked(const Filter<N>& f) {
    if constexpr (N == 5) return f.x(4); else return 1.0;
  }
  template <int N> static double ked_var(const Filter<N>& f) {
    if constexpr (N == 5) return f.P(4, 4); else return 0.0;
  }

 public:
  using Vec4 = Eigen::Matrix<double, 4, 1>;
  using Mat4 = Eigen::Matrix<double, 4, 4>;
  using Vec5 = Eigen::Matrix<double, 5, 1>;
  using Mat5 = Eigen::Matrix<double, 5, 5>;
  // What changes after construction (time, the active filter's x and P, divergence, counters):
  // snapshot() and restore() give a rewind (the controller keeps the one after its last
  // reading) without copying the whole estimator, whose model Physics holds the parameter table.
  // restore() takes a snapshot of this estimator or of one built with the same model and tuning.
  struct Snapshot {
    double t_s = 0.0;
    bool diverged = false;
    EstimatorCounters c{};
    Vec4 x4;
    Mat4 P4;
    Vec5 x5;
    Mat5 P5;
    // The slots of a filter of that size (visit() picks the filter).
    std::pair<Vec4&, Mat4&> of(const Filter<4>&) { return {x4, P4}; }
    std::pair<Vec5&, Mat5&> of(const Filter<5>&) { return {x5, P5}; }
    std::pair<const Vec4&, const Mat4&> of(const Filter<4>&) const { return {x4, P4}; }
    std::pair<const Vec5&, const Mat5&> of(const Filter<5>&) const { return {x5, P5}; }
  };
  Snapshot snapshot() const {
    Snapshot s;
    s.t_s = t_s_;
    s.diverged = diverged_;
    s.c = c_;
    visit([&s](const auto& f) {
      auto [x, P] = s.of(f);
      x = f.x;
      P = f.P;
    });
    return s;
  }
  void restore(const Snapshot& s) {
    t_s_ = s.t_s;
    diverged_ = s.diverged;
    c_ = s.c;
    visit([&s](auto& f) {
      const auto [x, P] = s.of(f);
      f.x = x;
      f.P = P;
    });
  }

  static constexpr double kTorqueScaleMin = 0.25;  // k_ed clamp
  static constexpr double kTorqueScaleMax = 4.0;
  static constexpr double kMaxPredictS = 3600.0;  // longest accepted predict
  static constexpr double kSubstepS = 1.0;        // longest integration substep

  // Starts at time t0_s (simulation seconds) at x0 with the initial sigmas of `tuning`.
  // `model` is the controller's Physics (model_physics(p)); the estimator keeps a copy.
  // `tuning` must pass validate() (common/config.hpp: inside the table's ranges).
  // tuning.torque_scale != 0: the five-state filter with k_ed = x0.torque_scale.
  Estimator(const Physics& model, const EstimatorParams& tuning, double t0_s,
            const EstimatorState& x0);
  // x0 from a first sample: theta2 = theta_m (bias 0), theta2dot = rate_m (0 when missing),
  // Res_i = the model's, k_ed = 1; theta_m must be finite.
  static EstimatorState initial_state(const Physics& model, const Measurement& first);

  // Propagates by dt_s with `applied` held (see the guards above). true when done.
  bool predict(double dt_s, const ResistorInput& applied);
  // Propagates by dt_s over which the applied resistance switched from `before` to `after` at
  // an instant not known (real time: a command reaches the plant whenever the bus delivers it):
  // the switch is taken at mid-interval, and its time's uncertainty, uniform over the
  // interval (variance dt_s^2 / 12), enters as input noise at the switch:
  //   predict(dt_s / 2, before);  P += (dt_s^2 / 12) d d^T,  d = f(x, before) - f(x, after)
  //   (f the continuous dynamics at the mid-interval estimate: d = [0, delta theta2ddot, 0, 0]);
  //   predict(dt_s / 2, after).
  // The first-order effect of a switch tau seconds off the middle is tau d at mid-interval,
  // which the second half's F propagates. Equal inputs: predict(dt_s, after). The guards are
  // predict()'s (either input invalid: rejected); a failed half undoes the whole interval.
  // Counted once in predicts, and in switch_predicts.
  bool predict_switch(double dt_s, const ResistorInput& before, const ResistorInput& after);
  // The same with the switch's instant estimated: `before` over [0, switch_s], `after` over
  // [switch_s, dt_s], the switching time's variance switch_var_s2 entering as input noise:
  //   predict(switch_s, before);  P += switch_var_s2 d d^T;  predict(dt_s - switch_s, after).
  // predict_switch(dt, b, a) is predict_switch_at(dt, dt / 2, dt^2 / 12, b, a), operation for
  // operation. switch_s outside [0, dt_s] or switch_var_s2 < 0 or not finite: rejected like a bad dt.
  bool predict_switch_at(double dt_s, double switch_s, double switch_var_s2, const ResistorInput& before,
                         const ResistorInput& after);
  // The innovation test of z against the current prediction, without applying it.
  InnovationTest test(const Measurement& z) const;
  // Applies z when it passes the gate.
  UpdateResult update(const Measurement& z);
  // Re-acquisition (the fault monitor asks for it when samples return after an outage and
  // disagree with the prediction: the prediction, not the sensor, is then in doubt): P is
  // scaled by the smallest factor s = 2^j >= 1 (j <= 200) for which z's NIS falls to half its
  // gate; the state is not touched (the next updates correct it through the gain). Returns s
  // (1 when z was consistent or has no component).
  double reacquire(const Measurement& z);

  // The libration estimate (theta2 wrapped, theta2dot): what the control law acts on.
  TetherState estimate() const {
    return visit([](const auto& f) { return TetherState{f.x(0), f.x(1)}; });
  }
  EstimatorState state() const;
  double sigma_theta_rad() const { return std::sqrt(var(0)); }
  double sigma_rate_rad_s() const { return std::sqrt(var(1)); }
  double sigma_bias_rad() const { return std::sqrt(var(2)); }
  double sigma_res_i_ohm() const { return std::sqrt(var(3)); }
  double bias_rad() const { return visit([](const auto& f) { return f.x(2); }); }
  double res_i_ohm() const { return visit([](const auto& f) { return f.x(3); }); }
  // k_ed and its 1-sigma (1 and 0 when the torque scale is not estimated).
  bool torque_scale_estimated() const { return ks_; }
  double torque_scale() const { return visit([](const auto& f) { return ked(f); }); }
  double sigma_torque_scale() const {
    return std::sqrt(visit([](const auto& f) { return ked_var(f); }));
  }
  // The covariance of [theta2, theta2dot, b, Res_i] (the upper-left block with k_ed).
  Mat4 covariance() const {
    return visit([](const auto& f) { return Mat4(f.P.template topLeftCorner<4, 4>()); });
  }
  // The five-state covariance (k_ed's row and column 0 when it is not estimated).
  Mat5 covariance5() const;
  double time_s() const { return t_s_; }
  bool diverged() const { return diverged_; }
  const EstimatorCounters& counters() const { return c_; }
  // The chi-square gate for 1 and 2 components.
  double gate_bound(int dof) const { return dof == 1 ? gate1_ : dof == 2 ? gate2_ : 0.0; }

 private:
  template <int N> void init(Filter<N>& f, const EstimatorState& x0);
  template <int N> void substep(Filter<N>& f, double h, const ResistorInput& applied);
  template <int N> void condition(Filter<N>& f) const;  // symmetrize, cap, clamp
  template <int N> bool repair_psd(Mat<N>& P);  // see "PSD repair" above; true: repaired
  template <int N> bool predict_n(Filter<N>& f, double dt_s, const ResistorInput& applied);
  template <int N> bool predict_switch_n(Filter<N>& f, double dt_s, double switch_s, double switch_var_s2,
                                         const ResistorInput& before, const ResistorInput& after);
  template <int N> InnovationTest test_n(const Filter<N>& f, const Measurement& z) const;
  template <int N> double reacquire_n(Filter<N>& f, const Measurement& z);
  template <int N> UpdateResult update_n(Filter<N>& f, const Measurement& z);
  template <int N> static bool finite(const Filter<N>& f) {
    return f.x.allFinite() && f.P.allFinite();
  }
  double var(int i) const { return visit([i](const auto& f) { return f.P(i, i); }); }

  Physics ph_;
  EstimatorParams tune_;
  double res_i_model_ohm_;
  double t_s_;
  bool ks_ = false;  // the torque scale is estimated: f5_ (else f4_; the other stays zero)
  Filter<4> f4_;
  Filter<5> f5_;
  double r_theta_, r_rate_;
  double gate1_, gate2_;
  bool diverged_ = false;
  EstimatorCounters c_{};
};

// The covariance propagation of one substep, P <- F P F^T + diag(q h), for
//   F = I + A h + (A h)^2 / 2 + (A h)^3 / 6
// with A's only entries A(0, 1) = 1 and row 1 = a1 (a1[2] = 0: the bias does not enter Eq. 9).
// Then (A h)^k for k >= 1 has nonzero entries in rows 0 and 1 only, and F's rows 2.. are the
// identity's, so only F's first two rows are formed and only the products by them are made:
// 2 x 3 (2 x 4 for N = 5) products per column instead of N. The sums are those of the dense
// Eigen expression with the products by F's zeros left out, in the order of this build's dense
// evaluation (tests/firmware/estimator_test.cpp compares both).
template <int N>
inline void propagate_covariance(Eigen::Matrix<double, N, N>& P, const double (&a1)[N], double h,
                                 const Eigen::Matrix<double, N, 1>& q) {
  static_assert(N == 4 || N == 5);
  constexpr int kK = N == 5 ? 4 : 3;              // nonzero columns of F's rows 0 and 1
  constexpr int kCols[4] = {0, 1, 3, 4};
  double a[N];                                     // row 1 of A h (row 0 is h e_1)
  for (int j = 0; j < N; ++j) a[j] = a1[j] * h;
  double b0[N], b1[N];                             // rows 0 and 1 of (A h)^2
  for (int j = 0; j < N; ++j) b0[j] = h * a[j];
  for (int j = 0; j < N; ++j) b1[j] = a[1] * a[j];
  b1[1] = a[0] * h + a[1] * a[1];
  double F[2][N];
  for (int r = 0; r < 2; ++r) {
    const double* b = r == 0 ? b0 : b1;
    const double s0 = (1.0 / 6.0) * b[0], s1 = (1.0 / 6.0) * b[1];
    for (int j = 0; j < N; ++j) {
      const double ah = r == 0 ? (j == 1 ? h : 0.0) : a[j];
      const double c = j == 1 ? s0 * h + s1 * a[1] : s1 * a[j];  // (A h)^3 / 6
      F[r][j] = (((r == j ? 1.0 : 0.0) + ah) + 0.5 * b[j]) + c;
    }
  }
  Eigen::Matrix<double, N, N> FP = P;  // rows 2.. of F P are P's
  for (int r = 0; r < 2; ++r) {
    for (int j = 0; j < N; ++j) {
      double s = F[r][kCols[0]] * P(kCols[0], j) + F[r][kCols[1]] * P(kCols[1], j);
      for (int k = 2; k < kK; ++k) s += F[r][kCols[k]] * P(kCols[k], j);
      FP(r, j) = s;
    }
  }
  Eigen::Matrix<double, N, N> M = FP;  // columns 2.. of (F P) F^T are F P's
  for (int i = 0; i < N; ++i) {
    for (int r = 0; r < 2; ++r) {
      double p[kK];
      for (int k = 0; k < kK; ++k) p[k] = FP(i, kCols[k]) * F[r][kCols[k]];
      if constexpr (kK == 3) {
        M(i, r) = (p[0] + p[1]) + p[2];
      } else {
        M(i, r) = (p[0] + p[1]) + (p[2] + p[3]);
      }
    }
  }
  P = M + (q * h).asDiagonal().toDenseMatrix();
}

}  // namespace tether::fw
