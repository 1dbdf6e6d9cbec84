"""The FMU engine: the swarm's wiring (swarm_fmu.wiring) as FMI instances, stepped in the order
the FMUs' declared dependencies give.

Every component of the wiring but the network (the master's own block) becomes one instance,
of a built-in FMU or of the user's FMU that fills its role, with its parameters. The
connections are compiled once into a schedule: an output is read as soon as every connected
input it depends on (ModelStructure) has been set this step, and a connection's value is set
as soon as its source was read. The schedule splits where the network's outputs are needed:
``sliding(t)`` runs everything that does not depend on them and returns every s_i(t_k);
``actuate(rows)`` delivers the network's coordination rows and runs the rest. For the built-in
FMUs this is reference and dynamics outputs -> controller state inputs -> s (and the tracking
outputs) -> network -> coordination inputs -> torque -> dynamics, with one getReal / setReal
per FMU and direction. A direct-feedthrough cycle among the FMUs is refused before the run.
"""
from __future__ import annotations

import hashlib
import shutil
import tempfile
from pathlib import Path

from fmpy import extract

from swarm_fmu.wiring import CTL_OUT, DYN_OUT, REF_OUT, SLIDING, TORQUE_APPLIED, TORQUE_IN, swarm_wiring
from swarm_fmu.wiring.check import OBSERVED, FmuInterfaceError

from .fmi import Fmu, Instance
from .plant import TORQUE


class WiringCycle(FmuInterfaceError):
    """Outputs that depend, through the FMUs' direct feedthrough, on themselves."""


def _deps(fmu: Fmu) -> dict[str, set | None]:
    """Output name -> names of the inputs it depends on directly (None: on every input)."""
    out = {}
    for u in fmu.md.outputs:
        d = u.dependencies
        out[u.variable.name] = None if d is None else {v.name for v in d}
    return out


