"""The timing helpers the benchmarks share."""
import statistics
import subprocess
import time


def per_call_us(fn, repeats, n):
    """Median over `repeats` of the µs per call of fn(), called n times in a row."""
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        samples.append((time.perf_counter() - t0) / n * 1e6)
    return statistics.median(samples)


def wall(cmd, tries=2):
    """Whole-process seconds of cmd (retried once: others edit this working tree concurrently)."""
    for _ in range(tries):
        t0 = time.perf_counter()
        p = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if p.returncode == 0:
            return time.perf_counter() - t0
    raise RuntimeError(f"{' '.join(map(str, cmd))} failed (exit {p.returncode}):\n{p.stderr[-2000:]}")
