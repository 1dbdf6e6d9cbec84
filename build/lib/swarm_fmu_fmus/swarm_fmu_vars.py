"""The variables of the swarm-fmu slaves: declared one call per scalar or vector
(`name[1]..name[n]`), each Real with its unit and its place in the flat array `self.r`, each
input's stale bits and each output's dependencies and needs noted for the fast path and the XML;
and how a refusal names them ("value reference 7: no such variable", "a String, not a Real")."""
import math
from array import array

from pythonfmu import Fmi2Variability, Fmi2Initial, Real, Integer, Boolean, String

from .swarm_fmu_fsm import INPUT, OUTPUT, PARAM
from .swarm_fmu_xml import UNITS


def _unsigned(vr):
    """pythonfmu passes an fmi2ValueReference >= 2^31 as a negative int."""
    return vr + 2 ** 32 if isinstance(vr, int) and vr < 0 else vr


class VariablesMixin:
    """SwarmSlave's `param`, `input`, `output`, the other types' parameters and outputs, `vec`
    and `put`, and the names of value references in messages (`_name`, `_names`, `_unknown`).
    The bookkeeping dicts and sets they fill are made in SwarmSlave.__init__."""

    def _real(self, name, start, causality, description, unit, variability=None, initial=None):
        if unit not in UNITS:
            raise ValueError(f"{name}: unit {unit!r} is not one of {', '.join(UNITS)}")
        vr = len(self.vars)
        self.r.append(float(start))
        r = self.r                   # the same array for the slave's life (never resized once shared)
        setter = None if causality == OUTPUT else (lambda v, vr=vr: r.__setitem__(vr, v))
        self.register_variable(Real(name, causality=causality, description=description,
                                    variability=variability, initial=initial,
                                    getter=lambda vr=vr: r[vr], setter=setter))
        self._units[vr] = unit
        self._reals.add(vr)
        (self._inputs if causality == INPUT else self._params if causality == PARAM else set()).add(vr)
        return vr

    def _many(self, name, starts, causality, description, unit, **kw):
        if len(starts) == 1:
            return self._real(name, starts[0], causality, description, unit, **kw)
        first = None
        for k, x in enumerate(starts):
            vr = self._real(f"{name}[{k + 1}]", x, causality, f"{description} (component {k + 1})", unit, **kw)
            first = vr if first is None else first
        return first

    def param(self, name, starts, description, unit, allow_inf=False):
        """Fixed Real parameter(s), finite (or +inf if allow_inf); returns the first value reference."""
        first = self._many(name, starts, PARAM, description, unit, variability=Fmi2Variability.fixed)
        if allow_inf:
            self._allow_inf.update(range(first, first + len(starts)))
        return first

    def input(self, name, starts, description, unit, raises=0):
        """Real input(s); a set raises the stale bits `raises` (outputs to compute again)."""
        first = self._many(name, starts, INPUT, description, unit, variability=Fmi2Variability.continuous)
        for vr in range(first, first + len(starts)):
            self._raises[vr] = raises
        return first

    def output(self, name, starts, description, unit, depends_on=(), needs=0):
        """Real output(s); a get first has `refresh` clear the stale bits `needs`."""
        first = self._many(name, starts, OUTPUT, description, unit,
                           variability=Fmi2Variability.continuous, initial=Fmi2Initial.exact)
        for vr in range(first, first + len(starts)):
            self._deps[vr] = list(depends_on)
            self._needs[vr] = needs
        return first

    def int_param(self, name, start, description, lo, hi):
        """Fixed Integer parameter in [lo, hi] (min/max in the XML)."""
        self.r.append(math.nan)
        setattr(self, name, int(start))
        self.register_variable(Integer(name, causality=PARAM, variability=Fmi2Variability.fixed,
                                       description=description))
        self._bounds[len(self.vars) - 1] = (lo, hi)

    def str_param(self, name, start, description):
        self.r.append(math.nan)
        setattr(self, name, str(start))
        self.register_variable(String(name, causality=PARAM, variability=Fmi2Variability.fixed,
                                      description=description))

    def bool_param(self, name, start, description):
        self.r.append(math.nan)
        setattr(self, name, bool(start))
        self.register_variable(Boolean(name, causality=PARAM, variability=Fmi2Variability.fixed,
                                       description=description))

    def int_output(self, name, description):
        self.r.append(math.nan)
        setattr(self, name, 0)
        self.register_variable(Integer(name, causality=OUTPUT, variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.exact, description=description))
        self._deps[len(self.vars) - 1] = []

    def vec(self, vr, n=3):
        return tuple(self.r[vr:vr + n])

    def put(self, vr, values):
        self.r[vr:vr + len(values)] = array("d", values)

    def _name(self, vr):
        var = self.vars.get(vr) if isinstance(vr, int) else None
        return var.name if var is not None else f"value reference {_unsigned(vr)}"

    def _names(self, vrs):
        names = [self._name(vr) for vr in vrs[:3]]
        return ", ".join(names) + (f" and {len(vrs) - 3} more" if len(vrs) > 3 else "")

    def _unknown(self, vr, kind):
        var = self.vars.get(vr) if isinstance(vr, int) else None
        if var is None:
            return f"value reference {_unsigned(vr)}: no such variable (this FMU has 0..{len(self.vars) - 1})"
        a = lambda word: f"{'an' if word[0] in 'AEIOU' else 'a'} {word}"
        return f"{var.name} (value reference {vr}) is {a(type(var).__name__)}, not {a(kind)}"
