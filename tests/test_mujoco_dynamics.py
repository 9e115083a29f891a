"""Pinocchio's M and C dq + G of n-joint serial arms against an independent engine, MuJoCo,
loading the same URDF (its own URDF parser and its own recursive algorithms).

MuJoCo reads the URDF with its compiler options set so that it models the same rigid bodies:
visuals and collisions dropped (no meshes needed, no inertia from geometry), static bodies kept
as bodies (``fusestatic="false"``), inertias as written (``balanceinertia="false"``); joint
damping and mimic tags are removed (damping is a passive force, not part of M or the bias
forces; the toolkit refuses a moving mimic joint); zero armature. A joint the toolkit locks at 0
is a fixed joint for MuJoCo (a prismatic finger at 0 m is the identity transform).
Reference: MuJoCo's ``mj_fullM`` (M) and ``qfrc_bias`` (C(q, dq) dq + G(q)) after
``mj_forward``; tolerance 1e-10 relative to the largest reference entry over the sample.
"""

from __future__ import annotations

import numpy as np
import pytest

from toolkit.dynamics import Dynamics
from toolkit.model import load_model
from toolkit.robots import ERD_ARMS, example_robot_data_urdf, mujoco_urdf

mujoco = pytest.importorskip("mujoco", reason="MuJoCo is in the test extras (pip install mujoco)")

RTOL = 1e-10  # relative to max |reference| over the sample
ARMS = [a for a in ERD_ARMS if a[0] in ("ur5", "xarm7", "panda", "z1", "so101")]


def mujoco_model(path, lock=()):
    """A MuJoCo model of the URDF at ``path`` (see the module docstring), joints in ``lock`` fixed."""
    return mujoco.MjModel.from_xml_string(mujoco_urdf(path, lock))


@pytest.mark.parametrize("name,rel,lock", ARMS, ids=[a[0] for a in ARMS])
def test_mass_matrix_and_bias_forces_match_mujoco(name, rel, lock):
    path = example_robot_data_urdf(rel)
    robot = load_model(path, geometry=False, lock=list(lock), chain=True)
    m = mujoco_model(path, lock)
    d = mujoco.MjData(m)
    names = tuple(m.joint(i).name for i in range(m.njnt))
    assert names == robot.joint_names, f"MuJoCo's joints {names} are not the toolkit's {robot.joint_names}"
    assert np.all(m.dof_armature == 0) and np.all(m.dof_damping == 0), "armature and damping must be zero"
    assert_allclose = np.testing.assert_allclose
    assert_allclose(m.opt.gravity, robot.model.gravity.linear, rtol=0, atol=0, err_msg="gravity [m/s^2]")
    dyn = Dynamics(robot, threads=1)
    rng = np.random.default_rng(7)
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    q = rng.uniform(lo, hi, size=(100, robot.n))
    dq = rng.uniform(-3.0, 3.0, size=q.shape)
    M_mj, b_mj = np.empty((len(q), robot.n, robot.n)), np.empty_like(q)
    for k in range(len(q)):
        d.qpos[:], d.qvel[:] = q[k], dq[k]
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M_mj[k])
        b_mj[k] = d.qfrc_bias
    M, b = dyn.mass_matrix(q), dyn.rnea(q, dq, np.zeros_like(q))
    scale_M, scale_b = np.abs(M_mj).max(), np.abs(b_mj).max()
    assert_allclose(M, M_mj, rtol=0, atol=RTOL * scale_M, err_msg=f"{name}: M [kg m^2], Pinocchio vs mj_fullM")
    assert_allclose(b, b_mj, rtol=0, atol=RTOL * scale_b, err_msg=f"{name}: C dq + G [N m] vs qfrc_bias")
    assert scale_b > 0.1 and scale_M > 1e-4, f"{name}: the sample must exercise gravity and inertia"
