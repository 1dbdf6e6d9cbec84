"""Running a sweep's tasks on dask.distributed: a LocalCluster of worker processes, or an
existing scheduler whose workers share no file system with this client.

- What a run needs goes to every worker once, as a worker plugin (:class:`Shipment`: the FMUs'
  bytes and the scenario's text; see sweep.ship). The scheduler hands it to workers that join
  later or are restarted, too.
- Each worker writes a run's MCAP into its own temporary space and sends it back (inline, or
  pulled here in chunks); it is written into the output atomically, after its size and sha256
  were checked. A log that does not arrive (its worker died before it was pulled, or it is not
  where an fsspec output should have it) makes the run go again, up to ``RESEND`` times; after
  that the row is ``lost``.
- Dask does the scheduling; each worker keeps its FMU pool between tasks (sweep.worker._POOLS).
  A task whose worker dies is run again on another worker (the scheduler's
  ``allowed-failures``: once more on a LocalCluster); a run is delivered once, from one complete
  execution. A task that kept killing workers is a row with status ``crashed``.
"""
from __future__ import annotations

import contextlib
import logging
import secrets
from concurrent.futures import CancelledError
import signal
import time
from dataclasses import dataclass

from distributed import WorkerPlugin

from . import SchedulerLost, ship

RESEND = 2                 #: times a run whose log did not arrive is made again
POLL_S = 0.05              #: how often the client looks for finished runs
WORKERS_EVERY_S = 0.5      #: how often it asks the scheduler for the workers connected


class Unreachable(RuntimeError):
    """The Dask scheduler could not be reached (or the LocalCluster not started)."""


class LogLost(RuntimeError):
    """A run's log did not arrive in the output."""


class Shipment(WorkerPlugin):
    """The FMUs and the scenario of a sweep, installed on every worker (sweep.ship.install)."""

    idempotent = False

    def __init__(self, payload: dict):
        self.payload = payload

    def setup(self, worker=None):
        ship.install(self.payload)


@dataclass
class Session:
    client: object
    cluster: object | None
    startup: float
    address: str

    @property
    def label(self):
        return f"scheduler {self.address}" if self.cluster is None else "a LocalCluster"


#: A LocalCluster's workers run one simulation at a time on a machine we own: the statistical
#: profiler (a stack sample of every thread every 10 ms, under the GIL) and the 0.5 s system
#: monitor only take CPU from the run; measured, ~7 % of the workers' CPU on 8 runs of 50 s.
#: The nannies hand this configuration to their worker processes. And no MALLOC_TRIM_THRESHOLD_
#: in the workers' environment (the nanny's default sets 65536): setting it at all turns off
#: glibc's dynamic mmap threshold, so every allocation of 128 KiB or more (the network's tables,
#: a block of the grid at a time) is mmapped, page-faulted and unmapped each time; measured here,
#: a paper run in a worker took 0.57 s (median) with it and 0.36 s without, with ~20,000
#: against ~2,500 page faults (docs/performance.md). A cluster the user started keeps its own
#: configuration (docs/clusters.md says how to do the same there).
LOCAL_WORKER_CONFIG = {"distributed.worker.profile.enabled": False,
                       "distributed.admin.system-monitor.interval": "5s",
                       "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}


def start(address=None, workers=2):
    """(client, cluster or None, startup seconds); raises Unreachable."""
    import dask
    from dask.distributed import Client, LocalCluster
    t0 = time.perf_counter()
    # one task per worker thread at a time (no queue on the workers: balanced, and after Ctrl-C
    # at most the running task per worker is lost); a task whose worker dies is retried once
    with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                          "distributed.scheduler.worker-saturation": 1.0, **LOCAL_WORKER_CONFIG}):
        if address:
            timeout = dask.config.get("distributed.comm.timeouts.connect")
            try:
                client = Client(address, set_as_default=False)
            except Exception as exc:       # OSError / TimeoutError / ValueError (bad address)
                raise Unreachable(f"cannot reach the Dask scheduler at {address} (waited up to {timeout};"
                                  f" {type(exc).__name__}: {exc})") from None
            return client, None, time.perf_counter() - t0
        # the worker processes inherit SIGINT ignored: Ctrl-C is the master's to handle (it
        # keeps what finished and shuts the cluster down), not a traceback in every worker
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            # the workers' own log records stay silent below CRITICAL: a heartbeat that fails while
            # the cluster shuts down after Ctrl-C printed an ERROR with a traceback (seen once in
            # the suite, under load); what goes wrong in a run is its row, a worker lost a line
            # no dashboard; the scheduler's HTTP routes (health) on a free port, not on 8787, which
            # another cluster (a notebook's) may hold: then dask warned into the progress bar
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                   silence_logs=logging.CRITICAL)
        except Exception as exc:
            raise Unreachable(f"cannot start a LocalCluster of {workers} worker(s): {exc}") from None
        finally:
            signal.signal(signal.SIGINT, previous)
        client = Client(cluster, set_as_default=False)
    return client, cluster, time.perf_counter() - t0


