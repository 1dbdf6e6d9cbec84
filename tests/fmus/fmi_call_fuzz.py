"""A call-order fuzzer for the built swarm-fmu FMUs, through the raw FMI 2.0 C API (ctypes).

    python fmi_call_fuzz.py DIRS.json SEED FIRST COUNT [--ops N] [--jobs J] [--show]
    python fmi_call_fuzz.py DIRS.json --replay CASE.json

DIRS.json: {"Model": [unpacked FMU folder, ...], ...} (two folders of one model are two copies of
its binaries, as hosts that unpack each instance do). Case k (SEED, k) is a random, reproducible
sequence of fmi2 calls on several instances of several FMUs: Instantiate (odd names, NULL
location, no logger), Setup/Enter/Exit/Terminate/Reset in any order, Get/Set of every type with
random value-reference arrays (valid, unknown, huge, repeated, n = 0, NULL arrays), DoStep with
odd times and sizes, FMU states (get, set across instances and FMUs, free, serialize with odd
buffer sizes, deserialize of random or mutated bytes), the status inquiries, FreeInstance. Only
what FMI forbids is left out: arrays shorter than n, a component after fmi2FreeInstance, a freed
state (or one of a freed instance), freeing a state twice.

Each case runs in a child process of its own (fork): a crash, an abort or a hang is seen by its
exit status. A case also fails (exit 3) if a call returns something that is not an fmi2Status,
a NULL array with n > 0 is not refused with fmi2Error, or a call returns fmi2Fatal (pythonfmu
then drops the Python instance). Prints one line per failed case and a summary; exit status 0
when no case failed.
"""
import ctypes
import json
import math
import os
import random
import struct
import sys
from ctypes import POINTER, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p, byref

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
HUGE = (2 ** 31 - 1, 2 ** 31, 2 ** 32 - 1, 1 << 20)
REALS = (0.0, -0.0, 1.0, -1.0, 0.01, 1e-300, 5e-324, 1e300, -1e300, math.nan, math.inf, -math.inf, 0.5, 3.0,
         -7.25, 2.0 ** 52)
TIMES = (0.0, 0.01, 1.0, -1.0, 1e-300, 5e-324, 1e300, math.nan, math.inf, -math.inf, 0.1, 1e9)
STRINGS = (b"", b"fsm", b"lsm", b"tsm", b"x" * 5000, "\u00e9\u4e2d".encode(), b"\xff\xfe", b"\xed\xa0\x80",
           b"\xc0\x80", b"%s%n%d", b"\xf4\x90\x80\x80", b"a\xe9b", None)
NAMES = (b"a", b"", b"x" * 3000, b"%s%s%n", "\u00e9".encode(), b"\xff\xfe", None)


# ---- the case: a list of operations, from (seed, k) alone --------------------------------------
def vr_array(rng, model, kind):
    """A value-reference array for a get/set of `kind` on `model` (len >= n: always fair)."""
    info = model
    mine = info["by_type"].get(kind, []) or [0]
    every = list(range(info["n"]))
    pick = rng.random()
    if pick < 0.02:
        n = 0
    elif pick < 0.5:
        n = rng.randint(1, 6)
    elif pick < 0.9:
        n = rng.randint(1, 40)
    else:
        n = rng.randint(100, 3000)
    out = []
    for _ in range(n):
        p = rng.random()
        if p < 0.75:
            out.append(rng.choice(mine))
        elif p < 0.9:
            out.append(rng.choice(every))
        elif p < 0.96:
            out.append(info["n"] + rng.randint(0, 20))
        else:
            out.append(rng.choice(HUGE))
    if out and rng.random() < 0.1:
        out = [out[0]] * len(out)          # duplicates
    return out


def values(rng, kind, n):
    if kind == "Real":
        return [rng.choice(REALS) if rng.random() < 0.5 else rng.uniform(-2, 2) for _ in range(n)]
    if kind == "Integer":
        return [rng.choice((0, 1, 2, 3, -1, 10000, 10001, 2 ** 31 - 1, -2 ** 31)) for _ in range(n)]
    if kind == "Boolean":
        return [rng.choice((0, 1, 1, 0, 2, -1)) for _ in range(n)]
    return [rng.randrange(len(STRINGS)) for _ in range(n)]     # indices: a case is JSON


