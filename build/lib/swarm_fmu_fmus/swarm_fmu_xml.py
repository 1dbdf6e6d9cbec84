"""The model description of the swarm-fmu slaves beyond pythonfmu's: UnitDefinitions with SI
base-unit exponents (FMI 2.0 BaseUnit: kg, m, s, A, K, mol, cd, rad), each Real's unit= and
displayUnit=, Integer parameters' min/max, and ModelStructure with each output's direct
dependencies on inputs."""
import math
from xml.etree.ElementTree import Element, SubElement

from .swarm_fmu_fsm import DESCRIBING

# Units: SI base-unit exponents (FMI 2.0 BaseUnit: kg, m, s, A, K, mol, cd, rad), optional
# factor, and display units (name -> factor: display value = factor * value).
DEG = 180.0 / math.pi
UNITS = {
    "1": ({}, 1.0, {}),
    "s": ({"s": 1}, 1.0, {}),
    "1/s": ({"s": -1}, 1.0, {}),
    "1/s2": ({"s": -2}, 1.0, {}),
    "rad": ({"rad": 1}, 1.0, {"deg": DEG}),
    "rad/s": ({"s": -1, "rad": 1}, 1.0, {"deg/s": DEG}),
    "rad/s2": ({"s": -2, "rad": 1}, 1.0, {"deg/s2": DEG}),
    "deg": ({"rad": 1}, math.pi / 180.0, {}),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, 1.0, {}),
    "N.m.s": ({"kg": 1, "m": 2, "s": -1}, 1.0, {}),
    "kg.m2": ({"kg": 1, "m": 2}, 1.0, {}),
}
DISPLAY = {"rad": "deg", "rad/s": "deg/s"}     # displayUnit of variables in these units


class ModelXmlMixin:
    """SwarmSlave.to_xml: pythonfmu's XML with the units, bounds and dependencies the slave
    declared (self._units, self._bounds, self._deps)."""

    def to_xml(self, model_options=dict()):
        state = self.state
        self._enter(DESCRIBING)      # pythonfmu reads every start value through get_*
        try:
            root = super().to_xml(model_options)
        finally:
            self._enter(state)
        index = {vr: i + 1 for i, vr in enumerate(self.vars)}      # 1-based ScalarVariable index
        used = sorted(set(self._units.values()))
        units = Element("UnitDefinitions")
        for name in used:
            base, factor, displays = UNITS[name]
            unit = SubElement(units, "Unit", {"name": name})
            attrib = {k: str(v) for k, v in base.items()}
            if factor != 1.0:
                attrib["factor"] = repr(factor)
            SubElement(unit, "BaseUnit", attrib)
            for display, f in displays.items():
                SubElement(unit, "DisplayUnit", {"name": display, "factor": repr(f)})
        root.insert(list(root).index(root.find("CoSimulation")) + 1, units)
        for vr, sv in zip(self.vars, root.find("ModelVariables")):
            node = sv[0]
            if vr in self._units:
                unit = self._units[vr]
                node.set("unit", unit)
                if unit in DISPLAY:
                    node.set("displayUnit", DISPLAY[unit])
            elif vr in self._bounds:
                node.set("min", str(self._bounds[vr][0]))
                node.set("max", str(self._bounds[vr][1]))
        outputs = root.find("ModelStructure/Outputs")
        if outputs is not None:
            for node in outputs.findall("Unknown"):
                vr = int(node.get("index")) - 1
                deps = self._deps.get(vr)
                if deps is not None:
                    node.set("dependencies", " ".join(str(index[d]) for d in deps))
                    if deps:
                        node.set("dependenciesKind", " ".join("dependent" for _ in deps))
        return root
