"""swarm-run's summary table (commanded and applied torque, the saturation note) and
`swarm-run --check` (validation, links, satellites cut off; nothing run or written)."""
import subprocess
import sys
from pathlib import Path

import pytest

from swarm_fmu_runner.cli.check import strongly_connected_components
from swarm_fmu_runner.cli.swarm_run import main

SWARM_RUN = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run"]
SWARM_FMU = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_fmu"]


def _table(text):
    lines = text.splitlines()
    head = next(l for l in lines if "peak cmd" in l)
    return head, {l.split()[0]: l for l in lines if l.startswith("sat")}


def test_summary_shows_commanded_and_applied_peak_torque_and_the_saturation_note(paper, tmp_path, capsys):
    rc = main([str(paper), "--engine", "direct", "--set", "simulation.t_end=2", "-o", str(tmp_path / "r.mcap")])
    assert rc == 0
    text = capsys.readouterr().out
    head, rows = _table(text)
    assert "peak cmd |u| N.m" in head and "peak applied |u| N.m" in head and "saturated" in head
    # the cells are right-aligned under their headers
    for name in ("sat1", "sat2", "sat3", "sat4"):
        line = rows[name]
        end_cmd = head.index("peak cmd |u| N.m") + len("peak cmd |u| N.m")
        end_app = head.index("peak applied |u| N.m") + len("peak applied |u| N.m")
        cmd = float(line[:end_cmd].split()[-1])
        applied = float(line[:end_app].split()[-1])
        assert cmd > 100.0                        # the law asks for hundreds of N m at the start
        assert applied == pytest.approx(1.0)      # the 1 N m limit
    notes = [l for l in text.splitlines() if l.startswith("note:")]
    assert len(notes) == 1
    assert ">= 95 %" in notes[0] and "scenarios/paper-nolimit.yaml" in notes[0] and "sat1" in notes[0]


def test_no_saturation_note_without_the_limit(paper, tmp_path, capsys):
    rc = main([str(paper), "--engine", "direct", "--set", "simulation.t_end=2", "--set", "controller.u_max=null",
               "-o", str(tmp_path / "r.mcap")])
    assert rc == 0
    text = capsys.readouterr().out
    head, rows = _table(text)
    end_cmd = head.index("peak cmd |u| N.m") + len("peak cmd |u| N.m")
    end_app = head.index("peak applied |u| N.m") + len("peak applied |u| N.m")
    for line in rows.values():
        if "-" in line.split()[0]:
            continue                              # pair rows have no torque
        assert float(line[:end_cmd].split()[-1]) == float(line[:end_app].split()[-1])
    assert not any(l.startswith("note:") for l in text.splitlines())


def test_check_lists_the_links_and_writes_nothing(paper, tmp_path):
    out = tmp_path / "x.mcap"
    p = subprocess.run(SWARM_RUN + ["--check", str(paper), "-o", str(out)], capture_output=True, text=True,
                       cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert lines[0].startswith("paper: valid; 4 satellites, 12 links")
    assert "  sat1 <- sat2, sat3, sat4" in lines
    assert "  sat4 <- sat1, sat2, sat3" in lines
    assert any(l.startswith("strongly connected") for l in lines)
    assert lines[-1] == f"nothing was run or written (a run would write {out})"
    assert not any(tmp_path.iterdir())
    assert "Traceback" not in p.stderr


def test_check_names_the_satellites_a_random_graph_cuts_off(tmp_path):
    # ring-64 cut down to 6 satellites on a random graph (p = 0.3, seed 1): sat2 sends to others
    # but hears no one (the loader only warns that the graph is not strongly connected)
    ring = Path(__file__).resolve().parents[2] / "scenarios" / "ring-64.yaml"
    sets = ["satellites.generate.count=6", "network.topology={kind: random, p: 0.3, seed: 1}"]
    p = subprocess.run(SWARM_RUN + ["--check", str(ring)] + [a for s in sets for a in ("--set", s)],
                       capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    lines = p.stdout.splitlines()
    k = next(i for i, l in enumerate(lines) if l.startswith("not strongly connected"))
    assert lines[k] == ("not strongly connected: 2 groups; the main group (the largest) has 5 of 6"
                        " satellites (sat1, sat3, sat4, sat5, sat6); cut off:")
    assert lines[k + 1:-1] == ["  sat2: hears no one of the main group"]
    senders = {l.split("<-")[0].strip(): [x.strip() for x in l.split("<-")[1].split(",")]
               for l in lines if l.startswith("  ") and " <- " in l}
    assert len(senders) == 6 and senders["sat2"] == ["(no one)"]
    assert "sat2" in senders["sat3"] and "sat2" in senders["sat4"]              # sat2 is heard
    assert not any(tmp_path.iterdir())


def test_check_of_a_bad_scenario_exits_2_and_writes_nothing(paper, tmp_path):
    p = subprocess.run(SWARM_RUN + ["--check", str(paper), "--set", "controller.a=-1"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 2 and "controller.a" in p.stderr and p.stdout == ""
    assert not any(tmp_path.iterdir())


def test_strongly_connected_components():
    class L:
        def __init__(self, s, r):
            self.sender, self.receiver = s, r
    ring = [L(k, (k + 1) % 5) for k in range(5)]
    assert strongly_connected_components(5, ring) == [[0, 1, 2, 3, 4]]
    chain = [L(0, 1), L(1, 0), L(1, 2), L(3, 3)]
    assert strongly_connected_components(4, chain) == [[0, 1], [2], [3]]
    assert strongly_connected_components(3, []) == [[0], [1], [2]]


def test_validate_on_a_scenario_points_to_swarm_run_check(paper):
    p = subprocess.run(SWARM_FMU + ["validate", str(paper)], capture_output=True, text=True)
    assert p.returncode == 2
    assert "swarm-run --check" in p.stderr and "not a zip" not in p.stderr + p.stdout
