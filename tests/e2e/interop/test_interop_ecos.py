"""The unmodified FMUs in Ecos (via ecospy), one satellite, 20 s.

Ecos 0.7.2's fixed-step algorithm is Jacobi too (set inputs, step, read outputs, for every
model; then transfer along the connections), so with every connection in the structure it
equals the lagged loop. But after the transfer Ecos sets the new inputs and reads every output
again, without stepping: the controller's torque for the state at t_k is then available before
the step from t_k. A pre-step listener that hands it to the dynamics (instead of a structure
connection) gives swarm-run's data flow, ref -> dyn outputs -> ctl -> dyn, and swarm-run's result.
"""
import numpy as np

TOL = 1e-9


def test_ecos_with_every_connection_equals_the_lagged_loop(host_run):
    ecos, lagged = host_run("ecos"), host_run("fmpy-jacobi")
    assert ecos["x"].shape == lagged["x"].shape == (2000, 6)
    np.testing.assert_allclose(ecos["t"], lagged["t"], rtol=0, atol=TOL)
    assert np.abs(ecos["x"] - lagged["x"]).max() <= TOL


def test_ecos_with_the_torque_handed_over_before_each_step_equals_swarm_run(host_run, ours):
    ecos = host_run("ecos-gs")
    np.testing.assert_allclose(ecos["t"], ours["t"][1:], rtol=0, atol=TOL)
    assert np.abs(ecos["x"] - ours["x"][1:]).max() <= TOL
