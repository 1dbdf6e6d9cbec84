"""SIGINT and SIGTERM during a run: noticed at a step boundary, never inside an FMU's Python code.

The FMUs run in this interpreter; an exception raised by a signal handler while an FMU's code
runs is turned into fmi2Fatal by pythonfmu. So while a run is active a signal only sets a flag
(:class:`StopOnSignal`), and the master's sink list raises :class:`Interrupted` between steps.
"""
from __future__ import annotations

import contextlib
import os
import signal
import threading

from .exits import INTERRUPTED

#: signal -> (message, exit code)
SIGNALS = {signal.SIGINT: ("interrupted by SIGINT", INTERRUPTED[signal.SIGINT]),
           signal.SIGTERM: ("terminated by SIGTERM", INTERRUPTED[signal.SIGTERM])}


class Interrupted(Exception):
    """SIGINT / SIGTERM received; raised by StopOnSignal between two steps."""

    def __init__(self, signum):
        self.signum = signum
        super().__init__(SIGNALS[signum][0])

    @property
    def exit_code(self) -> int:
        return SIGNALS[self.signum][1]


class StopOnSignal:
    """While active, SIGINT and SIGTERM only set a flag; as a sink it raises Interrupted at the
    next step boundary. A signal that was ignored when the run started (e.g. SIGINT in a
    background job) stays ignored. Outside the main thread (a Dask worker) it does nothing."""

    def __init__(self):
        self.signum, self._previous = None, {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in SIGNALS:
                if signal.getsignal(sig) is not signal.SIG_IGN:
                    self._previous[sig] = signal.signal(sig, self._note)
        return self

    def __exit__(self, *exc):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        return False

    def _note(self, signum, frame):
        self.signum = self.signum or signum

    def check(self):
        if self.signum is not None:
            raise Interrupted(self.signum)

    def __call__(self, k, t, plant, network, s):
        self.check()


@contextlib.contextmanager
def deferred_signals():
    """SIGINT/SIGTERM wait until the block is done, then take effect: a run whose log is
    final always gets its row. No-op outside the main thread (e.g. in a Dask worker)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got = []
    old = {s: signal.signal(s, lambda signum, frame: got.append(signum)) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if got:
            h = old[got[0]]
            if callable(h):
                h(got[0], None)          # default_int_handler: KeyboardInterrupt
            elif h == signal.SIG_DFL:
                os.kill(os.getpid(), got[0])
