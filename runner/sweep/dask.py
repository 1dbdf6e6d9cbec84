"""Running a sweep's tasks on dask.distributed: a LocalCluster of worker processes, or an
existing scheduler. Dask does the scheduling; each worker keeps its FMU pool between tasks
(sweep.worker._POOLS). A task whose worker dies is retried once on another worker, then it
is a row with status "crashed"."""
from __future__ import annotations

import logging
import secrets
import signal
import time


def start(address=None, workers=2):
    """(client, cluster or None, startup seconds)."""
    import dask
    from dask.distributed import Client, LocalCluster
    t0 = time.perf_counter()
    # one task per worker thread at a time (no queue on the workers: balanced, and after Ctrl-C
    # at most the running task per worker is lost); a task whose worker dies is retried once
    with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                          "distributed.scheduler.worker-saturation": 1.0}):
        if address:
            return Client(address), None, time.perf_counter() - t0
        # the worker processes inherit SIGINT ignored: Ctrl-C is the master's to handle (it
        # keeps what finished and shuts the cluster down), not a traceback in every worker
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR)
        finally:
            signal.signal(signal.SIGINT, previous)
        client = Client(cluster)
    return client, cluster, time.perf_counter() - t0


def stop(client, cluster):
    try:
        client.close(timeout=10)
    finally:
        if cluster is not None:
            cluster.close(timeout=10)


def run_on_dask(tasks, done, address=None, workers=2) -> str:
    """Submit every task (sweep.worker.run_one), call done(row) as each finishes."""
    from dask.distributed import as_completed
    from .worker import deferred_signals, run_one
    client, cluster, startup = start(address, workers)
    futures = []
    try:
        n = len(client.nthreads()) if cluster is None else workers
        token = secrets.token_hex(4)
        index = {}
        for task in tasks:
            fut = client.submit(run_one, task, pure=False, key=f"swarm-run-{token}-{task['index']}")
            index[fut.key] = task["index"]
            futures.append(fut)
        delivered = set()

        def deliver(fut):
            try:
                row = fut.result()
            except Exception as exc:          # KilledWorker: the process running it died
                row = {"status": "crashed", "error": f"the worker process died or failed: {exc!r}"}
            row["index"] = index[fut.key]
            delivered.add(fut.key)
            done(row)

        for fut in as_completed(futures):
            with deferred_signals():          # a finished run always gets its row
                deliver(fut)
            fut.release()
    except BaseException:
        with deferred_signals():              # interrupted: keep the rows of runs already done
            for fut in futures:
                if fut.key not in delivered and fut.status == "finished":
                    deliver(fut)
            client.cancel(futures)
        raise
    finally:
        stop(client, cluster)
    return f"{n} worker(s) at {address or 'a LocalCluster'}; cluster startup {startup:.2f} s"
