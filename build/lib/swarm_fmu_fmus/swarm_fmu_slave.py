"""Shared base of the swarm-fmu FMU slaves (bundled into every .fmu next to its script).

What it adds to pythonfmu's Fmi2Slave:
- every Real lives in one flat array `self.r` (array.array('d'), nan for the other types),
  indexed by value reference, with fast `get_real`/`set_real` overrides (no per-variable lambda
  calls on the hot path), shared with the native loader (the fast path: swarm_fmu_fast.py);
- vector variables `name[1]..name[n]` registered in one call, each Real with its unit
  (`UnitDefinitions` with SI base-unit exponents, `unit=` and `displayUnit=` in the XML);
- a strict FMI 2.0 Co-Simulation state machine (swarm_fmu_fsm.py);
- get/set FMU state capture the whole internal state (pythonfmu's default restores only
  settable variables), JSON-serialisable, the state machine's state included;
- ModelStructure declares each output's direct dependencies on inputs.

Its parts are modules of their own, bundled beside it in every .fmu: the state machine's states
and where each call is allowed (swarm_fmu_fsm.py), declaring the variables and naming them in
messages (swarm_fmu_vars.py), the fast path's block and registration (swarm_fmu_fast.py),
get/set FMU state (swarm_fmu_snapshot.py), the model description's units and dependencies
(swarm_fmu_xml.py). This module answers get/set and the life-cycle calls, and refuses what the
state machine does not allow.

How the status reaches the host. pythonfmu 0.7.0's binary (PySlaveInstance.cpp, fmi2.cpp) maps
a Python call that returns to fmi2OK, a doStep returning False to fmi2Discard, and any Python
exception to fmi2Fatal, after already releasing the Python instance (freeing it afterwards
double-frees). It offers no fmi2Error to Python. So this base never raises into pythonfmu; it
logs the refusal with its status and, in doStep, returns False. The native loader in front of
pythonfmu's binary (fmus/loader/swarm_fmu_loader.c, compiled at build time) returns the worst
of what the binary returned and the statuses logged during the call: the host gets fmi2Error
(fmi2Discard for a step the model could not complete) exactly when this base logged it. The
loader runs pythonfmu with debug logging always on and filters for the host as FMI 2.0 says:
messages of fmi2Warning or worse always reach the host's logger, fmi2OK (debug) messages only
with loggingOn and, if the host named categories (fmi2SetDebugLogging), only in one of them.
Without the loader (the FMU was built where no C compiler was found), the host talks to
pythonfmu's binary directly: a refused doStep returns fmi2Discard, every other refused call
fmi2OK, and the fmi2Error message reaches the host's logger only if it instantiated with
loggingOn = true.
"""
import math
import traceback
from array import array

from pythonfmu import Fmi2Slave, Real, Integer, Boolean, String
from pythonfmu.enums import Fmi2Status

from . import swarm_fmu_fast as fast   # the models take their native-step names from here
from .swarm_fmu_fast import (FAST_FLAG, FAST_GET, FAST_MAGIC, FAST_NATIVE, FAST_SET, FAST_STEP, MODE, NATIVE_SIZES, STALE,
                             declared, register)
from .swarm_fmu_fsm import (ERROR, GET_STATES, INITIALIZATION_MODE, INSTANTIATED, OUTPUT, PARAM,  # noqa: F401
                            SET_STATES, STEP_COMPLETE, STEP_FAILED, TERMINATED, WHERE)
from .swarm_fmu_snapshot import FmuStateMixin
from .swarm_fmu_vars import VariablesMixin
from .swarm_fmu_xml import ModelXmlMixin

INF = math.inf
EMPTY = frozenset()


class _Sharing(type(Fmi2Slave)):
    """Runs SwarmSlave._share once a slave is fully constructed (its variables all declared)."""

    def __call__(cls, *args, **kwargs):
        slave = super().__call__(*args, **kwargs)
        slave._share()
        return slave


