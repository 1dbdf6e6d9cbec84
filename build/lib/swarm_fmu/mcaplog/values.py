"""A logged step's values: write_step's arguments checked and flattened, in the order of the
step's message template (McapRecorder._register): the states' floats, the reference's, the
pairs', the links' (floats and booleans), each /tf stamp (ints) and quaternion, the extras."""
from itertools import chain

from .links import STATE_FLOATS as _STATE_FLOATS, LinkColumns
from .tf import mrp_to_quat_xyzw

_NS = 1_000_000_000


def step_values(t, states, reference, pairs, links, extras, n_sats: int, n_pairs: int, n_links_want: int,
                sigma_offsets, n_extra: int) -> list:
    """The values of one step for a recorder of ``n_sats`` satellites, ``n_pairs`` pairs,
    ``n_links_want`` links and ``n_extra`` component values (``sigma_offsets``: where each
    sigma_BN, then sigma_RN, starts among the floats). Raises ValueError, writes nothing."""
    columns = type(links) is LinkColumns
    n_links = len(links[0]) if columns else len(links)
    if len(states) != n_sats or len(pairs) != n_pairs or n_links != n_links_want:
        raise ValueError(f"write_step: expected {n_sats} states, {n_pairs} pairs, "
                         f"{n_links_want} links; got {len(states)}, {len(pairs)}, {n_links}")
    f = []
    ext = f.extend
    for st in states:
        if len(st) == _STATE_FLOATS:       # flat, in the message's order
            ext(st)
            continue
        sig, om, sbr, obr, th, tc, tq, s = st
        if not (len(sig) == len(om) == len(sbr) == len(obr) == len(tc) == len(tq) == len(s) == 3):
            raise ValueError("write_step: every state vector must have 3 components")
        ext(sig)
        ext(om)
        ext(sbr)
        ext(obr)
        f.append(th)
        ext(tc)
        ext(tq)
        ext(s)
    s_rn, w_rn = reference
    if len(s_rn) != 3 or len(w_rn) != 3:
        raise ValueError("write_step: reference vectors must have 3 components")
    ext(s_rn)
    ext(w_rn)
    ext(pairs)
    f = list(map(float, f))  # ints, numpy scalars -> float: exact
    ext = f.extend

    if columns:
        d, w, active, clamped, lost, held = cols = [c.tolist() if hasattr(c, "tolist") else list(c)
                                                    for c in links]
        if not len(w) == len(active) == len(clamped) == len(lost) == len(held) == n_links:
            raise ValueError("write_step: link columns of different lengths")
        ext(chain.from_iterable(zip(map(float, d), map(float, w), map(bool, active), map(bool, clamped),
                                    map(bool, lost), map(bool, held))))
    else:
        for link in links:
            d, w, active, clamped, *faults = link
            lost, held = faults if faults else (False, False)
            ext((float(d), float(w), True if active else False, True if clamped else False,
                 True if lost else False, True if held else False))

    sec, nsec = divmod(t, _NS)
    for b in sigma_offsets:  # sigma_BN of each satellite in f, then sigma_RN
        ext((sec, nsec))
        ext(mrp_to_quat_xyzw(f[b], f[b + 1], f[b + 2]))

    n = len(f)
    ext(map(float, extras))
    if len(f) - n != n_extra:
        raise ValueError(f"write_step: expected {n_extra} component values, got {len(f) - n}")
    return f
