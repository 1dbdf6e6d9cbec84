"""Generated swarms (`satellites: {generate: ...}`) and the random topology."""
import textwrap
from pathlib import Path

import numpy as np
import pytest

from swarm_fmu.scenario import load_scenario, ScenarioError

ROOT = Path(__file__).resolve().parents[3]
RING = ROOT / "scenarios" / "ring-64.yaml"

BASE = """\
name: gen
controller: {a: 1, b: 1, alpha: 0.75, d0: 0.1}
reference: {sigma0: [0, 0, 0], omega: {amplitude: [0, 0, 0], period: [1, 1, 1]}}
simulation: {t_end: 1, h: 0.01}
"""


@pytest.fixture
def gen(tmp_path):
    def make(satellites: str, network: str = ""):
        p = tmp_path / "gen.yaml"
        p.write_text(BASE + "satellites:\n" + textwrap.indent(textwrap.dedent(satellites), "  ")
                     + textwrap.dedent(network))
        return p
    return make


def problems(path, overrides=()):
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, overrides)
    return info.value.problems


def test_cycled_fixed_and_drawn_values(gen):
    p = gen("""\
    generate:
      count: 5
      name: "s{i:02d}"
      seed: 4
      J0: {cycle: [[[1, 0, 0], [0, 1, 0], [0, 0, 1]], [[2, 0, 0], [0, 2, 0], [0, 0, 3]]]}
      dJ: {scale: {uniform: [0.1, 0.2]}}
      sigma0: {attitude: uniform}
      omega0: {uniform: {low: [-0.1, -0.2, -0.3], high: [0.1, 0.2, 0.3]}}
      disturbance: [0.01, 0, 0]
      controller: {a: {cycle: [0.5, 1.5, 2.5]}}
    s04: {omega0: [0, 0, 7], controller: {b: 3}}
    """)
    sc = load_scenario(p)
    assert [s.name for s in sc.satellites] == ["s01", "s02", "s03", "s04", "s05"]
    assert [s.J0[2][2] for s in sc.satellites] == [1, 3, 1, 3, 1]
    assert [s.controller.a for s in sc.satellites] == [0.5, 1.5, 2.5, 0.5, 1.5]
    assert sc.satellites[3].omega0 == (0, 0, 7) and sc.satellites[3].controller.b == 3
    assert sc.satellites[2].controller.b == 1
    for s in sc.satellites:
        f = s.dJ[0][0] / s.J0[0][0]
        assert 0.1 <= f <= 0.2 and np.allclose(s.dJ, f * np.asarray(s.J0))
        assert np.linalg.norm(s.sigma0) <= 1 and s.disturbance == (0.01, 0, 0)
    assert len({s.sigma0 for s in sc.satellites}) == 5
    again = load_scenario(p)
    assert again.satellites == sc.satellites                             # seeded: reproducible
    other = load_scenario(p, ["satellites.generate.seed=5"])
    assert other.satellites[0].sigma0 != sc.satellites[0].sigma0
    # one more satellite, or one more drawn key, does not change the existing draws
    more = load_scenario(p, ["satellites.generate.count=6", "satellites.generate.disturbance="
                             "{normal: {mean: [0, 0, 0], std: 0.01}}"])
    assert [s.sigma0 for s in more.satellites[:5]] == [s.sigma0 for s in sc.satellites]
    assert [s.omega0 for s in more.satellites[:3]] == [s.omega0 for s in sc.satellites[:3]]


def test_set_overrides_reach_generated_satellites(gen):
    p = gen("generate: {count: 3, J0: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], sigma0: [0, 0, 0], omega0: [0, 0, 0]}\n")
    sc = load_scenario(p, ["satellites.sat2.omega0=[1, 2, 3]", "satellites.sat3.controller.d0=0.5"])
    assert sc.satellites[1].omega0 == (1, 2, 3) and sc.satellites[2].controller.d0 == 0.5


@pytest.mark.parametrize("text,path,message", [
    ("generate: {count: 0}", "satellites.generate.count", "out of range"),
    ("generate: {count: 1001}", "satellites.generate.count", "too many"),
    ("generate: {count: 2, name: 'x{j}'}", "satellites.generate.name", "is not allowed in a name pattern"),
    ("generate: {count: 2, name: 'same'}", "satellites.same.name", "duplicate satellite name"),
    ("generate: {count: 2, J1: 3}", "satellites.generate.J1", "unknown key"),
    ("generate: {count: 2, omega0: {uniform: [1, 0]}}", "satellites.generate.omega0.uniform", "low > high"),
    ("generate: {count: 2, sigma0: {attitude: random}}", "satellites.generate.sigma0.attitude", "got string"),
    ("generate: {count: 2, J0: {cycle: []}}", "satellites.generate.J0.cycle", "non-empty list"),
    ("{generate: {count: 2}, sat9: {omega0: [0, 0, 0]}}", "satellites.sat9", "no generated satellite"),
    ("{count: 2}", "satellites", "mapping needs `generate`"),
    ("generate: {count: 2, J0: [[1, 0, 0], [0, 1, 0], [0, 0, 3]]}", "satellites.sat1.J0", "triangle"),
])
def test_generation_problems_are_located(gen, text, path, message):
    full = text
    for key, value in (("J0", "[[1, 0, 0], [0, 1, 0], [0, 0, 1]]"), ("sigma0", "[0, 0, 0]"), ("omega0", "[0, 0, 0]")):
        if key not in full and "generate" in full:
            full = full.replace("count:", f"{key}: {value}, count:")
    probs = problems(gen(full + "\n"))
    assert any(p.key_path.startswith(path) and message in str(p) for p in probs), "\n".join(map(str, probs))
    assert all(p.file.endswith("gen.yaml") and p.line >= 1 for p in probs)


