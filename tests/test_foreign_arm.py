"""Any 2-DoF arm, end to end: example-robot-data's double pendulum through `model`,
`coupling`, `simulate` with every registered law, and `replay`, each as the real command."""

import json

import numpy as np
import pytest
from inprocess import scorbot_here

from toolkit.controllers import LAWS
from toolkit.record import load_record
from toolkit.robots import example_robot_data_urdf


def cli(*args, cwd=None):
    return scorbot_here(args, cwd=cwd)  # in this process: tests/inprocess.py


@pytest.fixture(scope="module")
def urdf():
    return str(example_robot_data_urdf("double_pendulum"))


def test_model_and_coupling(urdf):
    res = cli("model", "--urdf", urdf, "--states", "200", "--json")
    assert res.returncode == 0, res.stderr
    res = cli("coupling", "--urdf", urdf, "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    peaks = [j["peak"]["tau"] for j in out["joints"]]
    assert all(np.isfinite(p) and p > 0 for p in peaks), peaks


@pytest.mark.parametrize("name", sorted(LAWS))
def test_simulate_every_law(tmp_path, urdf, name):
    """Each law makes a valid record on the pendulum: complete, or stopped by the law with its
    reason (the paper's gains need not carry over; results are reported, not tuned here). The
    plant has no friction unless asked (Table 1's LuGre is the Scorbot's) and M_n comes from the
    pendulum's own model."""
    out = tmp_path / f"{name}.npz"
    res = cli("simulate", "--controller", name, "--urdf", urdf, "--duration", "0.2", "--out", str(out), "--json")
    assert res.returncode in (0, 3), res.stderr
    rec = load_record(out)
    assert rec.meta["scenario"]["plant"]["friction"]["model"]["value"] == "none"
    assert rec.complete or "left the funnel" in rec.meta["stop_reason"], rec.meta["stop_reason"]
    assert np.isfinite(rec.u).all() and np.isfinite(rec.q).all()
    M_n = rec.meta["controller"].get("parameters", {}).get("M_n")
    if M_n is not None:
        assert "double_pendulum.urdf" in M_n["source"], "M_n is computed from the model loaded"


def test_friction_on_a_light_arm_gets_stable_substeps(tmp_path, urdf):
    """Table 1's LuGre on the pendulum's tiny inertia: the plant chooses its substeps by the rule
    (the stiff bristle and viscous terms against the lightest inertia) and the run stays finite
    (with one RK4 substep it diverges within milliseconds)."""
    out = tmp_path / "fr.npz"
    res = cli(
        "simulate",
        "--controller",
        "pd",
        "--urdf",
        urdf,
        "--duration",
        "0.2",
        "--set",
        "plant.friction.model=lugre",
        "--out",
        str(out),
    )
    assert res.returncode == 0, res.stderr
    rec = load_record(out)
    assert rec.complete and rec.meta["integrator"]["substeps"] > 1, rec.meta["integrator"]
    assert "lambda_min" in rec.meta["plant"]["substeps_rule"]
    one = tmp_path / "one.npz"
    res = cli(
        "simulate",
        "--controller",
        "pd",
        "--urdf",
        urdf,
        "--duration",
        "0.2",
        "--set",
        "plant.friction.model=lugre",
        "--set",
        "plant.integrator.substeps=1",
        "--out",
        str(one),
    )
    bad = load_record(one)
    assert res.returncode == 3 and not bad.complete, "with one substep the explicit stages are unstable"


def test_replay_with_meshes(tmp_path, urdf):
    out = tmp_path / "pd.npz"
    assert cli("simulate", "--controller", "pd", "--urdf", urdf, "--duration", "0.5", "--out", str(out)).returncode == 0
    html = tmp_path / "replay.html"
    res = cli("replay", str(out), "--html", str(html), "--json")
    assert res.returncode == 0, res.stderr
    assert html.is_file() and html.stat().st_size > 10_000
