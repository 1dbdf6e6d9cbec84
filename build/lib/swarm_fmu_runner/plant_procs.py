"""The FMU engine over several processes: the satellites' FMU instances split over P processes
that step in lock-step (``swarm-run --processes P``): this one and P - 1 spawned workers.

Each process holds an ordinary :class:`~.plant_fmu.FmuPlant` over a contiguous slice of the
satellites (their dynamics and controller instances, plus its own instance of the reference
FMU, which is deterministic: every process computes the same floats). This process's slice is
the first and smaller (``default_share``: it also runs the network and the sinks). Per step,
per worker, one message each way and one more back:

- ``actuate(rows)``: the master writes each worker's coordination rows into the worker's
  shared-memory block and sends ``B``; the worker runs phase B (rows -> torque -> dynamics),
  writes ``out`` and answers ``o``. Then, without waiting, it does what the master's loop calls
  next (``advance(t_k, h)``, then phase A at t_k+1: x, ref, s into shared memory) and answers
  ``s``. The master meanwhile runs the same for its own slice, then its sinks log step k.
- ``advance(t, h)`` collects the ``s`` answers; ``sliding(t)`` reads x, ref and s from shared
  memory. (Called in any other order, each call is made explicitly instead.)

So the results are bit-identical to one process: every instance gets the same inputs, in the
same order, as float64; the satellites are read back in scenario order. An error in any
process comes back as the same FmuError (instance, call, time, the FMU's log), raised by the
same call of the master's loop, the first in satellite order first, as in one process; a
worker that dies raises :class:`WorkerDied` (an FmuError: the run fails with exit 1 and keeps
its MCAP). Workers ignore SIGINT (a terminal's Ctrl-C reaches them too; the master stops the
run at a step boundary and closes them); a worker whose master is gone (its pipe reaches EOF,
or its parent changes) frees its FMUs and exits.

The transport: a multiprocessing Pipe per worker for the messages (a worker's answers, its
errors, its FMUs' sources and logs, as JSON: the master unpickles nothing a worker sends, and a worker reads its scenario with an unpickler that builds only scenario and wiring records; EOF tells either side the
other is gone; measured 20-60 us a round trip here, semaphores 5-30 us, both small against a
step of many satellites) and a RawArray of float64 per worker for the data (an unlinked file
in /dev/shm: nothing named is left behind, even by a killed master). Start method: spawn
(never fork after FMUs were loaded). The scenario's own FMUs (fmus: / components:) are
refused (:func:`refusal`). docs/processes.md has the measurements. The worker's loop and what
crosses the pipe (block layout, messages, the JSON errors) are plant_procs_worker.py; this side's
messages, plant_procs_pipes.py.
"""
from __future__ import annotations

import atexit
import dataclasses
import json
import os
import signal
import threading
import time
from itertools import chain

import numpy as np

from .plant_procs_pipes import WorkerDied, WorkerPipes  # noqa: F401 (WorkerDied: importable from here)
from .plant_procs_worker import (_NC, _NO, _NR, _NS, _NX, _STEP, _TIME, dumps_payload, layout, send_payloads,
                                 slice_wiring, values_slots, worker_main)
from .procs_policy import (BREAK_EVEN_N, SERIAL_SHARE, ProcessesRefused, auto_processes,  # noqa: F401
                           default_share, refusal, split, usable_cpus)


