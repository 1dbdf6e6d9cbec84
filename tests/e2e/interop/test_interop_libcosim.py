"""The unmodified FMUs in libcosim (Open Simulation Platform, via libcosimpy), one satellite, 20 s.

libcosim 0.0.6's fixed-step algorithm is Jacobi: each step it sets the inputs received so far,
steps every FMU, then reads outputs and transfers them. The controller's torque therefore
reaches the dynamics one step late, and there is no Gauss-Seidel option (its other algorithm,
ecco, is variable-step). So libcosim is compared with the same loop lagged (fmpy-jacobi) to
1e-9, and its distance from swarm-run is the lag's effect (test_interop_coupling.py).
"""
import numpy as np

TOL = 1e-9


def test_libcosim_equals_the_lagged_loop(host_run):
    cosim, lagged = host_run("libcosim"), host_run("fmpy-jacobi")
    assert cosim["x"].shape == lagged["x"].shape == (2000, 6)
    np.testing.assert_allclose(cosim["t"], lagged["t"], rtol=0, atol=TOL)
    assert np.abs(cosim["x"] - lagged["x"]).max() <= TOL


def test_libcosim_is_not_swarm_run_by_one_step_of_lag(host_run, ours):
    """The comparison above is meaningful: libcosim's data flow is not ours."""
    cosim = host_run("libcosim")
    assert np.abs(cosim["x"] - ours["x"][1:]).max() > 1e-4
