"""Read an SSP archive back into a SystemWiring (the records the export wrote from).

Parses SystemStructure.ssd and the .ssv files it binds; checks what a consuming tool relies
on and reports every problem at once (SspError): each component's source is in the archive,
each connection names connectors its elements declare (output -> input, same type), each
bound .ssv exists. Namespaces are matched by URI, prefixes ignored.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import PurePosixPath

from .ssd import NS
from ..wiring import Component, Connection, SystemWiring

SSD_NAME = "SystemStructure.ssd"
_PARSE = {"Real": float, "Integer": int, "Boolean": lambda s: s.strip().lower() in ("true", "1"),
          "String": str}


class SspError(ValueError):
    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


def _t(tag):
    prefix, name = tag.split(":")
    return f"{{{NS[prefix]}}}{name}"


def _typed(node, ns_prefix):
    for kind, parse in _PARSE.items():
        child = node.find(_t(f"{ns_prefix}:{kind}"))
        if child is not None:
            return kind, child, parse
    return None, None, None


def _parameters(z, source, problems, where):
    try:
        root = ET.fromstring(z.read(source))
    except KeyError:
        problems.append(f"{where}: parameter binding {source!r} is not in the archive")
        return ()
    out = []
    for p in root.iter(_t("ssv:Parameter")):
        kind, child, parse = _typed(p, "ssv")
        if kind is None:
            problems.append(f"{where}: parameter {p.get('name')!r} has no Real/Integer/Boolean/String value")
            continue
        out.append((p.get("name"), parse(child.get("value"))))
    return tuple(out)


def read_ssp(path) -> tuple[SystemWiring, dict]:
    """(wiring, connectors) where connectors maps element -> {connector name: (kind, type)}."""
    problems = []
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        root = ET.fromstring(z.read(SSD_NAME))
        system = root.find(_t("ssd:System"))
        comps, connectors = [], {}
        for el in system.find(_t("ssd:Elements")).findall(_t("ssd:Component")):
            name, source = el.get("name"), el.get("source", "")
            if source not in names:
                problems.append(f"component {name}: source {source!r} is not in the archive")
            conn = connectors[name] = {}
            for c in el.iter(_t("ssd:Connector")):
                conn[c.get("name")] = (c.get("kind"), _typed(c, "ssc")[0])
            params = ()
            for b in el.iter(_t("ssd:ParameterBinding")):
                params += _parameters(z, b.get("source", ""), problems, f"component {name}")
            comps.append(Component(name, PurePosixPath(source).stem, params))
        conns = []
        for c in system.find(_t("ssd:Connections")).findall(_t("ssd:Connection")):
            rec = Connection(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
            ends = [connectors.get(rec.start_element, {}).get(rec.start_connector),
                    connectors.get(rec.end_element, {}).get(rec.end_connector)]
            for end, kind, (el, var) in zip(ends, ("output", "input"),
                                           ((rec.start_element, rec.start_connector),
                                            (rec.end_element, rec.end_connector))):
                if end is None or end[0] != kind:
                    problems.append(f"connection {el}.{var}: no {kind} connector of that name")
            if all(ends) and ends[0][1] != ends[1][1]:
                problems.append(f"connection {rec}: connector types {ends[0][1]} -> {ends[1][1]}")
            conns.append(rec)
    exp = root.find(_t("ssd:DefaultExperiment"))
    step = exp.find(".//" + _t("osp:FixedStepAlgorithm")) if exp is not None else None
    if step is None:
        problems.append("no DefaultExperiment with an osp:FixedStepAlgorithm baseStepSize")
    if problems:
        raise SspError(problems)
    wiring = SystemWiring(root.get("name"), tuple(comps), tuple(conns),
                          float(step.get("baseStepSize")), float(exp.get("stopTime")))
    return wiring, connectors
