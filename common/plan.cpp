#include "common/plan.hpp"

#include <algorithm>
#include <boost/math/tools/minima.hpp>
#include <boost/math/tools/roots.hpp>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <utility>
#include <vector>

#include "common/equilibria.hpp"
#include "common/settle.hpp"

namespace tether {

namespace {

constexpr double kMissTolRad = 1e-6;
constexpr int kSwitchGrid = 48;
constexpr int kFirstSwitchGrid = 24;
constexpr double kBig = 1e30;

TetherState step_g(const Physics& ph, double t, const TetherState& x, double g, double h) {
  return rk4_step(ph, t, x, ResistorInput{false, res_u_of_conductance(ph, g)}, h);
}

// step_g, with a conductance of 0 as the open circuit.
TetherState step_held(const Physics& ph, double t, const TetherState& x, double g, double h) {
  if (!(g > 0.0)) return rk4_step(ph, t, x, ResistorInput{true, 0.0}, h);
  return step_g(ph, t, x, g, h);
}

double accel(const Physics& ph, double t, const TetherState& x, double g) {
  return ph.derivatives_conductance(t, x, g).rate_rad_s;
}

// x after tau seconds of conductance g: ceil(tau / kPlanArcStepS) equal RK4 steps.
TetherState integrate_arc(const Physics& ph, double t, TetherState x, double g, double tau) {
  if (!(tau > 0.0)) return x;
  const int n = std::max(1, static_cast<int>(std::ceil(tau / kPlanArcStepS)));
  const double h = tau / n;
  for (int i = 0; i < n; ++i) x = step_g(ph, t + i * h, x, g, h);
  return x;
}

struct Turn {
  bool ok = false;
  double tau_s = 0.0;
  TetherState x{};
};

// Runs conductance g from x until the rate first returns to zero (the tether at rest).
Turn turn_arc(const Physics& ph, double t, const TetherState& x0, double g, double horizon_s) {
  Turn r;
  const double h = kPlanArcStepS;
  // A rate that the first step's acceleration outweighs a thousandfold counts as rest (a
  // sampled tether "at rest" carries rounding in its rate).
  const double a = accel(ph, t, x0, g);
  const bool from_rest = std::fabs(x0.rate_rad_s) <= 1e-3 * std::fabs(a) * h;
  double d = x0.rate_rad_s > 0.0 ? 1.0 : -1.0;
  if (from_rest) {
    if (!(std::fabs(a) > 0.0)) return r;
    d = a > 0.0 ? 1.0 : -1.0;
  }
  TetherState x = x0;
  double tau = 0.0;
  for (int k = 0; tau < horizon_s; ++k) {
    const TetherState next = step_g(ph, t + tau, x, g, h);
    if (!std::isfinite(next.theta_rad) || std::fabs(next.theta_rad - x0.theta_rad) > 2.0 * M_PI) {
      return r;
    }
    const bool can_turn = !(from_rest && k == 0);
    if (can_turn && next.rate_rad_s * d <= 0.0) {
      const auto f = [&](double s) { return step_g(ph, t + tau, x, g, s).rate_rad_s * d; };
      double s = h;
      const double f0 = x.rate_rad_s * d;
      if (f0 > 0.0 && next.rate_rad_s * d < 0.0) {
        std::uintmax_t it = 60;
        const auto br = boost::math::tools::toms748_solve(
            f, 0.0, h, f0, next.rate_rad_s * d, boost::math::tools::eps_tolerance<double>(50), it);
        s = 0.5 * (br.first + br.second);
      }
      r.ok = true;
      r.tau_s = tau + s;
      r.x = step_g(ph, t + tau, x, g, s);
      r.x.rate_rad_s = 0.0;
      return r;
    }
    x = next;
    tau += h;
  }
  return r;
}

// ----- phase-plane tracks (autonomous model: a circular orbit) -------------------------------
// On a circular orbit Eq. 9 does not depend on t, so an arc is a curve in the (theta, rate)
// plane that does not depend on when it is flown. An arc that ends at rest on the target is the
// backward integration from (target, 0); a switch from arc A to arc B is where A's forward curve
// crosses B's backward curve. Both curves are monotone in theta (each stops at its first turning
// point), so their crossings are found in one pass; the shooting then only polishes each
// crossing in a bracket of a few steps instead of scanning the whole switch interval.

constexpr int kTrackMax = static_cast<int>(kPlanHorizonS / kPlanArcStepS) + 2;
constexpr int kMaxCrossings = 8;

struct Track {
  int n = 0;
  double h = 0.0;  // signed step: point k is at time k * h from the first
  std::array<TetherState, kTrackMax> x{};
};

// Integrates g from x0 with step h (h < 0: backward) until the rate first returns to zero
// (that point included), the angle moves by 2 pi, or horizon_s.
void build_track(const Physics& ph, double t, const TetherState& x0, double g, double h,
                 double horizon_s, Track& tr) {
  tr.h = h;
  tr.n = 1;
  tr.x[0] = x0;
  const double a = accel(ph, t, x0, g);
  const bool from_rest = std::fabs(x0.rate_rad_s) <= 1e-3 * std::fabs(a) * std::fabs(h);
  double d = x0.rate_rad_s > 0.0 ? 1.0 : -1.0;
  if (from_rest) {
    if (!(std::fabs(a) > 0.0)) return;
    d = (a > 0.0) == (h > 0.0) ? 1.0 : -1.0;
  }
  const int n_max = std::min(kTrackMax, static_cast<int>(horizon_s / std::fabs(h)) + 1);
  TetherState x = x0;
  for (int k = 0; tr.n < n_max; ++k) {
    const TetherState next = step_g(ph, t + k * h, x, g, h);
    if (!std::isfinite(next.theta_rad) || std::fabs(next.theta_rad - x0.theta_rad) > 2.0 * M_PI) {
      return;
    }
    tr.x[static_cast<size_t>(tr.n++)] = next;
    if (!(from_rest && k == 0) && next.rate_rad_s * d <= 0.0) return;
    x = next;
  }
}

struct Crossing {
  double tau_p_s;  // time along p (forward) to the crossing
  double tau_q_s;  // time along q (backward) from its start back to the crossing
};

// Rate of q at angle th by linear interpolation in theta (q monotone in theta); false outside.
bool rate_at(const Track& q, double th, double& rate, double& pos) {
  if (q.n < 2) return false;
  const double th0 = q.x[0].theta_rad;
  const double th1 = q.x[static_cast<size_t>(q.n - 1)].theta_rad;
  const double sgn = th1 >= th0 ? 1.0 : -1.0;
  if ((th - th0) * sgn < 0.0 || (th - th1) * sgn > 0.0) return false;
  int lo = 0, hi = q.n - 1;
  while (hi - lo > 1) {
    const int mid = (lo + hi) / 2;
    if ((q.x[static_cast<size_t>(mid)].theta_rad - th) * sgn <= 0.0) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  const TetherState& a = q.x[static_cast<size_t>(lo)];
  const TetherState& b = q.x[static_cast<size_t>(hi)];
  const double span = b.theta_rad - a.theta_rad;
  const double w = span != 0.0 ? (th - a.theta_rad) / span : 0.0;
  rate = a.rate_rad_s + w * (b.rate_rad_s - a.rate_rad_s);
  pos = lo + w;
  return true;
}

// Crossings of forward track p with backward track q, in order along p.
int crossings(const Track& p, const Track& q, std::array<Crossing, kMaxCrossings>& out) {
  int n = 0;
  bool have_prev = false;
  double d_prev = 0.0, pos_prev = 0.0;
  for (int k = 0; k < p.n && n < kMaxCrossings; ++k) {
    const TetherState& x = p.x[static_cast<size_t>(k)];
    double rq = 0.0, pos = 0.0;
    if (!rate_at(q, x.theta_rad, rq, pos)) {
      have_prev = false;
      continue;
    }
    const double d = x.rate_rad_s - rq;
    if (have_prev && (d == 0.0 || d_prev * d < 0.0)) {
      const double w = d == 0.0 ? 1.0 : d_prev / (d_prev - d);
      out[static_cast<size_t>(n++)] =
          Crossing{(k - 1 + w) * p.h, (pos_prev + w * (pos - pos_prev)) * std::fabs(q.h)};
    }
    have_prev = true;
    d_prev = d;
    pos_prev = pos;
  }
  return n;
}

struct Candidate {
  bool ok = false;
  int n = 0;
  std::array<PlanArc, kMaxPlanArcs> arcs{};
  double total_s = kBig;
};

// Two arcs ga then gb, the second ending at rest on the target; the fastest root.
Candidate two_arc(const Physics& ph, double t, const TetherState& x0, double ga, double gb,
                  double target, double horizon_s) {
  Candidate best;
  if (!(horizon_s > 0.0)) return best;
  const Turn first = turn_arc(ph, t, x0, ga, horizon_s);
  const double s_max = first.ok ? first.tau_s : horizon_s;
  const auto miss = [&](double s, double* tau2) {
    const TetherState xs = integrate_arc(ph, t, x0, ga, s);
    const Turn tr = turn_arc(ph, t + s, xs, gb, horizon_s - s);
    if (!tr.ok) return std::numeric_limits<double>::quiet_NaN();
    if (tau2 != nullptr) *tau2 = tr.tau_s;
    return tr.x.theta_rad - target;
  };
  // Brackets [s_lo, s_hi] in which miss changes sign: around the phase-plane crossings
  // (circular orbit), else the grid over [0, s_max].
  std::array<std::array<double, 2>, kSwitchGrid> brackets{};
  int n_brackets = 0;
  if (ph.circular()) {
    Track fwd, bwd;  // on the stack (no heap in the planner)
    build_track(ph, t, x0, ga, kPlanArcStepS, std::min(s_max, horizon_s) + kPlanArcStepS, fwd);
    build_track(ph, t, TetherState{target, 0.0}, gb, -kPlanArcStepS, horizon_s, bwd);
    std::array<Crossing, kMaxCrossings> cr{};
    const int nc = crossings(fwd, bwd, cr);
    // The bracket: +-2 steps about the crossing, narrowed while an end has no turning point
    // (the second arc tumbles) or no sign change.
    for (int i = 0; i < nc; ++i) {
      const double c = cr[static_cast<size_t>(i)].tau_p_s;
      for (double w = 2.0 * kPlanArcStepS; w > 0.1 * kPlanArcStepS; w *= 0.5) {
        const double a = std::max(0.0, c - w), b = std::min(s_max, c + w);
        const double ma = miss(a, nullptr), mb = miss(b, nullptr);
        if (std::isfinite(ma) && std::isfinite(mb) && (ma == 0.0 || ma * mb < 0.0)) {
          brackets[static_cast<size_t>(n_brackets++)] = {a, b};
          break;
        }
      }
    }
  } else {
    for (int k = 1; k <= kSwitchGrid; ++k) {
      brackets[static_cast<size_t>(n_brackets++)] = {s_max * (k - 1) / kSwitchGrid,
                                                     s_max * k / kSwitchGrid};
    }
  }
  double m_next = std::numeric_limits<double>::quiet_NaN();
  for (int k = 0; k < n_brackets; ++k) {
    const double s_prev = brackets[static_cast<size_t>(k)][0];
    const double s = brackets[static_cast<size_t>(k)][1];
    // Adjacent grid brackets share an end: its miss is computed once.
    const double m_prev = k > 0 && s_prev == brackets[static_cast<size_t>(k - 1)][1]
                              ? m_next
                              : miss(s_prev, nullptr);
    const double m = miss(s, nullptr);
    m_next = m;
    if (std::isfinite(m_prev) && std::isfinite(m) && (m_prev == 0.0 || m_prev * m < 0.0)) {
      double root = s_prev;
      if (m_prev != 0.0) {
        std::uintmax_t it = 80;
        const auto f = [&](double v) {
          const double r = miss(v, nullptr);
          return std::isfinite(r) ? r : (m_prev > 0 ? 1.0 : -1.0);
        };
        const auto br = boost::math::tools::toms748_solve(
            f, s_prev, s, m_prev, m, boost::math::tools::eps_tolerance<double>(45), it);
        root = 0.5 * (br.first + br.second);
      }
      double tau2 = 0.0;
      const double r = miss(root, &tau2);
      if (std::isfinite(r) && std::fabs(r) < kMissTolRad && root + tau2 < best.total_s) {
        best.ok = true;
        best.n = 2;
        best.arcs[0] = PlanArc{ga, root};
        best.arcs[1] = PlanArc{gb, tau2};
        best.total_s = root + tau2;
      }
    }
  }
  if (best.ok && best.arcs[0].duration_s <= 0.0) {  // one arc
    best.n = 1;
    best.arcs[0] = best.arcs[1];
  }
  return best;
}

// Three arcs ga, gb, ga: the first switch by grid search and Brent's method.
Candidate three_arc(const Physics& ph, double t, const TetherState& x0, double ga, double gb,
                    double target, double horizon_s) {
  Candidate best;
  const Turn first = turn_arc(ph, t, x0, ga, horizon_s);
  const double s_max = first.ok ? first.tau_s : horizon_s / 2.0;
  // Circular orbit: the total time of a first switch s1 from the phase plane (the middle arc
  // flown forward to the last arc's backward curve from the target); the chosen s1 is then
  // solved exactly by two_arc. Otherwise two_arc for every s1.
  Track last;
  if (ph.circular()) build_track(ph, t, TetherState{target, 0.0}, ga, -kPlanArcStepS, horizon_s, last);
  const auto total = [&](double s1) {
    if (!(s1 > 0.0)) return kBig;
    const TetherState xs = integrate_arc(ph, t, x0, ga, s1);
    if (ph.circular()) {
      Track mid;
      build_track(ph, t + s1, xs, gb, kPlanArcStepS, horizon_s - s1, mid);
      std::array<Crossing, kMaxCrossings> cr{};
      const int nc = crossings(mid, last, cr);
      double best_s = kBig;
      for (int i = 0; i < nc; ++i) {
        const Crossing& c = cr[static_cast<size_t>(i)];
        best_s = std::min(best_s, s1 + c.tau_p_s + c.tau_q_s);
      }
      return best_s;
    }
    const Candidate c = two_arc(ph, t + s1, xs, gb, ga, target, horizon_s - s1);
    return c.ok ? s1 + c.total_s : kBig;
  };
  int k_best = -1;
  double f_best = kBig;
  for (int k = 1; k <= kFirstSwitchGrid; ++k) {
    const double f = total(s_max * k / kFirstSwitchGrid);
    if (f < f_best) {
      f_best = f;
      k_best = k;
    }
  }
  if (k_best < 0) return best;
  const double lo = s_max * (k_best - 1) / kFirstSwitchGrid;
  const double hi = s_max * std::min(k_best + 1, kFirstSwitchGrid) / kFirstSwitchGrid;
  std::uintmax_t it = 40;
  const auto m = boost::math::tools::brent_find_minima(total, lo, hi, 24, it);
  const double s1 = m.second < f_best ? m.first : s_max * k_best / kFirstSwitchGrid;
  const TetherState xs = integrate_arc(ph, t, x0, ga, s1);
  const Candidate c = two_arc(ph, t + s1, xs, gb, ga, target, horizon_s - s1);
  if (!c.ok) return best;
  best.ok = true;
  best.arcs[0] = PlanArc{ga, s1};
  for (int i = 0; i < c.n; ++i) best.arcs[static_cast<size_t>(i + 1)] = c.arcs[static_cast<size_t>(i)];
  best.n = 1 + c.n;
  best.total_s = s1 + c.total_s;
  return best;
}

Plan fail(Plan p, const char* why) {
  p.ok = false;
  p.reason = why;
  return p;
}

// Validates the request and fills the fixed part of the plan.
Plan prepare(const Physics& ph, double t0_s, const TetherState& start, double target_rad,
             double authority) {
  Plan p;
  p.t0_s = t0_s;
  p.start = start;
  p.target_rad = target_rad;
  p.authority = authority;
  p.bounds = plan_bounds(ph, authority);
  if (!std::isfinite(start.theta_rad) || !std::isfinite(start.rate_rad_s) ||
      !std::isfinite(target_rad) || !std::isfinite(t0_s)) {
    return fail(p, "start or target is not a finite number");
  }
  if (target_rad <= -M_PI || target_rad > M_PI) return fail(p, "target outside (-180, 180] deg");
  const ResistanceResult eq = equilibrium_resistance(ph, target_rad);
  if (!eq.feasible || !(eq.res_u_ohm >= 0.0) ||
      !(eq.res_u_ohm <= ph.params().actuator.res_u_max_ohm)) {
    return fail(p, "target is not an equilibrium for any resistance in the actuator range");
  }
  if (!eq.stable) return fail(p, "target is an unstable equilibrium");
  p.res_u_final_ohm = eq.res_u_ohm;
  p.g_final_S = 1.0 / (eq.res_u_ohm + ph.derived().res_i_ohm);
  p.reason = "";
  return p;
}

// Samples, end state and energy of the chosen arcs.
Plan finish(const Physics& ph, Plan p, const Candidate& c) {
  p.n_arcs = c.n;
  p.arcs = c.arcs;
  p.duration_s = 0.0;
  for (int i = 0; i < c.n; ++i) p.duration_s += c.arcs[static_cast<size_t>(i)].duration_s;
  p.sample_dt_s = p.duration_s / kPlanSamples;
  std::array<double, kMaxPlanArcs + 1> edge{};
  for (int i = 0; i < c.n; ++i) {
    edge[static_cast<size_t>(i + 1)] = edge[static_cast<size_t>(i)] + c.arcs[static_cast<size_t>(i)].duration_s;
  }
  TetherState x = p.start;
  p.samples[0] = x;
  double energy = 0.0;
  const auto power = [&](double tau, const TetherState& s, double g) {
    return ph.electrical(p.t0_s + tau, s, ResistorInput{false, res_u_of_conductance(ph, g)}).power_W;
  };
  int arc = 0;
  for (int k = 0; k < kPlanSamples; ++k) {
    double a = k * p.sample_dt_s;
    const double b = (k + 1) * p.sample_dt_s;
    while (a < b - 1e-12) {
      while (arc + 1 < c.n && a >= edge[static_cast<size_t>(arc + 1)] - 1e-12) ++arc;
      const double g = c.arcs[static_cast<size_t>(arc)].conductance_S;
      const double e = arc + 1 < c.n ? std::min(b, edge[static_cast<size_t>(arc + 1)]) : b;
      const double seg = e - a;
      const int n = std::max(1, static_cast<int>(std::ceil(seg / kPlanArcStepS)));
      const double h = seg / n;
      for (int i = 0; i < n; ++i) {
        const double p0 = power(a + i * h, x, g);
        x = step_g(ph, p.t0_s + a + i * h, x, g, h);
        energy += 0.5 * h * (p0 + power(a + (i + 1) * h, x, g));
      }
      a = e;
    }
    p.samples[static_cast<size_t>(k + 1)] = x;
  }
  p.end = x;
  p.energy_J = energy;
  p.ok = true;
  p.reason = "";
  return p;
}

}  // namespace

// The structures in a fixed order, one per slice: {lo,hi}, {hi,lo}, then (three) {lo,hi,lo},
// {hi,lo,hi}; the last slice samples the best.
void PlanJob::begin(const Physics& ph, double t0_s, const TetherState& start, double target_rad,
                    double authority, bool three) {
  plan_ = prepare(ph, t0_s, start, target_rad, authority);
  three_ = three;
  best_n_ = 0;
  best_total_s_ = kBig;
  stage_ = 0;
  unreachable_ = false;
  if (*plan_.reason == '\0' && std::fabs(start.theta_rad - target_rad) < kMissTolRad &&
      std::fabs(start.rate_rad_s) < 1e-12) {
    plan_ = fail(plan_, "start and target are the same state: there is no maneuver");
  }
  if (*plan_.reason != '\0') stage_ = kDoneStage;
}

bool PlanJob::step(const Physics& ph) {
  if (stage_ >= kDoneStage) return true;
  const double lo = plan_.bounds.g_lo_S, hi = plan_.bounds.g_hi_S;
  const double t0 = plan_.t0_s, target = plan_.target_rad;
  Candidate c;
  double margin = 0.0;
  switch (stage_) {
    case 0: c = two_arc(ph, t0, plan_.start, lo, hi, target, kPlanHorizonS); break;
    case 1: c = two_arc(ph, t0, plan_.start, hi, lo, target, kPlanHorizonS); break;
    case 2:
      if (three_) c = three_arc(ph, t0, plan_.start, lo, hi, target, kPlanHorizonS);
      margin = 1e-9;
      break;
    case 3:
      if (three_) c = three_arc(ph, t0, plan_.start, hi, lo, target, kPlanHorizonS);
      margin = 1e-9;
      break;
    default: {
      if (best_n_ == 0) {
        plan_ = fail(plan_, "no bang-bang plan reaches the target at rest within 6 h");
        unreachable_ = true;
      } else {
        Candidate b;
        b.ok = true;
        b.n = best_n_;
        b.arcs = best_arcs_;
        b.total_s = best_total_s_;
        plan_ = finish(ph, plan_, b);
      }
      stage_ = kDoneStage;
      return true;
    }
  }
  if (c.ok && c.total_s < best_total_s_ - margin) {
    best_n_ = c.n;
    best_arcs_ = c.arcs;
    best_total_s_ = c.total_s;
  }
  ++stage_;
  return false;
}

namespace {

Plan solve(const Physics& ph, double t0_s, const TetherState& start, double target_rad,
           double authority, bool three) {
  auto job = std::make_unique<PlanJob>();
  job->begin(ph, t0_s, start, target_rad, authority, three);
  while (!job->step(ph)) {
  }
  return job->plan();
}

}  // namespace

PlanBounds plan_bounds(const Physics& ph, double authority) {
  if (!(authority > 0.0 && authority <= 1.0)) {
    throw std::invalid_argument("plan authority must be in (0, 1]");
  }
  PlanBounds b;
  const double res_i = ph.derived().res_i_ohm;
  b.g_act_hi_S = 1.0 / res_i;
  b.g_act_lo_S = 1.0 / (ph.params().actuator.res_u_max_ohm + res_i);
  const double c = 0.5 * (b.g_act_hi_S + b.g_act_lo_S);
  const double half = 0.5 * authority * (b.g_act_hi_S - b.g_act_lo_S);
  b.g_lo_S = c - half;
  b.g_hi_S = c + half;
  return b;
}

Plan plan_min_time(const Physics& ph, double t0_s, const TetherState& start, double target_rad,
                   double authority) {
  return solve(ph, t0_s, start, target_rad, authority, true);
}

Plan plan_coast_brake(const Physics& ph, double t0_s, const TetherState& start, double target_rad,
                      double authority) {
  return solve(ph, t0_s, start, target_rad, authority, false);
}

const char* plan_structure(const Plan& plan) {
  if (!plan.ok || plan.n_arcs == 0) return "none";
  const bool first_low = plan.arcs[0].conductance_S < plan.arcs[plan.n_arcs > 1 ? 1 : 0].conductance_S ||
                         (plan.n_arcs == 1 && plan.arcs[0].conductance_S <= plan.bounds.g_lo_S);
  switch (plan.n_arcs) {
    case 1: return first_low ? "low" : "high";
    case 2: return first_low ? "low-high" : "high-low";
    default: return first_low ? "low-high-low" : "high-low-high";
  }
}

namespace {
// The arc flown at plan time tau_s (the first whose end lies beyond it); n_arcs past the last.
int arc_at(const Plan& plan, double tau_s) {
  double edge = 0.0;
  for (int i = 0; i < plan.n_arcs; ++i) {
    edge += plan.arcs[static_cast<size_t>(i)].duration_s;
    if (tau_s < edge) return i;
  }
  return plan.n_arcs;
}
}  // namespace

PlanPoint plan_point(const Physics& ph, const Plan& plan, double tau_s) {
  PlanPoint p{};
  if (!plan.ok || !(tau_s < plan.duration_s)) {
    p.theta_rad = plan.target_rad;
    p.rate_rad_s = 0.0;
    p.accel_rad_s2 = 0.0;
    p.conductance_S = plan.g_final_S;
    return p;
  }
  const double tau = std::max(tau_s, 0.0);
  const double u = tau / plan.sample_dt_s;
  const int k = std::min(static_cast<int>(u), kPlanSamples - 1);
  const double w = u - k;
  const TetherState& a = plan.samples[static_cast<size_t>(k)];
  const TetherState& b = plan.samples[static_cast<size_t>(k + 1)];
  p.theta_rad = a.theta_rad + w * (b.theta_rad - a.theta_rad);
  p.rate_rad_s = a.rate_rad_s + w * (b.rate_rad_s - a.rate_rad_s);
  const int arc = arc_at(plan, tau);
  p.conductance_S = plan.arcs[static_cast<size_t>(arc < plan.n_arcs ? arc : plan.n_arcs - 1)].conductance_S;
  p.accel_rad_s2 = accel(ph, plan.t0_s + tau, TetherState{p.theta_rad, p.rate_rad_s}, p.conductance_S);
  return p;
}

double plan_mean_conductance(const Plan& plan, double tau0_s, double tau1_s) {
  if (!plan.ok || plan.n_arcs == 0) return plan.g_final_S;
  if (!(tau1_s > tau0_s)) {
    if (!(tau0_s < plan.duration_s)) return plan.g_final_S;
    const int arc = arc_at(plan, tau0_s);
    return arc < plan.n_arcs ? plan.arcs[static_cast<size_t>(arc)].conductance_S : plan.g_final_S;
  }
  const auto overlap = [&](double a, double b) {
    return std::max(0.0, std::min(b, tau1_s) - std::max(a, tau0_s));
  };
  const double inf = std::numeric_limits<double>::infinity();
  double sum = plan.arcs[0].conductance_S * overlap(-inf, 0.0);
  double edge = 0.0;
  for (int i = 0; i < plan.n_arcs; ++i) {
    const double next = edge + plan.arcs[static_cast<size_t>(i)].duration_s;
    sum += plan.arcs[static_cast<size_t>(i)].conductance_S * overlap(edge, next);
    edge = next;
  }
  sum += plan.g_final_S * overlap(edge, inf);
  return sum / (tau1_s - tau0_s);
}

namespace {
struct Affine {
  double f, b, beta;
};
Affine affine_at(const Physics& ph, double t_s, const TetherState& x, const PlanBounds& bounds) {
  const double g_scale = bounds.g_act_hi_S;
  const double f = accel(ph, t_s, x, 0.0);
  const double b = (accel(ph, t_s, x, g_scale) - f) / g_scale;
  const double f_ref = accel(ph, t_s, TetherState{0.0, 0.0}, 0.0);
  const double b_ref = (accel(ph, t_s, TetherState{0.0, 0.0}, g_scale) - f_ref) / g_scale;
  return Affine{f, b, kRegularization * std::fabs(b_ref)};
}
}  // namespace

double tracking_feedback_weight(const Physics& ph, double t_s, const TetherState& sensed,
                                const PlanBounds& bounds) {
  const Affine a = affine_at(ph, t_s, sensed, bounds);
  return a.b * a.b / (a.b * a.b + a.beta * a.beta);
}

double tracking_integral_limit(const Physics& ph, double t_s, const PlanBounds& bounds) {
  const Affine a = affine_at(ph, t_s, TetherState{0.0, 0.0}, bounds);
  return kIntegralShare * (a.beta / kRegularization) * (bounds.g_act_hi_S - bounds.g_act_lo_S);
}

ControlOutput tracking_law(const Physics& ph, double t_s, const TetherState& sensed,
                           const PlanPoint& ref, const PlanBounds& bounds,
                           const TrackingGains& g, double e_int_rad_s) {
  ControlOutput out{};
  const double g_scale = bounds.g_act_hi_S;
  const double f = accel(ph, t_s, sensed, 0.0);
  const double b = (accel(ph, t_s, sensed, g_scale) - f) / g_scale;
  const double f_ref = accel(ph, t_s, TetherState{0.0, 0.0}, 0.0);
  const double b_ref = (accel(ph, t_s, TetherState{0.0, 0.0}, g_scale) - f_ref) / g_scale;
  const double beta = kRegularization * std::fabs(b_ref);
  const double e = wrap_angle_rad(sensed.theta_rad - ref.theta_rad);
  const double ed = sensed.rate_rad_s - ref.rate_rad_s;
  const double wn2 = g.wn_rad_s * g.wn_rad_s;
  const double i_lim = g.wi_rad_s > 0.0 ? tracking_integral_limit(ph, t_s, bounds) : 0.0;
  const double a_int = std::clamp(wn2 * g.wi_rad_s * e_int_rad_s, -i_lim, i_lim);
  const double a_des = ref.accel_rad_s2 - (2.0 * g.zeta * g.wn_rad_s + g.wi_rad_s) * ed -
                       (wn2 + 2.0 * g.zeta * g.wn_rad_s * g.wi_rad_s) * e - a_int;
  double gc = ref.conductance_S + b * (a_des - f - b * ref.conductance_S) / (b * b + beta * beta);
  if (!std::isfinite(gc)) gc = ref.conductance_S;
  const double res_max = ph.params().actuator.res_u_max_ohm;
  out.saturation = Saturation::None;
  if (gc >= bounds.g_act_hi_S) {
    out.saturation = gc > bounds.g_act_hi_S * (1.0 + 1e-12) ? Saturation::Low : Saturation::None;
    gc = bounds.g_act_hi_S;
  } else if (gc <= bounds.g_act_lo_S) {
    out.saturation = gc < bounds.g_act_lo_S * (1.0 - 1e-12) ? Saturation::High : Saturation::None;
    gc = bounds.g_act_lo_S;
  }
  const double unclamped = 1.0 / (ref.conductance_S + b * (a_des - f - b * ref.conductance_S) /
                                                          (b * b + beta * beta)) -
                           ph.derived().res_i_ohm;
  out.res_u_unclamped_ohm = std::isfinite(unclamped) ? unclamped : res_max;
  out.command = ResistorInput{false, std::clamp(res_u_of_conductance(ph, gc), 0.0, res_max)};
  out.term1 = ref.conductance_S;
  out.term2 = gc - ref.conductance_S;
  out.term3 = e;
  out.term4 = ed;
  return out;
}

double detumble_energy(const Physics& ph, double t_s, const TetherState& x, double target_rad,
                       double g_final_S) {
  // V_f(theta) = -int_target^theta (f + b0 G_f) ds at rest, Simpson's rule on the wrapped span.
  constexpr int kN = 16;
  const double span = wrap_angle_rad(x.theta_rad - target_rad);
  const double h = span / kN;
  double sum = 0.0;
  for (int i = 0; i <= kN; ++i) {
    const double w = (i == 0 || i == kN) ? 1.0 : (i % 2 == 1 ? 4.0 : 2.0);
    sum += w * accel(ph, t_s, TetherState{target_rad + i * h, 0.0}, g_final_S);
  }
  return 0.5 * x.rate_rad_s * x.rate_rad_s - sum * h / 3.0;
}

ControlOutput detumble_law(const Physics& ph, double t_s, const TetherState& x,
                           const PlanBounds& bounds, double target_rad, double g_final_S,
                           double hold_s) {
  const double h = hold_s > 0.0 ? hold_s : kPlanArcStepS;
  double g = bounds.g_act_lo_S;
  double e_best = 0.0;
  for (const double gc : {bounds.g_act_lo_S, bounds.g_act_hi_S}) {
    const TetherState y = integrate_arc(ph, t_s, x, gc, h);
    const double e = detumble_energy(ph, t_s + h, y, target_rad, g_final_S);
    if (gc == bounds.g_act_lo_S || e < e_best) {
      g = gc;
      e_best = e;
    }
  }
  const double res_max = ph.params().actuator.res_u_max_ohm;
  ControlOutput out{};
  out.command = ResistorInput{false, std::clamp(res_u_of_conductance(ph, g), 0.0, res_max)};
  out.res_u_unclamped_ohm = out.command.res_u_ohm;
  out.saturation = Saturation::None;
  out.term1 = g;
  out.term2 = e_best;
  out.term3 = x.rate_rad_s;
  out.term4 = detumble_energy(ph, t_s, x, target_rad, g_final_S);
  return out;
}

}  // namespace tether

namespace tether {

bool MinTimeTracker::start(const Physics& model, double t_s, const TetherState& x,
                           double target_rad, const MinTimeConfig& cfg) {
  cfg_ = cfg;
  const ControllerParams& tuning = model.params().controller;
  detumble_energy_rad2_s2_ = tuning.track_detumble_energy_rad2_s2;
  detumble_drift_rad_ = deg_to_rad(tuning.track_detumble_drift_deg);
  scale_window_s_ = tuning.track_scale_window_s;
  have_plan_ = false;
  planning_ = false;
  detumble_ = false;
  job_kind_ = JobKind::Plan;
  e_int_rad_s_ = 0.0;
  have_last_t_ = false;
  have_e_filt_ = false;
  retry_after_s_ = t_s;
  corr_.reset();
  job_corr_.reset();
  k_use_ = k_job_ = k_hat_ = 1.0;
  s_uy_ = s_uu_ = est_s_ = 0.0;
  s_uv_ = s_vv_ = s_vy_ = q_uu_ = q_uy_ = 0.0;
  d_use_ = d_job_ = d_hat_ = 0.0;
  prev_n_ = 0;
  sent_n_ = 0;
  first_rebase_ = false;
  t_apply_s_ = t_s;
  x_apply_ = x;
  job_.begin(model, t_s, x, target_rad, cfg.authority);
  if (job_.done()) {  // the request failed its validation
    plan_ = job_.plan();
    ++failures_;
    return false;
  }
  const ResistanceResult eq = equilibrium_resistance(model, x.theta_rad);
  const bool at_rest = std::fabs(x.rate_rad_s) < 1e-6;
  const bool hold_start = at_rest && eq.feasible && eq.res_u_ohm >= 0.0 &&
                          eq.res_u_ohm <= model.params().actuator.res_u_max_ohm;
  hold_res_u_ohm_ = hold_start ? eq.res_u_ohm : job_.plan().res_u_final_ohm;
  job_rebase_ = hold_start && model.circular();
  planning_ = true;
  if (!cfg.sliced) {
    while (!job_.step(model)) {
    }
    // With the hold compensation the first step moves the plan to where its first command
    // applies (the tether still at rest there); without it the plan starts at t_s.
    first_rebase_ = job_rebase_ && cfg.hold_s > 0.0;
    job_rebase_ = false;
    adopt(model, t_s);
    return have_plan_;
  }
  return true;
}

void MinTimeTracker::start_job(const Physics& model, double t_a, const TetherState& from,
                               JobKind kind) {
  job_.begin(job_physics(model), t_a, from, plan_.target_rad, cfg_.authority);
  job_kind_ = kind;
  job_rebase_ = false;
  planning_ = true;
  if (job_.done()) {
    adopt(model, t_a);
  } else if (!cfg_.sliced) {
    while (!job_.step(job_physics(model))) {
    }
    adopt(model, t_a);
  }
}

void MinTimeTracker::adopt(const Physics& model, double t_s) {
  (void)model;
  planning_ = false;
  if (!job_.plan().ok) {
    ++failures_;
    retry_after_s_ = t_s + kReplanRetryS;
    // No plan from here: a first plan, a re-plan from far off the plan, or one tried while
    // detumbling. Detumble (the old plan, if any, is dropped).
    if (job_.unreachable() && (!have_plan_ || job_kind_ == JobKind::ReplanFar || detumble_) &&
        detumble_energy(job_physics(model), job_.plan().t0_s, job_.plan().start,
                        job_.plan().target_rad, job_.plan().g_final_S) >=
            detumble_energy_rad2_s2_) {
      if (!detumble_) ++detumbles_;
      detumble_ = true;
      have_plan_ = false;
    }
    if (!have_plan_) plan_ = job_.plan();
    return;
  }
  if (detumble_) {
    detumble_ = false;
    e_int_rad_s_ = 0.0;
  }
  plan_ = job_.plan();
  if (job_rebase_) plan_.t0_s = t_s;
  if (job_corr_ && (k_job_ != k_use_ || d_job_ != d_use_)) ++corrections_;
  corr_ = job_corr_;
  k_use_ = k_job_;
  d_use_ = d_job_;
  have_plan_ = true;
  ++plans_;
  if (job_kind_ != JobKind::Plan) ++replans_;
}

void MinTimeTracker::estimate_scale(const Physics& model, double t_s, const TetherState& x) {
  const double dt = t_s - prev_t_s_;
  if (prev_n_ < 2 || !(dt > 0.0)) return;
  if (std::fabs(prev_g_S_ - prev2_g_S_) > kScaleSteadyFrac * std::fabs(prev_g_S_)) return;
  const double tm = prev_t_s_ + 0.5 * dt;
  const TetherState xm{prev_x_.theta_rad + 0.5 * wrap_angle_rad(x.theta_rad - prev_x_.theta_rad),
                       0.5 * (prev_x_.rate_rad_s + x.rate_rad_s)};
  const Affine a = affine_at(model, tm, xm, plan_.bounds);
  const double u = a.b * prev_g_S_;
  const double u_min = kScaleMinShare * (a.beta / kRegularization) * plan_.bounds.g_act_hi_S;
  if (!(std::fabs(u) >= u_min)) return;
  const double y = (x.rate_rad_s - prev_x_.rate_rad_s) / dt - a.f;
  if (!std::isfinite(y)) return;
  const double w = std::min(1.0, dt / scale_window_s_);
  const double v = u * prev_g_S_;
  const double uq = u / (1.0 + d_use_ * prev_g_S_);
  s_uy_ = (1.0 - w) * s_uy_ + w * u * y;
  s_uu_ = (1.0 - w) * s_uu_ + w * u * u;
  s_uv_ = (1.0 - w) * s_uv_ + w * u * v;
  s_vv_ = (1.0 - w) * s_vv_ + w * v * v;
  s_vy_ = (1.0 - w) * s_vy_ + w * v * y;
  q_uu_ = (1.0 - w) * q_uu_ + w * uq * uq;
  q_uy_ = (1.0 - w) * q_uy_ + w * uq * y;
  est_s_ += dt;
  if (!(est_s_ >= scale_window_s_)) return;
  const double det = s_uu_ * s_vv_ - s_uv_ * s_uv_;
  const double ri = model.derived().res_i_ohm;
  if (det >= kScaleCond * s_uu_ * s_vv_ && det > 0.0) {
    const double a1 = (s_uy_ * s_vv_ - s_vy_ * s_uv_) / det;
    const double a2 = (s_uu_ * s_vy_ - s_uv_ * s_uy_) / det;
    const double d = -a2 / a1;
    const double f = (ri + d) / ri;
    if (std::isfinite(a1) && std::isfinite(d) && f >= kScaleMin && f <= kScaleMax) {
      k_hat_ = a1;
      d_hat_ = d;
      return;
    }
  }
  if (q_uu_ > 0.0) {
    k_hat_ = q_uy_ / q_uu_;
    d_hat_ = d_use_;
  }
}

void MinTimeTracker::remember(const Physics& model, double t_apply_s, const ResistorInput& u) {
  const double g = u.open_circuit ? 0.0 : 1.0 / (u.res_u_ohm + model.derived().res_i_ohm);
  // A command never applies before the one sent ahead of it (the plant takes them in order).
  if (sent_n_ > 0) t_apply_s = std::max(t_apply_s, sent_[static_cast<size_t>(sent_n_ - 1)].t_s);
  if (sent_n_ == kCommandHistory) {
    std::copy(sent_.begin() + 1, sent_.end(), sent_.begin());
    --sent_n_;
  }
  sent_[static_cast<size_t>(sent_n_++)] = Sent{t_apply_s, g};
}

TetherState MinTimeTracker::predict(const Physics& ph, double t0_s, TetherState x,
                                    double t1_s) const {
  if (!(t1_s > t0_s)) return x;
  double g = 1.0 / (hold_res_u_ohm_ + ph.derived().res_i_ohm);
  int i = 0;
  while (i < sent_n_ && sent_[static_cast<size_t>(i)].t_s <= t0_s) g = sent_[static_cast<size_t>(i++)].g_S;
  double t = t0_s;
  const auto run = [&](double until) {
    const double span = until - t;
    if (!(span > 0.0)) return;
    const int n = std::max(1, static_cast<int>(std::ceil(span / kPlanArcStepS)));
    const double h = span / n;
    for (int k = 0; k < n; ++k) x = step_held(ph, t + k * h, x, g, h);
    t = until;
  };
  for (; i < sent_n_ && sent_[static_cast<size_t>(i)].t_s < t1_s; ++i) {
    run(sent_[static_cast<size_t>(i)].t_s);
    g = sent_[static_cast<size_t>(i)].g_S;
  }
  run(t1_s);
  return x;
}

ControlOutput MinTimeTracker::step(const Physics& model, double t_s, const TetherState& x,
                                   double latency_s) {
  const bool held = cfg_.hold_s > 0.0;
  const double lat = held && latency_s > 0.0 ? std::min(latency_s, kMaxLatencyHolds * cfg_.hold_s) : 0.0;
  const double t_a = t_s + lat;
  t_apply_s_ = t_a;
  x_apply_ = held ? predict(law_physics(model), t_s, x, t_a) : x;
  if (first_rebase_) {
    first_rebase_ = false;
    if (have_plan_ && t_a > plan_.t0_s) plan_.t0_s = t_a;
  }
  if (planning_) {
    ++slices_;
    if (job_.step(job_physics(model))) adopt(model, t_a);
  }
  if (detumble_ && !have_plan_ && !planning_ &&
      detumble_energy(law_physics(model), t_a, x_apply_, plan_.target_rad, plan_.g_final_S) <
          0.5 * detumble_energy_rad2_s2_) {
    detumble_ = false;  // at rest and still no plan: the caller's fallback takes over
  }
  if (detumble_ && !have_plan_ && !planning_ && t_s >= retry_after_s_) {
    job_corr_ = corr_;
    k_job_ = k_use_;
    d_job_ = d_use_;
    const TetherState from{wrap_angle_rad(x_apply_.theta_rad), x_apply_.rate_rad_s};
    start_job(model, t_a, from, JobKind::Plan);
  }
  if (detumble_ && !have_plan_) {  // no plan exists from here (yet): take energy out
    const Physics& ph = law_physics(model);
    const ControlOutput out = detumble_law(ph, t_a, x_apply_, plan_bounds(ph, cfg_.authority),
                                           plan_.target_rad, plan_.g_final_S, cfg_.hold_s);
    ref_ = PlanPoint{x.theta_rad, x.rate_rad_s, 0.0, out.term1};
    if (held) remember(model, t_a, out.command);
    have_last_t_ = false;
    prev_n_ = 0;
    return out;
  }
  if (!have_plan_) {  // the first plan is being computed (or failed): hold
    ControlOutput out{};
    out.command = ResistorInput{false, hold_res_u_ohm_};
    out.res_u_unclamped_ohm = hold_res_u_ohm_;
    out.saturation = Saturation::None;
    ref_ = PlanPoint{x.theta_rad, 0.0, 0.0, 1.0 / (hold_res_u_ohm_ + model.derived().res_i_ohm)};
    if (held) remember(model, t_a, out.command);
    return out;
  }
  if (cfg_.scale_tol > 0.0) estimate_scale(model, t_s, x);
  const TetherState& xa = x_apply_;
  const double drift_rad = std::fabs(wrap_angle_rad(
      xa.theta_rad - plan_point(law_physics(model), plan_, t_a - plan_.t0_s).theta_rad));
  const bool drift = drift_rad > cfg_.replan_rad;
  const bool drift_far = drift_rad > detumble_drift_rad_;
  // The ED factor k / (1 + d G) estimated against the one in use, at both edges of the band (G
  // the model's conductance of the band's resistances).
  double mismatch = 0.0;
  if (cfg_.scale_tol > 0.0 && est_s_ >= scale_window_s_) {
    const double ri = model.derived().res_i_ohm;
    for (const double g_band : {plan_.bounds.g_lo_S, plan_.bounds.g_hi_S}) {
      const double g = 1.0 / (res_u_of_conductance(law_physics(model), g_band) + ri);
      const double k_new = k_hat_ / (1.0 + d_hat_ * g), k_old = k_use_ / (1.0 + d_use_ * g);
      mismatch = std::max(mismatch, std::fabs(k_new - k_old) / std::fabs(k_old));
    }
  }
  const bool rescale = cfg_.scale_tol > 0.0 && est_s_ >= scale_window_s_ &&
                       k_hat_ >= kScaleMin && k_hat_ <= kScaleMax && mismatch > cfg_.scale_tol;
  if ((drift || rescale) && t_s >= retry_after_s_ && !planning_) {
    job_corr_ = corr_;
    k_job_ = k_use_;
    d_job_ = d_use_;
    if (rescale) {
      Params q = model.params();
      q.field.dipole_moment_A_m2 *= std::sqrt(k_hat_);
      q.tether.resistivity_ohm_m *= (model.derived().res_i_ohm + d_hat_) / model.derived().res_i_ohm;
      job_corr_.emplace(q);
      k_job_ = k_hat_;
      d_job_ = d_hat_;
      est_s_ = 0.0;  // the next correction needs a window of its own
    }
    start_job(model, t_a, xa, drift_far ? JobKind::ReplanFar : JobKind::Replan);
  }
  const Physics& ph = law_physics(model);
  ref_ = plan_point(ph, plan_, t_s - plan_.t0_s);
  const double dt = have_last_t_ ? t_s - last_t_s_ : 0.0;
  last_t_s_ = t_s;
  have_last_t_ = true;
  // The angle error the law acts on: low-pass filtered about the plan (reset on a new plan).
  TetherState x_in = x;
  if (cfg_.error_filter_s > 0.0) {
    const double e_raw = wrap_angle_rad(x.theta_rad - ref_.theta_rad);
    if (!have_e_filt_ || e_filt_plan_ != plans_ || !(dt > 0.0)) {
      e_filt_rad_ = e_raw;
    } else {
      e_filt_rad_ += dt / (cfg_.error_filter_s + dt) * (e_raw - e_filt_rad_);
    }
    have_e_filt_ = true;
    e_filt_plan_ = plans_;
    x_in.theta_rad = ref_.theta_rad + e_filt_rad_;
  }
  // The law's evaluation point: the sample (hold_s = 0), or the middle of the hold.
  double t_law = t_s;
  TetherState x_law = x_in;
  PlanPoint r_law = ref_;
  if (held) {
    const double tau_a = t_a - plan_.t0_s;
    const double g_mean = plan_mean_conductance(plan_, tau_a, tau_a + cfg_.hold_s);
    t_law = t_a + 0.5 * cfg_.hold_s;
    const TetherState xa_in = cfg_.error_filter_s > 0.0 ? predict(ph, t_s, x_in, t_a) : xa;
    x_law = step_held(ph, t_a, xa_in, g_mean, 0.5 * cfg_.hold_s);
    r_law = plan_point(ph, plan_, t_law - plan_.t0_s);
    r_law.conductance_S = g_mean;
    r_law.accel_rad_s2 = accel(ph, t_law, TetherState{r_law.theta_rad, r_law.rate_rad_s}, g_mean);
  }
  const ControlOutput out =
      tracking_law(ph, t_law, x_law, r_law, plan_.bounds, cfg_.gains, e_int_rad_s_);
  if (cfg_.gains.wi_rad_s > 0.0 && dt > 0.0 && out.saturation == Saturation::None &&
      tracking_feedback_weight(ph, t_law, x_law, plan_.bounds) >= 0.5) {
    const double wn2wi = cfg_.gains.wn_rad_s * cfg_.gains.wn_rad_s * cfg_.gains.wi_rad_s;
    const double z_max = tracking_integral_limit(ph, t_law, plan_.bounds) / wn2wi;
    e_int_rad_s_ = std::clamp(e_int_rad_s_ + out.term3 * dt, -z_max, z_max);
  }
  if (held) remember(model, t_a, out.command);
  if (dt > 0.0 || prev_n_ == 0) {
    prev2_g_S_ = prev_g_S_;
    prev_g_S_ = 1.0 / (out.command.res_u_ohm + model.derived().res_i_ohm);
    prev_x_ = x;
    prev_t_s_ = t_s;
    prev_n_ = std::min(prev_n_ + 1, 2);
  }
  return out;
}

MinTimeManeuver simulate_mintime_maneuver(const Physics& ph, const Physics& model,
                                          double from_rad, double to_rad,
                                          const MinTimeConfig& cfg, double duration_s,
                                          double dt_s,
                                          const std::function<void(const Sample&)>& on_sample,
                                          double sample_every_s, const LoopTiming& timing) {
  if (!(duration_s > 0.0) || !(dt_s > 0.0) || !(sample_every_s >= 0.0) ||
      !std::isfinite(from_rad) || !std::isfinite(to_rad)) {
    throw std::invalid_argument("simulate_mintime_maneuver: bad duration, step or angle");
  }
  const double every = timing.period_s > 0.0 ? timing.period_s / dt_s : 1.0;
  const long every_steps = std::lround(every);
  if (!(timing.period_s >= 0.0) || every_steps < 1 || std::fabs(every - static_cast<double>(every_steps)) > 1e-9 ||
      !(timing.latency_s >= 0.0) || !std::isfinite(timing.latency_s)) {
    throw std::invalid_argument(
        "simulate_mintime_maneuver: the control period must be a whole number of steps and the "
        "latency finite and >= 0");
  }
  // Steps from a sample to the step boundary where its command applies.
  const long delay_steps = static_cast<long>(std::ceil(timing.latency_s / dt_s - 1e-9));
  MinTimeManeuver m;
  // The tracker is large (its plan holds the sampled trajectory): on the heap, once.
  auto tracker = std::make_unique<MinTimeTracker>();
  TetherState x{from_rad, 0.0};
  MinTimeConfig c = cfg;
  c.sliced = false;  // offline: every plan at once
  m.plan_ok = tracker->start(model, 0.0, x, to_rad, c);
  m.plan = tracker->plan();
  if (!m.plan_ok) return m;
  ManeuverResult& res = m.result;
  res.min_res_u_ohm = std::numeric_limits<double>::infinity();
  res.max_res_u_ohm = -std::numeric_limits<double>::infinity();
  res.min_res_u_unclamped_ohm = std::numeric_limits<double>::infinity();
  res.max_res_u_unclamped_ohm = -std::numeric_limits<double>::infinity();
  SettleTracker settle;
  const auto sample = [&](double t, const TetherState& s, const ControlOutput& u) {
    return Sample{t, s, u, ph.electrical(t, s, u.command)};
  };
  double t = 0.0;
  double next_sample = 0.0;
  const long n = static_cast<long>(std::ceil(duration_s / dt_s - 1e-9));
  ControlOutput u{};
  // Commands on their way to the plant (step index where each applies), and the one applied.
  std::vector<std::pair<long, ResistorInput>> pending;
  ResistorInput applied{};
  bool have_applied = false;
  if (delay_steps > 0) {
    const ResistanceResult eq = equilibrium_resistance(model, from_rad);
    if (eq.feasible && eq.res_u_ohm >= 0.0 && eq.res_u_ohm <= ph.params().actuator.res_u_max_ohm) {
      applied = ResistorInput{false, eq.res_u_ohm};
      have_applied = true;
    }
  }
  for (long i = 0; i < n; ++i) {
    const double h = std::min(dt_s, duration_s - t);
    settle.add(t, x.theta_rad, to_rad);
    if (i % every_steps == 0) {
      u = tracker->step(model, t, x, timing.latency_s);
      pending.emplace_back(i + delay_steps, u.command);
      if (!have_applied) {
        applied = u.command;
        have_applied = true;
      }
    }
    while (!pending.empty() && pending.front().first <= i) {
      applied = pending.front().second;
      pending.erase(pending.begin());
    }
    count_command(res, u.command.res_u_ohm, u, h);
    if (on_sample && (sample_every_s == 0.0 || t >= next_sample)) {
      on_sample(sample(t, x, u));
      next_sample += sample_every_s;
    }
    x = rk4_step(ph, t, x, applied, h);
    t = (i + 1 == n) ? duration_s : t + h;
    ++res.steps;
  }
  settle.add(t, x.theta_rad, to_rad);
  res.settle_time_s = settle.settle_time_s();
  res.settled = !settle.outside(x.theta_rad, to_rad);
  res.final_theta_rad = x.theta_rad;
  if (on_sample) on_sample(sample(t, x, u));
  m.replans = tracker->replans();
  m.corrections = tracker->corrections();
  m.ed_scale = tracker->ed_scale();
  m.ed_res_offset_ohm = tracker->ed_res_offset_ohm();
  return m;
}

MinTimeConfig mintime_config(const Params& p, double period_s) {
  MinTimeConfig c;
  c.authority = p.controller.plan_authority;
  c.gains.wn_rad_s = p.controller.track_wn_rad_s;
  c.gains.wi_rad_s = p.controller.track_wi_rad_s;
  c.replan_rad = deg_to_rad(p.controller.replan_deg);
  c.scale_tol = p.controller.track_scale_tol;
  c.hold_s = p.controller.track_hold_comp != 0 ? period_s : 0.0;
  c.error_filter_s = p.controller.track_error_filter_s;
  return c;
}

}  // namespace tether
