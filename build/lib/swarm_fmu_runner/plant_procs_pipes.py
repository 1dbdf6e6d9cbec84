"""The master's side of plant_procs' pipes: a worker's answers received (its error raised as in
one process, a worker that is gone as WorkerDied), a message sent to every worker, every
worker's answer gathered in worker (= satellite) order. ProcessPlant's base; it holds the
pipes (``_conns``), the processes (``_procs``), their satellites' names (``_names``), the
plant's time (``_t``), the first failure (``_broken``) and whether it is closed (``_closed``)."""
from __future__ import annotations

from .fmu_error import FmuError
from .plant_procs_worker import read_error


class WorkerDied(FmuError):
    """A worker process ended in the middle of the run (killed, crashed in an FMU, out of memory)."""

    def __init__(self, worker: int, names: str, exitcode, time):
        self.instance, self.function, self.status, self.time, self.log = f"worker {worker}", "", 4, time, []
        how = ("it is gone" if exitcode is None else f"killed by signal {-exitcode}" if exitcode < 0
               else f"exit code {exitcode}")
        at = f" at t = {time:.6g} s" if time is not None else ""
        RuntimeError.__init__(self, f"the worker process {worker} holding the FMU instances of {names} died{at}"
                                    f" ({how})")


class WorkerPipes:
    """The messages of ProcessPlant (see the module docstring)."""

    def _recv(self, w: int, want: bytes, stage: str, timeout: float | None = None) -> bytes:
        """Worker w's next answer, which must be ``want``; its error raised as in one process."""
        conn = self._conns[w]
        try:
            if timeout is not None and not conn.poll(timeout):
                raise RuntimeError(f"worker process {w + 1} ({self._names[w]}) did not start within {timeout:g} s")
            msg = conn.recv_bytes()
        except (EOFError, OSError):
            raise self._died(w) from None
        kind, body = msg[:1], msg[1:]
        if kind == want:
            return body
        if kind == b"e":
            raise self._error(w, body)
        raise RuntimeError(f"worker process {w + 1}: answer {kind!r} where {want!r} was due ({stage})")

    def _died(self, w):
        self._procs[w].join(5)
        return WorkerDied(w + 1, self._names[w], self._procs[w].exitcode, self._t)

    def _error(self, w, body):
        """The exception a worker reported, tagged with the stage (``_stage``) it happened in."""
        return read_error(body, f"worker process {w + 1} ({self._names[w]})")

    def _fail(self, e):
        self._broken = e
        return e

    def _check(self):
        if self._broken is not None:
            raise RuntimeError(f"the plant failed earlier: {self._broken}")
        if self._closed:
            raise RuntimeError("the plant is closed")

    def _send_all(self, msg: bytes):
        for w, conn in enumerate(self._conns):
            try:
                conn.send_bytes(msg)
            except OSError:
                raise self._fail(self._died(w)) from None

    def _gather(self, want: bytes, stage: str):
        """Every worker's answer; the first error in worker (= satellite) order is raised."""
        first = None
        for w in range(len(self._conns)):
            try:
                self._recv(w, want, stage)
            except WorkerDied as e:
                raise self._fail(e)
            except Exception as e:        # noqa: BLE001
                first = first or e
        if first is not None:
            raise self._fail(first)

    def _collect(self):
        """Every worker's answer to phase A (after its advance, when it ran ahead): (the first
        advance error, the first phase-A error), in worker (= satellite) order."""
        first_adv, first_a = None, None
        for w in range(len(self._conns)):
            try:
                self._recv(w, b"s", "sliding")
            except WorkerDied as e:
                raise self._fail(e)
            except Exception as e:        # noqa: BLE001 - the worker's
                if getattr(e, "_stage", None) == "advance":
                    first_adv = first_adv or e
                else:
                    first_a = first_a or e
        return first_adv, first_a
