"""Each FMU carries its modules' bytecode, checked by the source's hash (fmus/stage.py
_byte_compile): an unpacked FMU's .py files carry the time of unpacking, so an mtime-checked
.pyc would never match, and where no bytecode is written every load compiled them again."""
import importlib.util
import subprocess
import sys
import textwrap
from pathlib import Path


def test_every_module_has_its_hash_checked_bytecode(fmu_dirs):
    _, folders = fmu_dirs
    for name, folder in folders.items():
        sources = [p for p in Path(folder, "resources").rglob("*.py") if p.parent.name != "resources"]
        assert len(sources) > 10, name
        for src in sources:
            pyc = Path(importlib.util.cache_from_source(str(src)))
            data = pyc.read_bytes()
            assert data[:4] == importlib.util.MAGIC_NUMBER, pyc
            flags = int.from_bytes(data[4:8], "little")
            assert flags == 0b11, (pyc, flags)                     # hash-based, checked
            assert data[8:16] == importlib.util.source_hash(src.read_bytes()), pyc


PROBE = textwrap.dedent(r"""
    import sys, importlib.util
    from pathlib import Path
    from fmpy import instantiate_fmu, read_model_description
    compiled = []
    original = importlib.machinery.SourceFileLoader.source_to_code
    def spy(self, data, path, *a, **k):
        compiled.append(path)
        return original(self, data, path, *a, **k)
    importlib.machinery.SourceFileLoader.source_to_code = spy
    folder = sys.argv[1]
    md = read_model_description(folder)
    fmu = instantiate_fmu(folder, md, fmi_type="CoSimulation")
    fmu.freeInstance()
    print(len([p for p in compiled if "/resources/" in p and not p.endswith("_slave.py")]))
""")


def test_loading_an_fmu_compiles_none_of_its_package(fmu_dirs):
    """Only the entry module (which pythonfmu's binary evaluates from its source anyway) is
    compiled; the package's ~18 modules come from their bytecode."""
    _, folders = fmu_dirs
    p = subprocess.run([sys.executable, "-c", PROBE, str(folders["SatelliteDynamics"])], capture_output=True, text=True,
                       timeout=120, env={"PYTHONDONTWRITEBYTECODE": "1", "PATH": "/usr/bin:/bin"})
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().splitlines()[-1] == "0"
