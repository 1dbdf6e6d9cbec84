"""`swarm-fmu plot` on a tiny run: the expected PNGs, the right size, the MCAP's data on the axes."""
import struct
from pathlib import Path

import numpy as np
import pytest

from swarm_fmu import plots, read_mcap
from swarm_fmu_runner.cli.swarm_fmu import main


def png_size(path: Path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def lines_by_gid(fig):
    return {ln.get_gid(): ln for ax in fig.axes for ln in ax.get_lines() if ln.get_gid()}


@pytest.fixture(scope="module")
def plotted(tiny_mcap, tmp_path_factory):
    mcap, _ = tiny_mcap
    out = tmp_path_factory.mktemp("plots")
    assert main(["plot", str(mcap), "-o", str(out)]) == 0
    return mcap, out


EXPECTED = {"theta_e.png": (1000, 620), "theta_ij.png": (1000, 790),
            "torque_paper.png": (1200, 900), "network_paper.png": (1100, 800)}


def test_expected_files_non_empty_and_sized(plotted):
    _, out = plotted
    assert sorted(p.name for p in out.iterdir()) == sorted(EXPECTED)
    for name, size in EXPECTED.items():
        p = out / name
        assert p.stat().st_size > 10_000, name
        assert png_size(p) == size, name


def test_remark7_files(tmp_path):
    assert main(["plot", "--remark7", "-o", str(tmp_path), "--a", "0.6", "--b", "0.8", "--alpha", "5/7"]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["fig1_remark7_tl_tf.png", "fig2_remark7_tt_tf.png"]
    assert all(png_size(tmp_path / n) == (700, 500) for n in names)


def test_no_input_is_a_usage_error(tmp_path, capsys):
    assert main(["plot", "-o", str(tmp_path)]) == 2
    assert main(["plot", str(tmp_path / "missing.mcap"), "-o", str(tmp_path)]) == 2


def test_plotted_data_is_the_mcap(plotted):
    mcap, _ = plotted
    dfs = read_mcap(mcap)
    runs = plots.load_runs([mcap])
    assert runs[0].label == "paper"                       # the run's metadata scenario name
    sats = ["sat1", "sat2", "sat3", "sat4"]
    lines = lines_by_gid(plots.fig_theta_e(runs))
    for sat in sats:
        df = dfs[f"/sat/{sat}/state"]
        ln = lines[f"paper|{sat}"]
        np.testing.assert_array_equal(ln.get_xdata(), df.index.to_numpy())
        np.testing.assert_array_equal(ln.get_ydata(), df["theta_err_deg"].to_numpy())
    lines = lines_by_gid(plots.fig_theta_ij(runs))
    assert len(lines) == 6
    for pair in dfs["/pairs"].columns:
        np.testing.assert_array_equal(lines[f"paper|{pair}"].get_ydata(), dfs["/pairs"][pair].to_numpy())
    lines = lines_by_gid(plots.fig_torque(runs[0]))
    for sat in sats:
        for k in (1, 2, 3):
            df = dfs[f"/sat/{sat}/state"]
            np.testing.assert_array_equal(lines[f"paper|{sat}|cmd{k}"].get_ydata(), df[f"torque_cmd_B[{k}]"].to_numpy())
            np.testing.assert_array_equal(lines[f"paper|{sat}|u{k}"].get_ydata(), df[f"torque_B[{k}]"].to_numpy())
    lines = lines_by_gid(plots.fig_network(runs[0]))
    df = dfs["/link/sat2/sat1"]
    np.testing.assert_array_equal(lines["paper|sat2->sat1|delay"].get_ydata(), df["delay_s"].to_numpy())
    assert sum(g.endswith("|delay") for g in lines) == 12


def test_overlaid_runs_get_distinct_labels(tiny_mcap, tmp_path):
    mcap, _ = tiny_mcap
    twin = tmp_path / "twin.mcap"
    twin.write_bytes(mcap.read_bytes())
    runs = plots.load_runs([mcap, twin])
    assert [r.label for r in runs] == ["paper (tiny)", "paper (twin)"]
    assert {g.split("|")[0] for g in lines_by_gid(plots.fig_theta_e(runs))} == {"paper (tiny)", "paper (twin)"}


def test_no_pyplot_state_is_left_behind(tiny_mcap):
    import sys
    plots.fig_theta_e(plots.load_runs([tiny_mcap[0]]))
    if "matplotlib.pyplot" in sys.modules:
        assert sys.modules["matplotlib.pyplot"].get_fignums() == []
