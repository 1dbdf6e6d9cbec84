"""The ``faults`` section: what goes wrong during a run (docs/scenario-format.md, "Faults").

Network faults (drop-outs, packet loss, delay jitter, silent senders) are resolved to the
scenario's link list, in its order; satellite faults (actuator failure, torque bias) to
satellite indices. The semantics live where they act: ``swarm_fmu.network.faults`` and the
dynamics FMU (``fmus/swarm_fmu_dynamics.py``, mirrored by the direct engine).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..core.grid import first_step_at_or_after
from .fields import Checker, Field, describe
from .model import Vector3
from .positioned import BAD

FAULT_KEYS = ("dropouts", "packet_loss", "jitter", "silent", "actuators")
DROPOUT_KEYS = ("from", "to", "start", "end")
LOSS_KEYS = ("from", "to", "probability")
JITTER_KEYS = ("from", "to", "amplitude")
SILENT_KEYS = ("satellite", "start", "hold")
ACTUATOR_KEYS = ("satellite", "fail_time", "stuck_B", "bias_B")
HOLDS = ("last", "zero")
NEVER = math.inf
ZERO3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Dropout:
    """Link ``link`` (index into Scenario.network.links) delivers nothing for start <= t_k < end."""

    link: int
    start: float             #: s
    end: float               #: s; inf = never resumes


@dataclass(frozen=True)
class Silent:
    """Satellite ``satellite`` sends nothing from ``start`` on; receivers hold its last value or see zero."""

    satellite: int
    start: float             #: s
    hold: str                #: "last" | "zero"


@dataclass(frozen=True)
class Actuator:
    """From the first step starting at or after ``fail_time`` the applied torque is ``stuck_B``;
    before it, the controller's torque plus ``bias_B``."""

    satellite: int
    fail_time: float         #: s; inf = never fails
    stuck_B: Vector3         #: N m, body frame
    bias_B: Vector3          #: N m, body frame

    @property
    def fails(self) -> bool:
        return self.fail_time != NEVER


@dataclass(frozen=True)
class Faults:
    """Every fault of a scenario. Per-link tuples follow Scenario.network.links."""

    dropouts: tuple[Dropout, ...] = ()
    packet_loss: tuple[float, ...] | None = None     #: per link: probability a step's sample is lost
    jitter: tuple[float, ...] | None = None          #: per link: amplitude of the delay jitter, s
    silent: tuple[Silent, ...] = ()
    actuators: tuple[Actuator, ...] = ()

    @property
    def on_links(self) -> bool:
        """Whether any network fault is set (a probability or amplitude of 0 counts as set)."""
        return bool(self.dropouts or self.silent or self.packet_loss is not None or self.jitter is not None)

    def actuator(self, satellite: int) -> Actuator | None:
        """The actuator fault of satellite index ``satellite``, if any."""
        return next((a for a in self.actuators if a.satellite == satellite), None)


def fail_time_parameter(act: Actuator | None, h: float) -> float:
    """``actuator_fail_time`` for the dynamics FMU (and the direct engine): the midpoint
    (k - 1/2) h before the first grid step t_k = k h >= fail_time (core/grid.py), so that
    rounding in t_k cannot move the failure by a step; 1e300 = never."""
    if act is None or not act.fails:
        return 1e300
    return (first_step_at_or_after(act.fail_time, h) - 0.5) * h


def _entries(ck: Checker, f: Field | None, keys, required=()) -> list[Field]:
    """The items of the list ``f`` that are mappings with valid keys."""
    if f is None or f.value is None or f.value is BAD:
        return []
    if not isinstance(f.value, list):
        ck.add(f, f"got {describe(f.value)}", expected="a list")
        return []
    return [it for it in f.items() if ck.mapping(it, keys, required=required)]


def _satellite(ck: Checker, item: Field, index: dict | None, key="satellite") -> int | None:
    f = item.child(key)
    name = ck.string(f) if f is not None else None
    if name is None or index is None:
        return None
    if name not in index:
        ck.add(f, f"unknown satellite {name!r}", expected="one of " + ", ".join(index))
        return None
    return index[name]


def _links_matching(ck: Checker, item: Field, index, pairs) -> list[int] | None:
    """Indices of the links an entry names: `from` and `to` (either may be omitted: any)."""
    ends = []
    for key in ("from", "to"):
        if item.child(key) is None or item.child(key).value is None:
            ends.append(None)
            continue
        j = _satellite(ck, item, index, key)
        if j is None:
            return None
        ends.append(j)
    if pairs is None:
        return None
    snd, rcv = ends
    out = [l for l, (j, i) in enumerate(pairs) if (snd is None or j == snd) and (rcv is None or i == rcv)]
    if not out:
        names = {v: k for k, v in index.items()}
        what = f"{names.get(snd, 'any')} -> {names.get(rcv, 'any')}"
        ck.add(item, f"no link of the network matches {what}", expected="a link listed in `network`")
        return None
    return out


def _time(ck: Checker, f: Field | None, sim, what: str) -> float | None:
    x = ck.number(f, ge=0)
    if x is not None and sim is not None and x > sim.t_end:
        ck.warn(f, f"{what} {x:g} s is after t_end = {sim.t_end:g} s: it never happens in this run")
    return x


