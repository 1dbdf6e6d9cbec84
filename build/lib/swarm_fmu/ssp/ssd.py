"""SystemStructure.ssd and the .ssv parameter sets of a SystemWiring (SSP 1.0 XML).

Every component lists as connectors the inputs and outputs of its FMU and the parameters it
binds (types from the FMU's modelDescription); its parameter values are an external
ssv:ParameterSet named PARAMETER_SET in resources/<component>.ssv, bound with
ssd:ParameterBinding. The DefaultExperiment carries start/stop time and, for libcosim, the
fixed step as an OSP annotation (osp:FixedStepAlgorithm baseStepSize = h).

The namespace prefixes are exactly ssd/ssc/ssv/osp: libcosim (boost.property_tree) and Ecos
(pugixml) match element names with their prefix.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)

PARAMETER_SET = "initialValues"    #: name of every component's parameter set (Ecos applies sets by name)
FMU_TYPE = "application/x-fmu-sharedlibrary"


def _q(tag: str) -> str:
    prefix, name = tag.split(":")
    return f"{{{NS[prefix]}}}{name}"


def _el(parent, tag, **attrs):
    return ET.SubElement(parent, _q(tag), {k: v for k, v in attrs.items() if v is not None})


def ssv_path(component_name: str) -> str:
    return f"resources/{component_name}.ssv"


def fmu_path(model: str) -> str:
    return f"resources/{model}.fmu"


def format_value(kind: str, value) -> str:
    """A value as an SSV attribute: shortest round-trip repr for Real, true/false for Boolean."""
    if kind == "Real":
        return repr(float(value))
    if kind == "Integer":
        return str(int(value))
    if kind == "Boolean":
        return "true" if value else "false"
    return str(value)


def _variables(md) -> dict:
    return {v.name: v for v in md.modelVariables}


def _connectors(parent, component, md):
    bound = {name for name, _ in component.parameters}
    conns = _el(parent, "ssd:Connectors")
    for v in md.modelVariables:
        if v.causality in ("input", "output") or (v.causality == "parameter" and v.name in bound):
            c = _el(conns, "ssd:Connector", name=v.name, kind=v.causality)
            _el(c, f"ssc:{v.type}")


def build_ssd(wiring, model_descriptions: dict) -> bytes:
    """The SystemStructure.ssd; model_descriptions maps model name -> fmpy ModelDescription."""
    root = ET.Element(_q("ssd:SystemStructureDescription"), {"name": wiring.name, "version": "1.0"})
    system = _el(root, "ssd:System", name=wiring.name,
                 description=f"swarm-fmu scenario {wiring.name!r}: {len(wiring.components)} components")
    elements = _el(system, "ssd:Elements")
    for comp in wiring.components:
        md = model_descriptions[comp.model]
        el = _el(elements, "ssd:Component", name=comp.name, type=FMU_TYPE, source=fmu_path(comp.model))
        _connectors(el, comp, md)
        if comp.parameters:
            bindings = _el(el, "ssd:ParameterBindings")
            _el(bindings, "ssd:ParameterBinding", source=ssv_path(comp.name))
    connections = _el(system, "ssd:Connections")
    for c in wiring.connections:
        _el(connections, "ssd:Connection", startElement=c.start_element, startConnector=c.start_connector,
            endElement=c.end_element, endConnector=c.end_connector)
    exp = _el(root, "ssd:DefaultExperiment", startTime="0.0", stopTime=repr(float(wiring.t_end)))
    ann = _el(_el(exp, "ssd:Annotations"), "ssc:Annotation", type="com.opensimulationplatform")
    _el(_el(ann, "osp:Algorithm"), "osp:FixedStepAlgorithm", baseStepSize=repr(float(wiring.h)))
    return _serialize(root)


def build_ssv(component, md) -> bytes:
    """The ssv:ParameterSet with the component's parameter values, typed by its FMU."""
    variables = _variables(md)
    root = ET.Element(_q("ssv:ParameterSet"), {"version": "1.0", "name": PARAMETER_SET})
    params = _el(root, "ssv:Parameters")
    for name, value in component.parameters:
        kind = variables[name].type
        _el(_el(params, "ssv:Parameter", name=name), f"ssv:{kind}", value=format_value(kind, value))
    return _serialize(root)


def _serialize(root) -> bytes:
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def check_against(wiring, model_descriptions: dict) -> list[str]:
    """Every problem of the wiring against the FMUs: unknown variables, wrong causalities/types."""
    problems = []
    elements = {c.name: c for c in wiring.components}
    for comp in wiring.components:
        variables = _variables(model_descriptions[comp.model])
        for name, _ in comp.parameters:
            v = variables.get(name)
            if v is None or v.causality != "parameter":
                problems.append(f"{comp.name}: {name!r} is not a parameter of {comp.model}")
    for c in wiring.connections:
        ends = []
        for el, var, causality in ((c.start_element, c.start_connector, "output"),
                                   (c.end_element, c.end_connector, "input")):
            v = _variables(model_descriptions[elements[el].model]).get(var) if el in elements else None
            if v is None or v.causality != causality:
                problems.append(f"connection {c}: {el}.{var} is not an {causality}")
            ends.append(v)
        if all(ends) and ends[0].type != ends[1].type:
            problems.append(f"connection {c}: {ends[0].type} -> {ends[1].type}")
    return problems
