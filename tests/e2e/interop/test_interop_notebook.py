"""examples/analysis.ipynb, executed headless with nbclient on a fresh run: its settling times
equal settling_time on the same file and swarm-run's own summary of that run."""
import json
import re
from pathlib import Path

import pytest

from swarm_fmu import read_mcap
from swarm_fmu.analysis import settling_time

NOTEBOOK = Path(__file__).resolve().parents[3] / "examples" / "analysis.ipynb"
DUMP = """import json
print(json.dumps({col: {name: (None if v is None or v != v else v) for name, v in values.items()}
                  for col, values in settling.to_dict().items()}))"""


def _summary(stdout):
    """swarm-run's table: {row name: [settling time per tolerance, None = not settled]}."""
    rows = {}
    for line in stdout.splitlines():
        m = re.match(r"^(sat\S*)\s+(.*)$", line)
        if m:
            cells = re.findall(r"not settled|\d+\.\d+ s", m.group(2))
            rows[m.group(1)] = [None if c == "not settled" else float(c[:-2]) for c in cells]
    return rows


def test_the_notebook_runs_headless_and_agrees_with_settling_time_and_the_cli(paper_run, tmp_path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    mcap, stdout = paper_run
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell(DUMP))
    monkeypatch.setenv("SWARM_FMU_MCAP", str(mcap))
    nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    assert sum("image/png" in o.get("data", {}) for o in outputs) == 3          # theta, torque, weights
    table = json.loads(nb.cells[-1].outputs[0].text)
    tols = (1, 0.1, 0.01)
    assert list(table) == [f"settle {tol:g} deg" for tol in tols]

    frames = read_mcap(mcap)
    series = {f"sat{k}": frames[f"/sat/sat{k}/state"]["theta_err_deg"] for k in range(1, 5)}
    series.update({pair: frames["/pairs"][pair] for pair in frames["/pairs"].columns})
    cli = _summary(stdout)
    assert set(cli) == set(series) and len(series) == 10
    for j, tol in enumerate(tols):
        column = table[f"settle {tol:g} deg"]
        for name, err in series.items():
            expected = settling_time(err.index, err.to_numpy(), tol)
            assert column[name] == expected, (name, tol)
            assert expected is not None                                          # the run settles
            assert cli[name][j] == pytest.approx(expected, abs=0.005)            # the CLI prints 2 decimals
