#include "common/plan_opt.hpp"

#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

namespace tether {

namespace {

constexpr int kN = kOptSegments;
constexpr int kVars = kN + 1;  // x[0] = T / T_min, x[1..N] = (G_i - G_lo) / (G_hi - G_lo)
constexpr double kFdStep = 1e-6;
constexpr double kThetaScaleRad = 0.01;
constexpr double kRateScaleRadS = 1e-4;

struct Traj {
  TetherState end{};
  double energy_J = 0.0;
  double max_p_W = 0.0;
  std::array<double, kN> seg_max_p_W{};
};

struct Problem {
  const Physics* ph = nullptr;
  TetherState start{};
  double target = 0.0;
  OptRequest req{};
  PlanBounds b{};
  double t_min_s = 0.0, e_min_J = 1.0;
  int steps_per_seg = 1;
  int evaluations = 0;
  // values and gradients at the cached point
  std::vector<double> cx;
  double f = 0.0;
  std::array<double, kVars> df{};
  std::array<double, 2> h{};
  std::array<std::array<double, kVars>, 2> dh{};
  std::array<double, kN> c{};
  std::array<std::array<double, kVars>, kN> dc{};
};

double g_of(const Problem& p, double u) { return p.b.g_lo_S + u * (p.b.g_hi_S - p.b.g_lo_S); }

Traj integrate(Problem& p, const double* x) {
  ++p.evaluations;
  Traj tr;
  const Physics& ph = *p.ph;
  const double res_i = ph.derived().res_i_ohm;
  const double seg = x[0] * p.t_min_s / kN;
  const double h = seg / p.steps_per_seg;
  TetherState s = p.start;
  double t = 0.0;
  const auto power = [&](double tt, const TetherState& st, double res_u, double& p_res) {
    const Electrical e = ph.electrical(tt, st, ResistorInput{false, res_u});
    p_res = e.current_A * e.current_A * res_u;
    return e.power_W;
  };
  for (int i = 0; i < kN; ++i) {
    const double res_u = 1.0 / g_of(p, x[i + 1]) - res_i;
    double pr = 0.0;
    double p0 = power(t, s, res_u, pr);
    double seg_max = pr;
    for (int k = 0; k < p.steps_per_seg; ++k) {
      s = rk4_step(ph, t, s, ResistorInput{false, res_u}, h);
      t += h;
      const double p1 = power(t, s, res_u, pr);
      seg_max = std::max(seg_max, pr);
      tr.energy_J += 0.5 * h * (p0 + p1);
      p0 = p1;
    }
    tr.seg_max_p_W[static_cast<size_t>(i)] = seg_max;
    tr.max_p_W = std::max(tr.max_p_W, seg_max);
  }
  tr.end = s;
  return tr;
}

double objective_of(const Problem& p, const double* x, const Traj& tr) {
  const double t_s = x[0] * p.t_min_s;
  switch (p.req.objective) {
    case PlanObjective::Time: return t_s / p.t_min_s;
    case PlanObjective::Energy: return tr.energy_J / p.e_min_J;
    case PlanObjective::Weighted: return (t_s + p.req.weight_s_per_J * tr.energy_J) / p.t_min_s;
  }
  return 0.0;
}

void values(const Problem& p, const double* x, const Traj& tr, double& f, std::array<double, 2>& h,
            std::array<double, kN>& c) {
  f = objective_of(p, x, tr);
  h[0] = wrap_angle_rad(tr.end.theta_rad - p.target) / kThetaScaleRad;
  h[1] = tr.end.rate_rad_s / kRateScaleRadS;
  for (int i = 0; i < kN; ++i) {
    c[static_cast<size_t>(i)] = p.req.power_limit_W > 0.0
                                    ? tr.seg_max_p_W[static_cast<size_t>(i)] / p.req.power_limit_W - 1.0
                                    : -1.0;
  }
}

// Values and forward-difference gradients at x (once per point: NLopt asks the objective and
// both constraint sets at the same x).
void evaluate(Problem& p, const double* x, const double* lb, const double* ub) {
  if (!p.cx.empty() && std::equal(p.cx.begin(), p.cx.end(), x)) return;
  p.cx.assign(x, x + kVars);
  const Traj tr = integrate(p, x);
  values(p, x, tr, p.f, p.h, p.c);
  std::array<double, kVars> xp{};
  std::copy(x, x + kVars, xp.begin());
  for (int j = 0; j < kVars; ++j) {
    const size_t jj = static_cast<size_t>(j);
    double step = kFdStep * std::max(1.0, std::fabs(x[j]));
    if (x[j] + step > ub[j]) step = -step;
    if (x[j] + step < lb[j]) step = 0.0;
    if (step == 0.0) {
      p.df[jj] = 0.0;
      for (auto& r : p.dh) r[jj] = 0.0;
      for (auto& r : p.dc) r[jj] = 0.0;
      continue;
    }
    xp[jj] = x[j] + step;
    const Traj tj = integrate(p, xp.data());
    double f1 = 0.0;
    std::array<double, 2> h1{};
    std::array<double, kN> c1{};
    values(p, xp.data(), tj, f1, h1, c1);
    p.df[jj] = (f1 - p.f) / step;
    for (size_t r = 0; r < 2; ++r) p.dh[r][jj] = (h1[r] - p.h[r]) / step;
    for (size_t r = 0; r < static_cast<size_t>(kN); ++r) p.dc[r][jj] = (c1[r] - p.c[r]) / step;
    xp[jj] = x[j];
  }
}

struct Ctx {
  Problem* p;
  std::array<double, kVars> lb, ub;
};

double f_cb(unsigned n, const double* x, double* grad, void* data) {
  Ctx& c = *static_cast<Ctx*>(data);
  evaluate(*c.p, x, c.lb.data(), c.ub.data());
  if (grad != nullptr) std::copy(c.p->df.begin(), c.p->df.begin() + n, grad);
  return c.p->f;
}

void h_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  Ctx& c = *static_cast<Ctx*>(data);
  evaluate(*c.p, x, c.lb.data(), c.ub.data());
  for (unsigned r = 0; r < m; ++r) {
    result[r] = c.p->h[r];
    if (grad != nullptr) std::copy(c.p->dh[r].begin(), c.p->dh[r].begin() + n, grad + r * n);
  }
}

void c_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  Ctx& c = *static_cast<Ctx*>(data);
  evaluate(*c.p, x, c.lb.data(), c.ub.data());
  for (unsigned r = 0; r < m; ++r) {
    result[r] = c.p->c[r];
    if (grad != nullptr) std::copy(c.p->dc[r].begin(), c.p->dc[r].begin() + n, grad + r * n);
  }
}

