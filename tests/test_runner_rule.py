"""The substep rule's configurations (toolkit.loading.rule_grid) take one q1: M(q) of a fixed-base
chain does not depend on the first joint's angle. Checked against Pinocchio's CRBA on a 7 x 37
grid for the Scorbot, example-robot-data's 2-DoF models, and a non-planar arm (skewed axes and
offsets), and the rule's lambda_min on the one-q1 grid against the full grid."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from toolkit import load_model
from toolkit.loading import rule_grid
from toolkit.robots import example_robot_data_urdf

REL = 1e-13  # relative to max |M|: a few ulp of CRBA's sums
ERD = ("double_pendulum", "TwoDofs", "borinot_flying_arm_2")


def _skewed(scorbot, tmp_path):
    xml = scorbot.urdf_path.read_text()
    xml = xml.replace('<origin xyz="0 0 0.35" rpy="0 0 0"/>\n    <axis xyz="0 -1 0"/>',
                      '<origin xyz="0.05 0.02 0.35" rpy="0.3 -0.2 0.1"/>\n    <axis xyz="0.2 -1 0.4"/>')  # fmt: skip
    xml = xml.replace('<origin xyz="0.3 0 0" rpy="0 0 0"/>\n    <axis xyz="0 -1 0"/>',
                      '<origin xyz="0.3 0.04 -0.02" rpy="0.5 0 0.2"/>\n    <axis xyz="1 0.3 -0.2"/>')  # fmt: skip
    assert xml.count('<axis xyz="0 -1 0"/>') == 0, "both joints made skew"
    path = tmp_path / "skewed.urdf"
    path.write_text(xml)
    return load_model(path)


@pytest.fixture(params=("scorbot", *ERD, "skewed"))
def robot(request, scorbot, tmp_path):
    if request.param == "scorbot":
        return scorbot
    if request.param == "skewed":
        return _skewed(scorbot, tmp_path)
    return load_model(example_robot_data_urdf(request.param))


def test_mass_matrix_does_not_depend_on_q1(robot):
    m, d = robot.model, robot.model.createData()
    one1, g2 = rule_grid(robot)
    assert one1.shape == (1,) and g2.shape == (37,), "one q1, 37 values of q2"
    q1s = np.linspace(-np.pi, np.pi, 7)
    for b in g2:
        ref = pin.crba(m, d, np.array([one1[0], b])).copy()
        ref = np.triu(ref) + np.triu(ref, 1).T
        for a in q1s:
            M = pin.crba(m, d, np.array([a, b]))
            M = np.triu(M) + np.triu(M, 1).T
            err = np.abs(M - ref).max()
            assert err <= REL * np.abs(ref).max(), (
                f"{robot.urdf_path.name}: M(q1={a:.3f}, q2={b:.3f}) differs from M(q1={one1[0]:.3f}) by {err:.3g}"
            )


def test_rule_lambda_min_on_one_q1_equals_the_full_grid(robot):
    m, d = robot.model, robot.model.createData()
    one1, g2 = rule_grid(robot)

    def lam(g1):
        Ms = [pin.crba(m, d, np.array([a, b])).copy() for a in g1 for b in g2]
        Ms = np.array([np.triu(M) + np.triu(M, 1).T for M in Ms])
        return float(np.linalg.eigvalsh(Ms)[:, 0].min())

    full, one = lam(np.linspace(-np.pi, np.pi, 7)), lam(one1)
    assert abs(one - full) <= 1e-12 * abs(full), f"{robot.urdf_path.name}: lambda_min {one!r} vs full grid {full!r}"