class SwarmSlave(VariablesMixin, FmuStateMixin, ModelXmlMixin, Fmi2Slave, metaclass=_Sharing):
    """Base class: subclasses declare variables with `param`/`input`/`output` and implement
    `validate()` -> list of problems, `initialize()`, `step(t, h)` and `state_attrs`.

    Lazy outputs: an input may raise stale bits (`input(..., raises=bits)`, on every successful
    setReal, here or in the loader), an output may need them clear (`output(..., needs=bits)`);
    `refresh(vrs, stale)` computes what a get of vrs needs and clears those bits in
    `self._ctl[STALE]`."""

    author = "swarm-fmu"
    license = "MIT"
    pure_step = False                # doStep does nothing when no stale bit is raised (FAST_STEP)
    eager_refresh = False            # inputs_set only computes at once what refresh would later
    native_step = 0                  # a kind of native step (swarm_fmu_fast.NATIVE_SIZES; 0: none)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.r = array("d")          # Real values by value reference (nan for other types), fixed size once shared
        self._ctl = array("I", (FAST_MAGIC, 0, 0, 0))     # the loader's block, completed by _share
        self.x = array("d")          # a native step's own state (its model sizes it), fixed size once shared
        self._raises = {}            # input vr -> stale bits a set raises
        self._needs = {}             # vr -> stale bits a get needs clear
        self._raise = self._need = None      # by vr: stale bits a set raises, a get needs (lists, from _share)
        self.shared = False          # the loader serves fast gets/sets from self.r
        self._fast_mode = 0
        self.invalid = None          # str: why the parameters were refused
        self.initialized = False     # exitInitializationMode done
        self._deps = {}              # output vr -> list of input vrs it depends on (None = all)
        self._units = {}             # Real vr -> unit
        self._reals, self._inputs, self._params = set(), set(), set()
        self._allow_inf = set()      # Real parameters that may be +inf
        self._bounds = {}            # Integer parameter vr -> (min, max)
        self.why = None              # the refusal that moved the instance to Error
        self._enter(INSTANTIATED)

    # ---- the state machine -----------------------------------------------------------------
    def _enter(self, state):
        self.state = state
        self._stepping = state == STEP_COMPLETE                # the fast paths' one test
        self._ctl[MODE] = self._fast_mode if self._stepping else 0
        self._set_fast = self._inputs if state in SET_STATES else EMPTY
        if self._stepping:           # what a fast getReal must not see: other types, negative vrs
            n = len(self.vars)
            self._not_real = frozenset(set(range(-n, n)) - self._reals)

    def _refuse(self, function, what, status=Fmi2Status.error):
        """Log the one message of a refused call; fmi2Error moves to the Error state."""
        self.log(f"{self.instance_name}: {function}: {what}", status)
        if status == Fmi2Status.error and self.state != ERROR:
            self.why = f"{function}: {what}"
            self._enter(ERROR)

    def _refuse_state(self, function, where, detail=""):
        since = f" (since {self.why})" if self.state == ERROR and self.why else ""
        self._refuse(function, f"{detail}not allowed in state {self.state}{since}: FMI 2.0 allows it "
                               f"only in {where}")

    def _guard(self, function, body, fallback):
        """Run body(); an exception is logged (fmi2Error) instead of reaching pythonfmu."""
        try:
            return body()
        except Exception:
            self._refuse(function, f"failed: {traceback.format_exc(limit=3)}")
            return fallback

    # ---- sharing self.r with the native loader -------------------------------------------------
    def _share(self):
        """Once every variable is declared: fix the size of self.r, build the loader's block (see
        fmus/loader/swarm_fmu_loader.c) and hand both to the loader (_register). Fast gets: every
        Real, unless a stale bit it needs is raised; fast sets: inputs, if the subclass keeps the
        base's set_real and inputs_set; fast doSteps: if it declares pure_step."""
        n = len(self.r)
        cls = type(self)
        flags = [0] * (2 * n)
        if cls.get_real is SwarmSlave.get_real:
            for vr in self._reals:
                flags[vr] = FAST_FLAG | self._needs.get(vr, 0)
        if cls.set_real is SwarmSlave.set_real and (cls.inputs_set is SwarmSlave.inputs_set
                                                    or declared(cls, "eager_refresh", "inputs_set", "refresh")):
            for vr in self._inputs:
                flags[n + vr] = FAST_FLAG | self._raises.get(vr, 0)
        self._raise = [self._raises.get(vr, 0) for vr in range(n)]
        self._need = [self._needs.get(vr, 0) for vr in range(n)]
        native = (cls.do_step is SwarmSlave.do_step and declared(cls, "native_step", *fast.NATIVE_METHODS)
                  and NATIVE_SIZES.get(cls.native_step) == (len(offs := self.native_offsets()), len(self.x)))
        self._ctl = array("I", [FAST_MAGIC, n, 0, self._ctl[STALE]] + flags + ([cls.native_step, *offs] if native else []))
        self._pin = (memoryview(self.r), memoryview(self._ctl), memoryview(self.x))  # none can be resized now
        pure = cls.do_step is SwarmSlave.do_step and declared(cls, "pure_step", "step", "refresh")
        self._fast_mode = FAST_GET | FAST_SET | (FAST_STEP if pure else 0) | (FAST_NATIVE if native else 0)
        self._enter(self.state)
        # pythonfmu calls these by name on the instance: the guarded versions (never raise)
        self._get_fmu_state, self._set_fmu_state = self._guarded_get_state, self._guarded_set_state
        try:
            self.shared = register(self)
        except Exception:            # no ctypes, no loader: every call goes through pythonfmu
            self.shared = False

    # ---- fast value access ---------------------------------------------------------------
    def get_real(self, vrs):
        if not (self._stepping and self._not_real.isdisjoint(vrs)):
            refused = self._get_refused(vrs)     # also: the preview in Initialization Mode
            if refused is not None:
                return refused
        stale = self._ctl[STALE]
        if stale:                    # outputs to compute first, if vrs needs them
            need, needs = 0, self._need
            try:
                for vr in vrs:
                    need |= needs[vr]
            except IndexError:       # a value reference beyond the last variable
                return self._get_refused(vrs)
            if need & stale:
                try:
                    failed = self.refresh(vrs, need & stale)
                except Exception:    # never let an exception reach pythonfmu (fmi2Fatal)
                    self._refuse("fmi2GetReal", f"{self._names(vrs)}: computing failed: "
                                                f"{traceback.format_exc(limit=3)}")
                    return [math.nan] * len(vrs)
                if failed is not None:
                    return failed
        r = self.r
        try:
            return [r[vr] for vr in vrs]
        except IndexError:           # a value reference beyond the last variable
            return self._get_refused(vrs)

    def refresh(self, vrs, bits):
        """A get of vrs needs the raised stale bits `bits` cleared: compute those outputs (and
        clear their bits in self._ctl[STALE]); return None, or the values to return after logging
        why that failed."""
        return None

    def _get_refused(self, vrs, function="fmi2GetReal", kind=Real, fill=math.nan):
        """None if the get may go ahead (previewing the outputs in Initialization Mode), else
        the values to return (fill) after logging why not."""
        if self.state not in GET_STATES:
            self._refuse_state(function, WHERE["get"], f"{self._names(vrs)}: ")
            return [fill] * len(vrs)
        for vr in vrs:
            if not isinstance(self.vars.get(vr) if isinstance(vr, int) else None, kind):
                self._refuse(function, self._unknown(vr, kind.__name__))
                return [fill] * len(vrs)
        if self.state == INITIALIZATION_MODE:
            self._preview()
        return None

    def _preview(self):
        """In Initialization Mode, outputs follow the parameters and inputs set so far, so a
        master that exchanges initial values (libcosim, Ecos) sees consistent ones at t0."""
        try:
            if not self._problems():
                self.preview()
        except Exception:            # incomplete parameters: keep the start values
            pass

    def set_real(self, vrs, values):
        if not self._set_fast.issuperset(vrs) and not self._may_set(vrs, values):
            return
        r, up, bits = self.r, self._raise, 0
        for vr, v in zip(vrs, values):
            r[vr] = v
            bits |= up[vr]
        if bits:
            self._ctl[STALE] |= bits
        try:
            self.inputs_set(vrs)
        except Exception:            # never let an exception reach pythonfmu (fmi2Fatal)
            self._refuse("fmi2SetReal", f"{self._names(vrs)}: computing the outputs failed: "
                                        f"{traceback.format_exc(limit=3)}")

    def inputs_set(self, vrs):
        """Called after values were stored by fmi2SetReal, through pythonfmu only (a subclass that
        overrides it gets no fast sets): prefer `raises` and `refresh`."""

    def _may_set(self, vrs, values, function="fmi2SetReal", kind=Real):
        """True if every value may be set now (inputs and parameters, by the state machine);
        else log the first reason why not and return False (the call then has no effect)."""
        if self.state not in SET_STATES:
            self._refuse_state(function, WHERE["set"], f"{self._names(vrs)}: ")
            return False
        for vr, v in zip(vrs, values):
            var = self.vars.get(vr) if isinstance(vr, int) else None
            if not isinstance(var, kind):
                self._refuse(function, self._unknown(vr, kind.__name__))
                return False
            if var.causality == OUTPUT:
                self._refuse(function, f"{var.name} is an output: only inputs and parameters can be set")
                return False
            if var.causality == PARAM:
                if self.state == STEP_COMPLETE:
                    self._refuse(function, f"{var.name} is a fixed parameter: it can be set only before "
                                           f"fmi2ExitInitializationMode")
                    return False
                problem = self._value_problem(vr, v)
                if problem:
                    self._refuse(function, f"{var.name}: {problem}")
                    return False
        return True

    def _value_problem(self, vr, v):
        if vr in self._bounds:
            lo, hi = self._bounds[vr]
            return None if lo <= v <= hi else f"must be in [{lo}, {hi}], got {v}"
        if vr in self._reals and not math.isfinite(v) and not (v == INF and vr in self._allow_inf):
            return f"must be finite{' or +inf' if vr in self._allow_inf else ''}, got {v!r}"
        return None

    # ---- the other types: pythonfmu's getters/setters behind the same checks --------------------
    def _get_other(self, vrs, function, kind, fill):
        refused = self._get_refused(vrs, function, kind, fill)
        if refused is not None:
            return refused
        cast = {Integer: int, Boolean: bool, String: str}[kind]
        return self._guard(function, lambda: [cast(self.vars[vr].getter()) for vr in vrs], [fill] * len(vrs))

    def _set_other(self, vrs, values, function, kind):
        if self._may_set(vrs, values, function, kind):
            for vr, v in zip(vrs, values):
                self.vars[vr].setter(v)

    def get_integer(self, vrs):
        return self._get_other(vrs, "fmi2GetInteger", Integer, 0)

    def get_boolean(self, vrs):
        return self._get_other(vrs, "fmi2GetBoolean", Boolean, False)

    def get_string(self, vrs):
        return self._get_other(vrs, "fmi2GetString", String, "")

    def set_integer(self, vrs, values):
        self._set_other(vrs, values, "fmi2SetInteger", Integer)

    def set_boolean(self, vrs, values):
        self._set_other(vrs, values, "fmi2SetBoolean", Boolean)

    def set_string(self, vrs, values):
        self._set_other(vrs, values, "fmi2SetString", String)

    # ---- FMI life cycle, guarded -----------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        if self.state != INSTANTIATED:
            return self._refuse_state("fmi2SetupExperiment", WHERE["fmi2SetupExperiment"])
        if not math.isfinite(start_time):
            return self._refuse("fmi2SetupExperiment", f"startTime: must be finite, got {start_time!r}")
        self._guard("fmi2SetupExperiment", lambda: self.experiment(start_time, stop_time, tolerance), None)

    def enter_initialization_mode(self):
        if self.state != INSTANTIATED:
            return self._refuse_state("fmi2EnterInitializationMode", WHERE["fmi2EnterInitializationMode"])
        self._enter(INITIALIZATION_MODE)

    def _problems(self):
        """Every parameter problem: the generic ones (finite Reals, Integer bounds), then the
        model's validate() (skipped if it fails on values already reported)."""
        problems = []
        for vr, var in self.vars.items():
            if var.causality == PARAM and (vr in self._reals or vr in self._bounds):
                problem = self._value_problem(vr, self.r[vr] if vr in self._reals else var.getter())
                if problem:
                    problems.append(f"{var.name}: {problem}")
        try:
            problems += self.validate()
        except Exception:
            if not problems:
                raise
        return problems

    def exit_initialization_mode(self):
        function = "fmi2ExitInitializationMode"
        if self.state != INITIALIZATION_MODE:
            return self._refuse_state(function, WHERE[function])
        try:
            problems = self._problems()
            if problems:
                self.invalid = "; ".join(problems)
                return self._refuse(function, f"invalid parameters: {self.invalid}")
            self.initialize()
            self.initialized = True
            self._enter(STEP_COMPLETE)
        except Exception:            # never let an exception reach pythonfmu (fmi2Fatal)
            self.invalid = traceback.format_exc(limit=3)
            self._refuse(function, f"initialization failed: {self.invalid}")

    def do_step(self, current_time, step_size):
        # x - x == 0.0 exactly when x is finite
        if not (self._stepping and step_size > 0.0 and step_size - step_size == 0.0
                and current_time - current_time == 0.0):
            return self._step_refused(current_time, step_size)
        try:
            ok = self.step(current_time, step_size) is not False
        except Exception:
            self._refuse("fmi2DoStep", f"the step from t={current_time!r} failed: {traceback.format_exc(limit=3)}")
            return False
        if not ok and self.state == STEP_COMPLETE:      # the model logged why (fmi2Discard)
            self._enter(STEP_FAILED)
        return ok

    def _step_refused(self, t, h):
        if not self._stepping:
            self._refuse_state("fmi2DoStep", WHERE["fmi2DoStep"])
        elif not 0.0 < h < INF:
            self._refuse("fmi2DoStep", f"communicationStepSize: must be finite and > 0, got {h!r}")
        else:
            self._refuse("fmi2DoStep", f"currentCommunicationPoint: must be finite, got {t!r}")
        return False

    def terminate(self):
        if self.state not in (STEP_COMPLETE, STEP_FAILED):
            return self._refuse_state("fmi2Terminate", WHERE["fmi2Terminate"])
        self._enter(TERMINATED)

    # ---- to implement --------------------------------------------------------------------------
    def validate(self):
        return []

    def experiment(self, start_time, stop_time, tolerance):
        """fmi2SetupExperiment, once in Instantiated (start_time finite)."""

    def initialize(self):
        pass

    def preview(self):
        """Compute the outputs from the current parameters and inputs (Initialization Mode)."""

    def step(self, t, h):
        raise NotImplementedError

    def native_offsets(self):
        """With `native_step`: the value references its native step takes, in its order."""
        return ()