def make_case(seed, k, models, n_ops):
    rng = random.Random(f"{seed}:{k}")
    names = sorted(models)
    focus = rng.sample(names, rng.randint(1, len(names)))
    ops = []
    for _ in range(n_ops):
        slot, sslot = rng.randrange(4), rng.randrange(6)
        p = rng.random()
        if p < 0.08 or not ops:
            model = rng.choice(focus)
            copy = rng.randrange(len(models[model]["dirs"]))
            var = rng.choice(("plain",) * 8 + ("name", "noloc", "nologger", "nocallbacks", "log", "guid", "me"))
            ops.append(["inst", slot, model, copy, var, rng.randrange(len(NAMES))])
        elif p < 0.13:
            ops.append(["setup", slot, rng.randrange(2), rng.choice(TIMES), rng.choice(TIMES), rng.randrange(2),
                        rng.choice(TIMES)])
        elif p < 0.2:
            ops.append([rng.choice(("enter", "exit", "exit", "terminate", "reset", "cancel")), slot])
        elif p < 0.45:
            kind = rng.choice(("Real",) * 4 + ("Integer", "Boolean", "String"))
            model = models[rng.choice(focus)]
            vrs = vr_array(rng, model, kind)
            null = rng.choice((None,) * 14 + ("vr", "v"))
            ops.append(["get", slot, kind, vrs, null])
        elif p < 0.65:
            kind = rng.choice(("Real",) * 4 + ("Integer", "Boolean", "String"))
            model = models[rng.choice(focus)]
            vrs = vr_array(rng, model, kind)
            null = rng.choice((None,) * 14 + ("vr", "v"))
            ops.append(["set", slot, kind, vrs, values(rng, kind, len(vrs)), null])
        elif p < 0.78:
            for _ in range(rng.randint(1, 5)):
                ops.append(["step", slot, rng.choice(TIMES), rng.choice(TIMES) if rng.random() < 0.3 else 0.01,
                            rng.randrange(2)])
        elif p < 0.83:
            ops.append(["getstate", slot, sslot, rng.random() < 0.2])
        elif p < 0.88:
            ops.append(["setstate", slot, sslot if rng.random() < 0.95 else None])
        elif p < 0.9:
            ops.append(["freestate", slot, sslot if rng.random() < 0.95 else None])
        elif p < 0.94:
            ops.append(["serialize", slot, sslot, rng.choice(("exact", "exact", "bigger", "smaller", "zero", "sizeonly",
                                                              "null"))])
        elif p < 0.97:
            how = rng.choice(("random", "valid", "mutated", "truncated", "empty", "json", "null"))
            ops.append(["deserialize", slot, sslot, how, rng.randrange(2 ** 30)])
        elif p < 0.98:
            ops.append(["debug", slot, rng.randrange(2), rng.choice((0, 1, 2, 3)), rng.random() < 0.2])
        elif p < 0.99:
            ops.append(["status", slot, rng.choice(("", "Real", "Integer", "Boolean", "String")),
                        rng.choice((0, 1, 2, 3, 7, -1)), rng.random() < 0.3])
        else:
            ops.append(["free", slot])
    if rng.random() < 0.5:
        ops.append(["freeall"])
    return ops


def how_seeded(how):
    return how != "raw"                  # ["deserialize", slot, sslot, "raw", bytes as latin-1]: those bytes


# ---- running one case (in the child) ------------------------------------------------------------
LOGGER = ctypes.CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
ALLOC = ctypes.CFUNCTYPE(c_void_p, c_size_t, c_size_t)
FREE = ctypes.CFUNCTYPE(None, c_void_p)
STEPFIN = ctypes.CFUNCTYPE(None, c_void_p, c_int)


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", ALLOC), ("freeMemory", FREE),
                ("stepFinished", STEPFIN), ("componentEnvironment", c_void_p)]


_libc = ctypes.CDLL(None)
_libc.calloc.restype, _libc.calloc.argtypes = c_void_p, (c_size_t, c_size_t)
_libc.free.argtypes = (c_void_p,)
LOGGED = [0]
_log = LOGGER(lambda env, name, status, cat, msg: LOGGED.__setitem__(0, LOGGED[0] + 1))
_alloc = ALLOC(lambda n, s: _libc.calloc(n, s))
_free = FREE(lambda p: _libc.free(p))
CB = Callbacks(_log, _alloc, _free, STEPFIN(), None)
CB_NOLOG = Callbacks(LOGGER(), _alloc, _free, STEPFIN(), None)
CTYPES = {"Real": c_double, "Integer": c_int, "Boolean": c_int, "String": c_char_p}