class ProcessPlant(WorkerPipes):
    """FmuPlant's interface with the satellites over ``processes`` processes: the first slice in
    this one (an FmuPlant; ``master_share`` of the satellites, less than an even share because
    this process also runs the network and the sinks), the others in worker processes (see the
    module docstring). ``master_share`` 0: every satellite in a worker."""

    engine = "fmu"
    extra_topics = ()

    def __init__(self, scenario, fmu_paths: dict, processes: int, wiring=None, master_share: float | None = None,
                 start_timeout: float = 600.0):
        import multiprocessing as mp
        from swarm_fmu.wiring import swarm_wiring
        from .plant_fmu import FmuPlant
        if scenario.uses_own_fmus:
            raise ProcessesRefused([refusal(scenario, "fmu", max(processes, 2))])
        sats = list(scenario.satellites)
        processes = max(1, min(int(processes), len(sats)))
        share = default_share(processes) if master_share is None else master_share
        sim = scenario.simulation
        self._h, self._n = sim.h, sim.n_steps
        wiring = wiring or swarm_wiring(scenario)
        ctx = mp.get_context("spawn")
        (_, m), *self._slices = split(len(sats), processes, share)
        self.slices = [(0, m)] + self._slices   #: [a, b) of the satellites in each process (this one first)
        self.processes = len(self._slices) + (m > 0)
        self._m = m
        self._names = [f"{sats[a].name}..{sats[b - 1].name}" if b - a > 1 else sats[a].name for a, b in self._slices]
        self._local = None
        self._conns, self._procs, self._arrs, self._lay = [], [], [], []
        self._blocks = []             # each worker's block (its RawArray) as a float64 numpy view
        self._closed, self._broken = False, None
        self._ahead = None            # the t at which the workers run (or ran) phase A ahead of sliding(t)
        self._expect = None           # the (t, h) of the advance they do ahead
        self._pending = None        # this process's values at its phase A (x, ref, s) for the next sliding(t)
        self._later = self._adv_error = None   # errors met ahead, for the call that raises them
        self._t = None
        self._x = self._out = self._at_a = None
        self._sliding = False                 # sliding() was called: x and ref are there
        self._outs_ready = False
        atexit.register(self.close)
        main = threading.current_thread() is threading.main_thread()

        def part(a, b):
            return (dataclasses.replace(scenario, satellites=tuple(sats[a:b])),
                    slice_wiring(wiring, {s.name for s in sats[a:b]}))
        try:
            # SIGINT ignored while a worker is spawned: an ignored signal stays ignored across exec, and
            # then Python installs no KeyboardInterrupt handler, so the worker ignores a Ctrl-C (which
            # reaches the whole process group; the master handles it) from its first instruction. A
            # blocked mask is not enough: multiprocessing's fork_exec clears it in the child. (A
            # Ctrl-C in the milliseconds of a fork is not seen; one during the rest of the start is.)
            for w, (a, b) in enumerate(self._slices):
                lay = layout(b - a)
                arr = ctx.RawArray("d", lay[-1])
                mine, theirs = ctx.Pipe()
                p = ctx.Process(target=worker_main, args=(w, theirs, arr, os.getpid()),
                                name=f"swarm-fmu-plant-{w + 1}", daemon=True)
                previous = signal.getsignal(signal.SIGINT) if main else None   # None: not Python's to set
                if previous is not None:
                    signal.signal(signal.SIGINT, signal.SIG_IGN)
                try:
                    p.start()
                finally:
                    if previous is not None:
                        signal.signal(signal.SIGINT, previous)
                theirs.close()
                self._conns.append(mine)
                self._procs.append(p)
                self._arrs.append(arr)
                self._lay.append(lay)
                self._blocks.append(np.frombuffer(arr))
            # the scenario goes over the worker's own pipe, not in the spawn's pickle: multiprocessing
            # writes that pickle while it still holds the pipe's read end, so a child that died before
            # reading a large one (a scenario of many satellites) left this process blocked for ever.
            # Sent from a thread, while this process builds its own slice; a worker that dies makes
            # the send fail and its pipe reach EOF, which _recv reports.
            payloads = []
            for w, (a, b) in enumerate(self._slices):
                sc, wi = part(a, b)
                payloads.append((self._conns[w], dumps_payload((sc, dict(fmu_paths), wi))))
            sender = threading.Thread(target=send_payloads, args=(payloads,), daemon=True, name="swarm-fmu-payloads")
            sender.start()
            if m:                     # meanwhile, this process's own slice
                self._local = FmuPlant(*part(0, m)[:1], fmu_paths, part(0, m)[1])
            ready = [self._recv(w, b"r", "setup", timeout=start_timeout) for w in range(len(self._slices))]
            sender.join(10)           # done: every worker read its payload (no thread left: the log may fork)
            self._t = 0.0
        except BaseException:
            self.close()
            raise
        self.sources = self._local.sources if self._local is not None else json.loads(ready[0])
        self._values_layout()

    # ---- values(): the step's values as one array, as FmuPlant gives them (the sinks' fast path) ----
    def _values_layout(self):
        """values() is this process's FmuPlant.values() followed, per worker, by its block's ref,
        x, s and out ([0, out end) of its layout), as they were at the step: x and s copied at
        sliding(t), out at actuate (the workers then run ahead and overwrite them)."""
        local = self._local
        self.state_slots, self.ref_slots, self.n_values = values_slots(local, self._lay)
        self.extra_slots = ()
        self._local_values = local.values() if local is not None else b""
        #: this process's x and out slots in its values (plant.x, .out: read from its values as
        #: they were at phase A and after actuate)
        self._local_x, self._local_out, self._local_s = (
            np.array([i for ix in local.slot_rows[k] for i in ix] if local else [], dtype=np.intp)
            for k in ("x", "out", "s"))
        self._xs = [bytes(8 * lay[2]) for lay in self._lay]             # ref, x, s of each worker
        self._outs = [bytes(8 * (lay[3] - lay[2])) for lay in self._lay]

    def values(self) -> bytes:
        return b"".join([self._local_values, *chain.from_iterable(zip(self._xs, self._outs))])   # one copy

    def _local_call(self, fn, *args):
        try:
            return fn(*args)
        except BaseException as e:
            self._fail(e)
            raise

    # ---- the three calls ---------------------------------------------------------------------------
    # In the master's loop order (sliding, actuate, advance at t_k = k h) everything runs one call
    # ahead: actuate(rows) sends the workers their rows, runs this process's phase B, advance and
    # phase A at t_k+1, then waits for the workers' out; the workers go on with their advance and
    # phase A while the sinks log step k; advance() collects them. Each error is raised by the
    # call that raises it in one process, the first in satellite order first.
    def _local_a(self, t):
        """This process's phase A at t: its values then (its s for sliding; x and ref, read if a
        sink asks: by then this process's slice has run ahead)."""
        local = self._local
        local.run_phase_a()
        return local.values()

    def sliding(self, t):
        self._check()
        if self._expect is not None:
            raise RuntimeError(f"ProcessPlant: sliding({t!r}) before the advance{self._expect!r} the workers made")
        if self._ahead is None:       # the first step, or not the master's loop order
            self._send_all(b"A" + _TIME.pack(t))
            local_error = None
            self._pending = None
            if self._local is not None:
                try:
                    self._pending = self._local_a(t)
                except Exception as e:    # noqa: BLE001 - raised in order below
                    local_error = e
            _, first = self._collect()
            for e in (local_error, first):
                if e is not None:
                    raise self._fail(e)
        elif self._ahead != t:
            raise RuntimeError(f"ProcessPlant: sliding({t!r}) after the workers ran ahead to {self._ahead!r}")
        elif self._later is not None:
            raise self._fail(self._later)
        self._ahead, self._t = None, t
        self._at_a = self._pending
        s = [np.frombuffer(self._at_a)[self._local_s]] if self._local is not None else []
        for w, (blk, (xo, so, oo, _, _)) in enumerate(zip(self._blocks, self._lay)):
            s.append(blk[so:oo])
            self._xs[w] = blk[:oo].tobytes()          # ref, x, s as they are now (the workers run ahead)
        self._x, self._sliding = None, True
        return np.concatenate(s).reshape(-1, _NS)      # every s_i(t), an (n, 3) array (a fresh copy)

    # the views the sinks read (plant.x, .ref, .out), made from this step's copies when one asks
    @property
    def x(self):
        if self._x is None and self._sliding:
            x = []
            if self._local is not None:
                x = np.frombuffer(self._at_a)[self._local_x].reshape(-1, _NX).tolist()
            for b, (xo, so, _, _, _) in zip(self._xs, self._lay):
                x += np.frombuffer(b)[xo:so].reshape(-1, _NX).tolist()
            self._x = x
        return self._x

    @property
    def ref(self):
        if not self._sliding:
            return None
        if self._local is not None:
            return np.frombuffer(self._at_a)[list(self._local.ref_slots)].tolist()
        return np.frombuffer(self._xs[0])[:_NR].tolist()

    @property
    def out(self):
        if self._out is None and self._outs_ready:
            out = (np.frombuffer(self._local_values)[self._local_out].reshape(-1, _NO).tolist()
                   if self._local is not None else [])
            for b in self._outs:
                out += np.frombuffer(b).reshape(-1, _NO).tolist()
            self._out = out
        return self._out

    def actuate(self, coordination):
        self._check()
        t, h = self._t, self._h
        k = round(t / h)
        ahead = k * h == t and k < self._n
        t_next = (k + 1) * h if ahead else 0.0
        msg = b"B" + _STEP.pack(t, h, t_next, ahead)
        for w, (blk, (_, _, _, ro, end), (a, b)) in enumerate(zip(self._blocks, self._lay, self._slices)):
            rows = np.fromiter(chain.from_iterable(coordination[a:b]), float)   # (rows of 5)
            if rows.size != end - ro:
                raise ValueError(f"actuate: coordination rows of {b - a} satellites must hold {end - ro} floats,"
                                 f" not {rows.size}")
            blk[ro:end] = rows
            try:
                self._conns[w].send_bytes(msg)
            except OSError:
                raise self._fail(self._died(w)) from None
        local = self._local
        self._later = self._adv_error = None
        self._out, self._outs_ready = None, False
        if local is not None:
            self._local_call(local.actuate, coordination[:self._m])
            self._local_values = local.values()
            if ahead:                 # this process's advance and phase A at t_next, while the workers run
                try:
                    local.advance(t, h)
                except Exception as e:    # noqa: BLE001 - raised by advance()
                    self._adv_error = e
                else:
                    try:
                        self._pending = self._local_a(t_next)
                    except Exception as e:    # noqa: BLE001 - raised by sliding(t_next)
                        self._later = e
        self._gather(b"o", "actuate")
        for w, (blk, (_, _, oo, ro, _)) in enumerate(zip(self._blocks, self._lay)):
            self._outs[w] = blk[oo:ro].tobytes()
        self._outs_ready = True
        if ahead:
            self._ahead, self._expect = t_next, (t, h)
            if local is None:
                self._pending = None

    def extras(self) -> list[float]:
        return []

    def advance(self, t, h):
        self._check()
        if self._expect is None:          # not the master's loop order: step explicitly
            self._send_all(b"V" + _STEP.pack(t, h, 0.0, 0))
            if self._local is not None:
                self._local_call(self._local.advance, t, h)
            self._gather(b"v", "advance")
            return
        if self._expect != (t, h):
            raise RuntimeError(f"ProcessPlant: advance{(t, h)!r} where the workers stepped {self._expect!r}")
        self._expect = None
        if self._adv_error is not None:   # this process's satellites come first
            raise self._fail(self._adv_error)
        first_adv, first_a = self._collect()
        if first_adv is not None:
            raise self._fail(first_adv)
        self._later = self._later or first_a

    def logs(self) -> dict:
        """Every instance's FMU log messages (the reference's from this process, or worker 1)."""
        out = dict(self._local.logs()) if self._local is not None else {}
        if self._closed or self._broken is not None or self._expect is not None:
            return out
        self._send_all(b"L")
        for w in range(len(self._conns)):
            for name, lines in json.loads(self._recv(w, b"l", "logs")).items():
                out.setdefault(name, lines)
        return out

    def close(self):
        """Stop the workers (they free their FMUs) and wait for them; kill the ones that hang."""
        if self._closed:
            return
        self._closed = True
        try:
            for conn in self._conns:
                try:
                    conn.send_bytes(b"Q")
                except OSError:
                    pass
            if self._local is not None:
                self._local.close()
            deadline = time.monotonic() + 10.0
            for p in self._procs:
                p.join(max(0.0, deadline - time.monotonic()))
        finally:
            for p in self._procs:
                if p.is_alive():
                    p.terminate()
                    p.join(2)
                if p.is_alive():
                    p.kill()
                    p.join()
            for conn in self._conns:
                conn.close()
            for p in self._procs:
                try:
                    p.close()
                except ValueError:
                    pass
            atexit.unregister(self.close)
