"""The fast path of the swarm-fmu slaves: calls the native loader answers in C from the slave's
own buffers.

Once a slave is constructed (every variable declared), `_share` fixes the size of
`self.r` (a memoryview pins it: it is never resized or moved) and builds `self._ctl`, a uint32
array: magic, n, mode, stale bits, then per value reference a get flag and a set flag (layout in
fmus/loader/swarm_fmu_loader.c). While pythonfmu instantiates (or resets) the slave, `register`
hands both addresses to the loader in front of pythonfmu (binaries/linux64/<model>.so, already
loaded, through ctypes); only the loader instantiating on this thread takes them. From then on
the loader answers, in C and without entering Python:
- fmi2GetReal in StepComplete when every value reference is a Real whose stale bits are clear;
- fmi2SetReal in StepComplete when every value reference is an input (it stores the values and
  raises the inputs' stale bits, as set_real does);
- fmi2DoStep of a model with `pure_step` (the controller) in StepComplete, with no stale bit
  raised and a finite step > 0 at a finite time (its doStep then does nothing);
which is exactly what the base (swarm_fmu_slave.py) would answer (it logs nothing there). Everything else, a call in
another state, n = 0, an unknown or non-Real value reference, a set on an output or a parameter,
an output with a stale bit raised (the model computes it in `refresh`, then later gets are
served in C), a refused call, goes through pythonfmu to the base, unchanged. Lazy outputs: an
input declared with `raises=bits` raises those stale bits when set (here or in the loader); an
output declared with `needs=bits` is computed by `refresh(vrs, bits)` before it is read; the
model clears the bits when it computes. `_enter` keeps the loader's mode current (only
StepComplete allows the fast path); get/set FMU state capture and restore the stale bits. A
subclass that overrides get_real gets no fast gets, set_real or inputs_set no fast sets (unless
it declares `eager_refresh`: its inputs_set computes at once what refresh would later, from the
same values), do_step or step no fast doSteps.

The native step: a model that declares `native_step` (a kind of fmus/loader/swarm_fmu_native.h)
and lists in `native_offsets()` the value references of the vectors its step uses has its whole
doStep (or, for the controller, its refresh of stale outputs) run in C
(fmus/loader/swarm_fmu_native.c) in StepComplete, on self.r and on `self.x`: the
doubles of its own state that are not Real variables (a fixed-size array.array("d"), kept by the
model; its attributes there are `Native` views, its vectors in self.r `Reals` views, so that the
Python step, get/set FMU state and every other call see what the native step wrote). A subclass
that overrides do_step or one of NATIVE_METHODS gets no native step. Without a loader (built without a C compiler, the
build's own instantiation, a slave made in-process) nothing registers and every call goes
through pythonfmu as before.

This module holds the block's layout and the registration; SwarmSlave._share builds the block.
"""
import os
from array import array

FAST_MAGIC = 0x53574650              # ctl[0]; ctl[1] = n, ctl[2] = mode, ctl[3] = stale bits
FAST_GET, FAST_SET, FAST_STEP, FAST_NATIVE = 1, 2, 4, 8
#: the native steps (fmus/loader/swarm_fmu_native.h): kind -> (value references it takes, size of x)
NATIVE_DYNAMICS, NATIVE_REFERENCE, NATIVE_CONTROLLER = 1, 2, 3
NATIVE_SIZES = {NATIVE_DYNAMICS: (9, 12), NATIVE_REFERENCE: (6, 1), NATIVE_CONTROLLER: (10, 9)}
NATIVE_METHODS = ("step", "refresh", "_evaluate")     # a subclass overriding one gets no native step
DYN_X_JINV, DYN_X_T_NEXT, DYN_X_SWITCHES, DYN_X_SUBSTEPS = 0, 9, 10, 11     # the dynamics' x
REF_X_SUBSTEPS = 0                                                           # the reference's x
CTL_X_LIN, CTL_X_TERM, CTL_X_LIMIT, CTL_X_Q, CTL_X_FF = 0, 1, 2, 3, 6        # the controller's x
FAST_FLAG, FAST_BITS = 0x80000000, 0x7FFFFFFF
MODE, STALE, HDR = 2, 3, 4
REGISTER = "swarm_fmu_loader_register"
_loaders = {}                        # dlopen handle -> ctypes library: loaders that took a registration


def register(slave):
    """Hand the slave's buffers to the loader instantiating it (SwarmSlave._share): True if it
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
        u32 = ctypes.c_uint32
        fn.restype, fn.argtypes = ctypes.c_int, (ctypes.c_void_p, ctypes.c_void_p, u32, u32, ctypes.c_void_p, u32)
        x = slave.x.buffer_info()[0] if len(slave.x) else None
        if fn(slave.r.buffer_info()[0], slave._ctl.buffer_info()[0], len(slave.r), len(slave._ctl), x, len(slave.x)):
            _loaders.setdefault(lib._handle, lib)
            return True
    return False


def declared(cls, flag, *methods):
    """cls has the class attribute `flag` true, from a class whose `methods` it still uses (a
    subclass that overrides one of them does not inherit the promise)."""
    owner = next((c for c in cls.__mro__ if flag in c.__dict__), None)
    return bool(owner is not None and owner.__dict__[flag]
                and all(getattr(cls, m, None) is getattr(owner, m, None) for m in methods))


class Reals:
    """A model's attribute kept in self.r: the `n` Reals from the value reference in attribute
    `vr_attr` (a tuple; assigning one writes them)."""

    def __init__(self, vr_attr, n=3):
        self.vr_attr, self.n = vr_attr, n

    def __get__(self, obj, cls=None):
        if obj is None:
            return self
        vr = getattr(obj, self.vr_attr)
        return tuple(obj.r[vr:vr + self.n])

    def __set__(self, obj, values):
        obj.put(getattr(obj, self.vr_attr), values)


class Native:
    """A model's number kept in self.x[index] (the native step's own state), of type `kind`."""

    def __init__(self, index, kind=float):
        self.index, self.kind = index, kind

    def __get__(self, obj, cls=None):
        return self if obj is None else self.kind(obj.x[self.index])

    def __set__(self, obj, value):
        obj.x[self.index] = value