class Failed(Exception):
    pass


def bind(lib):
    f = {}
    P = c_void_p
    sig = {
        "Instantiate": (c_void_p, (c_char_p, c_int, c_char_p, c_char_p, c_void_p, c_int, c_int)),
        "FreeInstance": (None, (P,)),
        "SetupExperiment": (c_int, (P, c_int, c_double, c_double, c_int, c_double)),
        "EnterInitializationMode": (c_int, (P,)), "ExitInitializationMode": (c_int, (P,)),
        "Terminate": (c_int, (P,)), "Reset": (c_int, (P,)), "CancelStep": (c_int, (P,)),
        "DoStep": (c_int, (P, c_double, c_double, c_int)),
        "GetFMUstate": (c_int, (P, c_void_p)), "SetFMUstate": (c_int, (P, c_void_p)),
        "FreeFMUstate": (c_int, (P, c_void_p)),
        "SerializedFMUstateSize": (c_int, (P, c_void_p, c_void_p)),
        "SerializeFMUstate": (c_int, (P, c_void_p, c_void_p, c_size_t)),
        "DeSerializeFMUstate": (c_int, (P, c_void_p, c_size_t, c_void_p)),
        "SetDebugLogging": (c_int, (P, c_int, c_size_t, c_void_p)),
        "GetStatus": (c_int, (P, c_int, c_void_p)), "GetRealStatus": (c_int, (P, c_int, c_void_p)),
        "GetIntegerStatus": (c_int, (P, c_int, c_void_p)), "GetBooleanStatus": (c_int, (P, c_int, c_void_p)),
        "GetStringStatus": (c_int, (P, c_int, c_void_p)),
    }
    for kind in CTYPES:
        sig[f"Get{kind}"] = (c_int, (P, c_void_p, c_size_t, c_void_p))
        sig[f"Set{kind}"] = (c_int, (P, c_void_p, c_size_t, c_void_p))
    for name, (res, args) in sig.items():
        fn = getattr(lib, "fmi2" + name)
        fn.restype, fn.argtypes = res, args
        f[name] = fn
    return f


