"""Shared base of the swarm-fmu FMU slaves (bundled into every .fmu next to its script).

What it adds to pythonfmu's Fmi2Slave:
- every Real lives in one flat array `self.r` (array.array('d'), nan for the other types),
  indexed by value reference, with fast `get_real`/`set_real` overrides (no per-variable lambda
  calls on the hot path), shared with the native loader (the fast path, below);
- vector variables `name[1]..name[n]` registered in one call, each Real with its unit
  (`UnitDefinitions` with SI base-unit exponents, `unit=` and `displayUnit=` in the XML);
- a strict FMI 2.0 Co-Simulation state machine (below);
- get/set FMU state capture the whole internal state (pythonfmu's default restores only
  settable variables), JSON-serialisable, the state machine's state included;
- ModelStructure declares each output's direct dependencies on inputs.

The state machine (FMI 2.0, section 4.2.4). States: Instantiated, InitializationMode,
StepComplete, StepFailed (after a doStep returned fmi2Discard), Terminated, Error. Allowed:

    setupExperiment, enterInitializationMode   Instantiated
    exitInitializationMode                     InitializationMode
    setReal/Integer/Boolean/String             Instantiated, InitializationMode (inputs and
                                               parameters), StepComplete (inputs only: every
                                               parameter here is fixed)
    getReal/Integer/Boolean/String             InitializationMode, StepComplete, StepFailed,
                                               Terminated, Error
    doStep                                     StepComplete, communicationStepSize finite and
                                               > 0, currentCommunicationPoint finite
    terminate                                  StepComplete, StepFailed
    get/setFMUstate, reset, freeInstance       every state (setFMUstate restores the state's
                                               state machine too; reset is pythonfmu's: a new
                                               Python instance, back to Instantiated)

Anything else is refused: an illegal call sequence, an unknown value reference or one of
another type, setReal on an output, on a fixed parameter after exitInitializationMode, a
non-finite Real parameter (`+inf` only where a parameter says so), an Integer parameter outside
its [min, max] (declared in the XML), parameters the model's `validate()` rejects. A refused
call has no effect, logs exactly one message through the FMI logger, "<instance>: <fmi2Function>:
<variable>: <rule>", with the call's status (fmi2Error; fmi2Discard for a step the model could
not complete), and an fmi2Error moves the instance to the Error state (sticky, as FMI 2.0 and
the reference FMUs have it: only get, setFMUstate, reset and freeInstance work there).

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

The fast path. Once a slave is constructed (every variable declared), `_share` fixes the size of
`self.r` (a memoryview pins it: it is never resized or moved) and builds `self._ctl`, a uint32
array: magic, n, mode, stale bits, then per value reference a get flag and a set flag (layout in
fmus/loader/swarm_fmu_loader.c). While pythonfmu instantiates (or resets) the slave, `_register`
hands both addresses to the loader in front of pythonfmu (binaries/linux64/<model>.so, already
loaded, through ctypes); only the loader instantiating on this thread takes them. From then on
the loader answers, in C and without entering Python:
- fmi2GetReal in StepComplete when every value reference is a Real whose stale bits are clear;
- fmi2SetReal in StepComplete when every value reference is an input (it stores the values and
  raises the inputs' stale bits, as set_real does);
- fmi2DoStep of a model with `pure_step` (the controller) in StepComplete, with no stale bit
  raised and a finite step > 0 at a finite time (its doStep then does nothing);
which is exactly what this base would answer (it logs nothing there). Everything else, a call in
another state, n = 0, an unknown or non-Real value reference, a set on an output or a parameter,
an output with a stale bit raised (the model computes it in `refresh`, then later gets are
served in C), a refused call, goes through pythonfmu to this base, unchanged. Lazy outputs: an
input declared with `raises=bits` raises those stale bits when set (here or in the loader); an
output declared with `needs=bits` is computed by `refresh(vrs, bits)` before it is read; the
model clears the bits when it computes. `_enter` keeps the loader's mode current (only
StepComplete allows the fast path); get/set FMU state capture and restore the stale bits. A
subclass that overrides get_real gets no fast gets, set_real or inputs_set no fast sets (unless
it declares `eager_refresh`: its inputs_set computes at once what refresh would later, from the
same values), do_step or step no fast doSteps. Without a loader (built without a C compiler, the
build's own instantiation, a slave made in-process) nothing registers and every call goes
through pythonfmu as before.
"""
import json
import math
import os
import traceback
from array import array
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Fmi2Initial, Real, Integer, Boolean, String
from pythonfmu.enums import Fmi2Status

