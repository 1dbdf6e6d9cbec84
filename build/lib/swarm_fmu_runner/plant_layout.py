"""The FMU plant's one values' array: where each connection value lives, so that every get and
set op of the compiled schedule (plant_fmu.FmuPlant) moves a contiguous run of it in one call.
"""
from typing import NamedTuple

_COORD_ORDER = ["coord_K", "coord_S[1]", "coord_S[2]", "coord_S[3]", "coord_Phi"]


class Layout(NamedTuple):
    size: int               #: slots in the values' array
    home: dict              #: (element, output) -> the one slot its value is read into
    phases: list            #: per phase its ops (kind, element, names, slots): slots contiguous
    copies: dict            #: (phase, op index) -> [(dst, src, n)] slot runs copied before that op


_NET = (1, -1)              #: the network's outputs: written into the array as phase B starts


def layout(phases, feeds) -> Layout:
    """The slots of the one values' array, so that every op's values are contiguous: each get
    reads into a run of slots and each set sends one, a single raw call each.

    ``phases``: per phase the ops ("get", element, outputs) / ("set", element, inputs) in
    call order; ``feeds``: (element, input) -> (source element, output), the network's outputs
    as source "network". Every output has one home slot. A set op's inputs are grouped by the
    op providing them (in the order those ops run, each group in its source's read order); a
    get op reads straight into the first set op that takes all of its outputs (the dynamics
    into its controller's state inputs), the network's outputs land in the first set op that
    takes them; a set op that hosts nothing and whose sources' homes already lie in a row
    sends from there (the torque from the controller's outputs); every other value a set op
    needs is copied into its run before the call (fan-out: the reference to the second and
    later controllers). The order of names inside an op may differ from the schedule's, the
    call is the same: which values, in which op, in which order of ops.
    """
    read_by = {}                                  # (element, output) -> (phase, index) of its get
    for p, ops in enumerate(phases):
        for i, (kind, e, names) in enumerate(ops):
            if kind == "get":
                read_by.update(((e, o), (p, i)) for o in names)
    groups = {}                                   # (phase, index) of a set op -> [(source op, inputs)]
    for p, ops in enumerate(phases):
        for i, (kind, e, names) in enumerate(ops):
            if kind != "set":
                continue
            by = {}
            for n in names:
                by.setdefault(read_by.get(feeds[(e, n)], _NET), []).append(n)
            for so, ins in by.items():
                if so == _NET:
                    ins.sort(key=lambda n: (_COORD_ORDER.index(n) if n in _COORD_ORDER else len(_COORD_ORDER), n))
                else:
                    order = phases[so[0]][so[1]][2]
                    ins.sort(key=lambda n: order.index(feeds[(e, n)][1]))
            groups[(p, i)] = sorted(by.items())
    host = {}                                     # get op -> the set op whose run it reads into
    for (p, i), gs in groups.items():             # in call order
        e = phases[p][i][1]
        for so, ins in gs:
            if so == _NET or so in host:
                continue
            g_e, g_outs = phases[so[0]][so[1]][1:3]
            srcs = [feeds[(e, n)] for n in ins]
            if len(srcs) == len(set(srcs)) == len(g_outs) and set(srcs) == {(g_e, o) for o in g_outs}:
                host[so] = (p, i)
    home, size = {}, 0
    for p, ops in enumerate(phases):              # the get ops no set op hosts: a run of their own
        for i, (kind, e, names) in enumerate(ops):
            if kind == "get" and (p, i) not in host:
                home.update(((e, o), size + k) for k, o in enumerate(names))
                size += len(names)
    out = [list(ops) for ops in phases]
    wanted = {}                                   # set op -> [(dst, source)] to copy
    for (p, i), gs in groups.items():
        e, names = phases[p][i][1:3]
        srcs = [feeds[(e, n)] for n in names]
        hosts = any(host.get(so) == (p, i) or (so == _NET and any(feeds[(e, n)] not in home for n in ins))
                    for so, ins in gs)
        if not hosts and all(x in home for x in srcs) and len(set(srcs)) == len(srcs):
            sl = sorted(home[x] for x in srcs)
            if sl == list(range(sl[0], sl[0] + len(sl))):
                out[p][i] = ("set", e, sorted(names, key=lambda n: home[feeds[(e, n)]]), sl)
                continue
        start, order, copy = size, [], []
        for so, ins in gs:
            here = so == _NET or host.get(so) == (p, i)
            for n in ins:
                src = feeds[(e, n)]
                if here and src not in home:
                    home[src] = size
                else:
                    copy.append((size, src))
                order.append(n)
                size += 1
        out[p][i] = ("set", e, order, list(range(start, size)))
        wanted[(p, i)] = copy
    for p, ops in enumerate(phases):
        for i, (kind, e, names) in enumerate(ops):
            if kind == "get":
                out[p][i] = ("get", e, list(names), [home[(e, o)] for o in names])
    copies = {}
    for key, pairs in wanted.items():
        runs = []
        for dst, src in pairs:
            s = home[src]
            if runs and runs[-1][0] + runs[-1][2] == dst and runs[-1][1] + runs[-1][2] == s:
                runs[-1][2] += 1
            else:
                runs.append([dst, s, 1])
        if runs:
            copies[key] = [tuple(r) for r in runs]
    return Layout(size, home, out, copies)
