"""The host matrix (docs/other-tools.md, "Host matrix"): every host x every way of hosting.

Hosts: fmpy.simulate_fmu, fmpy's FMU2Slave by hand, libcosim (libcosimpy), Ecos (ecospy), Ecos's
out-of-process proxyfmu, the `ecos` command-line simulator, a minimal C host (chost.c). Ways: one
FMU alone, all three side by side, one after another in one process in every order and twice over,
two different builds of one FMU side by side. The C host and the ecos CLI get a plain environment
(no LD_PRELOAD, no PYTHONPATH, no PYTHONHOME); the Python hosts this one without those variables.
"""
import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest

MODELS = ["SatelliteDynamics", "AttitudeReference", "AttitudeController"]
PY_HOSTS = ["fmpy-simulate", "fmpy-slave", "libcosim", "ecospy", "proxyfmu"]
DEBIAN_LIBPYTHON = Path(f"/usr/lib/x86_64-linux-gnu/libpython{sys.version_info[0]}.{sys.version_info[1]}.so.1.0")


def ok(p):
    return f"exit {p.returncode}\n--- stdout\n{p.stdout[-2000:]}\n--- stderr\n{p.stderr[-3000:]}"


# ---- the Python hosts ------------------------------------------------------------------------------
@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("host", PY_HOSTS)
def test_alone(host, model, drive, probe, check):
    runs = [[probe(model)]]
    results, p = drive(host, runs)
    assert p.returncode == 0, ok(p)
    check(runs, results)


@pytest.mark.parametrize("host", [h for h in PY_HOSTS if h != "fmpy-simulate"])
def test_side_by_side(host, drive, probe, check):
    runs = [[probe(m) for m in MODELS]]
    results, p = drive(host, runs)
    assert p.returncode == 0, ok(p)
    check(runs, results)


@pytest.mark.parametrize("host", PY_HOSTS)
def test_one_after_another_in_every_order_twice(host, drive, probe, check, hosting):
    """fmpy.simulate_fmu deletes each unpack folder after its run; libcosim and Ecos executions
    one after another in one process. proxyfmu starts a process per FMU and run (~0.7 s): there,
    the three in one order and in the reverse one."""
    order = hosting.every_order() if host != "proxyfmu" else MODELS + MODELS[::-1]
    runs = [[probe(m, instance=f"{m}_{i}")] for i, m in enumerate(order)]
    results, p = drive(host, runs)
    assert p.returncode == 0, ok(p)
    check(runs, results)


@pytest.mark.parametrize("host", [h for h in PY_HOSTS if h != "fmpy-simulate"])
def test_two_builds_side_by_side(host, drive, probe, check):
    runs = [[probe("SatelliteDynamics", "base"), probe("SatelliteDynamics", "variant"),
             probe("AttitudeController", "base"), probe("AttitudeController", "variant")]]
    results, p = drive(host, runs)
    assert p.returncode == 0, ok(p)
    check(runs, results)
    got = results[0]
    assert got["SatelliteDynamics_base"]["omega_BN_B[1]"] == pytest.approx(0.01, abs=1e-12)
    assert got["SatelliteDynamics_variant"]["omega_BN_B[1]"] == pytest.approx(0.02, abs=1e-12)


def test_two_builds_one_after_another_through_simulate_fmu(drive, probe, check):
    runs = [[probe("SatelliteDynamics", b)] for b in ("base", "variant", "base", "variant")]
    results, p = drive("fmpy-simulate", runs)
    assert p.returncode == 0, ok(p)
    check(runs, results)


def test_a_host_that_never_frees_its_instances_exits_cleanly(drive, probe, check):
    runs = [[probe(m) for m in MODELS] + [probe("SatelliteDynamics", "variant")]]
    results, p = drive("fmpy-slave", runs, free=False)
    assert p.returncode == 0 and "DONE" in p.stdout, ok(p)
    assert "corrupted" not in p.stderr and "free()" not in p.stderr
    check(runs, results)


