"""The run commands on arms of n joints, as a user types them (subprocesses): `scorbot scenario`,
`simulate` (kernels engine) and `replay` on the UR5 (6 joints) and the Panda (7, fingers locked
with --lock). References: the arm's joint count from Pinocchio's own loader and the record's own
arrays (the replay), the run's numbers against the same run through the Python API."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
from inprocess import scorbot_here

from toolkit.record import load_record
from toolkit.robots import example_robot_data_urdf

UR5 = str(example_robot_data_urdf("ur_description/urdf/ur5_robot.urdf"))
PANDA = str(example_robot_data_urdf("panda_description/urdf/panda.urdf"))
LOCK = ["--lock", "panda_finger_joint1", "--lock", "panda_finger_joint2=0.01"]


def scorbot(*args, ok=True):
    res = scorbot_here(args)  # in this process: tests/inprocess.py
    if ok:
        assert res.returncode == 0, f"exit {res.returncode}: {res.stderr}"
    return res


@pytest.mark.parametrize("urdf,lock,n", [(UR5, [], 6), (PANDA, LOCK, 7)], ids=["ur5", "panda"])
def test_simulate_and_replay_an_arm(tmp_path, urdf, lock, n):
    """simulate (PD, 0.2 s, kernels) writes a record of the arm's n joints equal to the reference
    path's to 1e-10 rad; the record replays into a self-contained HTML page."""
    assert pin.buildModelFromUrdf(urdf).nv == n + (2 if lock else 0), "the arm as Pinocchio loads it"
    k, r = tmp_path / "k.npz", tmp_path / "r.npz"
    common = ["--urdf", urdf, *lock, "--controller", "pd", "--duration", "0.2"]
    scorbot("simulate", *common, "--engine", "kernels", "--out", str(k))
    scorbot("simulate", *common, "--out", str(r))
    a, b = load_record(k), load_record(r)
    assert a.q.shape == (201, n), f"record of {n} joints, got {a.q.shape}"
    dq = float(np.max(np.abs(a.q - b.q)))
    assert dq <= 1e-10, f"kernels against the reference path: max |dq| = {dq:.2e} rad"
    html = tmp_path / "replay.html"
    out = json.loads(scorbot("replay", str(k), "--html", str(html), "--json").stdout)
    assert html.is_file() and html.stat().st_size == out["size_bytes"] > 0, "the replay page is written"
    assert out["duration"] == pytest.approx(0.2), f"animation of the run's 0.2 s, got {out['duration']}"


def test_scenario_shows_the_arms_values_and_refuses_a_wrong_count():
    """scorbot scenario on the Panda prints 7 values per joint key (with the rule in their
    provenance); a per-joint value of 3 on 7 joints is one line, exit 2."""
    sc = json.loads(scorbot("scenario", "--urdf", PANDA, *LOCK, "--json").stdout)
    assert len(sc["initial"]["q"]["value"]) == 7 and len(sc["funnel"]["rho_0"]["value"]) == 7, "7 joints"
    assert sc["robot"]["lock"]["panda_finger_joint2"]["value"] == 0.01, "the stated lock position"
    bad = scorbot("scenario", "--urdf", PANDA, *LOCK, "--set", "initial.q=[0.1,0.2,0.3]", ok=False)
    lines = bad.stderr.strip().splitlines()
    assert bad.returncode == 2 and len(lines) == 1, f"exit {bad.returncode}: {bad.stderr}"
    assert "initial.q: 3 values for an arm of 7 joints" in lines[0], lines[0]


def test_a_study_on_the_panda_with_per_joint_keys(tmp_path):
    """scorbot study run on the Panda: a grid of PD's omega_n and random axes on single joints
    (initial.q[4], initial.q[6]: joint i of a per-joint key, 1-based); the store has 7 columns per
    metric, and each row's max |xi| equals the same run made alone from its scenario (the study's
    own scenario of run k through toolkit.runner.run, kernels)."""
    import pyarrow.parquet as pq

    from toolkit.runner import run
    from toolkit.study import StudySpec

    spec = tmp_path / "panda.toml"
    spec.write_text(
        f"""[study]
name = "panda pd"
runs = 2
seed = 1

[base]
"controller.name" = "pd"
"robot.urdf" = "{PANDA}"
"robot.lock.panda_finger_joint1" = 0.0
"robot.lock.panda_finger_joint2" = 0.0
duration = 0.2

[grid]
"controller.omega_n" = [10.0, 20.0]

[random]
"initial.q[4]" = {{ uniform = [-1.53, -1.51] }}
"initial.q[6]" = {{ uniform = [1.86, 1.88] }}
"""
    )
    out = tmp_path / "store"
    scorbot("study", "run", str(spec), "--out", str(out))
    t = pq.read_table(out / "chunks").to_pylist()
    assert len(t) == 4 and all(r["completed"] for r in t), f"{len(t)} rows, completed {[r['completed'] for r in t]}"
    assert {f"max_abs_xi_{i}" for i in range(1, 8)} <= set(t[0]), "one column per joint"
    st = StudySpec.from_toml(spec.read_text(), check=False)
    for r in sorted(t, key=lambda r: r["run"]):
        sc = st.scenario(r["run"])
        assert float(sc.initial.q[3]) == r["initial.q[4]"], "the drawn value is joint 4's"
        alone = run(sc, engine="kernels").meta["metrics"]["values"]["max_abs_xi"]
        got = [r[f"max_abs_xi_{i}"] for i in range(1, 8)]
        assert np.allclose(got, alone, rtol=0, atol=1e-12), f"run {r['run']}: {got} vs {alone}"
