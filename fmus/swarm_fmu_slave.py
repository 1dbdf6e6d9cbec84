"""Shared base of the swarm-fmu FMU slaves (bundled into every .fmu next to its script).

What it adds to pythonfmu's Fmi2Slave:
- every Real lives in one flat list `self.r`, indexed by value reference, with fast
  `get_real`/`set_real` overrides (no per-variable lambda calls on the hot path);
- vector variables `name[1]..name[n]` registered in one call;
- exceptions never escape an FMI call: they are logged through the FMI logger and the step
  returns fmi2Discard (an exception inside pythonfmu is fmi2Fatal, and freeing a Fatal
  instance double-frees);
- parameters are validated in exitInitializationMode; a bad parameter is logged with its
  name and every later doStep is refused (fmi2Discard), so the instance stays safe to free;
- get/set FMU state capture the whole internal state (pythonfmu's default restores only
  settable variables), JSON-serialisable;
- ModelStructure declares each output's direct dependencies on inputs.
"""
import traceback

from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Fmi2Initial, Real, Integer, String
from pythonfmu.enums import Fmi2Status

PARAM, INPUT, OUTPUT = Fmi2Causality.parameter, Fmi2Causality.input, Fmi2Causality.output


class SwarmSlave(Fmi2Slave):
    """Base class: subclasses declare variables with `param`/`input`/`output` and implement
    `validate()` -> list of problems, `initialize()`, `step(t, h)` and `state_attrs`."""

    author = "swarm-fmu"
    license = "MIT"
    state_attrs: tuple = ()          # internal attributes captured by get/set FMU state

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.r = []                  # Real values by value reference (None for other types)
        self.invalid = None          # str: why the parameters were refused
        self.initialized = False     # exitInitializationMode done
        self._deps = {}              # output vr -> list of input vrs it depends on (None = all)

    # ---- declaring variables -------------------------------------------------------------
    def _real(self, name, start, causality, description, variability=None, initial=None):
        vr = len(self.vars)
        self.r.append(float(start))
        r = self.r
        setter = None if causality == OUTPUT else (lambda v, vr=vr: r.__setitem__(vr, v))
        self.register_variable(Real(name, causality=causality, description=description,
                                    variability=variability, initial=initial,
                                    getter=lambda vr=vr: r[vr], setter=setter))
        return vr

    def _many(self, name, starts, causality, description, **kw):
        if len(starts) == 1:
            return self._real(name, starts[0], causality, description, **kw)
        first = None
        for k, x in enumerate(starts):
            vr = self._real(f"{name}[{k + 1}]", x, causality, f"{description} (component {k + 1})", **kw)
            first = vr if first is None else first
        return first

    def param(self, name, starts, description):
        """Fixed Real parameter(s); returns the first value reference."""
        return self._many(name, starts, PARAM, description, variability=Fmi2Variability.fixed)

    def input(self, name, starts, description):
        return self._many(name, starts, INPUT, description, variability=Fmi2Variability.continuous)

    def output(self, name, starts, description, depends_on=()):
        first = self._many(name, starts, OUTPUT, description,
                           variability=Fmi2Variability.continuous, initial=Fmi2Initial.exact)
        for vr in range(first, first + len(starts)):
            self._deps[vr] = list(depends_on)
        return first

    def int_param(self, name, start, description):
        self.r.append(None)
        setattr(self, name, int(start))
        self.register_variable(Integer(name, causality=PARAM, variability=Fmi2Variability.fixed,
                                       description=description))

    def str_param(self, name, start, description):
        self.r.append(None)
        setattr(self, name, str(start))
        self.register_variable(String(name, causality=PARAM, variability=Fmi2Variability.fixed,
                                      description=description))

    def int_output(self, name, description):
        self.r.append(None)
        setattr(self, name, 0)
        self.register_variable(Integer(name, causality=OUTPUT, variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.exact, description=description))
        self._deps[len(self.vars) - 1] = []

    def vec(self, vr, n=3):
        return tuple(self.r[vr:vr + n])

    def put(self, vr, values):
        self.r[vr:vr + len(values)] = values

    # ---- fast value access ---------------------------------------------------------------
    def get_real(self, vrs):
        if not self.initialized:
            self._preview()
        r = self.r
        return [r[vr] for vr in vrs]

    def _preview(self):
        """In Initialization Mode, outputs follow the parameters and inputs set so far, so a
        master that exchanges initial values (libcosim, Ecos) sees consistent ones at t0."""
        try:
            if not self.validate():
                self.preview()
        except Exception:            # incomplete parameters: keep the start values
            pass

    def set_real(self, vrs, values):
        r = self.r
        for vr, v in zip(vrs, values):
            r[vr] = v

    # ---- FMI life cycle, guarded -----------------------------------------------------------
    def exit_initialization_mode(self):
        try:
            problems = self.validate()
            if problems:
                self.invalid = "; ".join(problems)
                for p in problems:
                    self.log(f"{self.instance_name}: invalid parameter: {p}", Fmi2Status.error)
                return
            self.initialize()
            self.initialized = True
        except Exception:            # never let an exception reach pythonfmu (fmi2Fatal)
            self.invalid = traceback.format_exc(limit=3)
            self.log(f"{self.instance_name}: initialization failed: {self.invalid}", Fmi2Status.error)

    def do_step(self, current_time, step_size):
        if self.invalid is not None:
            self.log(f"{self.instance_name}: refusing to step: {self.invalid}", Fmi2Status.error)
            return False
        try:
            return self.step(current_time, step_size) is not False
        except Exception:
            self.log(f"{self.instance_name}: doStep at t={current_time!r} failed: "
                     f"{traceback.format_exc(limit=3)}", Fmi2Status.error)
            return False

    # ---- whole-state save/restore ------------------------------------------------------------
    def _get_fmu_state(self):
        state = {"r": list(self.r), "invalid": self.invalid}
        for name in self.state_attrs:
            v = getattr(self, name)
            state[name] = list(v) if isinstance(v, tuple) else v
        return state

    def _set_fmu_state(self, state):
        self.r[:] = state["r"]
        self.invalid = state["invalid"]
        for name in self.state_attrs:
            v = state[name]
            setattr(self, name, tuple(v) if isinstance(v, list) else v)

    # ---- model description: declare output dependencies ------------------------------------
    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        index = {vr: i + 1 for i, vr in enumerate(self.vars)}      # 1-based ScalarVariable index
        outputs = root.find("ModelStructure/Outputs")
        if outputs is not None:
            for node in outputs.findall("Unknown"):
                vr = int(node.get("index")) - 1
                deps = self._deps.get(vr)
                if deps is not None:
                    node.set("dependencies", " ".join(str(index[d]) for d in deps))
                    if deps:
                        node.set("dependenciesKind", " ".join("dependent" for _ in deps))
        return root

    # ---- to implement --------------------------------------------------------------------------
    def validate(self):
        return []

    def initialize(self):
        pass

    def preview(self):
        """Compute the outputs from the current parameters and inputs (Initialization Mode)."""

    def step(self, t, h):
        raise NotImplementedError