PARAM, INPUT, OUTPUT = Fmi2Causality.parameter, Fmi2Causality.input, Fmi2Causality.output

INSTANTIATED, INITIALIZATION_MODE, STEP_COMPLETE = "Instantiated", "InitializationMode", "StepComplete"
STEP_FAILED, TERMINATED, ERROR = "StepFailed", "Terminated", "Error"
DESCRIBING = "Describing"            # internal: pythonfmu reads the start values for the XML
STATES = {s: s for s in (INSTANTIATED, INITIALIZATION_MODE, STEP_COMPLETE, STEP_FAILED, TERMINATED, ERROR)}
SET_STATES = frozenset((INSTANTIATED, INITIALIZATION_MODE, STEP_COMPLETE))
GET_STATES = frozenset((INITIALIZATION_MODE, STEP_COMPLETE, STEP_FAILED, TERMINATED, ERROR, DESCRIBING))
WHERE = {"fmi2SetupExperiment": "Instantiated", "fmi2EnterInitializationMode": "Instantiated",
         "fmi2ExitInitializationMode": "InitializationMode", "fmi2DoStep": "StepComplete",
         "fmi2Terminate": "StepComplete or StepFailed",
         "set": "Instantiated, InitializationMode or StepComplete",
         "get": "InitializationMode, StepComplete, StepFailed, Terminated or Error"}
INF = math.inf
EMPTY = frozenset()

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


# The block shared with the native loader (fmus/loader/swarm_fmu_loader.c, "The fast path").
FAST_MAGIC = 0x53574650              # ctl[0]; ctl[1] = n, ctl[2] = mode, ctl[3] = stale bits
FAST_GET, FAST_SET, FAST_STEP = 1, 2, 4
FAST_FLAG, FAST_BITS = 0x80000000, 0x7FFFFFFF
MODE, STALE, HDR = 2, 3, 4
REGISTER = "swarm_fmu_loader_register"
_loaders = {}                        # dlopen handle -> ctypes library: loaders that took a registration


def _register(slave):
    """Hand the slave's buffers to the loader instantiating it (see SwarmSlave._share): True if it
    took them. The loader is binaries/linux64/<model>.so next to resources/, already loaded by the
    host (RTLD_NOLOAD: nothing is loaded here), or one that took a registration before (the unpack
    folder may be gone); only the one in fmi2Instantiate/fmi2Reset on this thread accepts."""
    if not slave.resources or array("I").itemsize != 4 or array("d").itemsize != 8:
        return False
    import ctypes
    libs = []
    path = os.path.join(slave.resources, os.pardir, "binaries", "linux64", f"{slave.modelName}.so")
    try:
        libs.append(ctypes.CDLL(os.path.normpath(path), mode=os.RTLD_NOLOAD | os.RTLD_LOCAL))
    except OSError:
        pass
    libs += list(_loaders.values())
    for lib in libs:
        try:
            fn = getattr(lib, REGISTER)
        except AttributeError:       # pythonfmu's binary alone (built without the loader)
            continue
        fn.restype, fn.argtypes = ctypes.c_int, (ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint32)
        if fn(slave.r.buffer_info()[0], slave._ctl.buffer_info()[0], len(slave.r)):
            _loaders.setdefault(lib._handle, lib)
            return True
    return False


def _like(v, ref):
    """v (from a host's FMU state) has the shape of ref (this instance's own state)."""
    if ref is None or isinstance(ref, str):
        return v is None or isinstance(v, str)
    if isinstance(ref, bool):
        return isinstance(v, bool)
    if isinstance(ref, (int, float)):
        return isinstance(v, (int, float)) and not isinstance(v, bool)
    if isinstance(ref, (list, tuple)):
        if not isinstance(v, (list, tuple)):
            return False
        if len(v) == len(ref):
            return all(_like(a, b) for a, b in zip(v, ref))
        return not ref or all(_like(a, ref[0]) for a in v)
    if isinstance(ref, dict):
        return isinstance(v, dict)
    return True


