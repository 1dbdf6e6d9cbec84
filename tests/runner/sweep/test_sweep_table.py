"""The sweep's table without pandas (sweep.table): the CSV bytes pandas wrote, a Parquet file
pandas reads as the same DataFrame; and the report process that makes the Parquet file and the
histogram on a free core (sweep.report), with the same bytes as when they are made in process."""
import io
import math
import os
import signal
import sys
from pathlib import Path

import pandas as pd
import pytest

from swarm_fmu_runner.sweep import table
from swarm_fmu_runner.sweep.plan import RunPlan
from swarm_fmu_runner.sweep.report import ReportProcess, due
from swarm_fmu_runner.sweep.summary import Summary

COLUMNS = ["index", "seed", "status", "error", "a.sat1", "grid", "settle_1deg", "settle_0.1deg",
           "peak_torque", "steps", "t_reached", "flag", "maybe", "nothing", "nan_only", "mixed", "mcap"]


def _rows():
    """Rows as a sweep makes them: ok rows, a failed one without measures, an invalid one
    without steps, text that needs quoting, infinities and NaN, bools, a column never set."""
    return [
        {"index": 0, "seed": 2244058087, "status": "ok", "error": "", "a.sat1": 0.779701987099804,
         "grid": '{"k": [1, 2]}', "settle_1deg": 4.58, "settle_0.1deg": math.inf, "peak_torque": 1013.0,
         "steps": 10000, "t_reached": 100.0, "flag": True, "maybe": True, "nan_only": math.nan,
         "mixed": 1, "mcap": "run-0000.mcap"},
        {"index": 1, "seed": 7, "status": "failed", "error": 'FMU "x", t = 1.5 s,\nfmi2Discard',
         "a.sat1": 1.0, "grid": "null", "steps": 150, "t_reached": 1.5, "flag": False, "maybe": None,
         "nan_only": math.nan, "mixed": "text", "mcap": ""},
        {"index": 2, "seed": 8, "status": "invalid", "error": "x: expected a number", "a.sat1": 1e-05,
         "grid": "[]", "settle_1deg": 0.30000000000000004, "settle_0.1deg": -math.inf, "peak_torque": 1e16,
         "flag": True, "nan_only": math.nan, "mixed": 2.5, "mcap": ""},
        {"index": 3, "seed": 9, "status": "crashed", "error": math.nan, "a.sat1": 1.5, "flag": True,
         "maybe": False, "nan_only": math.nan, "mixed": None, "mcap": ""},
    ]


def _pandas_frame(rows):
    return pd.DataFrame(rows, columns=COLUMNS)


def test_the_csv_is_the_bytes_pandas_wrote():
    rows = _rows()
    assert table.to_csv(rows, COLUMNS) == _pandas_frame(rows).to_csv(index=False).encode()
    for k in range(len(rows)):                     # and every single row alone (other inferred types)
        assert table.to_csv(rows[k:k + 1], COLUMNS) == _pandas_frame(rows[k:k + 1]).to_csv(index=False).encode()
    assert table.to_csv([], COLUMNS) == _pandas_frame([]).to_csv(index=False).encode()


def test_the_parquet_reads_back_as_the_frame_pandas_wrote():
    rows = _rows()
    mine = pd.read_parquet(io.BytesIO(table.to_parquet(rows, COLUMNS)))
    assert list(mine.columns) == COLUMNS
    assert mine["steps"].dtype == "float64" and mine["index"].dtype == "int64"     # pandas' upcast kept
    # a column of numbers and text, which pandas' to_parquet refuses (ArrowInvalid), is text here
    assert mine["mixed"].tolist()[:3] == ["1", "text", "2.5"] and pd.isna(mine["mixed"][3])
    cols = [c for c in COLUMNS if c != "mixed"]
    buf = io.BytesIO()
    pd.DataFrame(rows, columns=cols).to_parquet(buf, index=False)
    theirs = pd.read_parquet(io.BytesIO(buf.getvalue()))
    pd.testing.assert_frame_equal(mine[cols], theirs)


def _summary(out):
    plans = [RunPlan(index=k, seed=k + 1) for k in range(4)]
    s = Summary(out, plans, {k: [f"sweep.only={k}"] for k in range(4)}, (1.0, 0.1), title="t")
    for k, settle in enumerate((2.5, 3.0, math.inf, None)):
        row = {"index": k, "status": "ok" if settle is not None else "failed", "error": "" if settle else "boom"}
        if settle is not None:
            row.update({"settle_1deg": settle, "settle_0.1deg": settle * 2, "final_err_deg": 0.01 * k,
                        "peak_torque": 1.0 + k, "steps": 100, "t_reached": 1.0})
        s.add(row)
    return s


