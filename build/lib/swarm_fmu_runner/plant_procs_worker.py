"""The worker side of plant_procs (``swarm-run --processes P``) and what crosses between the
master and a worker: the layout of a worker's shared-memory block, the per-step messages, the
scenario payload (master -> worker only; pickle read back by an unpickler that builds the
scenario's and the wiring's records and nothing else) and the errors (JSON, worker -> master).
"""
from __future__ import annotations

import copyreg
import dataclasses
import io
import json
import os
import pickle
import signal
import struct
import threading
import time
import types

import numpy as np

from swarm_fmu.wiring import COORD, CTL_OUT, DYN_OUT, REF_OUT, SLIDING
from swarm_fmu.wiring.check import FmuInterfaceError

from .fmu_error import FmuError

_NR, _NX, _NS, _NO, _NC = len(REF_OUT), len(DYN_OUT), len(SLIDING), len(CTL_OUT), len(COORD)
_STEP = struct.Struct("<dddB")       # t, h, t_next, advance?
_TIME = struct.Struct("<d")


def _proxy(d):
    return types.MappingProxyType(d)


def dumps_payload(obj) -> bytes:
    """pickle, with the scenario's read-only mappings (MappingProxyType) as plain dicts."""
    f = io.BytesIO()
    p = pickle.Pickler(f, protocol=pickle.HIGHEST_PROTOCOL)
    p.dispatch_table = copyreg.dispatch_table.copy()
    p.dispatch_table[types.MappingProxyType] = lambda m: (_proxy, (dict(m),))
    p.dump(obj)
    return f.getvalue()


#: the only callables a scenario payload may name besides the scenario's and the wiring's own
#: dataclasses: the read-only mappings, expressions (recompiled by the safe expression compiler)
#: and the FMUs' paths
_PAYLOAD_FUNCTIONS = {("swarm_fmu_runner.plant_procs_worker", "_proxy"), ("swarm_fmu.scenario.expressions", "_rebuild"),
                      ("pathlib", "PosixPath"), ("pathlib", "WindowsPath"), ("pathlib", "Path")}
_PAYLOAD_MODULES = ("swarm_fmu.scenario.", "swarm_fmu.wiring.")


class _PayloadUnpickler(pickle.Unpickler):
    """pickle restricted to a scenario payload (the Python documentation's "Restricting
    Globals"): the dataclasses of swarm_fmu.scenario and swarm_fmu.wiring and the callables
    above; any other global (os.system, builtins.eval, ...) is refused before it is looked up
    as a callable, so the payload can build our records and nothing else."""

    def find_class(self, module, name):
        import dataclasses
        if (module, name) in _PAYLOAD_FUNCTIONS:
            return super().find_class(module, name)
        if module.startswith(_PAYLOAD_MODULES) and "." not in name:
            obj = super().find_class(module, name)
            if isinstance(obj, type) and dataclasses.is_dataclass(obj):
                return obj
        raise pickle.UnpicklingError(f"a scenario payload may not name {module}.{name}")


def loads_payload(data: bytes):
    """dumps_payload's object back, through _PayloadUnpickler."""
    return _PayloadUnpickler(io.BytesIO(data)).load()


def layout(n: int) -> tuple[int, int, int, int, int]:
    """Offsets in a worker's block: ref, x, s, out, the coordination rows; and its size."""
    x = _NR
    s = x + _NX * n
    o = s + _NS * n
    r = o + _NO * n
    return x, s, o, r, r + _NC * n


def send_payloads(payloads):
    """The master's side: each (conn, payload) sent, in a thread of its own while it builds its
    slice; a worker that is gone is said by its pipe's EOF (ProcessPlant._recv)."""
    for conn, payload in payloads:
        try:
            conn.send_bytes(payload)
        except OSError:
            pass


def slice_wiring(wiring, names: set):
    """The wiring of some satellites (a worker's): their components, the swarm-wide ones (the
    reference, the network) and the connections among those."""
    keep = {c.name for c in wiring.components if c.satellite is None or c.satellite in names}
    return dataclasses.replace(
        wiring, components=tuple(c for c in wiring.components if c.name in keep),
        connections=tuple(k for k in wiring.connections if k.start_element in keep and k.end_element in keep))


