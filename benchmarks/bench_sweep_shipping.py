"""What shipping costs on Dask: the FMUs and the scenario out to a worker (once per worker) and
a run's MCAP back to the client, against the wall time of one 100 s run of
scenarios/montecarlo.yaml (run 0, t_end = 100 s) on that worker. Target: <= 5 %.

On a LocalCluster of 1 worker process (its own TMPDIR, so its FMU cache starts empty):
- the run itself, as a task that writes its log where it is told (no shipping; the baseline);
- FMUs + scenario: packing them (reading, hashing, compressing) and ``register_plugin(Shipment)``
  with an empty cache on the worker (pickling, client -> scheduler -> worker, unpacking and
  writing the .fmu files there), with the client's
  compiled modules (the log's encoder, the network's rows) as a sweep ships them;
- the log back, inline (the default below 64 MiB) and pulled in chunks (16 MiB): a worker task
  ``send_log`` on a copy of the run's own log, then the client's checked atomic write, minus
  the round trip of an empty task;
- end to end: the same run as ``swarm-run --scheduler`` makes it (shipped FMUs and
  scenario, log sent back) against the baseline task;
- and a sweep of ``--sweep-runs`` runs on a LocalCluster of 2 workers, as ``swarm-run`` makes it
  (run_on_dask with the shipment, logs back) against the same tasks writing their logs in place
  on shared paths (no shipment: what sweeps did before), in ABBA order, on the same cluster.

Run: .venv/bin/python benchmarks/bench_sweep_shipping.py [--repeats 5] [--runs 3] [--t-end 100]
"""
import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MC = ROOT / "scenarios" / "montecarlo.yaml"
TARGET = 0.05


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--runs", type=int, default=3, help="100 s runs per way of making them")
    ap.add_argument("--t-end", type=float, default=100.0)
    ap.add_argument("--sweep-runs", type=int, default=8, help="runs of the 2-worker sweep (0: skip it)")
    ap.add_argument("--sweep-repeats", type=int, default=2)
    args = ap.parse_args(argv)
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_fmus.build import ensure_built
    from swarm_fmu_runner.sweep import plan_sweep, shipped, tasks_for
    from swarm_fmu_runner.sweep import ship
    from swarm_fmu_runner.sweep.dask import Shipment, _receive, start, stop
    from swarm_fmu_runner.sweep.output import LocalOutput
    from swarm_fmu_runner.sweep.worker import run_one

    sc = load_scenario(MC, ["sweep.runs=1", f"simulation.t_end={args.t_end}"])
    planner, plans = plan_sweep(sc)
    fmu_paths = ensure_built()
    with tempfile.TemporaryDirectory(prefix="bench_shipping_") as tmp:
        tmp = Path(tmp)
        (tmp / "worker-tmp").mkdir()
        old_tmpdir = os.environ.get("TMPDIR")
        os.environ["TMPDIR"] = str(tmp / "worker-tmp")     # the worker's own (empty) cache
        try:
            client, cluster, _ = start(None, 1)
        finally:
            if old_tmpdir is None:
                os.environ.pop("TMPDIR")
            else:
                os.environ["TMPDIR"] = old_tmpdir
            tempfile.tempdir = None
        try:
            payload = ship.pack(fmu_paths, sc)
            size_fmus = (sum(f[1] for f in payload["fmus"]["files"].values())
                         + sum(item["size"] for item in payload["compiled"]))
            wire = len(payload["fmus"]["blob"]) + sum(len(item["data"]) for item in payload["compiled"])
            # FMUs + scenario packed (read, hashed, compressed) and out, with an empty cache each time
            t_fmus, t_pack = [], []
            for k in range(args.repeats):
                client.run(ship.forget)
                t0 = time.perf_counter()
                packed = ship.pack(fmu_paths, sc)
                t_pack.append(time.perf_counter() - t0)
                client.register_plugin(Shipment(packed), name=f"bench-shipment-{k}")
                t_fmus.append(time.perf_counter() - t0)
                client.unregister_worker_plugin(f"bench-shipment-{k}")
            client.register_plugin(Shipment(payload), name="bench-shipment")

            # the runs: the baseline task (log written in place) and as a sweep makes them
            local = tasks_for(sc, planner, plans, tmp / "baseline", "fmu", fmu_paths)[0]
            (tmp / "baseline").mkdir()
            out = LocalOutput(tmp / "shipped")
            inline_max, chunk = ship.log_limits()
            remote = shipped([local], payload, {"mode": "return", "inline_max": inline_max})[0]
            t_base, t_e2e, w_base, w_e2e = [], [], [], []
            for _ in range(args.runs):
                t0 = time.perf_counter()
                row = client.submit(run_one, local, pure=False).result()
                t_base.append(time.perf_counter() - t0)
                w_base.append(row["wall_s"])
                assert row["status"] == "ok", row
                t0 = time.perf_counter()
                row = client.submit(run_one, remote, pure=False).result()
                _receive(client, out, row["log"], chunk)
                t_e2e.append(time.perf_counter() - t0)
                w_e2e.append(row["wall_s"])
                assert row["status"] == "ok", row
            log = Path(local["mcap"])
            size_log = log.stat().st_size

            # the log back: inline and in chunks, minus an empty task's round trip
            def ship_back(how):
                copy = tmp / "worker-side.mcap"
                client.submit(shutil.copyfile, str(log), str(copy), pure=False).result()
                t0 = time.perf_counter()
                info = client.submit(ship.send_log, copy, how, pure=False).result()
                _receive(client, out, info, chunk)
                return time.perf_counter() - t0
            empty = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                client.submit(len, "x", pure=False).result()
                empty.append(time.perf_counter() - t0)
            rt = statistics.median(empty)
            t_inline = [ship_back({"mode": "return", "inline_max": inline_max}) - rt for _ in range(args.repeats)]
            t_chunks = [ship_back({"mode": "return", "inline_max": 0}) - rt for _ in range(args.repeats)]
        finally:
            stop(client, cluster)
        sweep = sweep_ab(args, tmp, fmu_paths) if args.sweep_runs else None

    med = statistics.median
    run_s = med(w_base)
    fm, li, lc = med(t_fmus), med(t_inline), med(t_chunks)
    print(f"one {args.t_end:g} s run of montecarlo.yaml on 1 LocalCluster worker, {os.cpu_count()} cores,"
          f" medians of {args.repeats} (runs: {args.runs}); load average {os.getloadavg()[0]:.2f}")
    print(f"  run (baseline task, log written in place): {run_s:7.3f} s inside the worker,"
          f" {med(t_base):.3f} s submit to result")
    print(f"  FMUs, compiled modules + scenario packed and out ({size_fmus / 1e6:.2f} MB, {wire / 1e6:.2f} MB"
          f" compressed, empty cache): {fm * 1e3:7.1f} ms   samples "
          + ", ".join(f"{x * 1e3:.0f}" for x in t_fmus))
    print(f"    of which packing them on the client (once per sweep): {med(t_pack) * 1e3:.1f} ms; out to the worker and"
          f" installed there: {med([a - b for a, b in zip(t_fmus, t_pack)]) * 1e3:.1f} ms")
    print(f"  log back ({size_log / 1e6:.2f} MB) inline:   {li * 1e3:7.1f} ms   samples "
          + ", ".join(f"{x * 1e3:.0f}" for x in t_inline))
    print(f"  log back in {chunk >> 20} MiB chunks:      {lc * 1e3:7.1f} ms   samples "
          + ", ".join(f"{x * 1e3:.0f}" for x in t_chunks))
    print(f"  end to end, as a sweep makes it: {med(t_e2e):.3f} s vs {med(t_base):.3f} s baseline"
          f" ({100 * (med(t_e2e) / med(t_base) - 1):+.1f} %, run-to-run noise included)   samples "
          + ", ".join(f"{a:.2f}/{b:.2f}" for a, b in zip(t_e2e, t_base)))
    out_e2e = med([a - b for a, b in zip(t_e2e, w_e2e)])
    out_base = med([a - b for a, b in zip(t_base, w_base)])
    print(f"  outside the run itself (submit to log written, minus the worker's run time):"
          f" {out_e2e * 1e3:.1f} ms as a sweep makes it, {out_base * 1e3:.1f} ms baseline")
    if sweep is not None:
        shipped_s, in_place_s = med(sweep["shipped"]), med(sweep["in place"])
        print(f"  sweep of {args.sweep_runs} runs on 2 workers: {shipped_s:.2f} s shipped vs {in_place_s:.2f} s"
              f" in place ({100 * (shipped_s / in_place_s - 1):+.1f} %)   samples "
              + ", ".join(f"{a:.2f}/{b:.2f}" for a, b in zip(sweep["shipped"], sweep["in place"])))
    worst = (fm + max(li, lc)) / run_s
    print(f"  shipping = (FMUs + log) / run = {100 * (fm + li) / run_s:.2f} % inline, {100 * worst:.2f} % chunked"
          f" (target <= {100 * TARGET:g} %, FMUs counted whole for one run): {'PASS' if worst <= TARGET else 'FAIL'}")
    return 0


