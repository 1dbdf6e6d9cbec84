"""Running an exported archive with fmpy's own SSP master, ``fmpy.ssp.simulation.simulate_ssp``.

fmpy 0.3.32's simulate_ssp reads the .ssd but applies no ``ssd:ParameterBinding``: every FMU
would run with its start values (every state 0). It applies only the ``parameter_set`` argument,
an object whose ``.parameters`` have a ``name`` "<component>.<variable>" and a ``value``; it sets
Real, Integer/Enumeration and Boolean values, no Strings (the controller's manifold is therefore
the Integer ``manifold_kind`` in the archive). So::

    from fmpy.ssp.simulation import simulate_ssp
    from swarm_fmu.ssp import fmpy_arguments
    result = simulate_ssp("paper20.ssp", **fmpy_arguments("paper20.ssp"))
    result["sat1_dynamics.sigma_BN[1]"]

``fmpy_parameters(archive)`` is the parameter set alone. What fmpy's master does with it
(docs/ssp-export.md, "fmpy"): a Jacobi master like libcosim's and Ecos's, but without an initial
exchange (every connector starts at 0.0, so the first step runs with zero inputs), and the row
labelled ``time`` = t_k holds the outputs after the step from t_k, i.e. at t_{k+1}.
"""
from __future__ import annotations

from .read import read_ssp

_PYTHON = {"Real": float, "Integer": int, "Enumeration": int, "Boolean": bool}


def fmpy_parameters(archive):
    """Every value the archive's .ssv files bind, as the ``parameter_set`` fmpy's simulate_ssp
    applies: an ``fmpy.ssp.ssd.ParameterSet`` of typed values named "<component>.<variable>".

    Raises ValueError for what fmpy would get wrong: a String parameter (fmpy cannot set one;
    archives exported before manifold_kind carry the String manifold: export again), or a
    component name that extends another's (fmpy matches parameters by name prefix)."""
    from fmpy.ssp.ssd import Parameter, ParameterSet
    wiring, connectors = read_ssp(archive)
    names = [c.name for c in wiring.components]
    clash = [(a, b) for a in names for b in names if a != b and b.startswith(a)]
    if clash:
        a, b = clash[0]
        raise ValueError(f"component {b!r} starts with the name of component {a!r}: fmpy's "
                         f"simulate_ssp would set {b}'s parameters on {a} too (rename a satellite)")
    out = []
    for comp in wiring.components:
        for name, value in comp.parameters:
            kind = connectors[comp.name][name][1]
            if kind not in _PYTHON:
                raise ValueError(f"{comp.name}.{name} is a {kind} parameter: fmpy's simulate_ssp "
                                 "sets only Real, Integer, Enumeration and Boolean values (an archive "
                                 "exported before the controller's manifold_kind: export it again)")
            # typed: fmpy sets a Boolean as `value != 0.0`, which is True for the string "false"
            out.append(Parameter(name=f"{comp.name}.{name}", type=kind, value=_PYTHON[kind](value)))
    return ParameterSet(name="initialValues", parameters=out)


def fmpy_arguments(archive) -> dict:
    """Keyword arguments for ``simulate_ssp(archive, **fmpy_arguments(archive))``: the parameter
    set, the step h and a stop time that makes exactly N = t_end / h steps (fmpy steps while
    time < stop_time, summing h; one step past t_end the network FMU refuses)."""
    wiring, _ = read_ssp(archive)
    return {"start_time": 0.0, "stop_time": wiring.t_end - wiring.h / 2, "step_size": wiring.h,
            "parameter_set": fmpy_parameters(archive)}
