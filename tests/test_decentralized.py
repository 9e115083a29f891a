"""The decentralized split (eqs. 2-3): eq. 2 reproduces row i of eq. 1 for any split."""

import json

import numpy as np
import pytest
from inprocess import scorbot_here
from numpy.testing import assert_allclose

from toolkit import InputError
from toolkit.closed_form import planar2r_point_masses
from toolkit.coupling import check_nominal, coupling_on_reference, coupling_sweep, sine_trajectory
from toolkit.decentralized import PARTS, Split, decentralize
from toolkit.friction import LuGre
from toolkit.sampling import random_states

SPLITS = [
    Split("frozen"),
    Split("frozen", (0.7, -1.2)),
    Split("constant"),
    Split("constant", M_nominal=(2.0, 0.5)),
    Split("frozen", coriolis="printed"),
    Split("constant", (0.3, 0.4), coriolis="printed"),
]


@pytest.mark.parametrize("split", SPLITS, ids=lambda s: f"{s.kind}-{s.nominal}-{s.coriolis}")
def test_eq2_reproduces_eq1(dyn, scorbot, split):
    """M_i q_i'' + C_i q_i' + G_i + R_i + F_fi + F_di = (M q'' + C q' + G + F_f + F_d)_i, <= 1e-10
    relative to the largest torque, with LuGre friction and a disturbance; Pinocchio's dynamics."""
    q, dq = random_states(scorbot, 2000, seed=5)
    rng = np.random.default_rng(6)
    ddq = rng.uniform(-20, 20, q.shape)
    Ff = LuGre().force(dq, rng.uniform(-1e-5, 1e-5, q.shape))
    Fd = rng.uniform(-1, 1, q.shape)
    res = decentralize(dyn, split, q, dq, ddq, friction=Ff, disturbance=Fd)
    C = dyn.coriolis(q, dq) if split.coriolis == "christoffel" else None
    if C is None:
        from toolkit.closed_form import eq40_coriolis_printed

        C = eq40_coriolis_printed(q, dq)
    eq1 = np.einsum("nij,nj->ni", dyn.mass_matrix(q), ddq) + np.einsum("nij,nj->ni", C, dq) + dyn.gravity(q) + Ff + Fd
    scale = np.abs(eq1).max()
    assert_allclose(res.lhs(dq, ddq), eq1, rtol=0, atol=1e-10 * scale, err_msg="eq. 2 vs row i of eq. 1")
    assert_allclose(res.tau, eq1, rtol=0, atol=1e-10 * scale, err_msg="tau of the split vs eq. 1")
    assert_allclose(res.R, sum(res.parts[p] for p in PARTS), rtol=0, atol=1e-12 * scale)


def test_frozen_split_local_parts_are_the_frozen_dynamics(dyn):
    """Frozen at q̄ = (0.2, -0.3): M_1 = M_11(q̄2), M_2 = M_22, G_1 = G_1(q1, q̄2), G_2 = G_2(q̄1, q2), C_i = 0."""
    q = np.array([[0.5, 0.1], [-0.3, 1.0]])
    res = decentralize(dyn, Split("frozen", (0.2, -0.3)), q, np.ones_like(q), np.zeros_like(q))
    M_nom = dyn.mass_matrix(np.array([0.0, -0.3]))
    assert_allclose(res.M_local[:, 0], M_nom[0, 0], rtol=1e-14, err_msg="M_1 = M_11 at q2 = q̄2")
    assert_allclose(res.M_local[:, 1], M_nom[1, 1], rtol=1e-14, err_msg="M_2 = M_22 (constant)")
    assert_allclose(res.G_local[:, 0], dyn.gravity(np.array([[0.5, -0.3], [-0.3, -0.3]]))[:, 0], rtol=1e-14)
    assert_allclose(res.G_local[:, 1], dyn.gravity(np.array([[0.2, 0.1], [0.2, 1.0]]))[:, 1], rtol=1e-14)
    assert_allclose(res.C_local, 0.0, atol=1e-15, err_msg="C_ii vanishes with the other joint at rest")


def test_closed_form_split_equals_pinocchio_split(dyn):
    """The sweep runs on the closed form for speed; on the paper's reference it equals the split
    computed with Pinocchio to 1e-12 of the torque scale."""
    _, q, dq, ddq = sine_trajectory(0.1, 0.4, 10.0)
    for split in (Split(), Split("constant"), Split("frozen", (1.0, 0.5))):
        a = decentralize(dyn, split, q, dq, ddq)
        b = decentralize(planar2r_point_masses(), split, q, dq, ddq)
        for part in PARTS:
            assert_allclose(a.parts[part], b.parts[part], rtol=0, atol=1e-12 * np.abs(a.tau).max(), err_msg=part)


def test_sweep_agrees_with_single_reference():
    arm, split = planar2r_point_masses(), Split()
    sw = coupling_sweep(arm, split, [0.05, 0.1], [0.2, 0.4], duration=2.0)
    rep = coupling_on_reference(arm, split, 0.1, 0.4, duration=2.0)
    assert_allclose(sw.ratio[1, 1], rep.peak_ratio, rtol=1e-12, err_msg="sweep cell vs single reference")
    assert_allclose(sw.peak["inertial"][1, 1], rep.peak["inertial"], rtol=1e-12)


def test_bad_inputs(scorbot):
    arm = planar2r_point_masses()
    with pytest.raises(InputError, match="outside the joint limits"):
        check_nominal(scorbot, (3.0, 0.0))
    with pytest.raises(InputError, match="finite"):
        check_nominal(scorbot, (np.nan, 0.0))
    with pytest.raises(InputError, match="shapes differ"):
        decentralize(arm, Split(), np.zeros((5, 2)), np.zeros((4, 2)), np.zeros((5, 2)))
    with pytest.raises(InputError, match="shape"):
        decentralize(arm, Split(), np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((5, 3)))
    for bad in (0.0, -0.1, np.inf, np.nan):
        with pytest.raises(InputError, match="amplitude"):
            sine_trajectory(bad, 0.4)
        with pytest.raises(InputError, match="frequency"):
            sine_trajectory(0.1, bad)
    with pytest.raises(InputError, match="split kind"):
        Split("magic")


def _cli(*args):
    return scorbot_here(["coupling", *args])  # in this process: tests/inprocess.py


def test_cli_coupling_json():
    res = _cli("--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert set(out) >= {"reference", "nominal", "coriolis", "joints"}
    assert out["reference"]["amplitude"] == 0.1 and out["reference"]["rate"] == 1000.0
    assert [j["name"] for j in out["joints"]] == ["shoulder", "elbow"]
    for j in out["joints"]:
        assert set(j["peak"]) == set(j["rms"]) == {"tau", "R", "inertial", "mismatch", "velocity", "gravity"}
        assert_allclose(j["peak_ratio_R_tau"], j["peak"]["R"] / j["peak"]["tau"], rtol=1e-12)
    rep = coupling_on_reference(planar2r_point_masses(), Split())
    assert_allclose([j["peak"]["R"] for j in out["joints"]], rep.peak["R"], rtol=1e-12, err_msg="CLI vs library")


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--nominal", "5", "0"], "outside the joint limits"),
        (["--nominal", "nan", "0"], "finite"),
        (["--amplitude", "0"], "--amplitude must be"),
        (["--amplitude", "-inf"], "--amplitude must be"),
        (["--frequency", "-2"], "--frequency must be"),
        (["--coriolis", "other"], "invalid choice"),
    ],
)
def test_cli_coupling_bad_input(args, needle):
    res = _cli(*args)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert needle in res.stderr and "Traceback" not in res.stderr
