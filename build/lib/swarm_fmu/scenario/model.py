"""Frozen, typed records of a loaded scenario: the only thing downstream code sees.

Produced by :func:`swarm_fmu.scenario.loader.load_scenario`; every value has
been validated (see ``docs/scenario-format.md``). Vectors are 3-tuples of
float, matrices 3-tuples of 3-tuples (row-major); satellite indices are 0-based
positions in :attr:`Scenario.satellites`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np

from ..core.sliding import KINDS
from .expressions import Expression

Vector3 = tuple[float, float, float]
Matrix3 = tuple[Vector3, Vector3, Vector3]

MANIFOLDS = KINDS                    #: the sliding manifolds (core.sliding)
#: the top-level keys of a scenario file
TOP_KEYS = ("name", "description", "extends", "satellite_defaults", "satellites", "controller",
            "reference", "network", "simulation", "output", "faults", "sweep", "fmus", "components")


@dataclass(frozen=True)
class Controller:
    """Sliding-mode controller parameters of one satellite (docs/model.md)."""

    manifold: str            #: "fsm" | "lsm" | "tsm"
    a: float
    b: float
    alpha: float             #: in (0.5, 1)
    eps: float               #: radius of the C1 patch of sig(x)^alpha
    d0: float                #: switching gain (``auto`` already resolved)
    u_max: float | None      #: per-axis torque limit, N m; None = unlimited
    boundary_layer: float    #: 0 = exact sgn; > 0 = sat(s / boundary_layer)


@dataclass(frozen=True)
class Satellite:
    """One satellite: inertia, initial state, disturbance and controller."""

    name: str
    J0: Matrix3              #: nominal inertia, kg m^2 (what the controller knows)
    dJ: Matrix3              #: inertia uncertainty; true inertia J = J0 + dJ
    sigma0: Vector3          #: MRP N->B at t = 0
    omega0: Vector3          #: body rate at t = 0, rad/s, body frame
    disturbance: Vector3     #: constant torque, N m (already times disturbance_scale)
    controller: Controller
    fmus: Mapping = field(default_factory=lambda: MappingProxyType({}), hash=False)   #: role -> fmus.FmuEntry

    @property
    def J(self) -> Matrix3:
        """True inertia J0 + dJ."""
        return tuple(tuple(a + b for a, b in zip(r0, r1)) for r0, r1 in zip(self.J0, self.dJ))


@dataclass(frozen=True)
class Reference:
    """Desired motion: sigma_d(0) and omega_d,k(t) = amplitude_k cos(t/period_k + phase_k)."""

    sigma0: Vector3
    amplitude: Vector3       #: rad/s
    period: Vector3          #: s (> 0)
    phase: Vector3           #: rad

    @property
    def omega_d_max(self) -> float:
        """Bound on ||omega_d||: the Euclidean norm of the amplitudes."""
        return math.sqrt(sum(a * a for a in self.amplitude))

    @property
    def omega_dot_d_max(self) -> float:
        """Bound on ||d omega_d/dt||: the norm of amplitude_k / period_k."""
        return math.sqrt(sum((a / p) ** 2 for a, p in zip(self.amplitude, self.period)))

    def omega_d(self, t) -> np.ndarray:
        """omega_d at times ``t``: shape ``t.shape + (3,)``."""
        t = np.asarray(t, dtype=np.float64)[..., None]
        return np.asarray(self.amplitude) * np.cos(t / np.asarray(self.period) + np.asarray(self.phase))

    def omega_dot_d(self, t) -> np.ndarray:
        """d omega_d / dt at times ``t``: shape ``t.shape + (3,)``."""
        t = np.asarray(t, dtype=np.float64)[..., None]
        p = np.asarray(self.period)
        return -np.asarray(self.amplitude) / p * np.sin(t / p + np.asarray(self.phase))


@dataclass(frozen=True)
class Link:
    """A directed communication link: ``sender`` transmits its s to ``receiver``.

    In the paper's notation with i = receiver, j = sender: ``delay`` is T_ij,
    ``k_i`` is k^i_ij, ``k_j`` is k^j_ij, ``k_s`` is k^s_ij. Expressions are
    functions of ``t`` and of the 1-based indices ``i``, ``j``; ``k_s`` may
    also read ``k_j``. Use :meth:`Network.evaluate` rather than calling them.
    """

    sender: int              #: 0-based index of the sending satellite
    receiver: int            #: 0-based index of the receiving satellite
    sender_name: str
    receiver_name: str
    delay: Expression        #: s; may be negative somewhere (the network clamps it at 0)
    k_i: Expression
    k_j: Expression
    k_s: Expression

    def evaluate(self, t) -> dict[str, np.ndarray]:
        """This link's ``delay``, ``k_i``, ``k_j``, ``k_s`` on the grid ``t`` (each of t's shape)."""
        env = {"i": float(self.receiver + 1), "j": float(self.sender + 1)}
        out = {"delay": self.delay.evaluate(t, **env), "k_i": self.k_i.evaluate(t, **env),
               "k_j": self.k_j.evaluate(t, **env)}
        out["k_s"] = self.k_s.evaluate(t, k_j=out["k_j"], **env)
        return out


@dataclass(frozen=True)
class Network:
    """All links plus the named definitions (name -> source) their expressions use."""

    links: tuple[Link, ...]
    definitions: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}), hash=False)

    def evaluate(self, t) -> dict[str, np.ndarray]:
        """Every link on the 1-D grid ``t``: ``{delay, k_i, k_j, k_s}``, each of shape (len(t), L).

        Columns follow :attr:`links`. Delays are returned as written (not clamped).
        """
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        out = {k: np.empty((t.size, len(self.links))) for k in ("delay", "k_i", "k_j", "k_s")}
        for col, link in enumerate(self.links):
            for k, v in link.evaluate(t).items():
                out[k][:, col] = v
        return out


@dataclass(frozen=True)
class Simulation:
    """Time grid and logging settings."""

    t_end: float             #: s
    h: float                 #: control period = communication step, s (divides t_end)
    substeps: int            #: RK4 substeps per h inside the dynamics FMU
    log_every: int           #: write the MCAP every N steps
    seed: int
    tolerances_deg: tuple[float, ...]

    @property
    def n_steps(self) -> int:
        """Number of steps of length h: round(t_end / h)."""
        return int(round(self.t_end / self.h))

    def times(self) -> np.ndarray:
        """The communication grid 0, h, ..., t_end (n_steps + 1 points; swarm_fmu.grid)."""
        from ..grid import times
        return times(self.n_steps, self.h)


#: output.pairs: which pairs theta_ij the /pairs topic and the end-of-run table carry
PAIRS_MODES = ("all", "links", "none")
#: output.pairs default: "all" up to this many satellites, "links" above (N(N-1)/2 pairs grow
#: quadratically; the links of a ring or a random graph linearly)
PAIRS_ALL_MAX_SATS = 16


@dataclass(frozen=True)
class Output:
    """Where the run is written; None = ``out/<scenario name>.mcap``."""

    path: str | None
    #: "all" (every i < j), "links" (the pairs joined by a link, either way), "none"
    pairs: str = "all"


@dataclass(frozen=True)
class Scenario:
    """A complete, validated scenario."""

    name: str
    description: str
    satellites: tuple[Satellite, ...]
    reference: Reference
    network: Network
    simulation: Simulation
    output: Output
    source_path: str | None          #: the file given to load_scenario (absolute), None if from text
    source_text: str                 #: that file's text, verbatim
    warnings: tuple[str, ...] = ()   #: non-fatal findings, formatted like problems
    overrides: tuple[str, ...] = ()  #: the --set strings applied, in order
    effective_text: str = ""         #: the merged document (extends + overrides) as YAML
    faults: object = None            #: faults.Faults: what goes wrong during the run (None: nothing)
    sweep: object = None             #: sweep.Sweep: a grid / Monte Carlo over this scenario (None: one run)
    fmus: Mapping = field(default_factory=lambda: MappingProxyType({}), hash=False)   #: role -> fmus.FmuEntry
    components: tuple = ()           #: fmus.ComponentSpec: extra FMUs wired in by connections
    input_files: tuple[str, ...] = ()  #: every file read (realpath): the file, then its extends chain

    def entry(self, role: str, sat_index: int | None = None):
        """The FmuEntry filling ``role`` (for satellite ``sat_index``), or None: the built-in FMU."""
        if sat_index is not None and role in self.satellites[sat_index].fmus:
            return self.satellites[sat_index].fmus[role]
        return self.fmus.get(role)

    @property
    def uses_own_fmus(self) -> bool:
        """True if any role is filled by an FMU other than the built-in one, or components exist."""
        return bool(self.fmus or self.components or any(s.fmus for s in self.satellites))

    @property
    def output_path(self) -> str:
        """:attr:`Output.path`, or ``out/<name>.mcap`` when it is None."""
        return self.output.path if self.output.path is not None else f"out/{self.name}.mcap"

    def satellite_index(self, name: str) -> int:
        """0-based index of the satellite called ``name`` (KeyError if none)."""
        for k, s in enumerate(self.satellites):
            if s.name == name:
                return k
        raise KeyError(name)
