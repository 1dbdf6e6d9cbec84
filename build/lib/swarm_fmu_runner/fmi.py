"""A thin, fast handle on one FMI 2.0 Co-Simulation instance, on top of fmpy.

fmpy's FMU2Slave does the loading; this adds what a master stepping thousands of times needs:
value references resolved once, pre-built ctypes arrays for the per-step get/set, the
instance's log messages captured, and errors that say which instance failed, in which call, at
what time. An instance that returned fmi2Fatal is never freed (freeing it double-frees inside
pythonfmu).

The hot path calls the library's fmi2GetReal / fmi2SetReal / fmi2DoStep through function
objects of its own that carry no ctypes argtypes, on arguments that are ctypes objects made
once (the component, the value references, their count, the values' array): fmpy's argtypes
convert every argument on every call, about 0.4 µs a get/set and 0.9 µs a doStep.
``real_reader(names, into)`` / ``real_writer(names, source)`` with an array, and
``stepper(True)``, return that call itself (a functools.partial): it returns the FMI status,
and the caller hands a non-zero one to :meth:`Instance.fail`.
"""
import ctypes
from functools import partial
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                       fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2StepFinishedTYPE, calloc, free, fmi2Real, fmi2ValueReference)

from .fmu_error import FATAL, STATUS, FmuError  # noqa: F401 (FmuError: importable from here too)


class Fmu:
    """An extracted .fmu: its model description, shared by all its instances."""

    def __init__(self, unzipdir):
        self.unzipdir = Path(unzipdir)
        self.md = read_model_description(str(self.unzipdir))
        self.variables = {v.name: v for v in self.md.modelVariables}

    def vrs(self, names) -> list[int]:
        try:
            return [self.variables[n].valueReference for n in names]
        except KeyError as e:
            raise KeyError(f"{self.md.modelName} has no variable {e.args[0]!r}") from None


class Instance:
    """One instance of an Fmu. Use `real_reader`/`real_writer` for the hot loop."""

    def __init__(self, fmu: Fmu, name: str):
        self.fmu, self.name = fmu, name
        self.log: list[str] = []
        self.fatal = False
        self.errored = False           # fmi2Error or worse: only freeInstance is allowed (FMI 2.0)
        self.time = None
        md = fmu.md
        self._slave = FMU2Slave(guid=md.guid, unzipDirectory=str(fmu.unzipdir),
                                modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._on_log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks.stepFinished = fmi2StepFinishedTYPE()
        self._slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        self._c = self._slave.component
        self._cp = ctypes.c_void_p(self._c)          # the component, as the raw calls take it
        lib = self._slave.dll
        # fresh function objects without argtypes (fmpy's own keep theirs): restype int (status)
        self._get_real, self._set_real, self._do_step = (
            lib._FuncPtr((name, lib)) for name in ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep"))

    def _on_log(self, env, instance, status, category, message):
        text = message.decode("utf-8", "replace") if message else ""
        self.log.append(f"[{STATUS.get(status, status)}] {text}")

    def _check(self, function: str, status: int):
        if status > 1:
            self.fatal = self.fatal or status == FATAL
            self.errored = self.errored or status >= 3
            raise FmuError(self.name, function, status, self.time, self.log)

    def _call(self, function: str, *args):
        method = getattr(self._slave, function)
        try:
            method(*args)
        except FMICallException as e:
            self._check("fmi2" + function[0].upper() + function[1:], e.status)

    # ---- life cycle ------------------------------------------------------------------------
    def setup(self, start_time: float, stop_time: float | None = None):
        self.time = start_time
        self._call("setupExperiment", None, start_time, stop_time)
        self._call("enterInitializationMode")

    def set_parameters(self, values: dict):
        """Set parameters by name: floats, ints, bools and strings by the variable's type."""
        groups = {}
        for name, value in values.items():
            v = self.fmu.variables.get(name)
            if v is None:
                raise KeyError(f"{self.fmu.md.modelName} has no variable {name!r}")
            groups.setdefault(v.type, ([], []))
            groups[v.type][0].append(v.valueReference)
            groups[v.type][1].append(value)
        for kind, (vrs, vals) in groups.items():
            if kind == "String":
                vals = [str(x) for x in vals]
            self._call(f"set{kind}", vrs, vals)

    def exit_initialization(self):
        self._call("exitInitializationMode")

    def terminate_and_free(self):
        """Terminate and free; after fmi2Error only free; after fmi2Fatal leave it alone."""
        if self.fatal or self._c is None:
            return
        if not self.errored:
            try:
                self._slave.terminate()
            except Exception:
                pass
        self._slave.freeInstance()
        self._c = None

    # ---- the hot path ----------------------------------------------------------------------
    def fail(self, function: str, status: int, time: float | None = None):
        """A hot-path call returned `status` (non-zero) at simulation time `time`: raise
        FmuError for discard/error/fatal, return for a warning."""
        if time is not None:
            self.time = time
        self._check(function, status)

    def _raw(self, fn, names, values):
        n = len(names)
        if len(values) != n:
            raise ValueError(f"{self.name}: {n} names but an array of {len(values)} values")
        vr = (fmi2ValueReference * n)(*self.fmu.vrs(names))
        return partial(fn, self._cp, vr, ctypes.c_size_t(n), values)

    def real_reader(self, names, into=None):
        """A function returning the current values of `names` as a list of floats.

        With `into` (a ctypes double array of len(names), e.g. a view into a larger one): the
        raw fmi2GetReal into it, a function of no arguments returning the status."""
        if into is not None:
            return self._raw(self._get_real, names, into)
        buf = (fmi2Real * len(names))()
        get, check = self._raw(self._get_real, names, buf), self._check

        def read():
            st = get()
            if st:
                check("fmi2GetReal", st)
            return buf[:]
        return read

    def real_writer(self, names, source=None):
        """A function setting `names` from a sequence of floats.

        With `source` (a ctypes double array of len(names)): the raw fmi2SetReal of its
        current values, a function of no arguments returning the status."""
        if source is not None:
            return self._raw(self._set_real, names, source)
        buf = (fmi2Real * len(names))()
        setr, check = self._raw(self._set_real, names, buf), self._check

        def write(values):
            buf[:] = values
            st = setr()
            if st:
                check("fmi2SetReal", st)
        return write

    def stepper(self, raw=False):
        """A function doing one step from t (s) with size h (s).

        raw: the fmi2DoStep call itself, taking (c_double(t), c_double(h), c_int(1)) and
        returning the status; the caller keeps `time` (fail(..., time=t))."""
        do, c = self._do_step, self._cp
        if raw:
            return partial(do, c)
        check, me, one, dbl = self._check, self, ctypes.c_int(1), ctypes.c_double

        def step(t, h):
            st = do(c, dbl(t), dbl(h), one)
            if st:
                me.time = t
                check("fmi2DoStep", st)
            me.time = t + h            # so a later get/set error names the right time
        return step

    def reset(self):
        """fmi2Reset: back to the state after instantiation (parameters must be set again)."""
        self._call("reset")
        self.log.clear()
        self.time = None

    def get_state(self):
        return self._slave.getFMUstate()

    def set_state(self, state):
        self._slave.setFMUstate(state)

    def free_state(self, state):
        self._slave.freeFMUstate(state)

    def get_integer(self, names):
        return self._slave.getInteger(self.fmu.vrs(names))
