"""A host for the built FMUs through the raw FMI 2.0 C API (ctypes), in a fresh process: the
tests of the native loader (test_fmu_fast_path.py, test_native_step.py) run their calls with
`run(dirs, code)` and read the loader's counters (swarm_fmu_loader_stats) through `Inst.stats`."""
import json
import struct
import subprocess
import sys

PRELUDE = r'''
import ctypes, json, math, sys, time
from ctypes import POINTER, c_double, c_int, c_size_t, c_uint, c_ulonglong, c_void_p
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, \
    fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2StepFinishedTYPE, calloc, free

DIRS = json.loads(sys.argv[1])
LOG = []
def _on_log(env, instance, status, category, message):
    LOG.append([status, message.decode("utf-8", "replace")])
CB = fmi2CallbackFunctions()
CB.logger = fmi2CallbackLoggerTYPE(_on_log)
CB.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
CB.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
CB.stepFinished = fmi2StepFinishedTYPE()
KINDS = ("get_fast", "set_fast", "step_fast", "get_fwd", "set_fwd", "step_fwd")

def fn(lib, name, *argtypes):
    f = getattr(lib, name)
    f.argtypes, f.restype = argtypes, c_int
    return f

class Inst:
    def __init__(self, model, name):
        d = DIRS[model]
        md = read_model_description(d)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(callbacks=CB, loggingOn=True)
        self.c, lib = self.fmu.component, self.fmu.dll
        self.lib = lib
        self._get = fn(lib, "fmi2GetReal", c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double))
        self._set = fn(lib, "fmi2SetReal", c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double))
        self._step = fn(lib, "fmi2DoStep", c_void_p, c_double, c_double, c_int)
        self._stats = fn(lib, "swarm_fmu_loader_stats", c_void_p, POINTER(c_ulonglong))

    def refs(self, names):
        return [self.vr[n] if isinstance(n, str) else n for n in names]

    def arrays(self, names, values=None):
        vrs = self.refs(names)
        return (c_uint * len(vrs))(*vrs), (c_double * len(vrs))(*(values or [0.0] * len(vrs))), len(vrs)

    def get(self, names):
        vr, v, n = self.arrays(names)
        return self._get(self.c, vr, n, v), list(v)

    def set(self, names, values):
        vr, v, n = self.arrays(names, values)
        return self._set(self.c, vr, n, v)

    def step(self, t, h):
        return self._step(self.c, t, h, 1)

    def stats(self):
        counts = (c_ulonglong * 6)()
        registered = self._stats(self.c, counts)
        return {"registered": registered, **dict(zip(KINDS, counts))}

    def start(self, params=None):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        if params:
            assert self.set(list(params), list(params.values())) == 0
        self.fmu.exitInitializationMode()
        return self

    def free(self):
        self.fmu.freeInstance()

V3 = lambda name: [f"{name}[{k}]" for k in (1, 2, 3)]
STATE = V3("sigma_BN") + V3("omega_BN_B") + V3("sigma_RN") + V3("omega_RN_R") + V3("omega_dot_RN_R")
COORD = ["coord_K"] + V3("coord_S") + ["coord_Phi"]
out = {}
'''



def run(dirs, code, timeout=120):
    """Run PRELUDE + code in a fresh process; its `out`."""
    script = PRELUDE + code + '\nprint("RESULT " + json.dumps(out), flush=True)\n'
    proc = subprocess.run([sys.executable, "-c", script, json.dumps({k: str(v) for k, v in dirs.items()})],
                          capture_output=True, text=True, timeout=timeout)
    line = next((x for x in proc.stdout.splitlines() if x.startswith("RESULT ")), None)
    assert line, f"the host process died ({proc.returncode}):\n{proc.stderr[-3000:]}"
    assert proc.returncode == 0, f"the host process died at exit ({proc.returncode}): {proc.stderr[-1000:]}"
    return json.loads(line[len("RESULT "):])


def bits(values):
    return [struct.pack("<d", x) for x in values]