def _per_link(ck, f, keys, value_key, bounds, n_links, index, pairs) -> tuple[float, ...] | None:
    """packet_loss / jitter: per link, the value of the last entry that matches it."""
    entries = _entries(ck, f, keys, required=(value_key,))
    if f is None or f.value is None:
        return None
    values = [0.0] * n_links
    for item in entries:
        v = ck.number(item.child(value_key), **bounds)
        links = _links_matching(ck, item, index, pairs)
        if v is not None and links is not None:
            for l in links:
                values[l] = v
    return tuple(values)


def _duplicate(ck: Checker, item: Field, sat, seen: dict, sat_names, what: str) -> bool:
    """Whether satellite ``sat`` already has an entry (reported); records the first one."""
    if sat is None:
        return False
    if sat in seen:
        ck.add(item, f"satellite {sat_names[sat]!r} {what} (line {seen[sat].line})")
        return True
    seen[sat] = item.pos
    return False


def _network_pairs(root: Field, sat_names, sim):
    """(sender, receiver) of every link, in the scenario's order; None if the network is broken.

    The network section is built a second time on a scratch Checker (its problems were
    reported by the first pass), so generated topologies give the same list."""
    from .network_check import build_network
    scratch = Checker()
    net = build_network(scratch, root, sat_names, sim)
    if net is None or scratch.problems:
        return None
    return [(l.sender, l.receiver) for l in net.links]


def build_faults(ck: Checker, root: Field, sat_names, sim) -> Faults | None:
    """Parse ``faults``; None when absent (or null)."""
    f = root.child("faults")
    if f is None or f.value is None:
        return None
    if not ck.mapping(f, FAULT_KEYS, what="a mapping of fault kinds"):
        return None
    n_problems = len(ck.problems)
    usable = sat_names is not None and None not in sat_names
    index = {name: k for k, name in enumerate(sat_names)} if usable else None
    has_links = any((g := f.child(k)) is not None and g.value is not None
                    for k in ("dropouts", "packet_loss", "jitter", "silent"))
    pairs = _network_pairs(root, sat_names, sim) if has_links and usable else None
    n_links = len(pairs) if pairs is not None else 0

    dropouts = []
    for item in _entries(ck, f.child("dropouts"), DROPOUT_KEYS, required=("start",)):
        start = _time(ck, item.child("start"), sim, "start")
        g = item.child("end")
        end = NEVER if g is None or g.value is None else ck.number(g, gt=0)
        if start is not None and end is not None and end <= start:
            ck.add(g, f"end {end:g} s is not after start {start:g} s", expected="end > start")
            end = None
        links = _links_matching(ck, item, index, pairs)
        if None not in (start, end, links):
            dropouts += [Dropout(link=l, start=start, end=end) for l in links]
    loss = _per_link(ck, f.child("packet_loss"), LOSS_KEYS, "probability",
                     {"ge": 0, "le": 1, "expected": "a probability in [0, 1]"}, n_links, index, pairs)
    jitter = _per_link(ck, f.child("jitter"), JITTER_KEYS, "amplitude",
                       {"ge": 0, "expected": "an amplitude >= 0 s"}, n_links, index, pairs)

    silent, seen = [], {}
    for item in _entries(ck, f.child("silent"), SILENT_KEYS, required=("satellite", "start")):
        sat = _satellite(ck, item, index)
        start = _time(ck, item.child("start"), sim, "start")
        g = item.child("hold")
        hold = "last" if g is None else ck.string(g, expected=" | ".join(HOLDS))
        if hold is not None and hold not in HOLDS:
            ck.add(g, f"unknown hold {hold!r}", expected=" | ".join(HOLDS))
            hold = None
        if _duplicate(ck, item, sat, seen, sat_names, "is already silent"):
            continue
        if None not in (sat, start, hold):
            silent.append(Silent(satellite=sat, start=start, hold=hold))
            if pairs is not None and all(j != sat for j, _ in pairs):
                ck.warn(item, f"{sat_names[sat]} sends on no link: going silent changes nothing")

    actuators, seen = [], {}
    for item in _entries(ck, f.child("actuators"), ACTUATOR_KEYS, required=("satellite",)):
        sat = _satellite(ck, item, index)
        g = item.child("fail_time")
        fail = NEVER if g is None or g.value is None else _time(ck, g, sim, "fail_time")
        stuck = ZERO3 if item.child("stuck_B") is None else ck.vector(item.child("stuck_B"))
        bias = ZERO3 if item.child("bias_B") is None else ck.vector(item.child("bias_B"))
        if fail == NEVER and item.child("stuck_B") is not None:
            ck.add(item.child("stuck_B"), "stuck_B without fail_time never applies", expected="a fail_time")
            stuck = None
        elif fail == NEVER and item.child("bias_B") is None:
            ck.add(item, "an actuator fault needs fail_time or bias_B")
            fail = None
        if _duplicate(ck, item, sat, seen, sat_names, "already has an actuator fault"):
            continue
        if None not in (sat, fail, stuck, bias):
            actuators.append(Actuator(satellite=sat, fail_time=fail, stuck_B=stuck, bias_B=bias))
    if len(ck.problems) > n_problems or (has_links and pairs is None):
        return None
    return Faults(dropouts=tuple(dropouts), packet_loss=loss, jitter=jitter, silent=tuple(silent),
                  actuators=tuple(actuators))
