// libFuzzer target: the state estimator (firmware/estimator.hpp) and its fault monitor
// (firmware/fdi.hpp) driven by odd inputs: samples with NaN, inf, huge and out-of-range
// components, predicts with NaN, inf, negative, zero and huge dt and odd resistances, open
// circuit, re-acquisitions; the tuning itself drawn from the parameter table's ranges, the
// five-state filter (estimator.torque_scale = 1, k_ed) when the header's persist byte has its
// high bit set (k_ed stays in its clamp; without it k_ed's row of covariance5() stays 0).
// Input: a tuning header (see below), then records of 1 op byte + payload
// (fuzz_input.hpp Cursor; ends when the input does, or after 32 records):
//   op % 4 == 0: predict(dt, input)     dt and Res_u odd or plausible by the op's high bits;
//                                       the accepted spans of one input add up to <= 60 s
//   op % 4 == 1: update(sample)
//   op % 4 == 2: one control cycle: test -> FaultMonitor::step -> reacquire/update -> predict
//   op % 4 == 3: reacquire(sample)     the first in an input; later ones update(sample)
// Oracles (the header's contracts): the state and the covariance stay finite; the covariance
// stays symmetric (exactly: it is symmetrized) and positive semi-definite (smallest eigenvalue
// >= -1e-9 of the largest); each variance stays within its cap; the estimator never reports
// itself diverged (no numeric fault); a rejected predict changes nothing; the filter's time
// never decreases; the monitor never uses an inconsistent sample.
// fuzz-link: tether_fw
#include <Eigen/Eigenvalues>
#include <cmath>
#include <numbers>

#include "common/params.hpp"
#include "common/physics.hpp"
#include "firmware/estimator.hpp"
#include "firmware/fdi.hpp"
#include "fuzz/codec_fuzz.hpp"
#include "fuzz/fuzz_input.hpp"

using namespace tether;
using namespace tether::fw;
using tether::fuzz::Cursor;
using tether::fuzz::odd_value;
using tether::fuzz::scaled;

