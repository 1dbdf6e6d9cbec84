"""Planning a sweep: run k -> the ``--set`` overrides that make it, and the values it drew.

Run k = grid point k // runs, replicate k % runs. Its random draws come from
``SeedSequence(sweep.seed, spawn_key=(k, d, what))`` (d: the dispersion's place in the list,
what: the satellite or link), so a run is re-made from its index alone, and adding a
dispersion or a satellite does not change the other draws. Its seed (summary.csv ``seed``,
the run's ``simulation.seed``) is ``SeedSequence(sweep.seed, spawn_key=(k,))``'s first
32-bit word.

The run's scenario is the sweep file loaded with ``[*cli --set, "sweep=null", *grid,
"simulation.seed=...", *d0 pins, *dispersions]``: an ordinary scenario, re-runnable with
plain ``swarm-run FILE --set ...`` from the ``overrides`` column.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np
import yaml

from swarm_fmu.scenario.draws import random_mrp, scale_dJ, scale_moments, stream
from swarm_fmu.scenario.loader import load_scenario


class PlanError(ValueError):
    """A sweep that cannot be planned for this scenario (reported before anything runs)."""


@dataclass(frozen=True)
class RunPlan:
    index: int
    seed: int
    grid: dict = field(default_factory=dict)          #: path -> value (this grid point)
    values: dict = field(default_factory=dict)        #: column -> float, what was drawn
    overrides: tuple[str, ...] = ()                   #: after the CLI's --set


def run_seed(master: int, k: int) -> int:
    return int(np.random.SeedSequence(master, spawn_key=(k,)).generate_state(1, np.uint32)[0])


def yaml_value(v) -> str:
    """v as a one-line YAML flow value that reads back exactly (floats by repr)."""
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if v is None:
        return "null"
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(v):
            raise PlanError(f"non-finite value {v!r}")
        return repr(float(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(yaml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))}: {yaml_value(x)}" for k, x in v.items()) + "}"
    raise PlanError(f"cannot write {type(v).__name__} as YAML")


def _columns(name: str, value) -> dict:
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        return {name: float(a)}
    return {f"{name}[{','.join(str(i + 1) for i in ix)}]": float(a[ix]) for ix in np.ndindex(a.shape)}


class Planner:
    """Plans the runs of ``scenario.sweep``; one base scenario is loaded per grid point."""

    def __init__(self, scenario):
        if scenario.source_path is None:
            raise PlanError("a sweep needs a scenario file")
        self.scenario, self.sweep = scenario, scenario.sweep
        self.path = scenario.source_path
        # --set sweep.* (e.g. sweep.only=K) chooses runs; it is not part of any run
        self.cli = tuple(o for o in scenario.overrides if o.split("=", 1)[0].split(".")[0].strip() != "sweep")
        self._bases: dict = {}

    def grid_overrides(self, k: int) -> list[str]:
        return [f"{p}={yaml_value(v)}" for p, v in self.sweep.grid_point(k)]

    def base(self, k: int):
        """The scenario of run k's grid point, without dispersions (ScenarioError if invalid)."""
        g = k // self.sweep.runs
        if g not in self._bases:
            self._bases[g] = load_scenario(self.path, [*self.cli, "sweep=null", *self.grid_overrides(k)])
        return self._bases[g]

    def plan(self, k: int) -> RunPlan:
        sw = self.sweep
        if not 0 <= k < sw.total:
            raise PlanError(f"run {k} does not exist (the sweep has {sw.total} runs)")
        base = self.base(k)
        seed = run_seed(sw.seed, k)
        ov = ["sweep=null", *self.grid_overrides(k), f"simulation.seed={seed}"]
        if sw.dispersions and not sw.redesign_d0:
            ov += [f"satellites.{s.name}.controller.d0={s.controller.d0!r}" for s in base.satellites]
        values: dict = {}
        for d in sw.dispersions:
            ov += getattr(self, f"_{d.kind}")(d, base, k, values)
        return RunPlan(index=k, seed=seed, grid=dict(sw.grid_point(k)), values=values, overrides=tuple(ov))

    def overrides(self, plan: RunPlan) -> list[str]:
        """Every override of the run, the CLI's first."""
        return [*self.cli, *plan.overrides]

    def load(self, plan: RunPlan):
        return load_scenario(self.path, self.overrides(plan))

    # ---- one method per dispersion kind: overrides, and the drawn values into `values` -------
    def _sats(self, d, base):
        names = [s.name for s in base.satellites]
        if d.satellites is not None:
            unknown = [n for n in d.satellites if n not in names]
            if unknown:
                raise PlanError(f"sweep.disperse.{d.index}: no satellite named {', '.join(unknown)}")
        return [s for s in base.satellites if d.satellites is None or s.name in d.satellites]

    def _inertia(self, d, base, k, values):
        out = []
        for s in self._sats(d, base):
            rng = stream(self.sweep.seed, k, d.index, s.name)
            try:
                if d.mode == "dJ_scale":
                    J, drawn = scale_dJ(s.J0, s.dJ, d.draw, rng)
                else:
                    J, drawn = scale_moments(s.J, d.draw, d.rotate_deg, rng)
            except ValueError as exc:
                raise PlanError(f"sweep.disperse.{d.index} ({s.name}): {exc}") from None
            dJ = J - np.asarray(s.J0, dtype=float)
            out.append(f"satellites.{s.name}.dJ={yaml_value(dJ)}")
            for key, x in drawn.items():     # "moment_scale[2]" -> "moment_scale.sat1[2]"
                name, bracket, rest = key.partition("[")
                values[f"{name}.{s.name}{bracket}{rest}"] = float(x)
        return out

    def _disturbance(self, d, base, k, values):
        out = []
        for s in self._sats(d, base):
            rng = stream(self.sweep.seed, k, d.index, s.name)
            f = np.array([d.draw.sample(rng) for _ in range(3 if d.mode == "component" else 1)])
            dist = np.asarray(s.disturbance, dtype=float) * f
            out += [f"satellites.{s.name}.disturbance={yaml_value(dist)}",
                    f"satellites.{s.name}.disturbance_scale=1"]
            values.update(_columns(f"disturbance_scale.{s.name}", f if d.mode == "component" else f[0]))
        return out

    def _attitude(self, d, base, k, values):
        out = []
        for s in self._sats(d, base):
            sigma = random_mrp(stream(self.sweep.seed, k, d.index, s.name))
            out.append(f"satellites.{s.name}.sigma0={yaml_value(sigma)}")
            values.update(_columns(f"sigma0.{s.name}", sigma))
        return out

    def _delay(self, d, base, k, values):
        links = base.network.links
        if not links:
            return []
        net = (yaml.safe_load(base.effective_text) or {}).get("network") or {}
        generated = net.get("topology") is not None
        if generated and d.mode == "link":
            raise PlanError(f"sweep.disperse.{d.index}: delay per: link needs explicit network.links "
                            "(a generated topology shares one delay expression; use per: swarm)")
        if d.mode == "swarm":
            f = d.draw.sample(stream(self.sweep.seed, k, d.index, "swarm"))
            values["delay_scale"] = float(f)
            if generated:
                return [f"network.link_defaults.delay={json.dumps(f'{f!r}*({links[0].delay.source})')}"]
            return [f"network.links.{n}.delay={json.dumps(f'{f!r}*({lk.delay.source})')}"
                    for n, lk in enumerate(links)]
        out = []
        for n, lk in enumerate(links):
            f = d.draw.sample(stream(self.sweep.seed, k, d.index, f"{lk.sender_name}->{lk.receiver_name}"))
            values[f"delay_scale.{lk.sender_name}-{lk.receiver_name}"] = float(f)
            out.append(f"network.links.{n}.delay={json.dumps(f'{f!r}*({lk.delay.source})')}")
        return out

    def _set(self, d, base, k, values):
        if ".*." not in f".{d.path}.":
            x = d.draw.sample(stream(self.sweep.seed, k, d.index, "value"))
            values.update(_columns(d.path, x))
            return [f"{d.path}={yaml_value(x)}"]
        out = []
        for s in base.satellites:
            path = d.path.replace("satellites.*.", f"satellites.{s.name}.", 1)
            x = d.draw.sample(stream(self.sweep.seed, k, d.index, s.name))
            values.update(_columns(path, x))
            out.append(f"{path}={yaml_value(x)}")
        return out
