"""The general planar 2R closed form: it reduces to eq. 40, and it matches Pinocchio on
example-robot-data's double pendulum (a model nobody in this project wrote)."""

import numpy as np
from numpy.testing import assert_allclose

from toolkit import closed_form as cf
from toolkit.consistency import skew_residual
from toolkit.dynamics import Dynamics
from toolkit.sampling import random_states


def test_general_form_read_off_the_urdf_is_eq40(scorbot, states):
    q, dq = states
    arm = cf.planar2r_from_model(scorbot)
    assert_allclose([arm.m1, arm.m2], [12.1, 3.59], rtol=1e-15, err_msg="masses from the URDF vs Table 1 [kg]")
    assert_allclose(arm.mass_matrix(q), cf.eq40_mass_matrix(q), rtol=1e-13, atol=0, err_msg="M")
    assert_allclose(arm.gravity(q), cf.eq40_gravity(q), rtol=0, atol=1e-13, err_msg="G")
    assert_allclose(arm.coriolis(q, dq), cf.eq40_coriolis_christoffel(q, dq), rtol=0, atol=1e-14, err_msg="C")


def test_double_pendulum_pinocchio_vs_general_closed_form(pendulum):
    dyn = Dynamics(pendulum)
    q, dq = random_states(pendulum, 10_000, seed=7)  # its URDF gives limits 0..0: q in [-pi, pi]
    arm = cf.planar2r_from_model(pendulum)
    assert arm.I1 > 0 and arm.I2 > 0 and abs(arm.c2[1]) > 0, "the pendulum has inertias and offsets"
    M, G, C = dyn.mass_matrix(q), dyn.gravity(q), dyn.coriolis(q, dq)
    assert_allclose(M, arm.mass_matrix(q), rtol=0, atol=1e-12 * np.abs(M).max(), err_msg="M")
    assert_allclose(G, arm.gravity(q), rtol=0, atol=1e-12 * np.abs(G).max(), err_msg="G")
    assert_allclose(C, arm.coriolis(q, dq), rtol=0, atol=1e-12 * np.abs(C).max(), err_msg="Christoffel C")
    Cdq = dyn.coriolis_times_dq(q, dq)
    assert_allclose(Cdq, np.einsum("nij,nj->ni", C, dq), rtol=0, atol=1e-12 * np.abs(Cdq).max(), err_msg="C dq")
    Md = dyn.mass_matrix_dot(q, dq)
    assert_allclose(Md, arm.mass_matrix_dot(q, dq), rtol=0, atol=1e-12 * np.abs(Md).max(), err_msg="dM/dt")
    assert skew_residual(Md, C) <= 1e-9, "dM/dt - 2C skew for the pendulum"


def test_antiparallel_second_axis(tmp_path, scorbot):
    """A 2R arm whose elbow axis is flipped (s2 = -1) still matches the general closed form."""
    xml = scorbot.urdf_path.read_text().replace(
        '<axis xyz="0 -1 0"/>\n    <limit lower="-2.2689', '<axis xyz="0 1 0"/>\n    <limit lower="-2.2689'
    )
    assert xml.count('<axis xyz="0 1 0"/>') == 1
    path = tmp_path / "flipped.urdf"
    path.write_text(xml)
    from toolkit import load_model

    robot = load_model(path)
    arm = cf.planar2r_from_model(robot)
    assert arm.s2 == -1.0
    dyn = Dynamics(robot)
    q, dq = random_states(robot, 2000, seed=3)
    assert_allclose(dyn.mass_matrix(q), arm.mass_matrix(q), rtol=0, atol=1e-13, err_msg="M, flipped elbow")
    assert_allclose(dyn.gravity(q), arm.gravity(q), rtol=0, atol=1e-12, err_msg="G, flipped elbow")
    assert_allclose(dyn.coriolis(q, dq), arm.coriolis(q, dq), rtol=0, atol=1e-13, err_msg="C, flipped elbow")
