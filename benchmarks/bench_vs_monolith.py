"""Issue 15's table in one invocation: swarm-run against an independent monolithic numpy
implementation of the same model (benchmarks/monolith.py, vectorised over satellites), the FMU
engine against pythonfmu's call floor, the ring's scaling in N, and the MCAP logging share.

First it checks the monolith against the direct engine (<= 1e-9 on the paper's first 5 s; an
assertion). Then, interleaved and repeated (medians):
  * whole process, scenarios/paper.yaml, 100 s at h = 0.01 s: `swarm-run` (FMU engine, MCAP
    written), `swarm-run --engine direct`, and `benchmarks/monolith.py` (numpy, no log);
  * the master loop without sinks, FMU vs direct engine, against the floor x the calls it makes
    (benchmarks/bench_fmi_floor.py);
  * ring (scenarios/ring-64.yaml, satellites.generate.count = N), FMU engine, the master loop
    with the sinks swarm-run uses, wall per simulated second, N = 4, 64, 256;
  * the MCAP share: the paper's master loop (FMU engine, 100 s, summary sink) with and without the MCAP sink,
    the recorder chosen as swarm-run chooses it (assemble.open_recorder);
  * ring N = 256 with --processes 2 against 1 (bench_processes.py);
  * peak RSS of the direct engine at t_end 100 and 1000 s (bench_memory.py);
  * Basilisk's two loops (bench_basilisk.py), in the whole-process round, where bsk is installed.

Run: .venv/bin/python benchmarks/bench_vs_monolith.py [--repeats 3] [--quick]
"""
import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PAPER = ROOT / "scenarios" / "paper.yaml"
#: the logging share's pairs (at least): the paper's master loop now takes ~0.3 s, and one pair
#: alone here ranges over +-50 % (the machine's drift), so its median needs many
LOGGING_REPEATS = 15
sys.path.insert(0, str(HERE))

from _timing import wall  # noqa: E402
import bench_fmi_floor  # noqa: E402
import bench_memory  # noqa: E402
import bench_processes  # noqa: E402
import bench_scaling  # noqa: E402
import monolith  # noqa: E402


def check_monolith(t_end=5.0, tol=1e-9):
    """max |monolith - direct engine| over sigma and omega of every satellite, every step."""
    import numpy as np
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner.assemble import make_network   # the rows compiled, as swarm-run
    from swarm_fmu_runner.assemble import make_plant
    from swarm_fmu_runner.master import run
    sc = load_scenario(PAPER, [f"simulation.t_end={t_end}"])
    rows = []
    plant = make_plant(sc, "direct")
    run(sc, plant, make_network(sc), [lambda k, t, p, n, s: rows.append([v for x in p.x for v in x])])
    direct = np.array(rows).reshape(len(rows), len(sc.satellites), 6)
    _, s, w = monolith.simulate(sc, network="paper")
    err = float(np.max(np.abs(np.concatenate([s, w], axis=2) - direct)))
    assert err <= tol, f"monolith and direct engine differ by {err:.3g} over {t_end} s (> {tol:g})"
    return err


def whole_process(repeats, tmp):
    run = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run", str(PAPER), "-q"]
    cmds = {"fmu": run + ["-o", str(Path(tmp) / "f.mcap")],
            "direct": run + ["--engine", "direct", "-o", str(Path(tmp) / "d.mcap")],
            "monolith": [sys.executable, str(HERE / "monolith.py"), str(PAPER)]}
    try:                                                      # the peer, where it is installed
        import Basilisk  # noqa: F401
        basilisk = str(HERE / "bench_basilisk.py")
        cmds["bsk_cpp"] = [sys.executable, basilisk, "--case", "cpp"]
        cmds["bsk_python"] = [sys.executable, basilisk, "--case", "python"]
    except ImportError:
        pass
    wall(cmds["fmu"])                                         # warm-up: FMU build check, caches
    got = {k: [] for k in cmds}
    for _ in range(repeats):                                  # interleaved
        for k, c in cmds.items():
            got[k].append(wall(c))
    return {k: statistics.median(v) for k, v in got.items()}