namespace {

// Predicted seconds (so RK4 substeps) one input may ask for in all; a cycle asks for ~1 s.
constexpr double kSpanBudgetS = 60.0;
// Re-acquisitions one input may make (each up to 200 doublings of P, each conditioned and
// tested); past them a cycle that asks for one goes on without it, and op 3 is an update.
constexpr int kReacquireBudget = 1;
// Records one input may hold (the rest is ignored): a few dozen steps reach every branch.
constexpr int kMaxOps = 32;

// A tuning value inside [lo, hi] (log-uniform for positive ranges spanning decades).
double tuned(uint16_t raw, double lo, double hi) {
  const double f = static_cast<double>(raw) / 65535.0;
  if (lo > 0.0 && hi / lo > 100.0) return lo * std::pow(hi / lo, f);
  return lo + (hi - lo) * f;
}

void check(const Estimator& est, double res_i_model) {
  const Estimator::Mat5 P = est.covariance5();  // k_ed's row and column 0 without the torque scale
  can::fuzz::require(!est.diverged());
  can::fuzz::require(est.counters().numeric_faults == 0);
  const EstimatorState s = est.state();
  can::fuzz::require(std::isfinite(s.theta_rad) && std::isfinite(s.rate_rad_s) &&
                     std::isfinite(s.bias_rad) && std::isfinite(s.res_i_ohm));
  can::fuzz::require(s.torque_scale >= Estimator::kTorqueScaleMin &&
                     s.torque_scale <= Estimator::kTorqueScaleMax);
  can::fuzz::require(P.allFinite());
  can::fuzz::require(P == P.transpose());
  const double caps[5] = {std::numbers::pi * std::numbers::pi, 1e-4, 0.25,
                          100.0 * res_i_model * res_i_model, 4.0};
  for (int i = 0; i < 5; ++i) {
    can::fuzz::require(P(i, i) >= 0.0 && P(i, i) <= caps[i] * (1.0 + 1e-12));
  }
  can::fuzz::require(est.torque_scale_estimated() || (P.row(4).isZero(0.0) && s.torque_scale == 1.0));
  const Eigen::SelfAdjointEigenSolver<Estimator::Mat5> eig(P, Eigen::EigenvaluesOnly);
  const double big = eig.eigenvalues().cwiseAbs().maxCoeff();
  can::fuzz::require(eig.eigenvalues().minCoeff() >= -1e-9 * big);
  can::fuzz::require(s.theta_rad > -std::numbers::pi - 1e-12 && s.theta_rad <= std::numbers::pi);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const Params params{};
  static const Physics ph = model_physics(params);
  const double res_i_model = ph.derived().res_i_ohm;
  Cursor in{data, size};
  // Tuning header: 11 x uint16 (one per real parameter), 2 x uint8 (counts).
  EstimatorParams e;
  uint16_t t[11] = {};
  uint8_t persist = 3, recover = 30;
  if (in.take(t, sizeof t) && in.get(persist) && in.get(recover)) {
    e.theta_walk_rad_sqrt_s = tuned(t[0], 0.0, 1e-2);
    e.rate_walk_rad_s_sqrt_s = tuned(t[1], 0.0, 1e-4);
    e.bias_walk_rad_sqrt_s = tuned(t[2], 0.0, 1e-2);
    e.res_i_walk_ohm_sqrt_s = tuned(t[3], 0.0, 10.0);
    e.theta_noise_rad = tuned(t[4], 1e-8, 0.5);
    e.rate_noise_rad_s = tuned(t[5], 1e-11, 1e-2);
    e.init_theta_sigma_rad = tuned(t[6], 1e-8, 3.2);
    e.init_rate_sigma_rad_s = tuned(t[7], 1e-11, 1e-2);
    e.init_bias_sigma_rad = tuned(t[8], 1e-8, 0.5);
    e.init_res_i_sigma_ohm = tuned(t[9], 1e-6, 1e3);
    e.gate_false_alarm = tuned(t[10], 1e-12, 0.1);
    e.fdi_persist_samples = 1u + persist % 20u;
    e.fdi_recover_samples = 1u + recover % 60u;
    e.torque_scale = (persist & 0x80u) ? 1u : 0u;  // the five-state filter (k_ed) on half the inputs
    e.torque_scale_walk_per_sqrt_s = tuned(t[3] ^ t[0], 0.0, 1e-2);
    e.init_torque_scale_sigma = tuned(t[9] ^ t[1], 1e-6, 2.0);
  }
  uint32_t a0 = 0, b0 = 0;
  in.get(a0);
  in.get(b0);
  Estimator est(ph, e, 0.0,
                EstimatorState{scaled(a0, -3.1, 3.1), scaled(b0, -3e-4, 3e-4), 0.0, res_i_model});
  FaultMonitor fdi(e);
  check(est, res_i_model);
  auto sample = [&](uint8_t sel, uint32_t a, uint32_t b) {
    Measurement z;
    z.theta_rad = (sel & 0x08) ? odd_value(sel, a, -20.0, 20.0) : scaled(a, -3.2, 3.2);
    z.rate_rad_s = (sel & 0x10) ? odd_value(sel >> 2, b, -1e300, 1e300) : scaled(b, -1e-3, 1e-3);
    return z;
  };
  double span_left_s = kSpanBudgetS;
  int reacquires_left = kReacquireBudget;
  for (int guard = 0; guard < kMaxOps; ++guard) {
    uint8_t op = 0, sel = 0;
    uint32_t a = 0, b = 0;
    if (!in.get(op) || !in.get(sel) || !in.get(a) || !in.get(b)) break;
    const double t_before = est.time_s();
    switch (op % 4) {
      case 0:
      case 2: {
        if (op % 4 == 2) {
          const Measurement z = sample(sel, a, b);
          const InnovationTest it = est.test(z);
          const FdiOutput o = fdi.step(it, est.sigma_theta_rad());
          if (o.reacquire && reacquires_left > 0) {
            --reacquires_left;
            est.reacquire(z);
          }
          if (o.use_sample) {
            can::fuzz::require(it.consistent);
            est.update(z);
          }
        }
        // Long predicts (up to twice the accepted hour) only with both top bits. An accepted
        // span costs one substep per second, so the spans an input may ask for are bounded:
        // a dt the filter would accept but which exceeds what is left of kSpanBudgetS is
        // scaled into it (the rejected ones, NaN, negative or over the hour, cost nothing).
        const double dt_hi = (op & 0x80) && (sel & 0x80) ? 2.0 * Estimator::kMaxPredictS : 20.0;
        double dt = (op & 0x10) ? odd_value(op >> 5, a, -10.0, dt_hi) : scaled(a, 0.0, 2.0);
        if (dt >= 0.0 && dt <= Estimator::kMaxPredictS && dt > span_left_s) {
          dt = span_left_s * (dt / Estimator::kMaxPredictS);
        }
        if (dt >= 0.0 && dt <= Estimator::kMaxPredictS) span_left_s -= dt;
        ResistorInput u;
        u.open_circuit = (op & 0x40) != 0 && (sel & 1) != 0;
        u.res_u_ohm = (op & 0x20) ? odd_value(sel >> 1, b, -1e3, 2e5) : scaled(b, 0.0, 1e5);
        const EstimatorState before = est.state();
        const Estimator::Mat5 P_before = est.covariance5();
        const bool ok = est.predict(dt, u);
        if (!ok) {
          can::fuzz::require(est.state().theta_rad == before.theta_rad &&
                             est.covariance5() == P_before && est.time_s() == t_before);
        }
        break;
      }
      case 1:
        est.update(sample(sel, a, b));
        break;
      case 3:
        if (reacquires_left > 0) {
          --reacquires_left;
          can::fuzz::require(est.reacquire(sample(sel, a, b)) >= 1.0);
        } else {
          est.update(sample(sel, a, b));
        }
        break;
    }
    can::fuzz::require(est.time_s() >= t_before);
    check(est, res_i_model);
  }
  return 0;
}
