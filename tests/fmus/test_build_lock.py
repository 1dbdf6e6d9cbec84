"""Builds started at the same time into one folder (two `swarm-run` on a fresh machine, or a
parallel test session): one builds, the others wait for it and use its files."""
import json
import subprocess
import sys

import pytest

from swarm_fmu_fmus import build

PROBE = """
import json, sys
from swarm_fmu_fmus.build import _digest, ensure_built
print(json.dumps({name: _digest(p) for name, p in ensure_built(sys.argv[1]).items()}))
"""


def test_simultaneous_builds_into_one_folder_build_once(tmp_path):
    out = tmp_path / "fmus"
    procs = [subprocess.Popen([sys.executable, "-c", PROBE, str(out)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(3)]
    results = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], [err[-2000:] for _, err in results]
    seen = [json.loads(o) for o, _ in results]
    # a build's files differ from another build's (each model description has its own guid):
    # the same digests in every process mean one build, which every process found complete
    assert seen[0] == seen[1] == seen[2]
    assert build.is_current(out)
    assert sorted(p.name for p in out.glob("*.fmu")) == sorted(f"{n}.fmu" for n in build.SCRIPTS)


def test_a_folder_that_cannot_be_made_is_a_build_error_and_nothing_is_written(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    with pytest.raises(build.BuildError, match=r"cannot build the FMUs into .*a-file/fmus: Not a directory"):
        build.build_all(blocker / "fmus")
    assert blocker.read_text() == "not a folder" and sorted(tmp_path.iterdir()) == [blocker]
