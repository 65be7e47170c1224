"""The inner loop's arithmetic written once (``plants.inner_loop``): the joint PD and the force
feed-forward give each world, alone or among many worlds, the same numbers bit for bit."""

import numpy as np
import pytest

from fuzzy_foaic.plants.inner_loop import feedforward_torques, pd_acceleration


def test_pd_acceleration_on_lanes_equals_it_joint_by_joint_on_floats():
    rng = np.random.default_rng(7)
    n, nv, period = 64, 6, 0.004
    q_ref, q_prev, v_prev, q, v = (rng.normal(scale=0.3, size=(n, nv)) for _ in range(5))
    kp, kd = rng.uniform(100, 900, size=n), rng.uniform(10, 60, size=n)
    v_ref, a_cmd = pd_acceleration(q_ref, q_prev, v_prev, q, v, kp[:, None], kd[:, None], period)
    for i in range(n):
        for j in range(nv):
            one = pd_acceleration(*(float(a[i, j]) for a in (q_ref, q_prev, v_prev, q, v)), float(kp[i]), float(kd[i]), period)
            assert one == (v_ref[i, j], a_cmd[i, j])


def test_pd_acceleration_is_the_backward_difference_law():
    # a reference moving at 0.5 rad/s from rest, the joint where the reference was: v_ref = 0.5,
    # a_cmd = (0.5 - 0) / T + k_d (0.5 - 0) + k_p (0.002 - 0)
    v_ref, a_cmd = pd_acceleration(0.002, 0.0, 0.0, 0.0, 0.0, 400.0, 40.0, 0.004)
    assert v_ref == pytest.approx(0.5, rel=1e-12)
    assert a_cmd == pytest.approx(0.5 / 0.004 + 40.0 * 0.5 + 400.0 * 0.002, rel=1e-12)


@pytest.mark.parametrize("nv", [1, 6, 7])
def test_feedforward_over_worlds_equals_each_worlds_own_product(nv):
    rng = np.random.default_rng(nv)
    jac, force = rng.normal(size=(32, 3, nv)), rng.normal(scale=20.0, size=(32, 3))
    tau = feedforward_torques(jac, force)
    assert tau.shape == (32, nv)
    for i in range(32):
        np.testing.assert_array_equal(tau[i], jac[i].T @ force[i])
        np.testing.assert_array_equal(feedforward_torques(jac[i : i + 1], force[i : i + 1])[0], tau[i])
    np.testing.assert_allclose(tau, np.einsum("nki,nk->ni", jac, force), rtol=1e-12, atol=1e-12)


def test_the_compiled_torque_check_refuses_what_a_plants_own_check_refuses():
    from fuzzy_foaic.plants.base import Plant
    from fuzzy_foaic.plants.inner_loop import torques_ok

    big = Plant.MAX_VALUE
    rows = [
        [1.0, -2.0, 3.0], [big, 0.0, 0.0], [0.0, -big, 0.0], [np.nextafter(big, 0.0), 0.0, -1.0],
        [np.nan, 0.0, 0.0], [0.0, np.nan, 1.0], [0.0, np.nan, 2e10], [np.inf, 0.0, 0.0], [0.0, 0.0, -np.inf],
        [-0.0, 0.0, 0.0], [np.nan, np.nan, np.nan],
    ]  # fmt: skip
    tau = np.array(rows)
    ok = np.empty(len(rows), dtype=bool)
    torques_ok(tau, big, ok)

    class _Motors:  # the plant's own check reads only its motors' torques
        command_is_finite = Plant.command_is_finite
        MAX_VALUE = big

    for row, verdict in zip(rows, ok.tolist()):
        motors = _Motors()
        motors._motor_ctrl = np.array(row)
        assert verdict == motors.command_is_finite(), row
