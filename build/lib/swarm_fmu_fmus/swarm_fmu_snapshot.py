"""get/set FMU state for the swarm-fmu slaves: the whole internal state (pythonfmu's default
restores only settable variables), JSON-serialisable, the state machine's state and the fast
path's stale bits included, every state a host hands in checked before it is used.

pythonfmu 0.7.0 turns any exception of these into fmi2Fatal after releasing the Python
instance, and passes whatever object the host hands it (a state of another instance, of
another FMU, one deserialized from any bytes): each is checked, none raises. A state that
is not one of this FMU is refused (fmi2Error) and changes nothing; bytes that are no state
deserialize to None, which the loader refuses (fmi2Error) and frees.
"""
import json
import math
import traceback
from array import array

from .swarm_fmu_fast import FAST_BITS, STALE
from .swarm_fmu_fsm import STATES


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


class FmuStateMixin:
    """SwarmSlave's get/set FMU state (pythonfmu calls these by name; SwarmSlave._share puts the
    guarded versions in place). Captures self.r, the stale bits, the state machine's state and
    the attributes a model lists in `state_attrs`."""

    state_attrs: tuple = ()          # internal attributes captured by get/set FMU state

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
