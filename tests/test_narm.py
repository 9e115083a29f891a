"""Serial arms of n joints through the model layer: loading with locked joints, the commands
`model`, `dynamics`, `coupling` on the UR5 and the Panda (as subprocesses), the identities for
n joints, the meshes, and the Scorbot's numbers unchanged by the generalization.

References: Pinocchio's own URDF loader and ``buildReducedModel`` called directly (not through
the toolkit's XML checks); Pinocchio's identities (RNEA = M ddq + C dq + G, ABA = M^-1 (...),
dM/dt = C + C^T); eq. 2 as row i of eq. 1; the toolkit's Scorbot numbers before the
generalization (commit fc23fed, printed by ``scorbot coupling/dynamics --json``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose

from toolkit.consistency import consistency_check
from toolkit.coupling import reference_center, sine_trajectory
from toolkit.decentralized import Split, decentralize
from toolkit.dynamics import Dynamics
from toolkit.model import load_model, package_root
from toolkit.robots import example_robot_data_urdf

UR5 = "ur_description/urdf/ur5_robot.urdf"
PANDA = "panda_description/urdf/panda.urdf"
FINGERS = ("panda_finger_joint1", "panda_finger_joint2")
LOCK_ARGS = ["--lock", FINGERS[0], "--lock", FINGERS[1]]


def scorbot(*args):
    res = subprocess.run([sys.executable, "-m", "toolkit.cli", *args], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, f"exit {res.returncode}: {res.stderr}"
    return json.loads(res.stdout)


def pinocchio_direct(rel, lock=(), q_lock=0.0):
    """The model by Pinocchio's loader and buildReducedModel alone (the independent path)."""
    full = pin.buildModelFromUrdf(str(example_robot_data_urdf(rel)))
    q_ref = pin.neutral(full)
    ids = [full.getJointId(n) for n in lock]
    for jid in ids:
        q_ref[full.joints[jid].idx_q] = q_lock
    return pin.buildReducedModel(full, ids, q_ref) if ids else full


@pytest.mark.parametrize("rel,lock", [(UR5, ()), (PANDA, FINGERS)], ids=["ur5", "panda"])
def test_dynamics_command_matches_pinocchio_direct(rel, lock):
    m = pinocchio_direct(rel, lock)
    n = m.nv
    q = np.linspace(-0.9, 0.8, n) + (np.arange(n) == 3) * (-1.5 if "panda" in rel else 0.0)
    dq = np.linspace(1.0, -0.7, n)
    out = scorbot("dynamics", "--urdf", str(example_robot_data_urdf(rel)), *(LOCK_ARGS if lock else []),
                  "--q", *(repr(float(x)) for x in q), "--dq", *(repr(float(x)) for x in dq), "--json")  # fmt: skip
    d = m.createData()
    M = pin.crba(m, d, q)
    M = np.triu(M) + np.triu(M, 1).T
    C, G = pin.computeCoriolisMatrix(m, d, q, dq), pin.computeGeneralizedGravity(m, d, q)
    assert len(out["joints"]) == n == (6 if rel == UR5 else 7)
    for key, ref in (("M", M), ("C", C), ("G", G)):
        assert_allclose(out[key], ref, rtol=0, atol=1e-12 * np.abs(ref).max(), err_msg=f"{rel}: {key}")
    assert out["closed_form"]["kind"] == "not applicable" and out["difference"] is None


@pytest.mark.parametrize("rel,lock", [(UR5, ()), (PANDA, FINGERS)], ids=["ur5", "panda"])
def test_model_command_identities(rel, lock):
    out = scorbot("model", "--urdf", str(example_robot_data_urdf(rel)), *(LOCK_ARGS if lock else []),
                  "--states", "300", "--json")  # fmt: skip
    m = pinocchio_direct(rel, lock)
    assert out["n_joints"] == m.nv and [j["name"] for j in out["joints"]] == list(m.names)[1:]
    assert [x["name"] for x in out["locked"]] == list(lock) and all(x["position"] == 0.0 for x in out["locked"])
    assert_allclose(out["total_mass"], sum(i.mass for i in m.inertias), rtol=1e-12, err_msg="total mass [kg]")
    c = out["consistency"]
    assert {r["quantity"] for r in c["rows"]} >= {"M (CRBA)", "dM/dt", "ABA", "RNEA", "RNEA (random ddq)"}
    for r in c["rows"]:
        assert r["max_rel"] < 1e-10, f"{rel}: {r['quantity']} vs {r['reference']}: {r['max_rel']:.3e} relative"
    assert c["mass_matrix"]["min_eigenvalue"] > 0, "M positive definite"
    assert c["mass_matrix"]["max_asymmetry"] == 0.0
    assert c["skew_residual"]["pinocchio"] < 1e-10, "dM/dt - 2C skew [kg m^2/s]"


