"""The checks of a Network's arguments: every problem at once, as messages (Network raises them
together as one ValueError, "Network: ...; ...")."""
from __future__ import annotations

import numpy as np


def table_problems(arrays, n_links: int) -> list[str]:
    """Problems of whole-grid tables (delay, k_i, k_j, k_s): each of shape (n_steps + 1, L),
    finite, all four alike."""
    problems = []
    for name, a in zip(("delay", "k_i", "k_j", "k_s"), arrays):
        if a.ndim != 2 or a.shape[1] != n_links or a.shape[0] < 1:
            problems.append(f"{name} must have shape (n_steps + 1, {n_links}), got {a.shape}")
        elif not np.all(np.isfinite(a)):
            problems.append(f"{name} has non-finite values")
    if not problems and len({a.shape for a in arrays}) != 1:
        problems.append(f"delay, k_i, k_j, k_s differ in shape: {[a.shape for a in arrays]}")
    return problems


def argument_problems(n_sats, snd, rcv, h, n_steps, block, backend, tables=()) -> list[str]:
    """Problems of the swarm (n_sats satellites, int arrays snd, rcv of the links' ends), then those
    of the tables (table_problems, given), then of the grid, the block and the backend."""
    L, n, head, problems = snd.size, int(n_sats), [], list(tables)
    if n < 1:
        head.append(f"n_sats must be >= 1, got {n_sats}")
    if not h > 0:
        head.append(f"h must be > 0 s, got {h}")
    if rcv.size != L:
        head.append(f"senders has {L} links, receivers {rcv.size}")
    elif L:
        if min(snd.min(), rcv.min()) < 0 or max(snd.max(), rcv.max()) >= n:
            head.append(f"satellite indices must be in 0..{n - 1}")
        if np.any(snd == rcv):
            head.append("self-links j->j are not allowed (the sum is over j != i)")
        if len(set(zip(snd.tolist(), rcv.tolist()))) != L:
            head.append("duplicate links")
    if not (isinstance(n_steps, (int, np.integer)) and n_steps >= 0):
        problems.append(f"n_steps must be an integer >= 0, got {n_steps!r}")
    if not (isinstance(block, (int, np.integer)) and block >= 1):
        problems.append(f"block must be an integer >= 1, got {block!r}")
    if backend not in ("auto", "python", "numpy"):
        problems.append(f"backend must be 'auto', 'python' or 'numpy', got {backend!r}")
    return head + problems
