"""The damped-least-squares IK against independent references: MuJoCo's forward kinematics of
the same MJCF, central finite differences of the tip pose, and Newton's quadratic convergence."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from fuzzy_foaic.plants import model_path
from fuzzy_foaic.plants.ik import DampedLeastSquaresIK

MJCF = model_path("puma560.xml")
TIP = "tool_tip"
Q_STAR = np.array([0.3, 0.5, -2.6, 0.2, 0.7, -0.4])  # a well-conditioned pose inside the limits


@pytest.fixture(scope="module")
def engines():
    mj = mujoco.MjModel.from_xml_path(str(MJCF))
    return mj, mujoco.MjData(mj), pin.buildModelFromMJCF(str(MJCF))


def _mujoco_tip(engines, q):
    mj, d, _ = engines
    d.qpos[:] = q
    mujoco.mj_kinematics(mj, d)
    site = mj.site(TIP).id
    return d.site_xpos[site].copy(), d.site_xmat[site].reshape(3, 3).copy()


def test_solution_reaches_the_pose_mujoco_computes(engines):
    p_star, r_star = _mujoco_tip(engines, Q_STAR)
    ik = DampedLeastSquaresIK(engines[2], TIP, iterations=100)
    q = ik.solve(p_star, r_star, Q_STAR + 0.05)
    p, r = _mujoco_tip(engines, q)
    assert np.linalg.norm(p - p_star) < 1e-8
    assert np.linalg.norm(pin.log3(r_star @ r.T)) < 1e-8


def test_axis_only_leaves_the_roll_free(engines):
    p_star, r_star = _mujoco_tip(engines, Q_STAR)
    roll = pin.exp3(np.array([0.0, 0.0, 0.8]))  # a target rotated about its own z
    ik = DampedLeastSquaresIK(engines[2], TIP, iterations=100, axis_only=True)
    q = ik.solve(p_star, r_star @ roll, Q_STAR + 0.05)
    p, r = _mujoco_tip(engines, q)
    assert np.linalg.norm(p - p_star) < 1e-8
    assert np.linalg.norm(r[:, 2] - r_star[:, 2]) < 1e-8  # the axis is reached ...
    assert abs(float(r[:, 0] @ (r_star @ roll)[:, 0]) - 1.0) > 1e-3  # ... the roll is not imposed


def test_jacobian_matches_finite_differences_of_mujoco_kinematics(engines):
    model = engines[2]
    data = model.createData()
    fid = model.getFrameId(TIP)
    pin.computeJointJacobians(model, data, Q_STAR)
    pin.updateFramePlacements(model, data)
    jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    h = 1e-6
    for i in range(model.nv):
        dq = np.zeros(model.nv)
        dq[i] = h
        (p_plus, r_plus), (p_minus, r_minus) = _mujoco_tip(engines, Q_STAR + dq), _mujoco_tip(engines, Q_STAR - dq)
        # central differences: O(h^2) truncation, ~1e-16 / h rounding
        np.testing.assert_allclose(jac[:3, i], (p_plus - p_minus) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(jac[3:, i], pin.log3(r_plus @ r_minus.T) / (2 * h), atol=1e-8)


def test_one_step_converges_quadratically(engines):
    """``last_error`` is the error at the start of the (single) iteration of a call."""
    p_star, r_star = _mujoco_tip(engines, Q_STAR)
    ik = DampedLeastSquaresIK(engines[2], TIP, iterations=1, damping=1e-6)

    def errors_before_and_after_one_step(offset):
        q1 = ik.solve(p_star, r_star, Q_STAR + offset)
        e0 = ik.last_error
        ik.solve(p_star, r_star, q1)
        return e0, ik.last_error

    (e0a, e1a), (e0b, e1b) = errors_before_and_after_one_step(1e-2), errors_before_and_after_one_step(1e-3)
    # Gauss-Newton: e1 = O(e0^2); ten times closer seeds give ~a hundred times smaller residuals
    assert e1a < 10 * e0a**2 and e1b < 10 * e0b**2
    assert e1a / e1b > 30


def test_unknown_frame_is_refused(engines):
    with pytest.raises(ValueError, match="frame = 'nope' is not in the model"):
        DampedLeastSquaresIK(engines[2], "nope")