@pytest.mark.parametrize("rel,lock", [(UR5, ()), (PANDA, FINGERS)], ids=["ur5", "panda"])
def test_coupling_command(rel, lock):
    out = scorbot("coupling", "--urdf", str(example_robot_data_urdf(rel)), *(LOCK_ARGS if lock else []),
                  "--bound-samples", "300", "--json")  # fmt: skip
    m = pinocchio_direct(rel, lock)
    n = m.nv
    c = reference_center(m.lowerPositionLimit, m.upperPositionLimit, 0.1)
    assert out["reference"]["center"] == c.tolist() and out["nominal"] == c.tolist()
    t, q, dq, ddq = sine_trajectory(0.1, 2.5132 / (2 * np.pi), n=n, center=c)
    d = m.createData()
    tau = np.array([pin.rnea(m, d, q[k], dq[k], ddq[k]) for k in range(0, len(t))])
    peak_tau = np.abs(tau).max(axis=0)
    rms_tau = np.sqrt(np.mean(tau**2, axis=0))
    assert_allclose([j["peak"]["tau"] for j in out["joints"]], peak_tau, rtol=1e-12, err_msg="peak tau [N m]")
    assert_allclose([j["rms"]["tau"] for j in out["joints"]], rms_tau, rtol=1e-12, err_msg="rms tau [N m]")
    for j in out["joints"]:
        assert_allclose(j["peak_ratio_R_tau"], j["peak"]["R"] / j["peak"]["tau"], rtol=1e-14)
        assert_allclose(j["rms_ratio_R_tau"], j["rms"]["R"] / j["rms"]["tau"], rtol=1e-14)
        assert j["peak"]["R"] <= sum(j["peak"][k] for k in ("inertial", "mismatch", "velocity", "gravity")) * (
            1 + 1e-12
        ), "|R| <= sum of its parts' peaks"
    b = out["bounds"]
    lam = b["eq4"]["M_ii_over_joint_range"]
    assert np.all(np.array(lam["lambda_l"]) > 0) and np.all(np.array(lam["lambda_h"]) >= lam["lambda_l"])
    assert len(b["eq5"]["rho_u"]) == n and np.all(np.array(b["eq5"]["rho_u"]) > 0)


@pytest.fixture(scope="module")
def panda():
    return load_model(example_robot_data_urdf(PANDA), geometry=False, lock=list(FINGERS), chain=True)


def test_split_is_row_i_of_eq1_for_n_joints(panda):
    """Eq. 2 summed with R_i of eq. 3 equals row i of eq. 1 (RNEA) on 7 joints; R_i = 0 when only
    joint i moves and the others sit at the nominal configuration (the frozen split's local model)."""
    dyn = Dynamics(panda, threads=1)
    c = reference_center(panda.lower, panda.upper, 0.3)
    split = Split(nominal=tuple(c))
    t, q, dq, ddq = sine_trajectory(0.3, np.linspace(0.2, 0.8, 7), duration=1.0, rate=200.0, n=7, center=c)
    res = decentralize(dyn, split, q, dq, ddq)
    tau = dyn.rnea(q, dq, ddq)
    assert_allclose(res.lhs(dq, ddq), tau, rtol=0, atol=1e-12 * np.abs(tau).max(), err_msg="eq. 2 vs eq. 1")
    for i in range(7):
        qi, dqi, ddqi = np.tile(c, (len(t), 1)), np.zeros_like(q), np.zeros_like(q)
        qi[:, i], dqi[:, i], ddqi[:, i] = q[:, i], dq[:, i], ddq[:, i]
        R = decentralize(dyn, split, qi, dqi, ddqi).R[:, i]
        assert np.abs(R).max() < 1e-12 * np.abs(tau).max(), f"joint {i + 1}: R_i = {np.abs(R).max():.3e} N m"


def test_two_joint_grids_refuse_n_joints(panda):
    """The sweep and grid bounds are 2-joint grids: a 7-joint split is refused, not mis-shaped."""
    from toolkit.coupling import coupling_sweep, fu_bound, inertia_bounds
    from toolkit.errors import InputError

    dyn, split = Dynamics(panda, threads=1), Split(nominal=(0.0,) * 7)
    for call in (
        lambda: coupling_sweep(dyn, split, [0.1], [0.4]),
        lambda: inertia_bounds(dyn, split, panda.lower, panda.upper),
        lambda: fu_bound(dyn, split, {"q_lo": panda.lower, "q_hi": panda.upper, "V": 1.0, "A": 1.0}),
    ):
        with pytest.raises(InputError, match="grids 2 joints; this split has 7"):
            call()