def sweep_ab(args, tmp: Path, fmu_paths):
    """Seconds of a sweep on a 2-worker LocalCluster: {"shipped": [...], "in place": [...]}."""
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner.sweep import plan_sweep, shipped, tasks_for
    from swarm_fmu_runner.sweep import ship
    from swarm_fmu_runner.sweep.dask import connect, run_on_dask, stop
    from swarm_fmu_runner.sweep.output import LocalOutput
    sc = load_scenario(MC, [f"sweep.runs={args.sweep_runs}", f"simulation.t_end={args.t_end}"])
    planner, plans = plan_sweep(sc)
    session = connect(None, 2)
    times = {"shipped": [], "in place": []}
    try:
        for k in range(args.sweep_repeats):
            for way in (("shipped", "in place") if k % 2 else ("in place", "shipped")):   # ABBA...
                out = LocalOutput(tmp / f"sweep-{way.replace(' ', '-')}-{k}")
                out.mkdir()
                tasks = tasks_for(sc, planner, plans, out, "fmu", fmu_paths)
                shipment = None
                if way == "shipped":
                    shipment = ship.pack(fmu_paths, sc)
                    tasks = shipped(tasks, shipment, {"mode": "return", "inline_max": ship.log_limits()[0]})
                rows = []
                t0 = time.perf_counter()
                run_on_dask(tasks, lambda row, size=None: rows.append(row), session=session, output=out,
                            shipment=shipment)
                times[way].append(time.perf_counter() - t0)
                assert len(rows) == len(tasks) and all(r["status"] == "ok" for r in rows), rows
    finally:
        stop(session.client, session.cluster)
    return times


if __name__ == "__main__":
    sys.exit(main())
