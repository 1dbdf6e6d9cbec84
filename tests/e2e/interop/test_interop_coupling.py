"""How much one step of lag on the controller (a Jacobi master: libcosim, Ecos) moves the result.

The lagged loop is tests/e2e/interop/hosts.py's fmpy-jacobi, which libcosim and Ecos both reproduce
to 1e-9 (test_interop_libcosim.py, test_interop_ecos.py). The numbers are in docs/other-tools.md.
"""
import numpy as np

from swarm_fmu.analysis import relative_angle_deg


def test_the_lag_moves_sigma_omega_and_theta_e_by_a_measurable_amount(host_run, ours):
    lagged = host_run("fmpy-jacobi")["x"]
    x = ours["x"][1:]
    theta_lagged = relative_angle_deg(ours["sigma_RN"][1:], lagged[:, :3])
    np.testing.assert_allclose(relative_angle_deg(ours["sigma_RN"], ours["x"][:, :3]), ours["theta"],
                               rtol=0, atol=1e-9)                   # theta_e as the controller gives it
    d_sigma, d_omega = np.abs(lagged[:, :3] - x[:, :3]), np.abs(lagged[:, 3:] - x[:, 3:])
    d_theta = np.abs(theta_lagged - ours["theta"][1:])
    print(f"\nlag effect at 20 s: |d sigma| {np.linalg.norm(lagged[-1, :3] - x[-1, :3]):.3g}, "
          f"|d omega| {np.linalg.norm(lagged[-1, 3:] - x[-1, 3:]):.3g} rad/s, "
          f"theta_e {ours['theta'][-1]:.4f} -> {theta_lagged[-1]:.4f} deg; "
          f"max over 0..20 s: {d_sigma.max():.3g}, {d_omega.max():.3g} rad/s, {d_theta.max():.3g} deg")
    # far above 1e-9: comparing a Jacobi host with swarm-run directly would be meaningless
    assert 1e-4 < d_sigma.max() < 1e-1 and 1e-4 < d_omega.max() < 1e-1
    assert 1e-3 < d_theta[-1] < 5.0