def logging_share(repeats, tmp, t_end=100.0):
    """The paper's master loop (FMU engine) with and without the MCAP sink, interleaved, both
    with the run summary's sink (as swarm-run runs it: what the log adds to the run), the
    recorder chosen as swarm-run chooses it (assemble.open_recorder: in a process of its own
    where a core is free); from opening the log to closing it and the plant, in execute()'s
    order (a log's own process finishes the file while the plant closes); the plant's close is
    in both runs' time. Which of the two goes first alternates from one repeat to the next.
    Medians of: the wall time, this process's CPU time (immune to other jobs taking the core,
    not to a busy sibling), the CPU time inside the sink on the steps it logs and in the
    close, and the CPU time of the log's own process (0 in process).
    Returns the shares of the run with the log: wall, CPU of this process, sink, log process."""
    import resource
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner.assemble import make_network   # the rows compiled, as swarm-run
    from swarm_fmu_runner.assemble import make_plant, open_recorder, start_log
    from swarm_fmu_runner.master import run
    from swarm_fmu_runner.sinks import McapSink
    from swarm_fmu_runner.summary_sink import SummarySink
    sc = load_scenario(PAPER, [f"simulation.t_end={t_end}"])
    sim = sc.simulation

    def children_cpu():
        r = resource.getrusage(resource.RUSAGE_CHILDREN)
        return r.ru_utime + r.ru_stime
    got = {True: [], False: []}
    kind = None
    for i in range(repeats):
        for log in ((True, False) if i % 2 == 0 else (False, True)):    # alternated: the second of
            # two back-to-back runs here is often the faster (bench_processes.py found it)
            path = Path(tmp) / f"x{i}.mcap"
            started = start_log(path) if log else None   # as execute(): forked before the plant is made
            plant, net = make_plant(sc, "fmu"), make_network(sc)
            sinks, spent = [SummarySink(sc, keep_series=False)], [0.0]     # as swarm-run: always
            t0, c0, k0 = time.perf_counter(), time.process_time(), children_cpu()
            if log:
                rec = open_recorder(sc, path, "fmu", plant=plant, started=started)
                kind = type(rec).__name__
                sink, clock = McapSink(rec, sim.log_every, sim.n_steps), time.process_time

                def timed(k, *a, sink=sink, clock=clock, spent=spent, every=sim.log_every, last=sim.n_steps):
                    if k % every and k != last:    # not logged: not timed (2 clock reads cost more)
                        return sink(k, *a)
                    c = clock()
                    sink(k, *a)
                    spent[0] += clock() - c
                sinks.insert(0, timed)
            run(sc, plant, net, sinks)
            closing = 0.0
            if log and hasattr(rec, "finish"):   # as execute() (run_log.close_log_and_plant): the log's
                rec.finish("ok")                 # process finishes the file while the plant closes,
                plant.close()                    # then exits (reap)
                c1 = time.process_time()
                rec.close("ok")
                closing = time.process_time() - c1
                rec.reap()                       # reaped: its CPU time is counted
            else:
                if log:
                    c1 = time.process_time()
                    rec.close("ok")
                    closing = time.process_time() - c1
                plant.close()
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            got[log].append((wall, cpu, spent[0] + closing, children_cpu() - k0))
    med = {log: [statistics.median(r[j] for r in rows) for j in range(4)] for log, rows in got.items()}
    (w1, c1, sink, child), (w0, c0, _, _) = med[True], med[False]
    pairs = [(a[0] - b[0]) / a[0] for a, b in zip(got[True], got[False])]   # each interleaved pair's share
    pairs_cpu = [(a[1] - b[1]) / a[1] for a, b in zip(got[True], got[False])]
    return {"wall": (w1, w0), "cpu": (c1, c0), "share_wall": (w1 - w0) / w1, "share_cpu": (c1 - c0) / c1,
            "sink": sink / c1, "child": child / c1, "kind": kind, "pairs": (min(pairs), max(pairs)),
            "pair_median": (statistics.median(pairs), statistics.median(pairs_cpu))}


