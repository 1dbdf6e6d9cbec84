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

The values the schedule moves live in one ctypes double array (:func:`layout`): each get op
reads into a contiguous run of it and each set op sends one, so every op is a single raw
library call on a view into the array (runner/fmi.py), and the phases are flat lists of those
calls (and the few copies a fan-out needs). The views the sinks read (``x``, ``ref``, ``out``)
are taken from the array only when a sink asks.
"""
from __future__ import annotations

import ctypes
import hashlib
import shutil
import tempfile
from functools import partial
from operator import itemgetter
from pathlib import Path

from fmpy import extract

from swarm_fmu.wiring import CTL_OUT, DYN_OUT, REF_OUT, SLIDING, TORQUE_APPLIED, TORQUE_IN, swarm_wiring
from swarm_fmu.wiring.check import OBSERVED, FmuInterfaceError

from .fmi import Fmu, Instance
from .plant import TORQUE
from .plant_layout import _COORD_ORDER, Layout, layout  # noqa: F401 (Layout: importable from here too)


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
        self._do = [inst.stepper(True) for _, inst in self.by_name.values()]   # raw fmi2DoStep calls
        #: raw call -> (instance, FMI function), to name a failing call (_failed)
        self._who = {do: (inst, "fmi2DoStep") for do, (_, inst) in zip(self._do, self.by_name.values())}
        self._one, self._time = ctypes.c_int(1), 0.0   # the time a failing get/set names
        self.steps = []                     #: further steppers step(t, h), after the plant's own FMUs
        try:
            self._compile(scenario)
            for inst in self.instances:
                inst.exit_initialization()
        except BaseException:
            self.close()
            raise

    def _new(self, fmu, name, params):
        inst = Instance(fmu, name)
        self.instances.append(inst)
        inst.setup(0.0)
        inst.set_parameters(params)
        return inst

    # ---- the schedule ---------------------------------------------------------------------------
    def _compile(self, scenario):
        wiring, by_name = self.wiring, self.by_name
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
                    ops.append(("get", e, outs))
                    done_out.update((e, o) for o in outs)
            pending = {}
            for (e, i), src in feeds.items():
                if (e, i) in done_in or e == "network":
                    continue
                if src in done_out or (phase_b and src in network_outputs):
                    pending.setdefault(e, []).append(i)
            for e, ins in pending.items():
                ins = _natural(ins)
                ops.append(("set", e, ins))
                done_in.update((e, i) for i in ins)
            if ready or pending:
                continue
            if not phase_b:
                phases.append(ops)
                ops, phase_b = [], True
                continue
            phases.append(ops)
            break
        left = sorted(set(deps) - done_out)
        if left:
            raise WiringCycle([f"direct-feedthrough cycle: {', '.join(f'{e}.{o}' for e, o in left[:8])}"
                               " cannot be read before inputs that depend on them"])
        lay = layout(phases, feeds)
        self.slots, self.copies = lay.home, lay.copies
        self._buf = buf = (ctypes.c_double * max(lay.size, 1))()
        self.n_values = len(buf)       #: how many doubles values() holds
        self._bytes = memoryview(buf).cast("B").tobytes     # values(): one C copy, no ctypes call
        self._phase_a, self._phase_b = ([f for i, op in enumerate(ops) for f in self._op(p, i, op, buf)]
                                        for p, ops in enumerate(lay.phases))
        self.schedule = lay.phases          #: (phase A ops, phase B ops): (kind, element, names, slots)
        # the views the master and the sinks read (satellites in scenario order): tuples of floats
        slot = lay.home
        sats = [s.name for s in scenario.satellites]
        comp = {(c.satellite, c.role): c.name for c, _ in by_name.values()}
        self._ref_get = _getter([slot[("reference", v)] for v in REF_OUT])
        self._x_get, self._s_get, self._out_get, coord = [], [], [], []
        #: per satellite (scenario order) the slots of its x, s, out and coordination row [K, S1,
        #: S2, S3, Phi] in the values' array (plant_procs' workers copy through them)
        self.slot_rows = rows = {"x": [], "s": [], "out": [], "coord": []}
        #: per satellite the slots of its x, out and s, concatenated (values(): the log's process
        #: gathers a step's states from the values' bytes there)
        self.state_slots = []
        for name in sats:
            dyn, ctl = comp[(name, "dynamics")], comp[(name, "controller")]
            x = [slot[(dyn, v)] for v in DYN_OUT]
            sl = [slot[(ctl, v)] for v in SLIDING]
            out = [slot[(ctl, v)] for v in CTL_OUT]
            out[TORQUE] = ([slot[(dyn, v)] for v in TORQUE_APPLIED] if fault[dyn]
                           else [slot[feeds[(dyn, v)]] for v in TORQUE_IN])
            self._x_get.append(_getter(x))
            self._s_get.append(_getter(sl))
            self._out_get.append(_getter(out))
            self.state_slots.append(tuple(x + out + sl))
            ks = sorted((k for k in wiring.connections if k.start_element == "network" and k.end_element == ctl),
                        key=lambda k: _COORD_ORDER.index(k.end_connector))
            coord.append([slot[(k.start_element, k.start_connector)] for k in ks])
            for key, ix in (("x", x), ("s", sl), ("out", out), ("coord", coord[-1])):
                rows[key].append(ix)
        # a receiver's row [K, S1, S2, S3, Phi] goes in as one slice when its slots are in a row
        self._coord_rng = [(ix[0], ix[-1] + 1) if ix == list(range(ix[0], ix[0] + len(ix))) else ix
                           for ix in coord]
        # extra components' outputs, for the log: /sat/<sat>/<component> (or /component/<name>)
        self.extra_topics, extra = [], []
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
            extra += [i for ix in fields.values() for i in ix]
        self._extra_get = _getter(extra)
        self.ref_slots, self.extra_slots = tuple(slot[("reference", v)] for v in REF_OUT), tuple(extra)

    def values(self) -> bytes:
        """The values' array as it is now, as bytes (native doubles; state_slots, ref_slots and
        extra_slots index it): what x, out, s, ref and extras() read, in one copy (0.2 us here,
        against 2.1 us for ctypes.string_at: timeit, 144 doubles)."""
        return self._bytes()

    def _op(self, phase, index, op, buf):
        """The raw calls of one schedule op: its copies (fan-out), then its get or set."""
        kind, element, names, slots = op
        c, inst = self.by_name[element]
        calls = [partial(_memmove, ctypes.c_void_p(ctypes.addressof(buf) + 8 * dst),
                         ctypes.c_void_p(ctypes.addressof(buf) + 8 * src), ctypes.c_size_t(8 * n))
                 for dst, src, n in self.copies.get((phase, index), ())]
        view = (ctypes.c_double * len(slots)).from_buffer(buf, 8 * slots[0])
        fmi = [c.fmi_name(n) for n in names]
        if kind == "get":
            call, function = inst.real_reader(fmi, view), "fmi2GetReal"
        else:
            call, function = inst.real_writer(fmi, view), "fmi2SetReal"
        self._who[call] = (inst, function)
        return calls + [call]

    # ---- the three calls --------------------------------------------------------------------------
    def sliding(self, t):
        """Plant and reference outputs at t into the controllers; returns every s_i(t)."""
        self.run_phase_a()
        buf = self._buf
        return [g(buf) for g in self._s_get]

    def run_phase_a(self):
        """sliding() without building its result: every s_i(t) is then in the values' array
        (``slot_rows["s"]``)."""
        self._xs = self._outs = None                  # this step's views, built at the first read
        for op in self._phase_a:
            if st := op():                            # copies return None, FMI calls 0 when ok
                self._failed(op, st)

    def actuate(self, coordination):
        """Per-receiver [K, S1, S2, S3, Phi] into the controllers, their torque into the plants.

        out[i][TORQUE] is the torque the dynamics applies (after an actuator fault, or what an
        extra component such as the reaction wheels hands it), not the controller's."""
        buf = self._buf
        for rng, row in zip(self._coord_rng, coordination):
            if type(rng) is tuple:
                buf[rng[0]:rng[1]] = row
            else:
                for i, x in zip(rng, row):
                    buf[i] = x
        self.run_phase_b()

    def run_phase_b(self):
        """actuate() with the coordination rows already in the values' array (``slot_rows["coord"]``)."""
        self._outs = None
        for op in self._phase_b:
            if st := op():
                self._failed(op, st)

    # the views, read from the values' array when a sink first asks in a step (tuples of floats;
    # the MCAP and summary sinks share them)
    _xs = _outs = None
    @property
    def ref(self):
        """[sigma_RN(3), omega_RN_R(3), omega_dot_RN_R(3)] at this step (after sliding)."""
        return self._ref_get(self._buf)

    @property
    def x(self):
        """Per satellite [sigma_BN(3), omega_BN_B(3)] at this step (after sliding)."""
        if self._xs is None:
            buf = self._buf
            self._xs = [g(buf) for g in self._x_get]
        return self._xs

    @property
    def out(self):
        """Per satellite the controller's outputs in CTL_OUT order, the applied torque at
        TORQUE (after actuate)."""
        if self._outs is None:
            buf = self._buf
            self._outs = [g(buf) for g in self._out_get]
        return self._outs

    def extras(self) -> tuple:
        """The extra components' outputs at this step, in extra_topics order (for the log)."""
        return self._extra_get(self._buf)

    def advance(self, t, h):
        tt, hh = ctypes.c_double(t), ctypes.c_double(h)
        one = self._one
        for step in self._do:
            if st := step(tt, hh, one):
                self._failed(step, st, t)
        for step in self.steps:                       # steppers added from outside (tests)
            step(t, h)
        self._time = t + h

    def _failed(self, call, status, t=None):
        inst, function = self._who[call]
        inst.fail(function, status, self._time if t is None else t)

    def close(self):
        for inst in self.instances:
            inst.terminate_and_free()
        shutil.rmtree(self._tmp, ignore_errors=True)

    def logs(self):
        return {inst.name: list(inst.log) for inst in self.instances if inst.log}



#: memmove without a result (copies in a phase's list return None, FMI calls their status)
_memmove = ctypes.CFUNCTYPE(None)(ctypes.cast(ctypes.memmove, ctypes.c_void_p).value)


def _getter(idx):
    """A function of the values' array returning the tuple of its values at `idx`."""
    if len(idx) > 1:
        return itemgetter(*idx)
    if idx:
        i = idx[0]
        return lambda buf: (buf[i],)
    return lambda buf: ()


def _natural(names):
    """Names in a stable order with vector elements by index (x[1], x[2], ..., x[10])."""
    def key(n):
        base, _, idx = n.partition("[")
        return (base, int(idx[:-1]) if idx else 0)
    return sorted(set(names), key=key)