struct Nlopt {  // owns the handle on every path
  nlopt_opt o;
  explicit Nlopt(unsigned n) : o(nlopt_create(NLOPT_LD_SLSQP, n)) {}
  ~Nlopt() { nlopt_destroy(o); }
  Nlopt(const Nlopt&) = delete;
  Nlopt& operator=(const Nlopt&) = delete;
};

}  // namespace

const char* to_string(PlanObjective o) {
  switch (o) {
    case PlanObjective::Time: return "time";
    case PlanObjective::Energy: return "energy";
    case PlanObjective::Weighted: return "weighted";
  }
  return "?";
}

OptPlan plan_optimal(const Physics& ph, const TetherState& start, double target_rad,
                     const OptRequest& req) {
  OptPlan out;
  const auto mt = std::make_unique<Plan>(plan_min_time(ph, 0.0, start, target_rad, req.authority));
  out.bounds = plan_bounds(ph, req.authority);
  if (!mt->ok) {
    out.reason = mt->reason;
    return out;
  }
  if (!(req.weight_s_per_J >= 0.0) || !(req.power_limit_W >= 0.0) || !std::isfinite(req.weight_s_per_J) ||
      !std::isfinite(req.power_limit_W)) {
    out.reason = "weight and power limit must be finite and not negative";
    return out;
  }
  out.min_time_s = mt->duration_s;
  out.min_time_energy_J = mt->energy_J;
  Problem p;
  p.ph = &ph;
  p.start = start;
  p.target = target_rad;
  p.req = req;
  p.b = out.bounds;
  p.t_min_s = mt->duration_s;
  p.e_min_J = std::max(mt->energy_J, 1.0);
  p.steps_per_seg =
      std::max(1, static_cast<int>(std::ceil(kOptTimeFactor * mt->duration_s / kN / kPlanArcStepS)));
  Ctx ctx{&p, {}, {}};
  std::array<double, kVars> x{};
  ctx.lb[0] = 0.5;
  ctx.ub[0] = kOptTimeFactor;
  x[0] = 1.0;
  // The bang-bang plan's mean conductance over each segment.
  const double seg = mt->duration_s / kN;
  for (int i = 0; i < kN; ++i) {
    double acc = 0.0, edge = 0.0;
    const double a = i * seg, b = (i + 1) * seg;
    for (int k = 0; k < mt->n_arcs; ++k) {
      const PlanArc& arc = mt->arcs[static_cast<size_t>(k)];
      const double lo = std::max(a, edge), hi = std::min(b, edge + arc.duration_s);
      if (hi > lo) acc += (hi - lo) * arc.conductance_S;
      edge += arc.duration_s;
    }
    const double g = acc / seg;
    const size_t j = static_cast<size_t>(i + 1);
    x[j] = std::clamp((g - p.b.g_lo_S) / (p.b.g_hi_S - p.b.g_lo_S), 0.0, 1.0);
    ctx.lb[j] = 0.0;
    ctx.ub[j] = 1.0;
  }
  Nlopt opt(kVars);
  nlopt_set_lower_bounds(opt.o, ctx.lb.data());
  nlopt_set_upper_bounds(opt.o, ctx.ub.data());
  nlopt_set_min_objective(opt.o, f_cb, &ctx);
  const std::array<double, 2> htol{1e-6, 1e-6};
  nlopt_add_equality_mconstraint(opt.o, 2, h_cb, &ctx, htol.data());
  if (req.power_limit_W > 0.0) {
    std::array<double, kN> ctol{};
    ctol.fill(1e-6);
    nlopt_add_inequality_mconstraint(opt.o, kN, c_cb, &ctx, ctol.data());
  }
  nlopt_set_ftol_rel(opt.o, 1e-9);
  nlopt_set_xtol_rel(opt.o, 1e-9);
  nlopt_set_maxeval(opt.o, 400);
  double f = 0.0;
  const nlopt_result rc = nlopt_optimize(opt.o, x.data(), &f);
  out.evaluations = p.evaluations;
  const Traj tr = integrate(p, x.data());
  out.duration_s = x[0] * p.t_min_s;
  for (int i = 0; i < kN; ++i) out.conductance_S[static_cast<size_t>(i)] = g_of(p, x[static_cast<size_t>(i + 1)]);
  out.energy_J = tr.energy_J;
  out.max_res_power_W = tr.max_p_W;
  out.end = tr.end;
  out.objective = req.objective == PlanObjective::Time     ? out.duration_s
                  : req.objective == PlanObjective::Energy ? out.energy_J
                                                           : out.duration_s + req.weight_s_per_J * out.energy_J;
  if (rc < 0) {
    out.reason = "the optimiser (NLopt SLSQP) failed";
  } else if (!(std::fabs(wrap_angle_rad(tr.end.theta_rad - target_rad)) <= kOptMissRad) ||
             !(std::fabs(tr.end.rate_rad_s) <= kOptMissRateRadS)) {
    out.reason = "no plan found that ends at rest on the target (the optimiser's miss is too large)";
  } else if (req.power_limit_W > 0.0 && !(tr.max_p_W <= req.power_limit_W * (1.0 + 1e-4))) {
    out.reason = "no plan found within the power limit";
  } else {
    out.ok = true;
  }
  return out;
}

void plan_opt_nodes(const Physics& ph, const OptPlan& p, const TetherState& start,
                    const std::function<void(const OptSample&)>& f) {
  const double res_i = ph.derived().res_i_ohm;
  const int m = std::max(1, static_cast<int>(std::ceil(kOptTimeFactor * p.min_time_s / kN / kPlanArcStepS)));
  const double h = p.duration_s / kN / m;
  TetherState s = start;
  double t = 0.0;
  for (int i = 0; i < kN; ++i) {
    const double g = p.conductance_S[static_cast<size_t>(i)];
    const double res_u = 1.0 / g - res_i;
    for (int k = 0; k <= m; ++k) {
      if (k > 0) {
        s = rk4_step(ph, t, s, ResistorInput{false, res_u}, h);
        t += h;
      }
      // (a segment's first node is the previous one's last, with this segment's conductance)
      const Electrical e = ph.electrical(t, s, ResistorInput{false, res_u});
      f(OptSample{t, s, g, e.current_A * e.current_A * res_u});
    }
  }
}

}  // namespace tether
