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


# ---- figures that scale and read right ---------------------------------------------------------

def synthetic_run(n_sats, label="big", steps=61, seed=0):
    """A Run with n_sats satellites, every pair, a ring of links: made in memory, no MCAP."""
    import pandas as pd
    from swarm_fmu.analysis import pair_names
    rng = np.random.default_rng(seed)
    t = pd.Index(np.arange(steps) * 0.5, name="t")
    names = [f"sat{k + 1}" for k in range(n_sats)]
    topics = {}
    decay = np.exp(-t.to_numpy() / (2 + rng.uniform(0, 8, n_sats))[:, None])      # (sats, steps)
    for k, s in enumerate(names):
        cols = {"theta_err_deg": 170 * decay[k] + 1e-4}
        for a in (1, 2, 3):
            cols[f"torque_cmd_B[{a}]"] = 50 * decay[k] * (-1) ** a
            cols[f"torque_B[{a}]"] = np.clip(cols[f"torque_cmd_B[{a}]"], -1, 1)
        topics[f"/sat/{s}/state"] = pd.DataFrame(cols, index=t)
    pn = pair_names(names)
    topics["/pairs"] = pd.DataFrame({p: 100 * np.exp(-t.to_numpy() / (1 + j % 7)) + 1e-4 for j, p in enumerate(pn)},
                                    index=t)
    for k, s in enumerate(names):
        topics[f"/link/{s}/{names[(k + 1) % n_sats]}"] = pd.DataFrame(
            {"delay_s": 0.5 + 0.1 * k + 0 * t.to_numpy(), "weight": 4.0 * ((t.to_numpy() + k) % 7 <= 6),
             "clamped": np.zeros(steps, bool)}, index=t)
    return plots.Run(label, Path(f"{label}.mcap"), topics, {"scenario": label})


def test_large_swarms_draw_envelopes_and_name_the_worst():
    run = synthetic_run(12)
    fig = plots.fig_theta_e([run])
    gids = set(lines_by_gid(fig))
    assert {"big|median", "big|worst"} <= gids
    named = sorted(g for g in gids if g.split("|")[1].startswith("sat"))
    assert len(named) == plots.WORST_NAMED
    # the worst are the slowest to decay (largest time constant), named by satellite
    Y = np.column_stack([run.topics[f"/sat/{s}/state"]["theta_err_deg"].to_numpy() for s in run.satellites])
    slowest = {run.satellites[c] for c in np.argsort(-Y[-1])[:plots.WORST_NAMED]}
    assert {g.split("|")[1] for g in named} == slowest
    assert len(fig.axes) == 1                                   # one envelope panel for the one run
    fig = plots.fig_theta_ij([run])                             # 66 pairs > 28
    assert {"big|median", "big|worst"} <= set(lines_by_gid(fig)) and len(fig.axes) == 1
    names = [g.split("|")[1] for g in lines_by_gid(fig) if "\u2013" in g]
    assert len(names) == plots.WORST_NAMED and all(n.startswith("sat") for n in names)
    assert len(plots.fig_torque(run).axes) == 3                 # per axis, not 12 x 3 panels
    assert "big|links_up" in lines_by_gid(plots.fig_network(run)) or len(run.links) <= plots.ENVELOPE_LINKS
    small = synthetic_run(8, "small")                           # 8 satellites, 28 pairs: one panel each
    assert sum(ax.get_visible() for ax in plots.fig_theta_e([small]).axes) == 8
    assert sum(ax.get_visible() for ax in plots.fig_theta_ij([small]).axes) == 28


def test_theta_axes_end_at_180_and_panels_are_named_by_satellite(tiny_mcap):
    runs = plots.load_runs([tiny_mcap[0]])
    for fig, names in ((plots.fig_theta_e(runs), runs[0].satellites),
                       (plots.fig_theta_ij(runs), [p.replace("-", " \u2013 ") for p in runs[0].topics["/pairs"]])):
        axes = [ax for ax in fig.axes if ax.get_visible()]
        assert all(ax.get_ylim()[1] == 180.0 for ax in axes)
        assert [ax.get_title(loc="left") for ax in axes] == names
        assert not any("theta_{" in ax.get_ylabel() for ax in axes)
    big = plots.fig_theta_e([synthetic_run(20)])
    assert big.axes[0].get_ylim()[1] == 180.0


