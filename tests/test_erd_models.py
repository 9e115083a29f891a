"""The 2-DoF URDFs of example-robot-data (models nobody in this project wrote) through the
real ``scorbot model`` and ``scorbot dynamics`` commands, the general planar closed form
against Pinocchio on them (1e-12 relative), the continuous-joint model against Pinocchio's
own continuous joints (cos/sin pair), kinematics against yourdfpy, and their meshes found
in the package layout."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from inprocess import scorbot_here
from numpy.testing import assert_allclose

from toolkit import closed_form as cf
from toolkit import load_model
from toolkit.dynamics import Dynamics
from toolkit.kinematics import YourdfpyKinematics
from toolkit.robots import example_robot_data_urdf
from toolkit.sampling import random_states

ERD_2DOF = [
    "double_pendulum_simple",
    "TwoDofs",
    "borinot_flying_arm_2",
    "double_pendulum_continuous",
    "double_pendulum",
]
REL = 1e-12  # relative tolerance of the closed form against Pinocchio


def run_cli(*args, cwd):
    return scorbot_here(args, cwd=cwd)  # in this process: tests/inprocess.py


def _close(x, ref, what):
    x, ref = np.asarray(x, float), np.asarray(ref, float)
    scale = np.abs(ref).max()
    assert_allclose(x, ref, rtol=0, atol=REL * scale if scale > 0 else 1e-15, err_msg=what)


@pytest.fixture(scope="module", params=ERD_2DOF)
def erd(request):
    return request.param, example_robot_data_urdf(request.param)


def test_model_command(erd, tmp_path):
    name, path = erd
    res = run_cli("model", "--urdf", str(path), "--states", "300", "--json", cwd=tmp_path)
    assert res.returncode == 0, f"{name}: exit {res.returncode}: {res.stderr}"
    assert res.stderr == "", f"{name}: stderr not empty: {res.stderr}"
    out = json.loads(res.stdout)
    assert out["consistency"]["closed_form"] == "general", f"{name}: {out['consistency']['closed_form']}"
    for row in out["consistency"]["rows"]:
        if row["max_rel"] is None:  # reference zero everywhere: G of TwoDofs (axes along gravity)
            assert row["max_abs"] <= 1e-15, f"{name}: {row}"
        else:
            assert row["max_rel"] <= REL, f"{name}: {row['quantity']} vs {row['reference']}: {row['max_rel']:.3e}"
    assert out["tip_frame"] in out["links"], f"{name}: tip {out['tip_frame']} is not a link"
    assert list(os_listdir(tmp_path)) == [], f"{name}: left files behind"


def os_listdir(p: Path):
    return [q.name for q in p.iterdir()]


def test_dynamics_command(erd, tmp_path):
    name, path = erd
    q, dq = [0.4, -0.7], [1.5, -2.0]
    res = run_cli("dynamics", "--urdf", str(path), "--q", *map(str, q), "--dq", *map(str, dq), "--json", cwd=tmp_path)
    assert res.returncode == 0, f"{name}: exit {res.returncode}: {res.stderr}"
    assert res.stderr == "", f"{name}: stderr not empty: {res.stderr}"
    out = json.loads(res.stdout)
    assert out["closed_form"]["kind"] == "general planar 2R"
    _close(out["closed_form"]["M"], out["M"], f"{name}: closed-form M vs Pinocchio [kg m^2]")
    _close(out["closed_form"]["G"], out["G"], f"{name}: closed-form G vs Pinocchio [N m]")
    _close(out["closed_form"]["C_christoffel"], out["C"], f"{name}: closed-form C vs Pinocchio [kg m^2/s]")
    # the JSON's Pinocchio numbers against Pinocchio on the file itself (continuous: cos/sin)
    m = pin.buildModelFromUrdf(str(path))
    qp = np.array(q) if m.nq == 2 else np.array([np.cos(q[0]), np.sin(q[0]), np.cos(q[1]), np.sin(q[1])])
    _close(out["M"], pin.crba(m, m.createData(), qp), f"{name}: M vs pin.buildModelFromUrdf [kg m^2]")


def test_closed_form_against_pinocchio(erd):
    name, path = erd
    robot = load_model(path, geometry=False)
    dyn = Dynamics(robot)
    arm = cf.planar2r_from_model(robot)
    q, dq = random_states(robot, 2000, seed=11)
    _close(arm.mass_matrix(q), dyn.mass_matrix(q), f"{name}: M [kg m^2]")
    _close(arm.gravity(q), dyn.gravity(q), f"{name}: G [N m]")
    _close(arm.coriolis(q, dq), dyn.coriolis(q, dq), f"{name}: C [kg m^2/s]")
    _close(arm.mass_matrix_dot(q, dq), dyn.mass_matrix_dot(q, dq), f"{name}: dM/dt [kg m^2/s]")


def test_tip_against_yourdfpy(erd):
    name, path = erd
    robot = load_model(path, geometry=False)
    q, _ = random_states(robot, 50, seed=5)
    x_pin = Dynamics(robot).frame_position(q)
    x_ydf = YourdfpyKinematics(robot).frame_position(q)
    assert_allclose(x_pin, x_ydf, rtol=0, atol=1e-12, err_msg=f"{name}: tip {robot.tip_frame} [m]")


def test_continuous_equals_pinocchio_continuous():
    """Loaded as revolute with unbounded limits (nq = 2) against Pinocchio's own continuous
    joints (nq = 4, q = (cos, sin) pairs): M, C, G and ABA equal to 1e-12 relative."""
    path = example_robot_data_urdf("double_pendulum_continuous")
    robot = load_model(path, geometry=False)
    assert robot.continuous == ("joint1", "joint2") and robot.nq == 2
    assert np.all(np.isinf(robot.lower)) and np.all(np.isinf(robot.upper)), "continuous: unbounded limits"
    ref = pin.buildModelFromUrdf(str(path))
    assert (ref.nq, ref.nv) == (4, 2), "Pinocchio's continuous joints are cos/sin pairs"
    rd = ref.createData()
    dyn = Dynamics(robot)
    rng = np.random.default_rng(3)
    q = rng.uniform(-7, 7, (500, 2))  # beyond +-2 pi: no wrapping assumed
    dq = rng.uniform(-3, 3, (500, 2))
    tau = rng.uniform(-1, 1, (500, 2))
    M, C, G, ddq = dyn.mass_matrix(q), dyn.coriolis(q, dq), dyn.gravity(q), dyn.aba(q, dq, tau)
    for k in range(len(q)):
        qc = np.array([np.cos(q[k, 0]), np.sin(q[k, 0]), np.cos(q[k, 1]), np.sin(q[k, 1])])
        Mr = pin.crba(ref, rd, qc)
        Mr = np.triu(Mr) + np.triu(Mr, 1).T
        _close(M[k], Mr, f"M at state {k} [kg m^2]")
        _close(C[k], pin.computeCoriolisMatrix(ref, rd, qc, dq[k]), f"C at state {k} [kg m^2/s]")
        _close(G[k], pin.computeGeneralizedGravity(ref, rd, qc), f"G at state {k} [N m]")
        _close(ddq[k], pin.aba(ref, rd, qc, dq[k], tau[k]), f"ABA at state {k} [rad/s^2]")


def test_double_pendulum_meshes_in_package_layout():
    path = example_robot_data_urdf("double_pendulum")
    robot = load_model(path, geometry=True)
    pkg = path.resolve().parent.parent
    files = sorted(g.meshPath for g in robot.visual_model.geometryObjects)
    want = sorted(str(pkg / "meshes" / f) for f in ("base_link.stl", "link1.stl", "link2.stl"))
    assert files == want, f"visual meshes {files}, expected {want}"
    assert robot.collision_model.ngeoms == 3


def test_survey_script(tmp_path):
    """analyses/erd_survey.py on three URDFs: its verdicts against Pinocchio's own loading."""
    script = Path(__file__).resolve().parent.parent / "analyses" / "erd_survey.py"
    res = subprocess.run(
        [
            sys.executable,
            str(script),
            "--only",
            "double_pendulum_continuous",
            "TwoDofs",
            "panda",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    rows = {r["urdf"].split("/")[-1]: r for r in json.loads((tmp_path / "survey.json").read_text())["rows"]}
    assert set(rows) == {"double_pendulum_continuous.urdf", "TwoDofs.urdf", "panda.urdf"}
    assert (tmp_path / "survey.csv").read_text().count("\n") == 4, "header + 3 rows"
    for r in rows.values():
        assert r["pinocchio_loads"] is True, r
    assert (rows["double_pendulum_continuous.urdf"]["pinocchio_nq"], rows["panda.urdf"]["pinocchio_nv"]) == (4, 9)
    assert rows["TwoDofs.urdf"]["toolkit"] == "loaded" and rows["TwoDofs.urdf"]["closed_form"] == "general"
    assert rows["double_pendulum_continuous.urdf"]["toolkit"] == "loaded"
    assert rows["TwoDofs.urdf"]["n"] == 2 and rows["TwoDofs.urdf"]["simulate"].startswith("yes, n = 2"), rows
    assert "planar 2R closed form" in rows["TwoDofs.urdf"]["simulate"], rows["TwoDofs.urdf"]["simulate"]
    panda = rows["panda.urdf"]
    assert panda["toolkit"] == "refused" and panda["refusal_is_structural"] is True
    assert "joint 'panda_finger_joint1' is prismatic" in panda["reason"], panda["reason"]
    assert panda["with_locks"].startswith("loaded, n = 7 (--lock panda_finger_joint1"), panda["with_locks"]
    assert panda["meshes"] == "11 visual, 17 collision", panda["meshes"]
    assert panda["simulate"].startswith("yes, n = 7 (--lock panda_finger_joint1"), panda["simulate"]
    assert "compiled serial chain" in panda["simulate"], panda["simulate"]