@contextlib.contextmanager
def quiet_logs():
    """No log record below CRITICAL while the bar is up: what goes wrong (a worker that left, the
    scheduler lost) is said once, above the bar, by the sweep itself."""
    previous = logging.root.manager.disable
    logging.disable(logging.ERROR)
    try:
        yield
    finally:
        logging.disable(previous)


def stop(client, cluster):
    try:
        client.close(timeout=10)
    finally:
        if cluster is not None:
            cluster.close(timeout=10)


def connect(address=None, workers=2) -> Session:
    client, cluster, startup = start(address, workers)
    return Session(client, cluster, startup, address or client.scheduler.address)


def _workers(client) -> set:
    try:
        return set(client.scheduler_info(n_workers=-1).get("workers", {}))
    except Exception:                       # the scheduler is busy or gone: ask again later
        return set()


#: what a worker's nanny sets by default (distributed.nanny.pre-spawn-environ); a LocalCluster's
#: workers go without it (LOCAL_WORKER_CONFIG), a cluster the user started is told about it
TRIM_VARIABLE = "MALLOC_TRIM_THRESHOLD_"
TRIM_ADVICE = ("MALLOC_TRIM_THRESHOLD_ is set in {n} worker(s) ({value}; Dask's nanny sets it by default), which"
               " turns glibc's dynamic mmap threshold off: a run took 1.6x as long in such a worker here."
               " Start the workers with DASK_DISTRIBUTED__NANNY__PRE_SPAWN_ENVIRON=\"{{'MALLOC_TRIM_THRESHOLD_': None}}\""
               " (docs/clusters.md)")


def trim_threshold():
    """This worker's MALLOC_TRIM_THRESHOLD_ (None: not set); run on the workers by _Watch."""
    import os
    return os.environ.get(TRIM_VARIABLE)


class _Watch:
    """Workers connected: the bar's count, and a line above it when one joins or leaves; on a
    cluster the user started, one line if its workers run with MALLOC_TRIM_THRESHOLD_ set."""

    def __init__(self, session: Session, progress):
        self.session, self.progress = session, progress
        self.known: set | None = None
        self.last = 0.0
        self.asked: set = set()          # workers whose environment was looked at
        self.trimmed: dict = {}          # worker -> its MALLOC_TRIM_THRESHOLD_
        self.advised = False

    def poll(self, force=False):
        now = time.monotonic()
        if not force and now - self.last < WORKERS_EVERY_S:
            return
        self.last = now
        ws = _workers(self.session.client)
        if self.known is None:
            if not ws:
                self.progress.write(f"dask: no worker connected to {self.session.address} yet; waiting"
                                    f" (start one with: dask worker {self.session.address})", info=True)
        else:
            for w in sorted(ws - self.known):
                self.progress.write(f"dask: worker {w} joined ({len(ws)} connected)", info=True)
            for w in sorted(self.known - ws):
                self.progress.write(f"dask: worker {w} left ({len(ws)} connected); its running run"
                                    " goes to another worker", info=True)
        self.known = ws
        self.progress.set_workers(len(ws))
        if self.session.cluster is None and not self.advised and ws - self.asked:
            self._ask(ws - self.asked)

    def _ask(self, workers):
        self.asked |= workers
        try:
            got = self.session.client.run(trim_threshold, workers=sorted(workers), on_error="return")
        except Exception:                   # the scheduler is busy or gone: not worth a word
            return
        self.trimmed.update({w: v for w, v in got.items() if isinstance(v, str)})
        if self.trimmed:
            self.advised = True
            values = sorted(set(self.trimmed.values()))
            self.progress.write("dask: " + TRIM_ADVICE.format(n=len(self.trimmed), value=", ".join(values)), info=True)


def _receive(client, output, info: dict, chunk: int):
    """Put the log described by ``info`` (a row's ``log`` entry) into ``output``; LogLost."""
    name = info["name"]
    if "written" in info:                   # an fsspec output: the worker put it there
        size = output.size(name)
        if size != info["size"]:
            raise LogLost(f"the worker wrote {info['written']}/{name} ({info['size']} bytes) but this"
                          f" client finds {'no such file' if size is None else f'{size} bytes'} there"
                          " (is the URL the same storage for the workers and the client?)")
        if getattr(output, "protocol", None) in ("file", "local", "memory") and output.sha256(name) != info["sha256"]:
            raise LogLost(f"{output.where(name)} is not the log the worker wrote (sha256 differs)")
        return
    try:
        if "data" in info:
            output.receive(name, [info["data"]], info["size"], info["sha256"])
            return
        worker, token = info.get("worker"), info["held"]
        if worker not in _workers(client):
            raise LogLost(f"the worker {worker} holding it is gone")

        dropped = False

        def chunks():
            nonlocal dropped
            for offset in range(0, info["size"], chunk):
                last = offset + chunk >= info["size"]
                got = client.run(ship.read_chunk, token, offset, chunk, last, workers=[worker], on_error="return")
                data = got.get(worker)
                if not isinstance(data, bytes):
                    raise LogLost(f"reading it from {worker} failed: {data!r}")
                dropped = last
                yield data
        try:
            output.receive(name, chunks(), info["size"], info["sha256"])
        finally:
            if not dropped:                 # the last read drops it; else (a failure, an empty log) here
                client.run(ship.drop_held, [token], workers=[worker], on_error="ignore")
    except LogLost:
        raise
    except Exception as exc:                # LogMismatch, a connection lost half-way, ...
        raise LogLost(f"{type(exc).__name__}: {exc}") from exc


