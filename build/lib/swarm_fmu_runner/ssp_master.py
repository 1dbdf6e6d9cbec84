"""Run an SSP archive with fmpy: a small fixed-step master, two ways of coupling the FMUs.

``ordered``: at every t_k the connected inputs are set and the outputs read level by level of
  the variable dependency graph (connections, plus each FMU's ModelStructure dependencies), so
  a direct-feedthrough output is read only after the inputs it depends on were set at t_k; then
  every FMU steps. For this project's archives that is swarm-run's sampled-data loop.
``jacobi``: the coupling of fixed-step masters such as libcosim's and Ecos's: outputs are read
  only after the step; every FMU steps with inputs taken from the outputs read at the end of the
  previous step. Every direct-feedthrough path (controller: state -> torque; controller.s ->
  network -> controller) gains one step of lag. Our FMUs compute their outputs from the values
  set so far already in Initialization Mode, so the tools' initial exchange gives consistent
  values at t_0: emulated by one exchange in dependency order in Initialization Mode (this
  matches libcosim 0.0.6 and Ecos 0.7.2 to 1e-14).
``jacobi-zero-start``: ``jacobi`` without that first exchange (the first step runs with the
  outputs published at exitInitializationMode, before any input was connected): what a master
  that does no initial exchange sees.

Recorded: the named outputs at t_0 .. t_n, as the master sees them at t_k (before the step).
"""
from __future__ import annotations

import shutil
import tempfile
import zipfile
from collections import defaultdict
from pathlib import Path

import numpy as np
from fmpy import extract

from swarm_fmu_runner.fmi import Fmu, Instance

from swarm_fmu.ssp.read import read_ssp

COUPLINGS = ("ordered", "jacobi", "jacobi-zero-start")


def _levels(wiring, fmus):
    """Level of every (element, variable) node: 1 + the highest level of what it depends on."""
    deps = defaultdict(list)                          # node -> nodes it depends on
    for c in wiring.connections:
        deps[(c.end_element, c.end_connector)].append((c.start_element, c.start_connector))
    connected_in = set(deps)
    for comp in wiring.components:
        md = fmus[comp.name].md
        inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        for u in md.outputs:
            on = inputs if u.dependencies is None else [v.name for v in u.dependencies]
            deps[(comp.name, u.variable.name)] = [(comp.name, v) for v in on if (comp.name, v) in connected_in]
    level = {}

    def visit(node, path=()):
        if node not in level:
            if node in path:
                raise ValueError(f"algebraic loop through {node}")
            level[node] = 1 + max((visit(d, path + (node,)) for d in deps[node]), default=-1)
        return level[node]
    for node in list(deps):
        visit(node)
    return level


class SspMaster:
    """The archive's components as fmpy instances, parameters from its .ssv files, initialized."""

    def __init__(self, archive, coupling="ordered"):
        if coupling not in COUPLINGS:
            raise ValueError(f"coupling must be one of {COUPLINGS}, got {coupling!r}")
        self.coupling = coupling
        self.wiring, _ = read_ssp(archive)
        self._tmp = Path(tempfile.mkdtemp(prefix="swarm_fmu_sspm_"))
        with zipfile.ZipFile(archive) as z:
            z.extractall(self._tmp / "ssp")
        models, self.instances = {}, {}
        for comp in self.wiring.components:
            if comp.model not in models:
                src = self._tmp / "ssp" / "resources" / f"{comp.model}.fmu"
                models[comp.model] = Fmu(extract(str(src), str(self._tmp / comp.model)))
            inst = self.instances[comp.name] = Instance(models[comp.model], comp.name)
            inst.setup(0.0, self.wiring.t_end)
            inst.set_parameters(dict(comp.parameters))
        self._plan()
        self.vals = [0.0] * len(self.slots)
        if coupling == "jacobi":                     # the tools' initial exchange, in Initialization Mode
            self._exchange(("get", "set"))
        for inst in self.instances.values():
            inst.exit_initialization()

    def _plan(self):
        """Per level, per element: one reader of outputs, one writer of inputs (value slots)."""
        fmus = {name: inst.fmu for name, inst in self.instances.items()}
        level = _levels(self.wiring, fmus)
        src = {(c.end_element, c.end_connector): (c.start_element, c.start_connector)
               for c in self.wiring.connections}
        outs = sorted(set(src.values()), key=lambda n: level[n])
        self.slots = {node: i for i, node in enumerate(outs)}
        groups = defaultdict(lambda: defaultdict(list))   # (level, kind) -> element -> nodes
        for node in outs:
            groups[(level[node], "get")][node[0]].append(node)
        for node in src:
            groups[(level[node], "set")][node[0]].append(node)
        self.actions = []
        for (_, kind), by_el in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1] == "get")):
            for el, nodes in by_el.items():
                inst, names = self.instances[el], [n[1] for n in nodes]
                if kind == "get":
                    self.actions.append(("get", inst.real_reader(names), [self.slots[n] for n in nodes]))
                else:
                    self.actions.append(("set", inst.real_writer(names), [self.slots[src[n]] for n in nodes]))
        self.steppers = [inst.stepper() for inst in self.instances.values()]

    def _exchange(self, kinds):
        vals = self.vals
        for kind, f, idx in self.actions:
            if kind not in kinds:
                continue
            if kind == "get":
                for i, v in zip(idx, f()):
                    vals[i] = v
            else:
                f([vals[i] for i in idx])

    def run(self, n_steps: int, record) -> np.ndarray:
        """Step n_steps times from t = 0 (once per master); returns the recorded outputs,
        shape (n_steps + 1, len(record)), row k at t_k as the master sees it before the step."""
        h = self.wiring.h
        readers = [self.instances[el].real_reader([var]) for el, var in record]
        ordered, rows = self.coupling == "ordered", []
        if not ordered:
            self._exchange(("get",))                 # outputs after exitInitializationMode
        for k in range(n_steps + 1):
            if ordered:
                self._exchange(("get", "set"))       # level by level: inputs before the outputs they feed
            rows.append([r()[0] for r in readers])
            if k == n_steps:
                break
            if not ordered:
                self._exchange(("set",))             # all inputs from the outputs read after the last step
            for step in self.steppers:
                step(k * h, h)
            if not ordered:
                self._exchange(("get",))
        return np.array(rows)

    def close(self):
        for inst in self.instances.values():
            inst.terminate_and_free()
        shutil.rmtree(self._tmp, ignore_errors=True)
