"""Scenario files: a safe expression language, a YAML loader with located
problems, and the frozen records downstream code uses.

>>> from swarm_fmu.scenario import load_scenario
>>> sc = load_scenario("scenarios/paper.yaml", ["simulation.t_end=20"])  # doctest: +SKIP
"""
from .errors import Problem, ScenarioError
from .expressions import Expression, ExpressionError, compile_definitions, compile_expression
from .loader import load_scenario
from .model import Controller, Link, Network, Output, Reference, Satellite, Scenario, Simulation

__all__ = ["load_scenario", "Scenario", "ScenarioError", "Problem", "Satellite", "Controller",
           "Reference", "Link", "Network", "Simulation", "Output", "Expression", "ExpressionError",
           "compile_expression", "compile_definitions"]
