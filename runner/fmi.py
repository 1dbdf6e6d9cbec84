"""A thin, fast handle on one FMI 2.0 Co-Simulation instance, on top of fmpy.

fmpy's FMU2Slave does the loading; this adds what a master stepping thousands of times needs:
value references resolved once, pre-built ctypes arrays for the per-step get/set (the raw
library functions, status checked here), the instance's log messages captured, and errors
that say which instance failed, in which call, at what time. An instance that returned
fmi2Fatal is never freed (freeing it double-frees inside pythonfmu).
"""
import ctypes
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                       fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2StepFinishedTYPE, calloc, free, fmi2Real, fmi2ValueReference)

STATUS = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}
FATAL = 4


class FmuError(RuntimeError):
    """An FMI call returned discard/error/fatal. Carries the instance, call, time and its log."""

    def __init__(self, instance: str, function: str, status: int, time: float | None, log: list[str]):
        self.instance, self.function, self.status, self.time, self.log = instance, function, status, time, log
        at = f" at t = {time:.6g} s" if time is not None else ""
        msg = f"FMU instance '{instance}' failed in {function}{at} (status {STATUS.get(status, status)})"
        if log:
            msg += ":\n  " + "\n  ".join(log[-10:])
        super().__init__(msg)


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
        lib = self._slave.dll
        self._get_real, self._set_real, self._do_step = lib.fmi2GetReal, lib.fmi2SetReal, lib.fmi2DoStep
        self._do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        self._do_step.restype = ctypes.c_int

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
    def real_reader(self, names):
        """A function returning the current values of `names` as a list of floats."""
        n = len(names)
        vr = (fmi2ValueReference * n)(*self.fmu.vrs(names))
        buf = (fmi2Real * n)()
        get, c, check = self._get_real, self._c, self._check

        def read():
            st = get(c, vr, n, buf)
            if st:
                check("fmi2GetReal", st)
            return buf[:]
        return read

    def real_writer(self, names):
        """A function setting `names` from a sequence of floats."""
        n = len(names)
        vr = (fmi2ValueReference * n)(*self.fmu.vrs(names))
        buf = (fmi2Real * n)()
        setr, c, check = self._set_real, self._c, self._check

        def write(values):
            buf[:] = values
            st = setr(c, vr, n, buf)
            if st:
                check("fmi2SetReal", st)
        return write

    def stepper(self):
        """A function doing one step from t (s) with size h (s)."""
        do, c, check, me = self._do_step, self._c, self._check, self

        def step(t, h):
            st = do(c, t, h, 1)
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