NET = """\
network:
  topology: {kind: random, %s}
  link_defaults: {k_i: 6, k_j: 4, delay: 0.1}
"""
SATS = "generate: {count: 12, J0: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], sigma0: [0, 0, 0], omega0: [0, 0, 0]}\n"


def links(sc):
    return [(lk.sender, lk.receiver) for lk in sc.network.links]


def test_random_topology_by_degree_and_by_probability(gen):
    sc = load_scenario(gen(SATS, NET % "degree: 3, seed: 1"))
    ls = links(sc)
    assert len(ls) == 36 and len(set(ls)) == 36 and all(j != i for j, i in ls)
    assert all(sum(1 for _, i in ls if i == r) == 3 for r in range(12))          # in-degree 3
    assert links(load_scenario(gen(SATS, NET % "degree: 3, seed: 1"))) == ls     # seeded
    assert links(load_scenario(gen(SATS, NET % "degree: 3, seed: 2"))) != ls
    dense = links(load_scenario(gen(SATS, NET % "p: 0.5, seed: 3")))
    assert 0.3 * 132 < len(dense) < 0.7 * 132
    assert links(load_scenario(gen(SATS, NET % "p: 1"))) == [(j, i) for i in range(12) for j in range(12) if i != j]


def test_random_topology_problems_and_warnings(gen):
    probs = problems(gen(SATS, NET % "p: 0.1, degree: 2"))
    assert [p.key_path for p in probs] == ["network.topology"] and "exactly one" in probs[0].message
    probs = problems(gen(SATS, NET % "degree: 12"))
    assert [p.key_path for p in probs] == ["network.topology.degree"]
    probs = problems(gen(SATS, NET % "p: 1.5"))
    assert [p.key_path for p in probs] == ["network.topology.p"]
    probs = problems(gen(SATS, NET.replace("random, %s", "ring, p: 0.2")))
    assert [p.key_path for p in probs] == ["network.topology.p"] and "only for kind: random" in probs[0].message
    sc = load_scenario(gen(SATS, NET % "p: 0.02, seed: 0"))
    assert any("not strongly connected" in w for w in sc.warnings)
    sc = load_scenario(gen(SATS, NET % "degree: 4, seed: 0"))
    assert not any("strongly connected" in w for w in sc.warnings)


def test_ring_64_scenario():
    sc = load_scenario(RING)
    assert len(sc.satellites) == 64 and len(sc.network.links) == 64
    assert {(lk.sender, lk.receiver) for lk in sc.network.links} == {(k, (k + 1) % 64) for k in range(64)}
    assert sc.satellites[4].J0 == sc.satellites[0].J0 and sc.satellites[5].J0 == sc.satellites[1].J0
    assert len({s.sigma0 for s in sc.satellites}) == 64
    assert [round(s.controller.d0, 5) for s in sc.satellites[:4]] == [0.02867, 0.02623, 0.01371, 0.01843]


def test_ring_64_runs_on_both_engines(tmp_path, fmu_dir):
    from swarm_fmu_runner.cli.swarm_run import main
    for engine in ("direct", "fmu"):
        out = tmp_path / f"{engine}.mcap"
        assert main([str(RING), "--engine", engine, "--set", "simulation.t_end=0.05", "-o", str(out), "-q",
                     "--fmu-dir", str(fmu_dir)]) == 0
    from swarm_fmu import read_mcap
    a, b = read_mcap(tmp_path / "direct.mcap"), read_mcap(tmp_path / "fmu.mcap")
    assert len(a["/pairs"].columns) == 64              # output.pairs defaults to the linked pairs above 16 satellites
    assert set(a["/pairs"].columns) >= {"sat1-sat2", "sat1-sat64", "sat63-sat64"}
    np.testing.assert_allclose(a["/sat/sat64/state"]["theta_err_deg"], b["/sat/sat64/state"]["theta_err_deg"],
                               rtol=1e-9)
