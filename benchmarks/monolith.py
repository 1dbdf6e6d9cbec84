"""An independent monolithic implementation of the paper's model, vectorised over satellites.

Benchmark-only baseline (issue 15): the same sampled-data loop as the master (s_i at t_k, the
delayed and weighted coordination sums, the torque held over [t_k, t_k + h], one RK4 step of the
dynamics and of the reference with the MRP shadow switch), written from the equations with
numpy on arrays of shape (N, 3) and (N, 3, 3), not from the project's core. It takes from the
project only the scenario's numbers (load_scenario: inertias, gains, d0, initial states) and, for
the network, the paper's delay and weight formulas (coded here) or, for other scenarios, the
grid tables of the network expressions (swarm_fmu.network.make.evaluate).

Run alone (what bench_vs_monolith.py times as a whole process):
    .venv/bin/python benchmarks/monolith.py scenarios/paper.yaml [--t-end 100]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

SNAP = 1e-9   # steps: a delayed time this close to a grid time reads that sample


def _cross(a, b):
    return np.stack((a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]), axis=-1)


def _dot(a, b):
    return (a * b).sum(-1)


def _mv(M, v):
    """(N, 3, 3) @ (N, 3) -> (N, 3)."""
    return (M @ v[..., None])[..., 0]


def _G(s, w):
    """sigma_dot = 1/4 [(1 - |s|^2) w + 2 s x w + 2 s (s.w)]."""
    n2 = _dot(s, s)[..., None]
    return 0.25 * ((1.0 - n2) * w + 2.0 * _cross(s, w) + 2.0 * s * _dot(s, w)[..., None])


def _Ginv(s, v):
    """G(s)^-1 v = 16 / (1 + |s|^2)^2 G(s)^T v."""
    n2 = _dot(s, s)[..., None]
    return 4.0 / (1.0 + n2) ** 2 * ((1.0 - n2) * v - 2.0 * _cross(s, v) + 2.0 * s * _dot(s, v)[..., None])


def _Gdot(s, sd, w):
    return 0.5 * (-_dot(s, sd)[..., None] * w + _cross(sd, w) + sd * _dot(s, w)[..., None]
                  + s * _dot(sd, w)[..., None])


def _shadow(s):
    n2 = _dot(s, s)[..., None]
    return np.where(n2 > 1.0, -s / n2, s)


def _dcm(s):
    """C_BN of sigma_BN, (N, 3) -> (N, 3, 3)."""
    n2 = _dot(s, s)[..., None, None]
    X = np.zeros(s.shape[:-1] + (3, 3))
    X[..., 0, 1], X[..., 0, 2], X[..., 1, 2] = -s[..., 2], s[..., 1], -s[..., 0]
    X[..., 1, 0], X[..., 2, 0], X[..., 2, 1] = s[..., 2], -s[..., 1], s[..., 0]
    return np.eye(3) + (8.0 * X @ X - 4.0 * (1.0 - n2) * X) / (1.0 + n2) ** 2


def _relative(b, r):
    """sigma_BR of sigma_BN (N, 3) and sigma_RN (3,), short set."""
    nr, nb = _dot(r, r), _dot(b, b)[..., None]
    den = 1.0 + nr * nb + 2.0 * _dot(b, r)[..., None]
    x = ((1.0 - nr) * b - (1.0 - nb) * r + 2.0 * _cross(b, np.broadcast_to(r, b.shape))) / den
    return _shadow(x)


class Paper:
    """The network of scenarios/paper.yaml from its formulas: T_ij = T12(t) + offset, k^j_ij(t) =
    k212(t - lag), k^i_ij = 6, k^s_ij = k^j_ij / 100 (docs/model.md, "Network")."""
    #            from to  delay offset  k_j lag
    LINKS = [(2, 1, 0.0, 0.0), (3, 1, -0.1, 1.0), (4, 1, 0.1, 1.3), (1, 2, -0.2, 2.2),
             (3, 2, -0.3, 0.3), (4, 2, -0.5, 0.6), (1, 3, 0.4, 2.0), (2, 3, -0.6, 0.4),
             (4, 3, 0.3, 2.6), (1, 4, 0.2, 3.0), (2, 4, -0.4, 1.7), (3, 4, -0.7, 0.8)]

    @classmethod
    def tables(cls, t):
        t = t[:, None]
        off = np.array([o for _, _, o, _ in cls.LINKS])
        lag = np.array([g for _, _, _, g in cls.LINKS])
        T12 = 0.8 + 0.5 * np.sin(t / 10) * np.cos(t / 5)
        kj = 4.0 * (np.mod(t - lag, 7) <= 6)
        return (np.array([a - 1 for a, *_ in cls.LINKS]), np.array([b - 1 for _, b, *_ in cls.LINKS]),
                T12 + off, np.full_like(kj, 6.0), kj, kj / 100)


def scenario_tables(sc, n):
    from swarm_fmu.network.make import evaluate
    tab = evaluate(sc, 0, n + 1)
    links = sc.network.links
    names = [s.name for s in sc.satellites]
    snd = np.array([names.index(l.sender_name) for l in links])
    rcv = np.array([names.index(l.receiver_name) for l in links])
    return snd, rcv, tab["delay"], tab["k_i"], tab["k_j"], tab["k_s"]


def simulate(sc, n_steps=None, network=None, record_every=1):
    """Step the swarm n_steps (default the scenario's); returns (k, sigma, omega) recorded every
    record_every steps (arrays (K,), (K, N, 3), (K, N, 3)) at t_k, before the step from t_k."""
    sim = sc.simulation
    h, n = sim.h, sim.n_steps if n_steps is None else n_steps
    if sim.substeps != 1 or sc.faults is not None:
        raise ValueError("the monolith does one RK4 step per h and no faults")
    sats = sc.satellites
    N = len(sats)
    J = np.array([s.J for s in sats], dtype=float)
    Jinv = np.linalg.inv(J)
    J0 = np.array([s.J0 for s in sats], dtype=float)
    dist = np.array([s.disturbance for s in sats], dtype=float)
    ctl = [s.controller for s in sats]
    a = np.array([c.a if c.manifold != "tsm" else 0.0 for c in ctl])[:, None]
    b = np.array([c.b if c.manifold != "lsm" else 0.0 for c in ctl])[:, None]
    al = np.array([c.alpha for c in ctl])[:, None]
    eps = np.array([c.eps for c in ctl])[:, None]
    d0 = np.array([c.d0 for c in ctl])[:, None]
    umax = np.array([np.inf if c.u_max is None else c.u_max for c in ctl])[:, None]
    if any(c.boundary_layer for c in ctl):
        raise ValueError("the monolith implements the exact sgn (boundary_layer 0)")
    r1 = (2.0 - al) * eps ** (al - 1.0)
    r2 = (al - 1.0) * eps ** (al - 2.0)
    sigma = _shadow(np.array([s.sigma0 for s in sats], dtype=float))
    omega = np.array([s.omega0 for s in sats], dtype=float)
    ref = sc.reference
    A, P, F = (np.array(x, dtype=float) for x in (ref.amplitude, ref.period, ref.phase))
    sd = _shadow(np.array(ref.sigma0, dtype=float))

    # the network on the grid: per step and link, the delayed sample's two grid rows and fraction
    tk = np.arange(n + 1) * h
    snd, rcv, T, ki, kj, ks = Paper.tables(tk) if network == "paper" else scenario_tables(sc, n)
    L = snd.size
    x = np.arange(n + 1)[:, None] - np.maximum(T, 0.0) / h
    xr = np.rint(x)
    x = np.maximum(np.where(np.abs(x - xr) < SNAP, xr, x), 0.0)
    i0 = np.floor(x).astype(np.int64)
    i1 = np.minimum(i0 + 1, np.arange(n + 1)[:, None])
    fr = (x - i0)[..., None]
    K = np.zeros((n + 1, N))
    np.add.at(K, (slice(None), rcv), ki)          # K_i counts every link, on or off
    on = kj != 0.0
    ksn = np.where(on, ks, 0.0)
    R = np.zeros((N, L))
    R[rcv, np.arange(L)] = 1.0                    # receiver sums as one product
    hist = np.empty((n + 1, N, 3))

    keep = list(range(0, n + 1, record_every))
    out_s, out_w = np.empty((len(keep), N, 3)), np.empty((len(keep), N, 3))
    j = 0
    for k in range(n + 1):
        t = tk[k]
        if k % record_every == 0:
            out_s[j], out_w[j] = sigma, omega
            j += 1
        # tracking error, s_i, and the own-state terms of the law at t_k
        wd = A * np.cos(t / P + F)
        wdd = -A / P * np.sin(t / P + F)
        se = _relative(sigma, sd)
        Me = _dcm(se)
        wdb, wddb = Me @ wd, Me @ wdd
        we = omega - wdb
        sed = _G(se, we)
        ax = np.abs(se)
        big = ax >= eps
        p = np.where(big, ax, 1.0) ** (al - 1.0)
        sig = np.where(big, p * se, r1 * se + r2 * se * ax)
        dsig = np.where(big, al * p, r1 + 2.0 * r2 * ax)
        s = sed + a * se + b * sig
        q = _Gdot(se, sed, we) + (a + b * dsig) * sed
        ff = _cross(omega, _mv(J0, omega)) + _mv(J0, wddb - _cross(we, wdb))
        hist[k] = s
        if k == n:
            break
        # the network: s_j(t_k - T_ij) interpolated on the grid, weighted, summed per receiver
        g0, g1 = hist[i0[k], snd], hist[i1[k], snd]
        v = g0 + fr[k] * (g1 - g0)
        S = R @ (kj[k][:, None] * v)
        Phi = R @ (ksn[k] * np.sqrt(np.sqrt(_dot(v, v))))
        # the torque, held over the step
        vv = q + (d0 + Phi[:, None]) * np.sign(s) + K[k][:, None] * s - S
        u = np.clip(ff - _mv(J0, _Ginv(se, vv)), -umax, umax)
        tau = u + dist
        # RK4 of the rigid bodies and of the reference, then the shadow switch
        def f(sg, w):
            return _G(sg, w), _mv(Jinv, tau - _cross(w, _mv(J, w)))
        k1s, k1w = f(sigma, omega)
        k2s, k2w = f(sigma + 0.5 * h * k1s, omega + 0.5 * h * k1w)
        k3s, k3w = f(sigma + 0.5 * h * k2s, omega + 0.5 * h * k2w)
        k4s, k4w = f(sigma + h * k3s, omega + h * k3w)
        sigma = _shadow(sigma + h / 6.0 * (k1s + 2.0 * (k2s + k3s) + k4s))
        omega = omega + h / 6.0 * (k1w + 2.0 * (k2w + k3w) + k4w)
        wm, we2 = A * np.cos((t + 0.5 * h) / P + F), A * np.cos((t + h) / P + F)
        c1 = _G(sd, wd)
        c2 = _G(sd + 0.5 * h * c1, wm)
        c3 = _G(sd + 0.5 * h * c2, wm)
        c4 = _G(sd + h * c3, we2)
        sd = _shadow(sd + h / 6.0 * (c1 + 2.0 * (c2 + c3) + c4))
    return np.array(keep[:j]), out_s[:j], out_w[:j]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario")
    ap.add_argument("--t-end", type=float)
    ap.add_argument("--record-every", type=int, default=10)
    args = ap.parse_args(argv)
    from swarm_fmu.scenario.loader import load_scenario
    sc = load_scenario(args.scenario, [f"simulation.t_end={args.t_end}"] if args.t_end else [])
    net = "paper" if Path(args.scenario).stem == "paper" else None
    k, s, w = simulate(sc, network=net, record_every=args.record_every)
    print(f"{len(k)} records, final |sigma_1| = {np.linalg.norm(s[-1, 0]):.6f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
