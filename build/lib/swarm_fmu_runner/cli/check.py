"""`swarm-run --check`: what a scenario makes (links per receiver, strong connectivity and the
satellites cut off from the largest group), without running it."""
from __future__ import annotations


def strongly_connected_components(n: int, links) -> list[list[int]]:
    """The strongly connected components of the directed graph on satellites 0..n-1 with an
    edge sender -> receiver per link (iterative Tarjan), each sorted, largest first."""
    adj = [[] for _ in range(n)]
    for ln in links:
        adj[ln.sender].append(ln.receiver)
    index, low, on, stack, comps, counter = [None] * n, [0] * n, [False] * n, [], [], 0
    for root in range(n):
        if index[root] is not None:
            continue
        work = [(root, 0)]
        while work:
            v, i = work.pop()
            if i == 0:
                index[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on[v] = True
            if i < len(adj[v]):
                work.append((v, i + 1))
                w = adj[v][i]
                if index[w] is None:
                    work.append((w, 0))
                elif on[w]:
                    low[v] = min(low[v], index[w])
                continue
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on[w] = False
                    comp.append(w)
                    if w == v:
                        break
                comps.append(sorted(comp))
            if work:                                  # back in the caller: propagate low
                u = work[-1][0]
                low[u] = min(low[u], low[v])
    return sorted(comps, key=lambda c: (-len(c), c[0]))


def cut_off(scenario) -> list[tuple[str, str]]:
    """(satellite, why) for every satellite outside the largest strongly connected group of the
    links: 'hears no one of the main group' (no path from it to this satellite), 'no one of the
    main group hears it' (no path back), or both. Empty if the graph is strongly connected."""
    n, links = len(scenario.satellites), scenario.network.links
    comps = strongly_connected_components(n, links)
    if len(comps) <= 1:
        return []
    main = set(comps[0])
    fwd, bwd = [[] for _ in range(n)], [[] for _ in range(n)]
    for ln in links:
        fwd[ln.sender].append(ln.receiver)
        bwd[ln.receiver].append(ln.sender)

    def reach(adj):
        seen, todo = set(main), list(main)
        while todo:
            for b in adj[todo.pop()]:
                if b not in seen:
                    seen.add(b)
                    todo.append(b)
        return seen
    hears, heard = reach(fwd), reach(bwd)    # reachable from the main group / reaching it
    out = []
    for k, sat in enumerate(scenario.satellites):
        if k in main:
            continue
        why = [w for w, ok in (("hears no one of the main group", k in hears),
                               ("no one of the main group hears it", k in heard)) if not ok]
        out.append((sat.name, "; ".join(why)))
    return out


def print_check(scenario, out) -> None:
    """`swarm-run --check`: what the scenario is, its links by receiver, who is cut off."""
    sim, sats, links = scenario.simulation, scenario.satellites, scenario.network.links
    print(f"{scenario.name}: valid; {len(sats)} satellites, {len(links)} links, t_end {sim.t_end:g} s,"
          f" h {sim.h:g} s ({sim.n_steps} steps)")
    if scenario.sweep is not None:
        print(f"sweep: {scenario.sweep.total} runs ({scenario.sweep.points} grid points x {scenario.sweep.runs})")
    print("links (receiver <- senders):")
    senders = {k: [] for k in range(len(sats))}
    for ln in links:
        senders[ln.receiver].append(ln.sender_name)
    width = max(len(s.name) for s in sats)
    for k, sat in enumerate(sats):
        print(f"  {sat.name.ljust(width)} <- {', '.join(senders[k]) if senders[k] else '(no one)'}")
    cut = cut_off(scenario)
    if cut:
        comps = strongly_connected_components(len(sats), links)
        main = ", ".join(sats[k].name for k in comps[0][:8]) + (", ..." if len(comps[0]) > 8 else "")
        print(f"not strongly connected: {len(comps)} groups; the main group (the largest) has"
              f" {len(comps[0])} of {len(sats)} satellites ({main}); cut off:")
        for name, why in cut:
            print(f"  {name}: {why}")
    elif len(sats) > 1:
        print("strongly connected: every satellite hears from every other, directly or through others")
    print(f"nothing was run or written (a run would write {out})")