def run_case(ops, models, show=False):
    libs = {}                       # (model, copy) -> bound functions
    insts = {}                      # slot -> [funcs, component, model]
    states = {}                     # sslot -> [owner slot, c_void_p state, owner component]
    keep = []
    serial = {}                     # last serialized bytes (for "valid"/"mutated")

    last = [None]

    def check(name, st, null=False):
        last[0] = st
        if show:
            print(f"  -> {st}", flush=True)
        if not isinstance(st, int) or not 0 <= st <= 4:
            raise Failed(f"{name} returned {st!r}, not an fmi2Status")
        if null and st != ERROR:
            raise Failed(f"{name} with a NULL array and n > 0 returned {st}, not fmi2Error")
        if st == FATAL:
            raise Failed(f"{name} returned fmi2Fatal")
        return st

    def drop(slot):
        for s in [s for s, v in states.items() if v[0] == slot]:
            del states[s]
        insts.pop(slot, None)

    for i, op in enumerate(ops):
        kind, slot = op[0], op[1] if len(op) > 1 else None
        if show:
            print(i, json.dumps(op)[:300], flush=True)
        if kind == "expect":                # (regression cases) the previous call's status
            if last[0] != op[1]:
                raise Failed(f"op {i - 1} {json.dumps(ops[i - 1])[:200]} returned {last[0]}, expected {op[1]}")
            continue
        if kind == "inst":
            _, slot, model, copy, var, name_i = op
            if slot in insts:
                continue
            d = models[model]["dirs"][copy % len(models[model]["dirs"])]
            key = (model, d)
            if key not in libs:
                libs[key] = bind(ctypes.CDLL(os.path.join(d, "binaries", "linux64", f"{model}.so")))
            f = libs[key]
            name = f"{model}{slot}".encode() if var != "name" else NAMES[name_i or 0]
            loc = ("file://" + d + "/resources").encode() if var != "noloc" else None
            cb = None if var == "nocallbacks" else byref(CB_NOLOG if var == "nologger" else CB)
            guid = models[model]["guid"].encode() if var != "guid" else b"{nope}"
            c = f["Instantiate"](name, 0 if var == "me" else 1, guid, loc, cb, 0, 1 if var == "log" else 0)
            if show:
                print(f"  -> {c}", flush=True)
            last[0] = "instance" if c else None
            if c:
                insts[slot] = [f, c, model]
            continue
        if kind == "freeall":
            for s in list(insts):
                f, c, _ = insts[s]
                f["FreeInstance"](c)
                drop(s)
            continue
        if slot not in insts:
            continue
        f, c, model = insts[slot]
        if kind == "free":
            f["FreeInstance"](c)
            drop(slot)
        elif kind == "setup":
            check(kind, f["SetupExperiment"](c, *op[2:]))
        elif kind in ("enter", "exit", "terminate", "reset", "cancel"):
            fn = {"enter": "EnterInitializationMode", "exit": "ExitInitializationMode", "terminate": "Terminate",
                  "reset": "Reset", "cancel": "CancelStep"}[kind]
            check(kind, f[fn](c))
        elif kind in ("get", "set"):
            t, vrs = op[2], op[3]
            null = op[-1]
            n = len(vrs)
            vr_arr = (c_uint * max(n, 1))(*vrs)
            T = CTYPES[t]
            if kind == "get":
                v_arr = (T * max(n, 1))()
            else:
                vals = [STRINGS[x] for x in op[4]] if t == "String" else op[4]
                v_arr = (T * max(n, 1))(*vals)
            st = f[f"{kind.capitalize()}{t}"](c, None if null == "vr" else vr_arr, n, None if null == "v" else v_arr)
            check(f"{kind}{t}", st, null=bool(null) and n > 0)
        elif kind == "step":
            check(kind, f["DoStep"](c, op[2], op[3], op[4]))
        elif kind == "getstate":
            s = c_void_p(states[op[2]][1].value if op[3] and op[2] in states and states[op[2]][0] == slot else None)
            st = check(kind, f["GetFMUstate"](c, byref(s)))
            if st == OK and s.value:
                states[op[2]] = [slot, s, c]
        elif kind == "setstate":
            s = states[op[2]][1] if op[2] in states else c_void_p() if op[2] is None else None
            if s is None:
                continue
            check(kind, f["SetFMUstate"](c, s))
        elif kind == "freestate":
            if op[2] is None:
                check(kind, f["FreeFMUstate"](c, byref(c_void_p())))
            elif op[2] in states and states[op[2]][0] == slot:
                s = states.pop(op[2])[1]
                check(kind, f["FreeFMUstate"](c, byref(s)))
        elif kind == "serialize":
            how = op[3]
            if how == "null":
                size = c_size_t(0)
                check(kind, f["SerializedFMUstateSize"](c, None, byref(size)))
                continue
            if op[2] not in states:
                continue
            s = states[op[2]][1]
            size = c_size_t(0)
            st = check(kind, f["SerializedFMUstateSize"](c, s, byref(size)))
            if st != OK or how == "sizeonly":
                continue
            n = {"exact": size.value, "bigger": size.value + 100, "smaller": max(size.value // 2, 0),
                 "zero": 0}[how]
            buf = ctypes.create_string_buffer(max(n, 1))
            st = check(kind, f["SerializeFMUstate"](c, s, buf, n))
            if st == OK and how == "exact":
                serial[model] = buf.raw[:n]
        elif kind == "deserialize":
            how, r = op[3], random.Random(op[4] if how_seeded(op[3]) else 0)
            base = serial.get(model) or next(iter(serial.values()), b'{"r": []}')
            data = {"random": bytes(r.randrange(256) for _ in range(r.randrange(0, 300))),
                    "valid": base, "truncated": base[:r.randrange(len(base) + 1)],
                    "empty": b"",
                    "json": r.choice((b"[]", b"null", b"1e400", b'"x"', b'{"r": 5}', b'{"r": [1, 2]}',
                                      b'{"r": null, "stale": -1}', b"[" * 100000, b'{"r": [], "fmi_state": 5}')),
                    "null": None, "raw": str(op[4]).encode("latin-1")}.get(how)
            if how == "mutated":
                b = bytearray(base)
                for _ in range(r.randint(1, 5)):
                    if b:
                        b[r.randrange(len(b))] = r.randrange(256)
                data = bytes(b)
            s = c_void_p()
            if data is None:
                check(kind, f["DeSerializeFMUstate"](c, None, 10, byref(s)), null=True)
                continue
            buf = ctypes.create_string_buffer(data, max(len(data), 1))
            st = check(kind, f["DeSerializeFMUstate"](c, buf, len(data), byref(s)))
            if st == OK and s.value:
                states[op[2]] = [slot, s, c]
            if st != OK and s.value:
                raise Failed(f"a refused fmi2DeSerializeFMUstate returned a state ({s.value:#x})")
        elif kind == "debug":
            _, _, on, n, null = op
            cats = (c_char_p * max(n, 1))(*([b"logStatusError", b"logAll", None][:n]))
            st = f["SetDebugLogging"](c, on, n, None if null else cats)
            check(kind, st)
        elif kind == "status":
            _, _, t, k, null = op
            out = {"": c_int, "Real": c_double, "Integer": c_int, "Boolean": c_int, "String": c_char_p}[t]()
            check(kind, f[f"Get{t}Status"](c, k, None if null else byref(out)))
        keep.append(op)
    return 0


# ---- the parent: fork one child per case ---------------------------------------------------------
def load_models(dirs):
    from fmpy import read_model_description
    models = {}
    for model, folders in dirs.items():
        md = read_model_description(folders[0])
        by_type = {}
        for v in md.modelVariables:
            by_type.setdefault(v.type, []).append(v.valueReference)
        models[model] = {"dirs": folders, "guid": md.guid, "n": len(md.modelVariables), "by_type": by_type}
    return models


def run_forked(ops, models, timeout=60.0, show=False):
    """(exit status, stderr tail) of one case in a forked child; negative: killed by that signal."""
    import select
    import signal
    import time
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:                    # the child: a fresh host process for this case
        os.close(r)
        os.dup2(w, 2)
        if not show:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)
        try:
            code = run_case(ops, models, show=show)
        except Failed as e:
            os.write(2, f"FAILED: {e}\n".encode())
            code = 3
        except BaseException as e:
            os.write(2, f"driver error: {e!r}\n".encode())
            code = 4
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code) if code else sys.exit(0)       # exit normally: the FMUs' exit handlers run too
    os.close(w)
    err, deadline = b"", time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            os.close(r)
            return "timeout", err.decode("utf-8", "replace")[-2000:]
        ready, _, _ = select.select([r], [], [], min(left, 1.0))
        if ready:
            chunk = os.read(r, 65536)
            if chunk:
                err += chunk
                continue
        done, status = os.waitpid(pid, os.WNOHANG)
        if done and not ready:
            break
        if done:
            err += os.read(r, 1 << 20) if select.select([r], [], [], 0)[0] else b""
            break
    os.close(r)
    code = os.waitstatus_to_exitcode(status)
    return code, err.decode("utf-8", "replace")[-2000:]


