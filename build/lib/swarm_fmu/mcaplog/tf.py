"""MRP -> Foxglove quaternion, and where each frame is drawn in Foxglove's 3D panel.

Convention check (why there is no conjugate):

* sigma_BN (Schaub & Junkins) = e tan(Phi/4): frame B is frame N rotated by the angle Phi about
  the unit axis e. Its Euler parameters are beta0 = cos(Phi/2) = (1 - |s|^2)/(1 + |s|^2) and
  beta_vec = e sin(Phi/2) = 2 s/(1 + |s|^2). They parameterise the *passive* DCM
  [BN] (v_B = [BN] v_N), whose rows are the B axes in N components.
* For the same (beta0, beta_vec) read as a Hamilton quaternion, the *active* rotation matrix
  R(q) = [BN]^T = [NB]: it maps B components to N components, i.e. its columns are the
  B axes expressed in N. (Passive and active matrices of one quaternion are transposes.)
* Foxglove's FrameTransform rotation is "the orientation of the child frame in the parent
  frame": p_parent = R(q) p_child + translation, Hamilton quaternion, fields x, y, z, w.
  With parent = world = N and child = B this is exactly R(q) = [NB], so
  q_foxglove = (x, y, z, w) = (beta1, beta2, beta3, beta0): same numbers, scalar moved last.
  The conjugate would be [BN] and would show every satellite rotated backwards.
* Check, 90 deg about z: sigma = (0, 0, tan(22.5 deg)) -> q = (0, 0, sin 45, cos 45);
  R(q) (1, 0, 0) = (0, 1, 0): the body x axis points along world +y, as B = N rotated +90
  deg about z must. tests/lib/mcaplog/test_mcap_tf.py checks this and the general case against
  the MRP DCM formula.
"""
import numpy as np


def mrp_to_quat_xyzw(s1: float, s2: float, s3: float) -> tuple[float, float, float, float]:
    """Foxglove quaternion (x, y, z, w) of frame B in frame N, from the MRP sigma_BN.

    Works for any MRP set (|sigma| > 1 gives w < 0: the same rotation).
    """
    n2 = s1 * s1 + s2 * s2 + s3 * s3
    d = 1.0 + n2
    return (2.0 * s1 / d, 2.0 * s2 / d, 2.0 * s3 / d, (1.0 - n2) / d)


def mrp_to_quat_xyzw_rows(sigmas, out):
    """mrp_to_quat_xyzw of every row of ``sigmas`` (m, 3) at once into ``out`` (m, 4): the same
    operations in the same order on float64, so the same floats (nan and inf as in Python)."""
    s1, s2, s3 = sigmas[:, 0], sigmas[:, 1], sigmas[:, 2]
    with np.errstate(all="ignore"):
        n2 = s1 * s1 + s2 * s2 + s3 * s3
        d = 1.0 + n2
        np.divide(2.0 * s1, d, out=out[:, 0])
        np.divide(2.0 * s2, d, out=out[:, 1])
        np.divide(2.0 * s3, d, out=out[:, 2])
        np.divide(1.0 - n2, d, out=out[:, 3])


def layout(n: int, spacing_m: float) -> list[tuple[float, float, float]]:
    """Translations (m) of n satellite frames: on the world x axis, spacing_m apart.

    The reference frame sits at the origin, so satellite k (0-based) is at
    ((k + 1) spacing_m, 0, 0); nothing overlaps for spacing_m > 0.
    """
    return [((k + 1) * float(spacing_m), 0.0, 0.0) for k in range(n)]