class FmuPlant:
    """The swarm's FMUs behind the three calls the master makes each step."""

    engine = "fmu"

    def __init__(self, scenario, fmu_paths: dict, wiring=None):
        self._tmp = Path(tempfile.mkdtemp(prefix="swarm_fmu_run_"))
        self.instances: list[Instance] = []
        self.wiring = wiring = wiring or swarm_wiring(scenario)
        comps = [c for c in wiring.components if c.role != "network"]
        fmus = {}
        self.sources = {}                   #: model name -> {guid, sha256} of every FMU used
        for c in comps:
            src = c.fmu if c.fmu is not None else fmu_paths[c.model]
            if src not in fmus:
                fmus[src] = f = Fmu(extract(str(src), str(self._tmp / f"fmu{len(fmus)}")))
                self.sources[f.md.modelName] = {"guid": f.md.guid,
                                                "sha256": hashlib.sha256(Path(src).read_bytes()).hexdigest()}
        self.by_name = {}
        for c in comps:
            fmu = fmus[c.fmu if c.fmu is not None else fmu_paths[c.model]]
            params = {k: v for k, v in c.parameters if k in fmu.variables}
            self.by_name[c.name] = (c, self._new(fmu, c.instance_name, params))
        self.steps = [inst.stepper() for _, inst in self.by_name.values()]
        try:
            self._compile(scenario)
            for inst in self.instances:
                inst.exit_initialization()
        except BaseException:
            self.close()
            raise
        self.x = self.ref = self.out = None

    def _new(self, fmu, name, params):
        inst = Instance(fmu, name)
        self.instances.append(inst)
        inst.setup(0.0)
        inst.set_parameters(params)
        return inst

    # ---- the schedule ---------------------------------------------------------------------------
    def _compile(self, scenario):
        wiring, by_name = self.wiring, self.by_name
        slot = {}                                     # (element, role connector) -> index in vals

        def slot_of(key):
            if key not in slot:
                slot[key] = len(slot)
            return slot[key]

        fault = {c.name: any(k == c.fmi_name("actuator_fail_time") for k, _ in c.parameters)
                 for c, _ in by_name.values()}
        wanted = {}                                   # element -> role output connectors to read
        for c, inst in by_name.values():
            outs = set()
            if c.role in OBSERVED:
                for base in OBSERVED[c.role]:
                    outs.update(v for v in (CTL_OUT + SLIDING + DYN_OUT + REF_OUT) if v.partition("[")[0] == base)
                if c.role == "dynamics" and fault[c.name]:
                    outs.update(TORQUE_APPLIED)
            else:                                     # extra components: every output, for the log
                outs.update(v.name for v in inst.fmu.md.modelVariables if v.causality == "output"
                            and v.type == "Real" and not c.rename)
            wanted[c.name] = outs
        feeds = {}                                    # (element, input) -> (source element, output)
        for k in wiring.connections:
            feeds[(k.end_element, k.end_connector)] = (k.start_element, k.start_connector)
            if k.start_element != "network":
                wanted.setdefault(k.start_element, set()).add(k.start_connector)
        deps = {}                                     # (element, output) -> connected inputs it needs
        for name, (c, inst) in by_name.items():
            d = _deps(inst.fmu)
            lag = c.entry is not None and getattr(c.entry, "accept_lag", False)
            ins = {i for (e, i) in feeds if e == name}
            for o in wanted[name]:
                fo = c.fmi_name(o)
                need = d.get(fo, set())
                if need is None:
                    got = set(ins)
                else:
                    got = {i for i in ins if c.fmi_name(i) in need}
                if lag and c.role == "controller" and o.partition("[")[0] in ("s", "sigma_BR", "omega_BR_B", "theta_err_deg"):
                    got = {i for i in got if not i.startswith("coord_")}
                deps[(name, o)] = got
        done_in, done_out = set(), set()
        network_outputs = {(k.start_element, k.start_connector) for k in wiring.connections
                           if k.start_element == "network"}
        phases, ops = [], []
        phase_b = False
        while True:
            ready = [(e, o) for (e, o), need in deps.items() if (e, o) not in done_out
                     and all((e, i) in done_in for i in need)]
            if ready:
                groups = {}
                for e, o in sorted(ready, key=lambda x: (list(by_name).index(x[0]), x[1])):
                    groups.setdefault(e, []).append(o)
                for e, outs in groups.items():
                    outs = _natural(outs)
                    ops.append(("get", e, outs, [slot_of((e, o)) for o in outs]))
                    done_out.update((e, o) for o in outs)
            pending = {}
            for (e, i), src in feeds.items():
                if (e, i) in done_in or e == "network":
                    continue
                if src in done_out or (phase_b and src in network_outputs):
                    pending.setdefault(e, []).append(i)
            for e, ins in pending.items():
                ins = _natural(ins)
                ops.append(("set", e, ins, [slot_of(feeds[(e, i)]) for i in ins]))
                done_in.update((e, i) for i in ins)
            if ready or pending:
                continue
            if not phase_b:
                phases.append(ops)
                ops, phase_b = [], True
                for src in sorted(network_outputs):
                    slot_of(src)
                continue
            phases.append(ops)
            break
        left = sorted(set(deps) - done_out)
        if left:
            raise WiringCycle([f"direct-feedthrough cycle: {', '.join(f'{e}.{o}' for e, o in left[:8])}"
                               " cannot be read before inputs that depend on them"])
        self._vals = [0.0] * len(slot)
        self._phase_a = [self._op(op) for op in phases[0]]
        self._phase_b = [self._op(op) for op in phases[1]]
        # the views the master and the sinks read (satellites in scenario order)
        sats = [s.name for s in scenario.satellites]
        comp = {(c.satellite, c.role): c.name for c, _ in by_name.values()}
        self._ref_idx = [slot[("reference", v)] for v in REF_OUT]
        self._x_idx, self._s_idx, self._out_idx, self._coord_idx = [], [], [], []
        for name in sats:
            dyn, ctl = comp[(name, "dynamics")], comp[(name, "controller")]
            self._x_idx.append([slot[(dyn, v)] for v in DYN_OUT])
            self._s_idx.append([slot[(ctl, v)] for v in SLIDING])
            out = [slot[(ctl, v)] for v in CTL_OUT]
            applied = ([slot[(dyn, v)] for v in TORQUE_APPLIED] if fault[dyn]
                       else [slot[feeds[(dyn, v)]] for v in TORQUE_IN])
            out[TORQUE] = applied
            self._out_idx.append(out)
            coord = [k for k in wiring.connections if k.start_element == "network" and k.end_element == ctl]
            self._coord_idx.append([slot[(k.start_element, k.start_connector)] for k in
                                    sorted(coord, key=lambda k: _COORD_ORDER.index(k.end_connector))])
        self.schedule = phases              #: (phase A ops, phase B ops), for tests and docs
        # extra components' outputs, for the log: /sat/<sat>/<component> (or /component/<name>)
        self.extra_topics, self._extra_idx = [], []
        for c, inst in by_name.values():
            if c.role is not None:
                continue
            fields = {}
            for o in _natural(wanted[c.name]):
                if (c.name, o) in slot:
                    fields.setdefault(o.partition("[")[0], []).append(slot[(c.name, o)])
            topic = (f"/sat/{c.satellite}/{c.name[len(c.satellite) + 1:]}" if c.satellite
                     else f"/component/{c.name}")
            self.extra_topics.append((topic, tuple((b, len(ix)) for b, ix in fields.items())))
            self._extra_idx += [i for ix in fields.values() for i in ix]

    def _op(self, op):
        kind, element, names, idx = op
        c, inst = self.by_name[element]
        fmi = [c.fmi_name(n) for n in names]
        vals = self._vals
        a, b = idx[0], idx[-1] + 1
        contiguous = idx == list(range(a, b))
        if kind == "get":
            read = inst.real_reader(fmi)
            if contiguous:
                def get():
                    vals[a:b] = read()
            else:
                def get():
                    for i, v in zip(idx, read()):
                        vals[i] = v
            return get
        write = inst.real_writer(fmi)
        if contiguous:
            return lambda: write(vals[a:b])
        return lambda: write([vals[i] for i in idx])

    # ---- the three calls --------------------------------------------------------------------------
    def sliding(self, t):
        """Plant and reference outputs at t into the controllers; returns every s_i(t)."""
        for op in self._phase_a:
            op()
        v = self._vals
        self.ref = [v[i] for i in self._ref_idx]
        self.x = [[v[i] for i in idx] for idx in self._x_idx]
        return [[v[i] for i in idx] for idx in self._s_idx]

    def actuate(self, coordination):
        """Per-receiver [K, S1, S2, S3, Phi] into the controllers, their torque into the plants.

        out[i][TORQUE] is the torque the dynamics applies (after an actuator fault, or what an
        extra component such as the reaction wheels hands it), not the controller's."""
        v = self._vals
        for idx, row in zip(self._coord_idx, coordination):
            for i, x in zip(idx, row):
                v[i] = x
        for op in self._phase_b:
            op()
        self.out = [[v[i] for i in idx] for idx in self._out_idx]

    def extras(self) -> list[float]:
        """The extra components' outputs at this step, in extra_topics order (for the log)."""
        v = self._vals
        return [v[i] for i in self._extra_idx]

    def advance(self, t, h):
        for step in self.steps:
            step(t, h)

    def close(self):
        for inst in self.instances:
            inst.terminate_and_free()
        shutil.rmtree(self._tmp, ignore_errors=True)

    def logs(self):
        return {inst.name: list(inst.log) for inst in self.instances if inst.log}


_COORD_ORDER = ["coord_K", "coord_S[1]", "coord_S[2]", "coord_S[3]", "coord_Phi"]


def _natural(names):
    """Names in a stable order with vector elements by index (x[1], x[2], ..., x[10])."""
    def key(n):
        base, _, idx = n.partition("[")
        return (base, int(idx[:-1]) if idx else 0)
    return sorted(set(names), key=key)
