"""What the sliding manifold asks of the actuator, against the torque limit (a back-of-envelope bound).

On s = 0 the error obeys sigma_e_dot = -(a sigma_e + b sig(sigma_e)^alpha), so the body rate
the manifold demands is omega_e = G(sigma_e)^-1 sigma_e_dot. For an error about one axis of
MRP size x (theta = 4 atan x) that is |omega| = 4 (a x + b x^alpha) / (1 + x^2): about
2.5 rad/s at theta = 106 deg for the paper's a = 0.6, b = 0.8. With |u_k| <= u_max a body of
inertia J needs at least |(J d_omega)_k| / u_max seconds to change its rate by d_omega,
whatever the law does; this module evaluates both for a scenario at t = 0.
"""
from __future__ import annotations

import math

import numpy as np


def manifold_rate(x, a: float, b: float, alpha: float):
    """|omega| (rad/s) the FSM demands for a single-axis error of MRP size x."""
    x = np.asarray(x, dtype=float)
    return 4.0 * (a * x + b * x ** alpha) / (1.0 + x * x)


def demand(scenario) -> list[dict]:
    """Per satellite at t = 0: error, rates, the manifold's demanded rate and the torque-time bound."""
    from swarm_fmu.core import control, reference
    from swarm_fmu.core.mrp import Ginv_times, short
    from swarm_fmu.core.linalg3 import matvec, norm, sym_eigvals
    from swarm_fmu.core.sliding import Manifold, sig

    r = scenario.reference
    motion = reference.ReferenceMotion(tuple(r.amplitude), tuple(r.period), tuple(r.phase))
    sd = short(tuple(r.sigma0))
    wd, wdd = motion.omega(0.0), motion.omega_dot(0.0)
    rows = []
    for sat in scenario.satellites:
        c = sat.controller
        m = Manifold(c.manifold, c.a, c.b, c.alpha, c.eps)
        p = control.ControlParams(sat.J0, m, c.d0, c.u_max, c.boundary_layer)
        tr = control.tracking(p, short(tuple(sat.sigma0)), tuple(sat.omega0), sd, wd, wdd)
        se = tr.sigma_e
        sdot = tuple(-(m.lin * x + m.term * sig(x, m.alpha, m.eps)) for x in se)
        w_req = Ginv_times(se, sdot)
        dw = tuple(a - b for a, b in zip(w_req, tr.omega_e))
        dh = matvec(sat.J, dw)
        xs = np.linspace(1e-3, 1.0, 2000)
        peak = float(np.max(manifold_rate(xs, m.lin, m.term, m.alpha)))
        u = c.u_max
        lam_max = max(sym_eigvals(sat.J))
        rows.append({
            "name": sat.name, "theta0_deg": tr.theta_deg, "omega_e0": norm(tr.omega_e),
            "omega_req0": norm(w_req), "peak_manifold_rate": peak,
            "t_reach_bound_s": (max(abs(x) for x in dh) / u) if u else 0.0,
            "t_brake_peak_s": (lam_max * peak / u) if u else 0.0,
            "u_needed_1s": max(abs(x) for x in dh),   # N m to make the change in 1 s
        })
    return rows


def demand_table(scenario) -> str:
    """Markdown table of :func:`demand`."""
    head = ("| satellite | θ_e(0) deg | ‖ω_e(0)‖ rad/s | ‖ω‖ demanded on s = 0 at t = 0, rad/s "
            "| peak demanded rate over θ, rad/s | ≥ time to reach it at u_max, s | ≥ time to stop from the peak, s |\n"
            "|---|---|---|---|---|---|---|\n")
    body = "".join(
        f"| {r['name']} | {r['theta0_deg']:.1f} | {r['omega_e0']:.2f} | {r['omega_req0']:.2f} "
        f"| {r['peak_manifold_rate']:.2f} | {r['t_reach_bound_s']:.1f} | {r['t_brake_peak_s']:.1f} |\n"
        for r in demand(scenario))
    return head + body


if __name__ == "__main__":  # pragma: no cover
    import sys
    from swarm_fmu.scenario.loader import load_scenario
    print(demand_table(load_scenario(sys.argv[1] if len(sys.argv) > 1 else "scenarios/paper.yaml")))
    print(f"peak rate for a=0.6, b=0.8: {float(np.max(manifold_rate(np.linspace(1e-3, 1, 2000), 0.6, 0.8, 5 / 7))):.3f} rad/s;"
          f" at x = tan(106/4 deg): {float(manifold_rate(math.tan(math.radians(106) / 4), 0.6, 0.8, 5 / 7)):.3f}")