def test_lock_position_is_pinocchios_reduced_model(panda):
    """A finger locked at 0.03 m: frames and dynamics equal buildReducedModel's at that position."""
    robot = load_model(example_robot_data_urdf(PANDA), geometry=False, lock=[f"{FINGERS[0]}=0.03", FINGERS[1]])
    assert robot.locked == ((FINGERS[0], 0.03), (FINGERS[1], 0.0))
    ref = pinocchio_direct(PANDA, FINGERS[:1], 0.03)
    ref = pin.buildReducedModel(ref, [ref.getJointId(FINGERS[1])], pin.neutral(ref))
    q = np.linspace(-0.5, 0.5, 7) - 1.0 * (np.arange(7) == 3)
    d1, d2 = robot.model.createData(), ref.createData()
    pin.framesForwardKinematics(robot.model, d1, q)
    pin.framesForwardKinematics(ref, d2, q)
    fid = robot.model.getFrameId("panda_leftfinger")
    assert_allclose(d1.oMf[fid].translation, d2.oMf[ref.getFrameId("panda_leftfinger")].translation, atol=1e-15)
    assert_allclose(pin.crba(robot.model, d1, q), pin.crba(ref, d2, q), rtol=0, atol=1e-14)
    assert not np.allclose(pin.crba(panda.model, panda.model.createData(), q)[6, 6], pin.crba(ref, d2, q)[6, 6])


def test_identities_on_twelve_joints(tmp_path):
    """The consistency table (Pinocchio against its identities) on a 12-joint chain with mixed axes."""
    from test_hostile_chain import chain_urdf

    p = tmp_path / "chain12.urdf"
    p.write_text(chain_urdf(12))
    robot = load_model(p, geometry=False, chain=True)
    rep = consistency_check(robot, n=200, seed=3)
    assert rep.n_joints == 12 and rep.closed_form.startswith("not applicable")
    for r in rep.rows:
        assert r.max_rel < 1e-10, f"{r.quantity} vs {r.reference}: {r.max_rel:.3e}"
    assert rep.spd["min_eigenvalue"] > 0 and rep.skew["pinocchio"] < 1e-10


@pytest.mark.parametrize(
    "rel,lock", [(UR5, ()), ("xarm_description/urdf/xarm7.urdf", ()), (PANDA, FINGERS)], ids=["ur5", "xarm7", "panda"]
)
def test_meshes_resolve_inside_the_package(rel, lock):
    path = example_robot_data_urdf(rel)
    robot = load_model(path, geometry=True, lock=list(lock), chain=True)
    root = package_root(path).resolve()
    xml = path.read_text()
    for gm, tag in ((robot.visual_model, "visual"), (robot.collision_model, "collision")):
        meshes = [g.meshPath for g in gm.geometryObjects if "/" in g.meshPath]  # primitives: "BOX", ...
        in_xml = sum("<mesh" in part.split(f"</{tag}>")[0] for part in xml.split(f"<{tag}")[1:])
        assert len(meshes) == in_xml > 0, f"{rel}: {len(meshes)} {tag} meshes loaded, the URDF has {in_xml}"
        for m in meshes:
            assert m.startswith(str(root) + "/") and os.path.isfile(m), f"{rel}: {m} not a file inside {root}"


def test_scorbot_numbers_unchanged():
    """The bundled Scorbot: coupling and dynamics as printed before the n-joint generalization."""
    out = scorbot("coupling", "--json", "--bound-samples", "0")
    before = {  # scorbot coupling --json at commit fc23fed: (peak tau, peak R, rms R) [N m]
        "shoulder": (62.58327005129589, 0.8715799805784271, 0.484371496342137),
        "elbow": (15.191359209423156, 0.8743666901850937, 0.4838927868643293),
    }
    for j in out["joints"]:
        got = (j["peak"]["tau"], j["peak"]["R"], j["rms"]["R"])
        assert_allclose(got, before[j["name"]], rtol=1e-14, err_msg=f"{j['name']}: coupling changed")
    d = scorbot("dynamics", "--q", "0.3", "-0.2", "--dq", "1", "2", "--json")
    assert_allclose(d["M"], [[2.8811149975547137, 1.0362469987773568], [1.0362469987773568, 0.6034789999999999]],
                    rtol=1e-14, err_msg="M [kg m^2]")  # fmt: skip
    assert_allclose(d["G"], [58.480504909684, 14.367202448861438], rtol=1e-14, err_msg="G [N m]")
    assert d["closed_form"]["kind"] == "eq40"


def test_reference_center_rule():
    """c_i = 0 where 0 +- A fits joint i's limits, else the middle of its range (the Scorbot's
    shoulder, [-0.6109, 2.2689] rad, at A = 1.2 rad); q_d then stays inside the limits."""
    lo, hi = np.array([-0.6108652381980153, -2.2689280275926285]), np.array([2.2689280275926285] * 2)
    assert_allclose(reference_center(lo, hi, 0.1), [0.0, 0.0], atol=0, err_msg="the paper's reference")
    c = reference_center(lo, hi, 1.2)
    assert_allclose(c, [(lo[0] + hi[0]) / 2, 0.0], rtol=1e-15, err_msg="shoulder shifted, elbow at 0")
    _, q, _, _ = sine_trajectory(1.2, 0.4, duration=2.5, n=2, center=c)
    assert np.all(q >= lo) and np.all(q <= hi), "q_d inside the limits [rad]"
    out = scorbot("coupling", "--amplitude", "1.2", "--bound-samples", "0", "--json")
    assert_allclose(out["reference"]["center"], c, rtol=1e-15, err_msg="the command's center [rad]")
    assert out["nominal"] == out["reference"]["center"], "the frozen split's nominal is the center"