def logging_row(lg) -> tuple[str, bool]:
    (w1, w0), (c1, c0) = lg["wall"], lg["cpu"]
    text = (f"{100 * lg['share_wall']:.1f} % by wall time ({w1:.2f} vs {w0:.2f} s without the MCAP sink), "
            f"{100 * lg['share_cpu']:.1f} % by this process's CPU time ({c1:.2f} vs {c0:.2f} s); in the sink and "
            f"close {100 * lg['sink']:.1f} %; the log's own process {100 * lg['child']:.1f} % more, on the other core; "
            f"by wall time, one interleaved pair at a time, from {100 * lg['pairs'][0]:.1f} % to {100 * lg['pairs'][1]:.1f} %"
            f" (the spread of this machine), the pairs' median {100 * lg['pair_median'][0]:.1f} % "
            f"({100 * lg['pair_median'][1]:.1f} % by CPU time)")
    # met only if all four are: the two arms' medians can fall in different phases of the
    # machine (a share of -23 % came so), the two runs of a pair seldom do
    return text, max(lg["share_wall"], lg["share_cpu"], *lg["pair_median"]) <= 0.05


def ring(repeats, tmp, sizes):
    bench_scaling.one(4, 0.1, tmp)                            # warm-up
    got = {n: [] for n in sizes}
    for _ in range(repeats):
        for n, t_end in sizes.items():
            got[n].append(bench_scaling.one(n, t_end, tmp))
    return {n: {k: statistics.median(r[k] for r in rs) for k in rs[0]} for n, rs in got.items()}


def memory_flat(tmp, t_ends=(100.0, 1000.0)):
    """Peak RSS (MB) of `swarm-run paper.yaml --engine direct` (log_every 1000) per t_end."""
    return {t: bench_memory.run_peak_rss(t, Path(tmp) / f"m{t:g}.mcap")[0] for t in t_ends}


def processes(repeats, tmp, n=256, t_end=1.0):
    """Ring N, FMU engine with the sinks, wall per simulated second: P = 1 and P = 2 interleaved."""
    got = {1: [], 2: []}
    for r in range(repeats):
        for p in ((1, 2) if r % 2 == 0 else (2, 1)):     # alternated, as bench_processes.py does
            got[p].append(bench_processes.one(n, p, t_end, tmp)["loop"])
    # the speed-up of each round alone (its P = 1 and P = 2 runs back to back): how far this
    # machine's speed drifts between rounds, which the medians above hide
    return {**{p: statistics.median(v) for p, v in got.items()}, "rounds": [a / b for a, b in zip(got[1], got[2])]}