def main(argv):
    import argparse
    ap = argparse.ArgumentParser()
    ap.add_argument("dirs")
    ap.add_argument("seed", nargs="?", type=int, default=0)
    ap.add_argument("first", nargs="?", type=int, default=0)
    ap.add_argument("count", nargs="?", type=int, default=10)
    ap.add_argument("--ops", type=int, default=60)
    ap.add_argument("--replay")
    ap.add_argument("--show", action="store_true")
    ap.add_argument("--timeout", type=float, default=60.0)
    a = ap.parse_args(argv)
    with open(a.dirs) as fh:
        models = load_models(json.load(fh))
    # what the slaves import, imported once here (the children inherit it: faster cases)
    for mod in ("pythonfmu", "swarm_fmu.core.control", "swarm_fmu.core.rigid_body", "swarm_fmu.core.wheels",
                "swarm_fmu.core.reference"):
        try:
            __import__(mod)
        except Exception:
            pass
    if a.replay:
        with open(a.replay) as fh:
            ops = json.load(fh)
        code, err = run_forked(ops, models, a.timeout, show=a.show)
        print(f"replay: exit {code}\n{err}")
        return 0 if code == 0 else 1
    failed = 0
    for k in range(a.first, a.first + a.count):
        ops = make_case(a.seed, k, models, a.ops)
        code, err = run_forked(ops, models, a.timeout)
        if code != 0:
            failed += 1
            last = err.strip().splitlines()[-3:]
            print(f"CASE {a.seed} {k}: exit {code}: {' | '.join(last)}", flush=True)
    print(f"SUMMARY seed {a.seed} cases {a.first}..{a.first + a.count - 1}: {failed} failed", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