def _tidy_variants(output, name: str):
    """A run's stale .failed / .interrupted log goes when its new log arrives."""
    stem = name.split(".", 1)[0]
    for other in (f"{stem}.failed.mcap", f"{stem}.interrupted.mcap"):
        if other != name:
            output.unlink(other)


def run_on_dask(tasks, done, address=None, workers=2, *, session: Session | None = None,
                progress=None, output=None, shipment: dict | None = None) -> str:
    """Submit every task (sweep.worker.run_one), call ``done(row, size)`` as each finishes.

    With ``shipment`` (sweep.ship: FMUs and scenario) the tasks must name it (``fmus`` /
    ``scenario`` hashes) and carry ``log`` = {"mode": "return" | "fsspec", ...}; their logs come
    back into ``output``. Without it the tasks run as given (e.g. writing to shared paths)."""
    from dask.distributed import as_completed
    from .worker import deferred_signals, run_one
    own = session is None
    session = session or connect(address, workers)
    client = session.client
    _, chunk = ship.log_limits()
    token = secrets.token_hex(4)
    plugin = f"swarm-fmu-sweep-{token}"
    watch = _Watch(session, progress) if progress is not None else None
    futures: dict = {}                      # key -> (index, attempt)
    live: dict = {}                         # key -> future, until delivered
    by_index = {t["index"]: t for t in tasks}
    delivered: set = set()
    ac = as_completed(loop=client.loop)
    stopping = False

    def submit(task, attempt=0):
        key = f"swarm-run-{token}-{task['index']}" + (f"-again-{attempt}" if attempt else "")
        fut = client.submit(run_one, task, pure=False, key=key)
        futures[fut.key] = (task["index"], attempt)
        live[fut.key] = fut
        ac.add(fut)

    def say(message, info=False):
        if progress is not None:
            progress.write(message, info=info)

    def deliver(fut):
        index, attempt = futures.pop(fut.key)
        live.pop(fut.key, None)
        if index in delivered:
            fut.release()
            return
        try:
            row = fut.result()
        except Exception as exc:
            if isinstance(exc, CancelledError) or client.status != "running":
                # not cancelled by us: the scheduler went away with it
                futures[fut.key], live[fut.key] = (index, attempt), fut
                raise SchedulerLost(f"lost the connection to the Dask scheduler at {session.address}") from None
            # KilledWorker: the process running it died (allowed-failures times)
            row = {"status": "crashed", "error": f"the worker process died or failed: {exc!r}"}
        fut.release()
        info = row.pop("log", None)
        size = None
        if info is not None and output is not None:
            try:
                _receive(client, output, info, chunk)
                row["mcap"], size = output.where(info["name"]), info["size"]
                _tidy_variants(output, info["name"])
            except LogLost as exc:
                if attempt < RESEND and not stopping:
                    say(f"run {index}: its log did not arrive ({exc}); making the run again")
                    submit(by_index[index], attempt + 1)
                    return
                row.update(status="lost", error=f"its log did not arrive: {exc}", mcap="")
        row["index"] = index
        delivered.add(index)
        done(row, size)

    quiet = quiet_logs()                      # Dask's own log lines would break the bar
    quiet.__enter__()
    try:
        if shipment is not None:
            client.register_plugin(Shipment(shipment), name=plugin)
            tasks = [{**t, "log": {**t["log"], "sweep": token}} for t in tasks]
            by_index = {t["index"]: t for t in tasks}
        if watch is not None:
            watch.poll(force=True)
        for task in tasks:
            submit(task)
        while not ac.is_empty():
            if ac.has_ready():
                for fut in ac.next_batch(block=False):
                    with deferred_signals():      # a finished run always gets its row
                        deliver(fut)
            else:
                time.sleep(POLL_S)
            if watch is not None:
                watch.poll()
    except SchedulerLost:
        raise
    except BaseException:
        stopping = True
        with deferred_signals():              # interrupted: keep the rows of runs already done
            for fut in list(live.values()):
                if fut.status == "finished" and fut.key in futures:
                    try:
                        deliver(fut)
                    except SchedulerLost:
                        break
            try:
                client.cancel(list(live.values()))
            except Exception:
                pass
        raise
    finally:
        quiet.__exit__(None, None, None)
        try:
            if shipment is not None and client.status == "running":
                client.run(ship.drop_held, prefix=token, on_error="ignore")
                client.unregister_worker_plugin(plugin)
        except Exception:
            pass
        if own:
            stop(client, session.cluster)
    n = len(_workers(client)) if not own else (workers if session.cluster is not None else 0)
    return f"{n} worker(s) at {address or 'a LocalCluster'}; cluster startup {session.startup:.2f} s"