def test_an_installed_swarm_fmu_or_pythonfmu_in_the_host_changes_nothing(drive, probe, check, tmp_path, hosting):
    """Modules named like everything the FMUs run, first on the host's sys.path, that fail on import."""
    poison = tmp_path / "poison"
    for name in ("swarm_fmu", "pythonfmu", "swarm_fmu_fmus"):
        (poison / name).mkdir(parents=True)
        (poison / name / "__init__.py").write_text(f"raise ImportError('the host\\'s {name} was imported')\n")
    from swarm_fmu_fmus.build import BASE, base_files
    # the shared base and its parts (stage.BASE_PARTS, the one list of them), then the models' scripts
    for name in [f.stem for f in base_files(BASE)] + ["swarm_fmu_dynamics", "swarm_fmu_controller", "swarm_fmu_reference"]:
        (poison / f"{name}.py").write_text(f"raise ImportError('the host\\'s {name} was imported')\n")
    env = hosting.python_env(tmp_path)
    env["PYTHONPATH"] = str(poison)
    runs = [[probe(m) for m in MODELS] + [probe("SatelliteDynamics", "variant")]]
    results, p = drive("fmpy-slave", runs, env=env)
    assert p.returncode == 0, ok(p)
    check(runs, results)


# ---- the C host, plain environment -------------------------------------------------------------------
def run_chost(chost, specs, tmp, *flags, env=None):
    args = [str(chost), *flags] + [s for s, _, _ in specs]
    return subprocess.run(args, capture_output=True, text=True, timeout=120, cwd=tmp,
                          env=env if env is not None else plain_env(tmp))


def plain_env(tmp, **extra):
    return {"PATH": "/usr/local/bin:/usr/bin:/bin", "HOME": os.environ.get("HOME", str(Path.home())), "LANG": "C.UTF-8",
            "TMPDIR": str(tmp), **extra}


def c_check(p, specs, check, hosting):
    assert p.returncode == 0 and "DONE" in p.stdout, ok(p)
    res = hosting.parse_chost(p.stdout, {f["instance"]: (f, vr) for _, f, vr in specs})
    check([[f for _, f, _ in specs]], [res])


@pytest.mark.parametrize("model", MODELS)
def test_c_host_alone(model, chost, c_spec, check, hosting, tmp_path):
    specs = [c_spec(model)]
    c_check(run_chost(chost, specs, tmp_path), specs, check, hosting)


def test_c_host_side_by_side(chost, c_spec, check, hosting, tmp_path):
    specs = [c_spec(m) for m in MODELS]
    c_check(run_chost(chost, specs, tmp_path), specs, check, hosting)


def test_c_host_one_after_another_in_every_order_twice(chost, c_spec, check, hosting, tmp_path):
    specs = [c_spec(m, instance=f"{m}_{i}") for i, m in enumerate(hosting.every_order())]
    c_check(run_chost(chost, specs, tmp_path, "--sequential"), specs, check, hosting)


def test_c_host_two_builds_side_by_side(chost, c_spec, check, hosting, tmp_path):
    specs = [c_spec("SatelliteDynamics", b) for b in ("base", "variant")]
    p = run_chost(chost, specs, tmp_path)
    c_check(p, specs, check, hosting)          # base: omega 0.01, variant: 0.02 (see conftest)


def test_c_host_that_never_frees_its_instances_exits_cleanly(chost, c_spec, check, hosting, tmp_path):
    specs = [c_spec(m) for m in MODELS] + [c_spec("SatelliteDynamics", "variant")]
    c_check(run_chost(chost, specs, tmp_path, "--no-free"), specs, check, hosting)


@pytest.mark.skipif(not DEBIAN_LIBPYTHON.is_file(), reason=f"no distribution libpython at {DEBIAN_LIBPYTHON}")
def test_c_host_with_the_distributions_libpython(chost, c_spec, check, hosting, tmp_path):
    """SWARM_FMU_LIBPYTHON picks another CPython of the same minor version (Debian's)."""
    specs = [c_spec(m) for m in MODELS]
    env = plain_env(tmp_path, SWARM_FMU_LIBPYTHON=str(DEBIAN_LIBPYTHON))
    c_check(run_chost(chost, specs, tmp_path, env=env), specs, check, hosting)


def test_c_host_without_a_suitable_python_gets_one_message_and_null(chost, c_spec, tmp_path):
    specs = [c_spec("SatelliteDynamics")]
    p = run_chost(chost, specs, tmp_path, env=plain_env(tmp_path, SWARM_FMU_LIBPYTHON="/nonexistent/libpython3.so"))
    assert p.returncode == 3, ok(p)                     # fmi2Instantiate returned NULL; no signal
    logs = [ln for ln in p.stdout.splitlines() if ln.startswith("LOG ")]
    assert len(logs) == 1, p.stdout
    assert "no CPython" in logs[0] and "SWARM_FMU_LIBPYTHON" in logs[0] and "/nonexistent/libpython3.so" in logs[0]
    assert "NULL SatelliteDynamics_base" in p.stdout