def _state_problem(state, mine, n):
    """Why `state` cannot be a state of the instance whose own state is `mine` (n Reals), or None."""
    if not isinstance(state, dict):
        return f"a {type(state).__name__}, not a dict"
    missing = [k for k in mine if k not in state]
    if missing:
        return f"it has no {', '.join(missing[:3])}"
    r = state["r"]
    if not isinstance(r, list) or len(r) != n:
        return f"its r holds {len(r) if isinstance(r, list) else type(r).__name__} values, this FMU {n}"
    if not all(x is None or (isinstance(x, (int, float)) and not isinstance(x, bool)) for x in r):
        return "its r holds values that are not numbers"
    stale = state["stale"]
    if not (isinstance(stale, int) and not isinstance(stale, bool) and 0 <= stale <= FAST_BITS):
        return f"stale = {stale!r}"
    if state["fmi_state"] not in STATES:
        return f"fmi_state = {state['fmi_state']!r}"
    bad = [k for k in mine if k not in ("r", "stale", "fmi_state") and not _like(state[k], mine[k])]
    if bad:
        return f"{', '.join(bad[:3])}: not of this FMU's shape"
    return None


def _declared(cls, flag, *methods):
    """cls has the class attribute `flag` true, from a class whose `methods` it still uses (a
    subclass that overrides one of them does not inherit the promise)."""
    owner = next((c for c in cls.__mro__ if flag in c.__dict__), None)
    return bool(owner is not None and owner.__dict__[flag]
                and all(getattr(cls, m) is getattr(owner, m) for m in methods))


class _Sharing(type(Fmi2Slave)):
    """Runs SwarmSlave._share once a slave is fully constructed (its variables all declared)."""

    def __call__(cls, *args, **kwargs):
        slave = super().__call__(*args, **kwargs)
        slave._share()
        return slave


def _unsigned(vr):
    """pythonfmu passes an fmi2ValueReference >= 2^31 as a negative int."""
    return vr + 2 ** 32 if isinstance(vr, int) and vr < 0 else vr


