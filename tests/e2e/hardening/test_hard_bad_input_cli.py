"""Hostile or broken input through the real `swarm-run`: exit 2, every problem as
file:line:col, no traceback, nothing run, no file created, an existing output untouched, and the
code in it never executed. (The loader's rules themselves are tested in tests/lib/scenario/.)"""
import re
import subprocess
import sys

import pytest

SWARM_RUN = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run"]
TOUCH = "touch SENTINEL"
BOMB = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [{', '.join(['*' + p] * 10)}]\n" for p, c in zip("abcdefgh", "bcdefghi"))

CASES = {
    "yaml syntax": ("name: [unclosed\n", [], "YAML syntax error"),
    "python tag": (f"name: !!python/object/apply:os.system [{TOUCH!r}]\n", [], "!!python/object/apply:os.system"),
    "alias bomb": (BOMB, [], "alias"),
    "oversized file": ("name: big\n" + "#" * (1 << 20) + "\n", [], "larger than"),
    "code in an expression": (None, [f"network.links.0.delay=__import__('os').system('{TOUCH}')"], "__import__"),
    "attribute access": (None, ["network.definitions.T12=t.__class__"], "attribute"),
    "lambda": (None, ["network.definitions.T12='(lambda: 1)()'"], "lambda"),
    "bad fault value": (None, ["faults.packet_loss=[{probability: 2}]"], "probability in [0, 1]"),
    "unknown fault key": (None, ["faults.dropout=[]"], "did you mean 'dropouts'?"),
    "several problems": (None, ["controller.a=-1", "faults.actuators=[{satellite: sat9, fail_time: -1}]"], "sat9"),
}
LOCATED = re.compile(r"^(.+):(\d+):(\d+): ")


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_exits_2_and_touches_nothing(case, paper, tmp_path):
    text, overrides, fragment = CASES[case]
    scenario = paper
    if text is not None:
        scenario = tmp_path / "bad.yaml"
        scenario.write_text(text)
    out = tmp_path / "out.mcap"
    out.write_bytes(b"previous result")
    before = sorted(p.name for p in tmp_path.iterdir())
    args = [str(scenario), "-o", str(out)] + [a for o in overrides for a in ("--set", o)]
    p = subprocess.run(SWARM_RUN + args, capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr and p.stdout == ""
    lines = [l for l in p.stderr.splitlines() if not l.startswith("warning: ")]
    *problems, last = lines
    assert problems and all(LOCATED.match(l) for l in problems), p.stderr
    assert last == f"swarm-run: {len(problems)} problem(s) in the scenario; nothing was run or written."
    assert any(fragment in l for l in problems), p.stderr
    if case == "several problems":
        assert len(problems) == 3                          # a, the satellite and the time: all at once
    assert out.read_bytes() == b"previous result"
    assert sorted(p.name for p in tmp_path.iterdir()) == before   # no SENTINEL, no .part, no log