def test_legends_name_the_case_and_twelve_links_are_distinguishable(tiny_mcap):
    runs = plots.load_runs([tiny_mcap[0], tiny_mcap[0]], labels=["h = 10 ms", "h = 1 ms"])
    fig = plots.fig_theta_e(runs)
    texts = [t.get_text() for lg in fig.legends for t in lg.get_texts()]
    assert texts[:2] == ["h = 10 ms", "h = 1 ms"]
    with pytest.raises(ValueError):
        plots.load_runs([tiny_mcap[0]], labels=["a", "b"])
    fig = plots.fig_network(plots.load_runs([tiny_mcap[0]])[0])
    delays = [ln for ln in fig.axes[0].get_lines() if (ln.get_gid() or "").endswith("|delay")]
    assert len(delays) == 12
    from matplotlib.colors import to_hex
    assert len({to_hex(ln.get_color()) for ln in delays}) == 12
    assert len({str(ln.get_linestyle()) for ln in delays}) >= 3


def test_runs_of_one_scenario_are_labelled_by_what_differs(tiny_mcap, tmp_path):
    from swarm_fmu_runner.assemble import run_case
    SCEN = Path(__file__).resolve().parents[3] / "scenarios"
    other = tmp_path / "h005.mcap"
    run_case(SCEN / "paper.yaml", ["simulation.t_end=2", "simulation.h=0.005"], out=other, engine="direct")
    labels = [r.label for r in plots.load_runs([tiny_mcap[0], other])]
    assert labels[0].startswith("paper (h = 10 ms") and labels[1].startswith("paper (h = 5 ms")


def test_cli_label_option(tiny_mcap, tmp_path):
    mcap = str(tiny_mcap[0])
    assert main(["plot", mcap, "-o", str(tmp_path), "--no-per-run", "--label", "h = 10 ms"]) == 0
    assert main(["plot", mcap, "-o", str(tmp_path), "--label", "a", "--label", "b"]) == 2


def test_reproduction_figures_each_have_their_own_title():
    from swarm_fmu_runner.reproduce import cases as rc
    nums = [n for _, pair, _, _ in rc.PAPER_FIGURES for n in pair]
    assert nums == list(range(3, 11))
    for stem, _, _, cases in rc.PAPER_FIGURES:
        labels = [rc.FIGURE_LABELS[stem][c] for c in cases]
        assert len(set(labels)) == len(labels) and not any(c in labels for c in cases)


def test_settling_histogram_is_one_opaque_panel_per_tolerance(tmp_path):
    import pandas as pd
    from matplotlib.image import imread
    from swarm_fmu_runner.sweep import plots as sp
    rng = np.random.default_rng(1)
    df = pd.DataFrame({"index": range(40), "status": ["ok"] * 39 + ["failed"],
                       "settle_1deg": rng.uniform(3, 5, 40), "settle_0.1deg": rng.uniform(4, 6, 40),
                       "settle_0.01deg": np.r_[rng.uniform(5, 7, 38), np.inf, np.inf]})
    png = sp.settling_histogram(df, tmp_path / "h.png")
    assert imread(png).shape[0] > 300
    # drawn again in memory to look at the artists
    import matplotlib.figure
    figs = []
    orig = matplotlib.figure.Figure.savefig
    matplotlib.figure.Figure.savefig = lambda self, *a, **k: (figs.append(self), orig(self, *a, **k))[1]
    try:
        sp.settling_histogram(df, tmp_path / "h2.png")
    finally:
        matplotlib.figure.Figure.savefig = orig
    fig = figs[0]
    assert len(fig.axes) == 3 and not fig.legends and all(ax.get_legend() is None for ax in fig.axes)
    for ax in fig.axes:
        assert all(p.get_alpha() in (None, 1.0) for p in ax.patches)
    assert "1 of 39 not settled" in fig.axes[2].get_title(loc="left")
    assert "1 failed" in fig._suptitle.get_text()
