#!/usr/bin/python3
"""Baseline for the 400-day natural-damping run (Fig. 4) with SciPy's solve_ivp.

Same problem as tether::simulate_natural: Eq. 10 (circular orbit), tether at rest at the
Res_u = 101.2 Ohm equilibrium near -82.6 deg, Res_u stepped to 545.8 Ohm, scaled state
(theta, rate/omega), rtol = atol, --method: "RK45" (Dormand-Prince 5(4), the same method as
Boost.Odeint's runge_kutta_dopri5) or "DOP853" (Dormand-Prince 8(5,3), the speed goal's
baseline), error checked on a 60 s grid (dense output). Prints one JSON line: wall time, steps,
results, the final angle at the last grid point (= the end of the run). Run with Debian's /usr/bin/python3 (python3-scipy).
"""
import argparse
import json
import math
import time

import numpy as np
from scipy.integrate import DOP853, RK45, solve_ivp
from scipy.optimize import brentq

GM = 3.986004418e14
MU0_4PI = 1e-7
M_DP = 7.788e22
R = 7671e3
L = 5000.0
AREA = math.pi * 1e-6
RESISTIVITY = 27.4e-9
DENSITY = 2700.0

M_C = DENSITY * AREA * L
RES_I = RESISTIVITY * L / AREA
B = MU0_4PI * M_DP / R**3
W = math.sqrt(GM / R**3)
CRIT = B * B * L * R / (2 * M_C * W)


def eq10(res_u):
    k = 3 * B * B * L / (2 * M_C * (res_u + RES_I))

    def f(t, y):
        th, v = y
        rate = v * W
        acc = -3 * W * W * math.sin(th) * math.cos(th) - k * (R * W * math.cos(th) + 0.5 * L * (W + rate))
        return [rate, acc / W]

    return f


class Counting:
    """Counts accepted steps: solve_ivp calls _step_impl once per accepted step."""
    steps = 0


class CountingRK45(RK45):
    def _step_impl(self):
        Counting.steps += 1
        return super()._step_impl()


class CountingDOP853(DOP853):
    def _step_impl(self):
        Counting.steps += 1
        return super()._step_impl()


def g(th, res_u):
    c = CRIT / (res_u + RES_I)
    return math.sin(th) * math.cos(th) + c * (math.cos(th) + L / (2 * R))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--days", type=float, default=400.0)
    ap.add_argument("--rtol", type=float, default=1e-10)
    ap.add_argument("--method", default="RK45")
    a = ap.parse_args()

    th0 = brentq(g, math.radians(-85), math.radians(-80), args=(101.2,), xtol=1e-15)
    target = brentq(g, math.radians(-20), math.radians(-10), args=(545.8,), xtol=1e-15)
    t_end = a.days * 86400.0
    # the 60 s check grid, end point included
    grid = np.linspace(0.0, t_end, int(round(t_end / 60.0)) + 1)
    method = {"RK45": CountingRK45, "DOP853": CountingDOP853}.get(a.method, a.method)
    t0 = time.perf_counter()
    c0 = time.process_time()
    sol = solve_ivp(eq10(545.8), (0.0, t_end), [th0, 0.0], method=method, rtol=a.rtol,
                    atol=a.rtol, t_eval=grid)
    err = np.abs(np.remainder(sol.y[0] - target + math.pi, 2 * math.pi) - math.pi)
    res = {}
    for name, thr in (("5deg", 5.0), ("1deg", 1.0), ("0p1deg", 0.1)):
        above = np.nonzero(err > math.radians(thr))[0]
        res["last_above_" + name + "_days"] = float(sol.t[above[-1]] / 86400.0) if above.size else 0.0
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    print(json.dumps({
        "solver": "scipy.solve_ivp " + a.method, "scipy_ok": bool(sol.success), "days": a.days,
        "rtol": a.rtol, "wall_s": wall, "cpu_s": cpu, "nfev": int(sol.nfev), "steps": Counting.steps,
        "steps_est": int(sol.nfev // (12 if a.method == "DOP853" else 6)),
        "start_deg": math.degrees(th0), "target_deg": math.degrees(target),
        "max_theta_deg": float(np.degrees(sol.y[0].max())),
        "final_theta_deg": float(np.degrees(sol.y[0][-1])), "final_t_s": float(sol.t[-1]), **res}))


if __name__ == "__main__":
    main()