# ---- the ecos command-line simulator, plain environment -------------------------------------------------
SCENARIO = """<?xml version="1.0" encoding="UTF-8"?>
<ecos:Scenario xmlns:ecos="http://github.com/Ecos-platform/libecos/resources/schema/ScenarioConfig">
    <ecos:action t="0">
{vars}
    </ecos:action>
</ecos:Scenario>
"""
SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    version="1.0" name="hosting">
  <ssd:System name="hosting">
    <ssd:Elements>
{components}
    </ssd:Elements>
  </ssd:System>
</ssd:SystemStructureDescription>
"""


def run_ecos_cli(tmp, hosting, path, fmus):
    """`ecos simulate` of path (an .fmu, or an SSP folder) for 0.2 s; fmus: [(instance, probe)].
    Its CSV rows at t = 0.1 s, per instance: {output: value}."""
    reason = hosting.skip_reason("ecos-cli")
    if reason:
        pytest.skip(reason)
    exe = hosting.ecos_binary("ecos", tmp)
    lines = [f'        <ecos:variable id="{inst}::{k}"><ecos:real value="{v!r}"/></ecos:variable>'
             for inst, f in fmus for k, v in f["sets"].items()]
    (tmp / "probe.xml").write_text(SCENARIO.format(vars="\n".join(lines)))
    env = plain_env(tmp, LD_LIBRARY_PATH=str(Path(sys.prefix) / "lib"))    # libtbb: the tool's own need
    p = subprocess.run([str(exe), "simulate", "--path", str(path), "--stepSize", "0.01", "--stopTime", "0.2",
                        "--scenarioConfig", "probe.xml", "--noParallel", "-l", "warn"], cwd=tmp, env=env,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, ok(p)
    out = {}
    for csv_file in tmp.glob("*.csv"):
        rows = list(csv.reader(csv_file.open()))
        head = [c.strip() for c in rows[0]]
        for row in rows[1:]:
            vals = dict(zip(head, (c.strip() for c in row)))
            if abs(float(vals["time"]) - 0.1) < 1e-9:
                for inst, f in fmus:
                    for g in f["gets"]:
                        key = f"{inst}::{g}[REAL]"
                        if key in vals:
                            out.setdefault(inst, {})[g] = float(vals[key])
    return out


def ecos_check(out, fmus, expected):
    for inst, f in fmus:
        want = expected.get((f["model"], f["build"])) or expected[(f["model"], "base")]
        assert out.get(inst, {}).keys() == want.keys(), out
        for k, v in want.items():
            assert out[inst][k] == pytest.approx(v, abs=1e-6), f"{inst}.{k}"        # the CSV has 6 decimals


@pytest.mark.parametrize("model", MODELS)
def test_ecos_cli_alone(model, probe, expected, hosting, tmp_path):
    f = probe(model)
    out = run_ecos_cli(tmp_path, hosting, f["path"], [("instance", f)])
    ecos_check(out, [("instance", f)], expected)


def _ssp(tmp, fmus):
    folder = tmp / "system"
    (folder / "resources").mkdir(parents=True)
    comps = []
    for inst, f in fmus:
        name = f"{inst}.fmu"
        Path(folder / "resources" / name).write_bytes(Path(f["path"]).read_bytes())
        comps.append(f'      <ssd:Component name="{inst}" source="resources/{name}"/>')
    (folder / "SystemStructure.ssd").write_text(SSD.format(components="\n".join(comps)))
    return folder


def test_ecos_cli_side_by_side(probe, expected, hosting, tmp_path):
    fmus = [(m, probe(m)) for m in MODELS]
    out = run_ecos_cli(tmp_path, hosting, _ssp(tmp_path, fmus), fmus)
    ecos_check(out, fmus, expected)


def test_ecos_cli_two_builds_side_by_side(probe, expected, hosting, tmp_path):
    fmus = [(f"dyn_{b}", probe("SatelliteDynamics", b)) for b in ("base", "variant")]
    out = run_ecos_cli(tmp_path, hosting, _ssp(tmp_path, fmus), fmus)
    ecos_check(out, fmus, expected)
    assert out["dyn_variant"]["omega_BN_B[1]"] == pytest.approx(2 * out["dyn_base"]["omega_BN_B[1]"], abs=2e-6)
