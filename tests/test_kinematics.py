"""Tip position: Pinocchio against yourdfpy (independent URDF library) and the closed form."""

import numpy as np
from numpy.testing import assert_allclose

from toolkit.kinematics import YourdfpyKinematics


def test_tip_pinocchio_vs_yourdfpy_vs_closed_form(scorbot, dyn, states):
    q, _ = states
    tip_pin = dyn.frame_position(q, "wrist")
    tip_ydf = YourdfpyKinematics(scorbot).frame_position(q, "wrist")
    L1, L2, h = 0.3, 0.41, 0.35  # paper: Table 1; choice: pedestal height in the URDF
    tip_cf = np.stack(
        [
            L1 * np.cos(q[:, 0]) + L2 * np.cos(q[:, 0] + q[:, 1]),
            np.zeros(len(q)),
            h + L1 * np.sin(q[:, 0]) + L2 * np.sin(q[:, 0] + q[:, 1]),
        ],
        axis=1,
    )
    assert_allclose(tip_pin, tip_ydf, rtol=0, atol=1e-12, err_msg="Pinocchio vs yourdfpy tip [m]")
    assert_allclose(tip_pin, tip_cf, rtol=0, atol=1e-12, err_msg="Pinocchio vs closed form tip [m]")


def test_positive_angles_lift_the_arm(dyn):
    z0 = dyn.frame_position(np.zeros(2))[2]
    assert dyn.frame_position(np.array([0.2, 0.0]))[2] > z0 + 0.1, "positive q1 must lift the tip"
    assert dyn.frame_position(np.array([0.0, 0.2]))[2] > z0 + 0.05, "positive q2 must lift the tip"
