"""The batch engine on arms of n != 2 joints: the compiled serial chain (toolkit/batch/_plant_chain.py)
against the reference path (the same loop with Pinocchio's ABA), and the defaults' rules.

The Panda (fingers locked, 7 joints) with BSMC and PD; a short window keeps the compiles few (one
loop per law, plant and joint count). The whole survey of every law on the UR5 and the Panda over
10 s is ``python analyses/bench_chain_engine.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from toolkit.batch import batch_structure, simulate_batch
from toolkit.batch.structure import CHAIN_RTOL
from toolkit.loading import reference_offset
from toolkit.model import load_model
from toolkit.robots import ERD_ARMS, example_robot_data_urdf
from toolkit.spec import extend_joints


def _arm(name):
    rel, lock = next((p, lk) for n, p, lk in ERD_ARMS if n == name)
    return load_model(example_robot_data_urdf(rel), geometry=False, lock=list(lock) or None, chain=True)


@pytest.fixture(scope="module")
def panda():
    return batch_structure(_arm("panda"))


def test_the_chain_plant_is_checked_against_pinocchio_when_a_batch_starts(panda):
    """batch_structure of a 7-joint arm compares the compiled chain's M, C v + G and G with
    Pinocchio's at 32 random states (relative to the largest entry)."""
    assert panda.planar is None and panda.robot.model.nv == 7
    for k in ("M", "nle", "G"):
        assert panda.check[k] <= CHAIN_RTOL, f"{k}: {panda.check[k]:.2e} > {CHAIN_RTOL:g}"


@pytest.mark.parametrize("law", ["pd", "bsmc"])
def test_both_engines_agree_on_the_panda(panda, law):
    """The kernels (compiled chain) and the reference path (Pinocchio's ABA) give the same run to
    1e-10 rad over 0.4 s: same stop, same states and torques (the laws' default gains by the
    declared rule; BSMC leaves the funnel on the Panda later, at 0.456 s, and diverges between the
    engines only in its last ~10 steps before that, where |xi| -> 1 amplifies every ulp)."""
    p = {"duration": 0.4}
    a = simulate_batch(panda, p, law, engine="numba", traces=1)
    b = simulate_batch(panda, p, law, engine="pinocchio", traces=1)
    assert a.stop_step.tolist() == b.stop_step.tolist() == [400], f"stops {a.stop_step}, {b.stop_step}"
    dq = float(np.nanmax(np.abs(a.traces.q - b.traces.q)))
    du = float(np.nanmax(np.abs(a.traces.u - b.traces.u)))
    assert dq <= 1e-10, f"{law}: max |q_kernels - q_reference| = {dq:.2e} rad"
    assert du <= 1e-7, f"{law}: max |u_kernels - u_reference| = {du:.2e} N m"
    assert a.traces.q.shape[-1] == 7 and a.metrics["max_abs_xi"].shape == (1, 7), "per-joint traces and metrics"


def test_defaults_for_another_arm_follow_the_declared_rules(panda):
    """Per-joint defaults: the Scorbot's (v1, v2) become (v1, v2, v2, ...); the reference offset is 0
    where the sine and funnel fit in the limits, else the limits' middle (the Panda's joint 4,
    whose range [-3.07, -0.07] rad excludes 0); no friction unless given."""
    assert extend_joints([70.0, 50.0], 4) == [70.0, 50.0, 50.0, 50.0], "two values on four joints"
    assert extend_joints([3.0], 3) == [3.0, 3.0, 3.0], "one value on every joint"
    assert extend_joints([70.0, 50.0], 1) == [70.0], "one joint takes the first"
    robot = panda.robot
    off = reference_offset(robot, [0.1] * 7, [0.25] * 7)
    lo, hi = robot.lower, robot.upper
    expect = np.where((lo + 0.35 <= 0) & (hi - 0.35 >= 0), 0.0, 0.5 * (lo + hi))
    np.testing.assert_allclose(off, expect, rtol=0, atol=1e-15, err_msg="reference offset rule")
    assert off[3] == pytest.approx(0.5 * (lo[3] + hi[3])), "joint 4's offset is its limits' middle"
    r = simulate_batch(panda, {"duration": 0.01}, "pd")
    assert float(r.params["friction"][0]) == 0.0, "no friction on an arm the scenario gives none for"
    np.testing.assert_allclose(r.params["q0"][0] - r.params["ref_offset"][0], extend_joints([-0.05, 0.05], 7))


