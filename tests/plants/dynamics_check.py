"""Shared check: MuJoCo and Pinocchio built from the same MJCF agree on the dynamics and sites."""

import mujoco
import numpy as np
import pinocchio as pin


def assert_same_dynamics(mujoco_file, pinocchio_file, states: int, seed: int, sites=(), atol: float = 1e-9):
    """At ``states`` random states within the joint ranges: mass matrix, bias forces
    (Coriolis, centrifugal, gravity; MuJoCo's passive damping apart) and the ``sites``' poses."""
    m = mujoco.MjModel.from_xml_path(str(mujoco_file))
    d = mujoco.MjData(m)
    pm = pin.buildModelFromMJCF(str(pinocchio_file))
    pd = pm.createData()
    assert pm.nv == m.nv
    rng = np.random.default_rng(seed)
    full = np.zeros((m.nv, m.nv))
    for _ in range(states):
        q = rng.uniform(m.jnt_range[:, 0], m.jnt_range[:, 1])
        v = rng.uniform(-3.0, 3.0, m.nv)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, full)  # MuJoCo 4 signature
        mass = pin.crba(pm, pd, q)
        mass = np.triu(mass) + np.triu(mass, 1).T  # crba fills the upper triangle
        np.testing.assert_allclose(mass, full, rtol=0, atol=atol)
        np.testing.assert_allclose(pin.nonLinearEffects(pm, pd, q, v), d.qfrc_bias, rtol=0, atol=atol)
        pin.framesForwardKinematics(pm, pd, q)
        for site in sites:
            frame = pd.oMf[pm.getFrameId(site)]
            np.testing.assert_allclose(frame.translation, d.site(site).xpos, atol=atol)
            np.testing.assert_allclose(frame.rotation, d.site(site).xmat.reshape(3, 3), atol=atol)
    return m, pm