class SwarmSlave(Fmi2Slave, metaclass=_Sharing):
    """Base class: subclasses declare variables with `param`/`input`/`output` and implement
    `validate()` -> list of problems, `initialize()`, `step(t, h)` and `state_attrs`.

    Lazy outputs: an input may raise stale bits (`input(..., raises=bits)`, on every successful
    setReal, here or in the loader), an output may need them clear (`output(..., needs=bits)`);
    `refresh(vrs, stale)` computes what a get of vrs needs and clears those bits in
    `self._ctl[STALE]`."""

    author = "swarm-fmu"
    license = "MIT"
    state_attrs: tuple = ()          # internal attributes captured by get/set FMU state
    pure_step = False                # doStep does nothing when no stale bit is raised (FAST_STEP)
    eager_refresh = False            # inputs_set only computes at once what refresh would later

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.r = array("d")          # Real values by value reference (nan for other types), fixed size once shared
        self._ctl = array("I", (FAST_MAGIC, 0, 0, 0))     # the loader's block, completed by _share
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

    def _name(self, vr):
        var = self.vars.get(vr) if isinstance(vr, int) else None
        return var.name if var is not None else f"value reference {_unsigned(vr)}"

    def _names(self, vrs):
        names = [self._name(vr) for vr in vrs[:3]]
        return ", ".join(names) + (f" and {len(vrs) - 3} more" if len(vrs) > 3 else "")

    def _unknown(self, vr, kind):
        var = self.vars.get(vr) if isinstance(vr, int) else None
        if var is None:
            return f"value reference {_unsigned(vr)}: no such variable (this FMU has 0..{len(self.vars) - 1})"
        a = lambda word: f"{'an' if word[0] in 'AEIOU' else 'a'} {word}"
        return f"{var.name} (value reference {vr}) is {a(type(var).__name__)}, not {a(kind)}"

    def _guard(self, function, body, fallback):
        """Run body(); an exception is logged (fmi2Error) instead of reaching pythonfmu."""
        try:
            return body()
        except Exception:
            self._refuse(function, f"failed: {traceback.format_exc(limit=3)}")
            return fallback

    # ---- declaring variables -------------------------------------------------------------
    def _real(self, name, start, causality, description, unit, variability=None, initial=None):
        if unit not in UNITS:
            raise ValueError(f"{name}: unit {unit!r} is not one of {', '.join(UNITS)}")
        vr = len(self.vars)
        self.r.append(float(start))
        r = self.r                   # the same array for the slave's life (never resized once shared)
        setter = None if causality == OUTPUT else (lambda v, vr=vr: r.__setitem__(vr, v))
        self.register_variable(Real(name, causality=causality, description=description,
                                    variability=variability, initial=initial,
                                    getter=lambda vr=vr: r[vr], setter=setter))
        self._units[vr] = unit
        self._reals.add(vr)
        (self._inputs if causality == INPUT else self._params if causality == PARAM else set()).add(vr)
        return vr

    def _many(self, name, starts, causality, description, unit, **kw):
        if len(starts) == 1:
            return self._real(name, starts[0], causality, description, unit, **kw)
        first = None
        for k, x in enumerate(starts):
            vr = self._real(f"{name}[{k + 1}]", x, causality, f"{description} (component {k + 1})", unit, **kw)
            first = vr if first is None else first
        return first

    def param(self, name, starts, description, unit, allow_inf=False):
        """Fixed Real parameter(s), finite (or +inf if allow_inf); returns the first value reference."""
        first = self._many(name, starts, PARAM, description, unit, variability=Fmi2Variability.fixed)
        if allow_inf:
            self._allow_inf.update(range(first, first + len(starts)))
        return first

    def input(self, name, starts, description, unit, raises=0):
        """Real input(s); a set raises the stale bits `raises` (outputs to compute again)."""
        first = self._many(name, starts, INPUT, description, unit, variability=Fmi2Variability.continuous)
        for vr in range(first, first + len(starts)):
            self._raises[vr] = raises
        return first

    def output(self, name, starts, description, unit, depends_on=(), needs=0):
        """Real output(s); a get first has `refresh` clear the stale bits `needs`."""
        first = self._many(name, starts, OUTPUT, description, unit,
                           variability=Fmi2Variability.continuous, initial=Fmi2Initial.exact)
        for vr in range(first, first + len(starts)):
            self._deps[vr] = list(depends_on)
            self._needs[vr] = needs
        return first

    def int_param(self, name, start, description, lo, hi):
        """Fixed Integer parameter in [lo, hi] (min/max in the XML)."""
        self.r.append(math.nan)
        setattr(self, name, int(start))
        self.register_variable(Integer(name, causality=PARAM, variability=Fmi2Variability.fixed,
                                       description=description))
        self._bounds[len(self.vars) - 1] = (lo, hi)

    def str_param(self, name, start, description):
        self.r.append(math.nan)
        setattr(self, name, str(start))
        self.register_variable(String(name, causality=PARAM, variability=Fmi2Variability.fixed,
                                      description=description))

    def bool_param(self, name, start, description):
        self.r.append(math.nan)
        setattr(self, name, bool(start))
        self.register_variable(Boolean(name, causality=PARAM, variability=Fmi2Variability.fixed,
                                       description=description))

    def int_output(self, name, description):
        self.r.append(math.nan)
        setattr(self, name, 0)
        self.register_variable(Integer(name, causality=OUTPUT, variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.exact, description=description))
        self._deps[len(self.vars) - 1] = []

    def vec(self, vr, n=3):
        return tuple(self.r[vr:vr + n])

    def put(self, vr, values):
        self.r[vr:vr + len(values)] = array("d", values)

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
                                                    or _declared(cls, "eager_refresh", "inputs_set", "refresh")):
            for vr in self._inputs:
                flags[n + vr] = FAST_FLAG | self._raises.get(vr, 0)
        self._raise = [self._raises.get(vr, 0) for vr in range(n)]
        self._need = [self._needs.get(vr, 0) for vr in range(n)]
        self._ctl = array("I", [FAST_MAGIC, n, 0, self._ctl[STALE]] + flags)
        self._pin = (memoryview(self.r), memoryview(self._ctl))  # neither can be resized now
        pure = cls.do_step is SwarmSlave.do_step and _declared(cls, "pure_step", "step", "refresh")
        self._fast_mode = FAST_GET | FAST_SET | (FAST_STEP if pure else 0)
        self._enter(self.state)
        # pythonfmu calls these by name on the instance: the guarded versions (never raise)
        self._get_fmu_state, self._set_fmu_state = self._guarded_get_state, self._guarded_set_state
        try:
            self.shared = _register(self)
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

    # ---- whole-state save/restore ------------------------------------------------------------
    # pythonfmu 0.7.0 turns any exception of these into fmi2Fatal after releasing the Python
    # instance, and passes whatever object the host hands it (a state of another instance, of
    # another FMU, one deserialized from any bytes): each is checked, none raises. A state that
    # is not one of this FMU is refused (fmi2Error) and changes nothing; bytes that are no state
    # deserialize to None, which the loader refuses (fmi2Error) and frees.
    @staticmethod
    def _fmu_state_to_bytes(state):
        try:
            return json.dumps(state).encode("utf-8")
        except Exception:            # not a state of ours: deserializes to None (refused)
            return b"null"

    @staticmethod
    def _fmu_state_from_bytes(data):
        try:
            state = json.loads(bytes(data).decode("utf-8"))
        except Exception:            # RecursionError too
            return None
        return state if isinstance(state, dict) else None

    def _guarded_get_state(self):
        try:
            return type(self)._get_fmu_state(self)
        except Exception:
            self._refuse("fmi2GetFMUstate", f"failed: {traceback.format_exc(limit=3)}")
            return None

    def _guarded_set_state(self, state):
        function = "fmi2SetFMUstate"
        try:
            mine = type(self)._get_fmu_state(self)
            problem = _state_problem(state, mine, len(self.r))
        except Exception:
            problem = f"cannot be checked: {traceback.format_exc(limit=3)}"
        if problem:
            return self._refuse(function, f"not a state of this FMU: {problem}")
        try:
            type(self)._set_fmu_state(self, state)
        except Exception:            # put back what was there, then refuse
            why = traceback.format_exc(limit=3)
            try:
                type(self)._set_fmu_state(self, mine)
            except Exception:
                pass
            self._refuse(function, f"restoring the state failed: {why}")

    def _get_fmu_state(self):
        reals = self._reals
        state = {"r": [x if vr in reals else None for vr, x in enumerate(self.r)], "stale": self._ctl[STALE],
                 "invalid": self.invalid, "fmi_state": self.state,
                 "initialized": self.initialized, "why": self.why}
        for name in self.state_attrs:
            v = getattr(self, name)
            state[name] = list(v) if isinstance(v, tuple) else v
        return state

    def _set_r(self, values):
        """Restore self.r in place (its size is fixed: the loader holds its address); False, after
        logging why, if the values cannot be this FMU's."""
        if len(values) != len(self.r):
            self._refuse("fmi2SetFMUstate", f"the state holds {len(values)} Real values, this FMU {len(self.r)}: "
                                            f"not a state of this FMU")
            return False
        self.r[:] = array("d", [math.nan if x is None else x for x in values])
        return True

    def _set_fmu_state(self, state):
        if not self._set_r(state["r"]):
            return
        self._ctl[STALE] = state.get("stale", 0)
        self.invalid = state["invalid"]
        self.initialized = state.get("initialized", self.initialized)
        self.why = state.get("why")
        self._enter(STATES.get(state.get("fmi_state"), self.state))
        for name in self.state_attrs:
            v = state[name]
            setattr(self, name, tuple(v) if isinstance(v, list) else v)

    # ---- model description: units, Integer bounds, output dependencies ---------------------------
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
