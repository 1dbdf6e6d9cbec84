"""/tf: MRP (Schaub, N->B) to Foxglove quaternion, frame layout, timestamps."""
import json
import math
import random

import pytest
from mcap.reader import make_reader

from swarm_fmu.mcaplog import McapRecorder, read_mcap
from swarm_fmu.mcaplog.tf import layout, mrp_to_quat_xyzw


def rotate(q, v):
    """Active rotation of v by the Hamilton quaternion q = (x, y, z, w): q v q*."""
    x, y, z, w = q
    # v' = v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
    ux = (y * v[2] - z * v[1], z * v[0] - x * v[2], x * v[1] - y * v[0])
    uux = (y * ux[2] - z * ux[1], z * ux[0] - x * ux[2], x * ux[1] - y * ux[0])
    return tuple(v[i] + 2 * w * ux[i] + 2 * uux[i] for i in range(3))


def dcm_BN(s):
    """[BN] of an MRP (Schaub & Junkins eq. 3.153), written independently of the package."""
    s2 = sum(c * c for c in s)
    tilde = ((0, -s[2], s[1]), (s[2], 0, -s[0]), (-s[1], s[0], 0))
    t2 = [[sum(tilde[i][k] * tilde[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    d = (1 + s2) ** 2
    return [[(i == j) + (8 * t2[i][j] - 4 * (1 - s2) * tilde[i][j]) / d for j in range(3)] for i in range(3)]


def test_90_deg_about_z_puts_body_x_on_world_y():
    sigma = (0.0, 0.0, math.tan(math.radians(90) / 4))
    q = mrp_to_quat_xyzw(*sigma)
    assert q == pytest.approx((0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)), abs=1e-15)
    assert rotate(q, (1, 0, 0)) == pytest.approx((0, 1, 0), abs=1e-15)   # body x along world +y
    assert rotate(q, (0, 1, 0)) == pytest.approx((-1, 0, 0), abs=1e-15)  # body y along world -x
    # and the DCM agrees: the first row of [BN] (b1 in N components) is +n2
    assert dcm_BN(sigma)[0] == pytest.approx([0, 1, 0], abs=1e-15)


@pytest.mark.parametrize("seed", range(5))
def test_quaternion_rotates_child_axes_into_parent(seed):
    """R(q) maps B components to N components: R(q) = [BN]^T, also for shadow sets |s| > 1."""
    rnd = random.Random(seed)
    for _ in range(20):
        s = [rnd.uniform(-2, 2) for _ in range(3)]
        q = mrp_to_quat_xyzw(*s)
        assert sum(c * c for c in q) == pytest.approx(1.0, abs=1e-14)
        c = dcm_BN(s)
        for i in range(3):
            e = [0.0, 0.0, 0.0]
            e[i] = 1.0
            # body axis b_i: its N components are row i of [BN]
            assert rotate(q, e) == pytest.approx(c[i], abs=1e-12)


def test_layout():
    assert layout(3, 2.5) == [(2.5, 0.0, 0.0), (5.0, 0.0, 0.0), (7.5, 0.0, 0.0)]


def test_tf_messages_in_file(tmp_path, swarm):
    path = tmp_path / "tf.mcap"
    steps = 3
    swarm.record(path, steps=steps, tf_spacing_m=2.5)
    tf = read_mcap(path)["/tf"]
    assert list(tf.columns) == ["parent_frame_id", "child_frame_id", "translation.x", "translation.y",
                                "translation.z", "rotation.x", "rotation.y", "rotation.z", "rotation.w"]
    frames = list(swarm.SATS) + ["reference"]
    assert list(tf["child_frame_id"]) == frames * steps
    assert set(tf["parent_frame_id"]) == {"world"}
    first = tf.iloc[:len(frames)]
    assert list(first["translation.x"]) == [2.5, 5.0, 7.5, 0.0]
    assert set(tf["translation.y"]) == {0.0} and set(tf["translation.z"]) == {0.0}
    for k in range(steps):
        _, states, ref, _, _ = swarm.step(k)
        rows = tf.loc[k * swarm.H_NS / 1e9]
        sigmas = [st[0] for st in states] + [ref[0]]
        for (_, row), sigma in zip(rows.iterrows(), sigmas):
            got = (row["rotation.x"], row["rotation.y"], row["rotation.z"], row["rotation.w"])
            assert got == mrp_to_quat_xyzw(*sigma)  # exact: same arithmetic, exact JSON floats


def test_tf_timestamp_matches_log_time(tmp_path):
    path = tmp_path / "ts.mcap"
    v = [0.0, 0.0, 0.0]
    t_ns = 12 * 1_000_000_000 + 345_678_901
    with McapRecorder(path, ["a"]) as rec:
        rec.write_step(t_ns, [(v, v, v, v, 0.0, v, v, v)], (v, v), [], [])
    with open(path, "rb") as fh:
        msgs = [(m.log_time, json.loads(m.data)) for _, _, m in make_reader(fh).iter_messages(topics=["/tf"])]
    assert [m["child_frame_id"] for _, m in msgs] == ["a", "reference"]
    for log_time, m in msgs:
        assert log_time == t_ns
        assert m["timestamp"] == {"sec": 12, "nsec": 345_678_901}
        assert m["rotation"] == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