def row(what, now, target, ok):
    print(f"| {what} | {now} | {target} | {'PASS' if ok else 'FAIL'} |")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="ring N = 256 for 0.5 s, fewer steps elsewhere")
    ap.add_argument("--only", choices=["logging"], help="just the MCAP logging share")
    args = ap.parse_args(argv)
    R = args.repeats
    if args.only == "logging":
        with tempfile.TemporaryDirectory() as tmp:
            lg = logging_share(R, tmp, 20.0 if args.quick else 100.0)
        text, ok = logging_row(lg)
        print(f"MCAP logging share (paper, FMU engine, master loop, {lg['kind']}, medians of {R}, interleaved): "
              f"{text}; target <= 5 %: {'PASS' if ok else 'FAIL'}")
        return 0
    err = check_monolith()
    print(f"monolith vs direct engine, paper.yaml first 5 s: max |difference| = {err:.2g} (<= 1e-9)")
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        wp = whole_process(R, tmp)
        fl = bench_fmi_floor.measure(R)
        # simulated seconds per size: at least ~0.1 s of loop each (N = 4 takes ~5 ms per simulated
        # second since the rows are in C: 2 s of it was a 10 ms loop, and a ratio of noise)
        rg = ring(R, tmp, {4: 2.0 if args.quick else 20.0, 64: 4.0, 256: 0.5 if args.quick else 1.0})
        lg = logging_share(max(R, LOGGING_REPEATS), tmp, 20.0 if args.quick else 100.0)
        mem = memory_flat(tmp)
        pp = processes(R, tmp, t_end=0.5 if args.quick else 2.0)
    load1 = os.getloadavg()
    print(f"medians of {R}, interleaved; load average (1 min) {load0[0]:.1f} before, {load1[0]:.1f} after, "
          f"on {os.cpu_count()} cores")
    print()
    print("| what | now | target | met |")
    print("|---|---|---|---|")
    m = wp["monolith"]
    row("`swarm-run scenarios/paper.yaml` vs the monolith (whole process, 100 s)",
        f"{wp['fmu']:.2f} s vs {m:.2f} s = {wp['fmu'] / m:.2f}x", "<= 0.5x", wp["fmu"] / m <= 0.5)
    row("same, `--engine direct`", f"{wp['direct']:.2f} s = {wp['direct'] / m:.2f}x", "<= 0.2x",
        wp["direct"] / m <= 0.2)
    extra = fl["fmu_us"] - fl["direct_us"]
    row("FMU engine / direct engine",
        f"{wp['fmu'] / wp['direct']:.2f}x whole process; loop {fl['fmu_us']:.0f} vs {fl['direct_us']:.0f} µs/step: "
        f"FMI adds {extra:.0f} µs = {fl['calls']} calls x {fl['per_call_us']:.2f} µs "
        f"(floor x calls {fl['floor_step_us']:.0f} µs; per round, against the floor measured beside it: "
        f"{fl['ratio']:.2f}x)",
        "FMI adds <= floor x calls + 10 %", fl["ratio"] <= 1.1)
    b = rg[4]["loop"]
    r256, r64 = rg[256]["loop"] / b, rg[64]["loop"] / b
    p = rg[256]
    row("ring, FMU engine, N = 256 vs N = 4 (wall per simulated second)",
        f"{p['loop']:.2f} vs {b:.3f} s = {r256:.0f}x (pairs {100 * p['pairs'] / p['loop']:.0f} % of the loop; "
        f"end table {p['table']:.2f} s)",
        f"<= {bench_scaling.TARGETS[256]}x (linear is 64x)", r256 <= bench_scaling.TARGETS[256])
    row("ring N = 64 vs N = 4", f"{rg[64]['loop']:.3f} s = {r64:.1f}x", f"<= {bench_scaling.TARGETS[64]}x",
        r64 <= bench_scaling.TARGETS[64])
    row("ring N = 256, FMU engine, `--processes 2` vs 1 (wall per simulated second)",
        f"{pp[2]:.2f} vs {pp[1]:.2f} s = {pp[1] / pp[2]:.2f}x faster (round by round: "
        f"{', '.join(f'{x:.2f}x' for x in pp['rounds'])})", ">= 1.6x", pp[1] / pp[2] >= 1.6)
    (t0, m0), (t1, m1) = mem.items()
    row(f"peak memory, paper.yaml direct, t_end {t0:g} -> {t1:g} s (log_every 1000)",
        f"{m0:.0f} MB -> {m1:.0f} MB (10^7 steps: `bench_memory.py --1e7`)", "flat, <= 150 MB", max(m0, m1) <= 150)
    if "bsk_python" in wp:
        row("swarm-run (FMU engine) vs Basilisk with a Python controller (4 hubs, 100 s, whole process)",
            f"{wp['fmu']:.2f} s vs {wp['bsk_python']:.2f} s = {wp['fmu'] / wp['bsk_python']:.2f}x", "< 1x",
            wp["fmu"] < wp["bsk_python"])
        row("`--engine direct` vs Basilisk's all-C++ loop", f"{wp['direct']:.2f} s vs {wp['bsk_cpp']:.2f} s = "
            f"{wp['direct'] / wp['bsk_cpp']:.2f}x", "< 1x", wp["direct"] < wp["bsk_cpp"])
    else:
        print("| Basilisk rows | SKIP: bsk not installed (`pip install --no-deps bsk==2.12.1 colorama==0.4.6`, as `make test` and `make bench` do) | | |")
    text, ok = logging_row(lg)
    row(f"MCAP logging share of the run (paper, FMU engine, master loop, medians of {max(R, LOGGING_REPEATS)}; {lg['kind']})",
        text, "<= 5 %", ok)
    print()
    print(f"pythonfmu floor (empty FMU, 6 reals): get {fl['floor']['get']:.2f}, set {fl['floor']['set']:.2f}, "
          f"doStep {fl['floor']['doStep']:.2f} µs; FMU engine: {fl['calls'] / fl['n_sats']:.2f} calls per "
          f"satellite-step ({fl['counts']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
