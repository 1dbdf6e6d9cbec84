"""The MCAP log's sink: what the master feeds it at every step (decimated); the run
summary's sink is runner/summary_sink.py."""
from operator import itemgetter

from swarm_fmu.analysis import pair_angles_deg, pair_names
from swarm_fmu.mcaplog import LinkColumns

from .plant import OMEGA, OMEGA_BR, SIGMA, SIGMA_BR, THETA, TORQUE, TORQUE_CMD


class McapSink:
    """Writes one MCAP step every `log_every` steps (and always at the last step)."""

    def __init__(self, recorder, log_every: int, n_steps: int, extras: bool = False):
        self.rec, self.every, self.last = recorder, log_every, n_steps
        self.extras = extras           #: the plant has extra components (plant.extras())
        names = list(recorder.satellites)
        logged = list(recorder.pair_names)
        #: None: every pair (the recorder's default); else (i, j) of the pairs /pairs carries
        self.pairs = None if logged == pair_names(names) else [
            (names.index(a), names.index(b)) for a, b in (_split_pair(p, names) for p in logged)]
        #: the recorder computes /pairs itself from the states' sigma_BN (pair_angles_deg, these pairs)
        self.rec_pairs = getattr(recorder, "measures_pairs", None) is not None
        if self.rec_pairs:
            recorder.measures_pairs(self.pairs)
        self._gathered = None          #: the recorder gathers each step from plant.values()

    def __call__(self, k, t, plant, network, s):
        if k % self.every and k != self.last:
            return
        if self._gathered is None:
            self._gathered = self._gather(plant)
        if self._gathered:             # one copy of the plant's values and of the link tables' rows
            self.rec.write_raw(round(t * 1e9), plant.values(), *network.link_bytes(k))
            return
        links = LinkColumns(*network.link_columns(k))
        xs, flat = plant.x, _STATE_ORDER
        states = [flat((*x, *o, *si)) for x, o, si in zip(xs, plant.out, s)]
        ref = plant.ref
        # McapRecorder and BackgroundRecorder measure the pairs themselves (measures_pairs)
        angles = None if self.rec_pairs else pair_angles_deg([x[SIGMA] for x in xs], self.pairs)
        self.rec.write_step(round(t * 1e9), states, (ref[0:3], ref[3:6]), angles, links,
                            plant.extras() if self.extras else ())

    def _gather(self, plant) -> bool:
        """A recorder that takes a step from a plant's values (McapRecorder.gather and
        write_raw, in process or in the log's own process) and a plant whose values are one
        array (FmuPlant.values, n_values, state_slots): the recorder is told where each step's
        states are, and gathers them there itself; True if so."""
        if not (self.rec_pairs and hasattr(self.rec, "write_raw") and hasattr(plant, "n_values")):
            return False
        self.rec.gather(plant.n_values, [_STATE_ORDER(ix) for ix in plant.state_slots], plant.ref_slots[0:6],
                        plant.extra_slots if self.extras else ())
        return True


def _state_order():
    """A /sat/<name>/state message's 22 floats from a satellite's x (6), out (13) and s (3)
    concatenated: sigma_BN, omega_BN_B, sigma_BR, omega_BR_B, theta_err_deg, torque_cmd_B,
    torque_B, s (McapRecorder.write_step's flat state)."""
    x, o, s = list(range(6)), list(range(6, 19)), list(range(19, 22))
    order = x[SIGMA] + x[OMEGA] + o[SIGMA_BR] + o[OMEGA_BR] + [o[THETA]] + o[TORQUE_CMD] + o[TORQUE] + s
    return itemgetter(*order)


_STATE_ORDER = _state_order()


def _split_pair(pair: str, names) -> tuple[str, str]:
    """"<a>-<b>" into (a, b); satellite names may hold '-', so split where both halves are names."""
    known = set(names)
    for k in range(1, len(pair)):
        if pair[k] == "-" and pair[:k] in known and pair[k + 1:] in known:
            return pair[:k], pair[k + 1:]
    raise ValueError(f"not a pair of these satellites: {pair!r}")