def values_slots(local, lays) -> tuple[list, tuple, int]:
    """ProcessPlant.values()' layout: this process's FmuPlant.values() (``local``, or None),
    then per worker its block's [0, out end): (state_slots, ref_slots, n_values) as FmuPlant
    has them (per satellite x, out, s; the reference from this process, else from worker 1)."""
    base = local.n_values if local is not None else 0
    state = list(local.state_slots) if local is not None else []
    ref = tuple(local.ref_slots) if local is not None else tuple(range(base, base + _NR))
    for xo, so, oo, ro, end in lays:
        for i in range((end - ro) // _NC):
            x = range(base + xo + _NX * i, base + xo + _NX * (i + 1))
            sl = range(base + so + _NS * i, base + so + _NS * (i + 1))
            out = range(base + oo + _NO * i, base + oo + _NO * (i + 1))
            state.append((*x, *out, *sl))
        base += ro
    return state, ref, base


#: exceptions a worker's setup may raise that reach the caller as the first of these it is an
#: instance of (rebuilt from its arguments, or its problems); anything else, and any error after
#: setup, comes back as a RuntimeError naming the worker and the error's text
_SETUP_ERRORS = (FmuInterfaceError, KeyError, FileNotFoundError, OSError, ValueError, RuntimeError)


def _json_args(args) -> list:
    """An exception's arguments as JSON values: strings, numbers, lists of strings; else str."""
    out = []
    for a in args:
        if isinstance(a, (str, int, float, bool)) or a is None:
            out.append(a)
        elif isinstance(a, (list, tuple)) and all(isinstance(x, str) for x in a):
            out.append(list(a))
        else:
            out.append(str(a))
    return out


def error_payload(stage: str, e: BaseException) -> bytes:
    """A worker's error as JSON (never pickle: the master reads nothing that could run code)."""
    if isinstance(e, FmuError):
        msg = {"stage": stage, "kind": "fmu", "fmu": [e.instance, e.function, e.status, e.time,
                                                      [str(x) for x in e.log]]}
    else:
        kind = next((c.__name__ for c in _SETUP_ERRORS if isinstance(e, c)), None)
        args = [[str(p) for p in e.problems]] if isinstance(e, FmuInterfaceError) else _json_args(e.args)
        msg = {"stage": stage, "kind": "exc", "type": kind, "args": args, "text": repr(e)}
    return json.dumps(msg).encode()


def read_error(body: bytes, who: str) -> BaseException:
    """The exception of an error_payload, tagged with its stage (``_stage``): an FmuError, a
    setup error of _SETUP_ERRORS' classes, else a RuntimeError naming `who` and the text."""
    msg = json.loads(body)
    stage = msg["stage"]
    if msg["kind"] == "fmu":
        e = FmuError(*msg["fmu"])
    elif stage == "setup" and msg["type"] is not None:
        e = {c.__name__: c for c in _SETUP_ERRORS}[msg["type"]](*msg["args"])
    else:
        e = RuntimeError(f"{who}, {stage}: {msg['text']}")
    e._stage = stage
    return e


# ---- the worker ----------------------------------------------------------------------------------
def _watch(parent: int):
    """In a worker: if the master is gone (its parent changed) and the main loop has not ended
    within 2 s (an FMU that hangs), leave."""
    while True:
        time.sleep(1.0)
        if os.getppid() != parent:
            time.sleep(2.0)
            os._exit(3)


def _views(plant, arr, lay):
    """The worker's block and its plant's values' array as numpy views, and the slots a step's
    values cross through (FmuPlant.slot_rows): ref, x, s into block[:out] in one take; out the
    same; the coordination rows out of the block in one indexed assignment. No per-satellite
    Python work, the same float64 values."""
    _, _, oo, ro, end = lay
    rows = plant.slot_rows
    flat = lambda key: [i for ix in rows[key] for i in ix]     # noqa: E731
    a_slots = np.array(list(plant.ref_slots) + flat("x") + flat("s"), dtype=np.intp)
    out_slots, coord_slots = np.array(flat("out"), dtype=np.intp), np.array(flat("coord"), dtype=np.intp)
    if len(a_slots) != oo or len(out_slots) != ro - oo or len(coord_slots) != end - ro:
        raise RuntimeError("plant_procs worker: the plant's slots do not match the block's layout")
    return np.frombuffer(arr), np.frombuffer(plant._buf), a_slots, out_slots, coord_slots


def worker_main(index: int, conn, arr, parent: int):
    signal.signal(signal.SIGINT, signal.SIG_IGN)       # already ignored since exec; stays so
    if os.getppid() != parent:
        return
    threading.Thread(target=_watch, args=(parent,), daemon=True, name="watch-master").start()
    from .plant_fmu import FmuPlant
    plant = None
    try:
        try:
            payload = conn.recv_bytes()     # the first message from the master that spawned us
        except (EOFError, OSError):
            return
        # every answer back is JSON
        scenario, paths, wiring = loads_payload(payload)
        plant = FmuPlant(scenario, paths, wiring)
        _, _, oo, ro, end = lay = layout(len(scenario.satellites))
        block, vals, a_slots, out_slots, coord_slots = _views(plant, arr, lay)
    except BaseException as e:        # noqa: BLE001 - reported to the master
        conn.send_bytes(b"e" + error_payload("setup", e))
        if plant is not None:
            plant.close()
        return

    def phase_a(t):
        plant.run_phase_a()
        np.take(vals, a_slots, out=block[:oo])

    send = conn.send_bytes
    try:
        send(b"r" + json.dumps(plant.sources).encode())
        while True:
            try:
                msg = conn.recv_bytes()
            except (EOFError, OSError):
                break                 # the master is gone
            kind = msg[:1]
            if kind == b"B":
                t, h, t_next, ahead = _STEP.unpack(msg[1:])
                try:
                    vals[coord_slots] = block[ro:end]
                    plant.run_phase_b()
                    np.take(vals, out_slots, out=block[oo:ro])
                except Exception as e:    # noqa: BLE001
                    send(b"e" + error_payload("actuate", e))
                    continue
                send(b"o")
                if not ahead:
                    continue
                try:
                    plant.advance(t, h)
                except Exception as e:    # noqa: BLE001
                    send(b"e" + error_payload("advance", e))
                    continue
                try:
                    phase_a(t_next)
                except Exception as e:    # noqa: BLE001
                    send(b"e" + error_payload("sliding", e))
                    continue
                send(b"s")
            elif kind == b"A":
                try:
                    phase_a(_TIME.unpack(msg[1:])[0])
                except Exception as e:    # noqa: BLE001
                    send(b"e" + error_payload("sliding", e))
                    continue
                send(b"s")
            elif kind == b"V":
                t, h, _, _ = _STEP.unpack(msg[1:])
                try:
                    plant.advance(t, h)
                except Exception as e:    # noqa: BLE001
                    send(b"e" + error_payload("advance", e))
                    continue
                send(b"v")
            elif kind == b"L":
                send(b"l" + json.dumps(plant.logs()).encode())
            else:                     # b"Q"
                break
    except (BrokenPipeError, ConnectionResetError):
        pass                          # the master is gone
    finally:
        plant.close()
