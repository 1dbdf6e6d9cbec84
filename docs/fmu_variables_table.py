"""Print the variables of the swarm-fmu FMUs as Markdown tables, from their modelDescription.xml.

    python docs/fmu_variables_table.py [FMU_DIR]      (default fmus/build; build with `swarm-fmu build`)

Vector components `x[1]`..`x[n]` are one row `x[1..n]`. The unit is the Real's declared `unit`
(defined in the modelDescription's UnitDefinitions; "1" = dimensionless); FMI 2.0 gives Integer,
Boolean and String variables none ("–"). docs/other-tools.md and README.md hold this output
between their `variables` markers; a test keeps them current.
"""
import re
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

FMUS = ("AttitudeReference", "SatelliteDynamics", "AttitudeController", "ReactionWheels")
TYPES = ("Real", "Integer", "Boolean", "String")


def variables(fmu: Path) -> list[dict]:
    """One dict per variable, vector components merged: name, type, causality, unit, description."""
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    rows = []
    for sv in root.iter("ScalarVariable"):
        name = sv.get("name")
        kind = next(t for t in TYPES if sv.find(t) is not None)
        head = re.sub(r" \(component \d+\)$", "", sv.get("description", ""))
        unit = sv.find(kind).get("unit", "")
        base, index = re.fullmatch(r"(.*?)(?:\[(\d+)\])?", name).groups()
        if index and int(index) > 1 and rows and rows[-1]["base"] == base:
            rows[-1]["n"] = int(index)
            continue
        rows.append({"base": base, "n": 1 if index else 0, "type": kind, "causality": sv.get("causality", "local"),
                     "unit": unit, "description": head})
    for r in rows:
        r["name"] = f"{r['base']}[1..{r['n']}]" if r["n"] else r["base"]
    return rows


def table(fmu: Path) -> str:
    lines = [f"#### {fmu.stem}", "", "| name | causality | type | unit | description |", "|---|---|---|---|---|"]
    for r in variables(fmu):
        desc = r["description"].replace("|", "\\|")
        lines.append(f"| `{r['name']}` | {r['causality']} | {r['type']} | {r['unit'] or '–'} | {desc} |")
    return "\n".join(lines)


def tables(fmu_dir) -> str:
    return "\n\n".join(table(Path(fmu_dir) / f"{name}.fmu") for name in FMUS) + "\n"


if __name__ == "__main__":
    print(tables(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "fmus" / "build"), end="")
