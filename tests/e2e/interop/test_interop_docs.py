"""docs/other-tools.md carries the FMUs' variables table as docs/fmu_variables_table.py prints it
from freshly built FMUs' modelDescription.xml."""
import importlib.util
import re
from pathlib import Path

DOCS = Path(__file__).resolve().parents[3] / "docs"


def test_the_variables_table_in_the_docs_is_current(fmu_dir):
    spec = importlib.util.spec_from_file_location("fmu_variables_table", DOCS / "fmu_variables_table.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    text = (DOCS / "other-tools.md").read_text(encoding="utf-8")
    found = re.search(r"<!-- variables: begin[^>]*-->\n(.*?)<!-- variables: end -->", text, re.S)
    assert found, "docs/other-tools.md lost its variables markers"
    assert found.group(1).strip() == gen.tables(fmu_dir).strip(), \
        "the FMUs changed: regenerate with `python docs/fmu_variables_table.py DIR` and paste"
    for name in gen.FMUS:                       # every causality the FMUs use appears
        assert f"#### {name}" in found.group(1)
    readme = (DOCS.parent / "README.md").read_text(encoding="utf-8")
    found = re.search(r"<!-- variables: begin[^>]*-->\n(.*?)<!-- variables: end -->", readme, re.S)
    assert found and found.group(1).strip() == gen.tables(fmu_dir).strip(), "README's variables table is stale"