def _panda_scenario(law="pd", duration=0.2):
    from toolkit.scenario import paper_scenario

    rel = next(p for n, p, _ in ERD_ARMS if n == "panda")
    sc = paper_scenario(law).set("robot.urdf", str(example_robot_data_urdf(rel)))
    for j in ("panda_finger_joint1", "panda_finger_joint2"):
        sc = sc.set(f"robot.lock.{j}", 0.0)
    return sc.set("duration", duration)


def test_a_scenario_runs_on_the_panda_on_both_engines_with_its_rules_recorded():
    """scorbot simulate's path (toolkit.runner.run) on the Panda, fingers locked by robot.lock: the
    record has 7 joints, both engines agree to 1e-10 rad, and the scenario in the record states the
    rules that gave the other arm its values (the Scorbot's two-joint values extended, the
    reference's offset inside the limits, no friction)."""
    from toolkit.runner import run

    sc = _panda_scenario()
    a, b = run(sc, engine="kernels"), run(sc, engine="pinocchio")
    assert a.q.shape == b.q.shape == (201, 7), f"record shapes {a.q.shape}, {b.q.shape}"
    dq = float(np.max(np.abs(a.q - b.q)))
    assert dq <= 1e-10, f"max |q_kernels - q_reference| = {dq:.2e} rad"
    recorded = a.meta["scenario"]
    assert "serial chain" in a.meta["integrator"]["engine"], a.meta["integrator"]["engine"]
    assert recorded["plant"]["friction"]["model"]["source"].startswith("choice: no friction"), "friction rule"

    def source(leaf, i):  # one string when every joint's is the same
        s = leaf["source"]
        return s if isinstance(s, str) else s[i]

    assert "for 7 joints" in source(recorded["initial"]["q"], 6), source(recorded["initial"]["q"], 6)
    assert "reference_offset" in source(recorded["reference"]["offset"], 3), "the offset rule is named"
    assert set(recorded["robot"]["lock"]) == {"panda_finger_joint1", "panda_finger_joint2"}, "locks recorded"


def test_a_per_joint_value_of_the_wrong_length_is_refused_in_one_line():
    """Per-joint keys take 1 to 12 values when set; building the run for its arm refuses a count
    that is neither 1, the arm's n, nor a two-joint default to extend."""
    from toolkit.errors import InputError
    from toolkit.runner import build
    from toolkit.scenario import paper_scenario

    with pytest.raises(InputError, match=r"initial\.q: 3 values for an arm of 2 joints"):
        build(paper_scenario("pd").set("initial.q", [0.01, 0.02, 0.03]))
    with pytest.raises(InputError, match=r"initial\.q: 2 values for an arm of 7 joints"):
        build(_panda_scenario().set("initial.q", [0.01, 0.02]))


def test_the_replay_loads_the_arm_with_the_records_locks(tmp_path):
    """A record of the Panda replays on its 7-joint model: the locked fingers come from the
    record's scenario (robot.lock), the model from the URDF whose SHA-256 it recorded."""
    from toolkit.replay import model_for_records
    from toolkit.runner import run

    rec = run(_panda_scenario(duration=0.01), engine="kernels")
    robot = model_for_records({"panda": rec})
    assert robot.model.nq == 7 and robot.urdf_sha256 == rec.meta["plant"]["urdf_sha256"], "the recorded arm"
