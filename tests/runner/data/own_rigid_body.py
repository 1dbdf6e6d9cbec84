"""A user's own rigid-body FMU, written apart from swarm-fmu (plain pythonfmu + numpy): its own
variable names and a second formulation of the same model (matrix form of the MRP kinematics,
numpy.linalg.solve for the Euler equation), RK4 with the torque held, shadow set after each
substep. Used by tests/runner/test_own_fmus.py to fill the dynamics role through a map."""
import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Fmi2Initial, Integer, Real


class MyRigidBody(Fmi2Slave):
    author = "a user"
    description = "rigid body, MRP attitude (test FMU)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.inertia = np.diag([10.0, 15.0, 20.0]).reshape(-1)
        self.mrp0, self.rate0, self.dist = np.zeros(3), np.zeros(3), np.zeros(3)
        self.tau, self.mrp, self.rate = np.zeros(3), np.zeros(3), np.zeros(3)
        self.n_sub = 1
        self._outs = []

        def vec(name, arr, causality, variability, n=3, initial=None):
            for k in range(n):
                setter = None if causality == Fmi2Causality.output else (
                    lambda v, k=k, a=arr: a.__setitem__(k, v))
                self.register_variable(Real(f"{name}[{k + 1}]", causality=causality, variability=variability,
                                            initial=initial, getter=lambda k=k, a=arr: float(a[k]), setter=setter))
                if causality == Fmi2Causality.output:
                    self._outs.append(len(self.vars) - 1)

        P, fixed = Fmi2Causality.parameter, Fmi2Variability.fixed
        vec("inertia", self.inertia, P, fixed, n=9)
        vec("mrp0", self.mrp0, P, fixed)
        vec("rate0", self.rate0, P, fixed)
        vec("dist", self.dist, P, fixed)
        self.register_variable(Integer("n_sub", causality=P, variability=fixed))
        vec("tau", self.tau, Fmi2Causality.input, Fmi2Variability.continuous)
        vec("mrp", self.mrp, Fmi2Causality.output, Fmi2Variability.continuous, initial=Fmi2Initial.exact)
        vec("rate", self.rate, Fmi2Causality.output, Fmi2Variability.continuous, initial=Fmi2Initial.exact)

    def exit_initialization_mode(self):
        self.mrp[:], self.rate[:] = self.mrp0, self.rate0

    def _f(self, s, w, u):
        J = self.inertia.reshape(3, 3)
        n2 = s @ s
        S = np.array([[0, -s[2], s[1]], [s[2], 0, -s[0]], [-s[1], s[0], 0]])
        B = (1 - n2) * np.eye(3) + 2 * S + 2 * np.outer(s, s)
        return 0.25 * B @ w, np.linalg.solve(J, u - np.cross(w, J @ w))

    def do_step(self, t, h):
        u = self.tau + self.dist
        s, w = self.mrp.copy(), self.rate.copy()
        dt = h / self.n_sub
        for _ in range(self.n_sub):
            k1 = self._f(s, w, u)
            k2 = self._f(s + dt / 2 * k1[0], w + dt / 2 * k1[1], u)
            k3 = self._f(s + dt / 2 * k2[0], w + dt / 2 * k2[1], u)
            k4 = self._f(s + dt * k3[0], w + dt * k3[1], u)
            s = s + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            w = w + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            if s @ s > 1:
                s = -s / (s @ s)
        self.mrp[:], self.rate[:] = s, w
        return True

    def to_xml(self, model_options=dict()):
        """Declare that the attitude and rate do not depend directly on the torque input."""
        root = super().to_xml(model_options)
        for node in root.findall("ModelStructure/Outputs/Unknown"):
            node.set("dependencies", "")
        return root