def _report_with_pandas(s, wall, files, plots):
    """Summary.print_report as it was written with pandas (until 2026-12-24): the reference."""
    df = s.frame()
    counts = df["status"].value_counts().to_dict()
    lines = [f"{len(df)} runs in {wall:.1f} s: " + ", ".join(f"{v} {k}" for k, v in counts.items())]
    ok = df[df["status"] == "ok"]
    for tol in s.tolerances:
        col = ok[f"settle_{tol:g}deg"].astype(float)
        fin = col[col.map(math.isfinite)]
        stats = (f"median {fin.median():.2f} s, 90 % {fin.quantile(0.9):.2f} s, max {fin.max():.2f} s"
                 if len(fin) else "no run settled")
        lines.append(f"  settle {tol:g} deg: {stats}; not settled: {len(col) - len(fin)} of {len(col)}")
    if len(ok):
        lines.append(f"  final error: median {ok['final_err_deg'].median():.3g} deg, max "
                     f"{ok['final_err_deg'].max():.3g} deg; peak |u| max {ok['peak_torque'].max():.3g} N m")
    lines.append("table: " + ", ".join(map(str, files)) + (f"; histogram: {plots[0]}" if plots else ""))
    return "\n".join(lines) + "\n"


def test_the_printed_report_says_what_it_said_with_pandas(tmp_path):
    s = _summary(tmp_path)
    s.add({"index": 3, "status": "failed", "error": "boom"})
    buf = io.StringIO()
    s.print_report(12.34, ["a.csv", "a.parquet"], ["h.png"], out=buf)
    assert buf.getvalue() == _report_with_pandas(s, 12.34, ["a.csv", "a.parquet"], ["h.png"])
    assert "3 ok, 1 failed" in buf.getvalue() and "not settled: 1 of 3" in buf.getvalue()


def test_the_report_process_makes_the_same_files_as_this_process(tmp_path):
    here, there = tmp_path / "here", tmp_path / "there"
    a = _summary(here)
    files_a = a.write(final=True)                  # no report process: made in this process
    plots_a = a.histogram()
    b, report = _summary(there), ReportProcess()
    report.start()
    assert report.started
    try:
        files_b = b.write(final=True, report=report)
        assert b._png is not None                  # the child drew it
        plots_b = b.histogram()
    finally:
        report.close()
    for fa, fb in zip(files_a + plots_a, files_b + plots_b):
        assert Path(fa).name == Path(fb).name and Path(fa).read_bytes() == Path(fb).read_bytes()
    assert [Path(f).name for f in files_b + plots_b] == ["summary.csv", "summary.parquet", "settling-times.png"]
    assert report.proc is None and report.scratch is None


def test_a_report_process_that_died_only_makes_the_sweep_do_the_work(tmp_path):
    s, report = _summary(tmp_path), ReportProcess()
    report.start()
    os.kill(report.proc.pid, signal.SIGKILL)
    report.proc.wait(10)
    try:
        files = s.write(final=True, report=report)
        plots = s.histogram()
    finally:
        report.close()
    assert [Path(f).name for f in files + plots] == ["summary.csv", "summary.parquet", "settling-times.png"]
    assert pd.read_parquet(files[1])["status"].tolist() == ["ok", "ok", "ok", "failed"]
    assert Path(plots[0]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_report_process_that_cannot_start_is_no_error(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "executable", str(tmp_path / "no-such-python"))
    report = ReportProcess()
    report.start()
    assert not report.started
    s = _summary(tmp_path)
    files = s.write(final=True, report=report)
    assert [Path(f).name for f in files] == ["summary.csv", "summary.parquet"]
    report.close()


def test_the_report_process_ends_when_the_sweep_goes_without_asking():
    report = ReportProcess()
    report.start()
    report.proc.stdin.close()                      # as when the sweep's process is gone
    assert report.proc.wait(60) == 0
    report.close()


@pytest.mark.parametrize("remaining, workers, remote, want", [
    (16, 0, False, True),      # serially: the second core is free from the start
    (16, 2, False, False), (2, 2, False, False), (1, 2, False, True), (0, 2, False, True), (3, 4, False, True),
    (16, 2, True, True),       # the workers are on other machines
])
def test_when_the_report_process_starts(remaining, workers, remote, want):
    assert due(remaining, workers, remote) is want
