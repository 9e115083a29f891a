"""Models the model commands must refuse, and bad options for n joints: each one line on stderr,
exit status 2, no traceback (as subprocesses). Reference: the reason the model has (a branched
tree, a floating base, 13 joints, ...), named in the line; and the cases next to each boundary
that must load (12 joints, a lock position on the limit)."""

from __future__ import annotations

import pytest
from inprocess import scorbot_here

from toolkit.model import load_model
from toolkit.robots import example_robot_data_urdf, repeated_chain_urdf

chain_urdf = repeated_chain_urdf


def run(*args, cwd=None):
    return scorbot_here(args, cwd=cwd)  # in this process: tests/inprocess.py


def one_line_exit2(res, needle):
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2, f"exit {res.returncode}, stderr: {res.stderr}"
    assert len(lines) == 1, f"expected one error line, got: {res.stderr}"
    assert "Traceback" not in res.stderr and res.stdout == ""
    assert needle in lines[0], f"{needle!r} not in: {lines[0]}"


@pytest.fixture()
def files(tmp_path):
    out = {}
    for name, xml in (
        ("branched", chain_urdf(3, branch=True)),
        ("floating", chain_urdf(3, floating=True)),
        ("chain13", chain_urdf(13)),
        ("chain12", chain_urdf(12)),
        ("limited", chain_urdf(3, first_limits=(0.5, 1.0))),
    ):
        (tmp_path / f"{name}.urdf").write_text(xml)
        out[name] = str(tmp_path / f"{name}.urdf")
    return out


ERD = {"panda": "panda_description/urdf/panda.urdf", "ur5": "ur_description/urdf/ur5_robot.urdf"}
FINGERS = ["--lock", "panda_finger_joint1", "--lock", "panda_finger_joint2"]

CASES = [  # (file, command and options, needle of the one line)
    ("branched", ["model"], "a tree with branches, not a serial chain: moving joints 'j2' and 'jb'"),
    ("floating", ["model"], "joint 'free' is a floating base"),
    ("chain13", ["model"], "a serial chain of 13 joints, above the cap of 12"),
    ("chain13", ["dynamics", "--q", "0", "--dq", "0"], "above the cap of 12"),
    ("chain13", ["coupling"], "above the cap of 12"),
    ("panda", ["model", "--lock", "nope"], "no joint named 'nope' to lock"),
    ("panda", ["model", "--lock", "panda_finger_joint1=0.05", "--lock", "panda_finger_joint2"],
     "lock position panda_finger_joint1=0.05 m is outside the joint's limits [0, 0.04] m"),
    ("limited", ["model", "--lock", "j1=0.4"], "lock position j1=0.4 rad is outside the joint's limits [0.5, 1] rad"),
    ("panda", ["model"], "joint 'panda_finger_joint1' is prismatic"),
    ("panda", ["model", "--lock", "panda_finger_joint1"], "joint 'panda_finger_joint2' is prismatic"),
    ("panda", ["model", "--lock", "panda_hand_joint"], "joint 'panda_hand_joint' is fixed; there is nothing to lock"),
    ("panda", ["model", *FINGERS, "--lock", "panda_finger_joint1"], "joint 'panda_finger_joint1' is locked twice"),
    ("panda", ["model", "--lock", "panda_finger_joint1=abc"], "the position is not a number"),
    ("panda", ["model", "--lock", "panda_finger_joint1=nan"], "the position must be finite"),
    ("panda", ["model", "--lock", "=1"], "--lock needs a joint name"),
    ("ur5", ["dynamics", "--q", "0", "0", "--dq", "0", "0"], "--q needs 6 numbers (one per joint of ur5_robot.urdf)"),
    ("ur5", ["coupling", "--amplitude", "0.1", "0.2"], "--amplitude needs 1 value (for every joint) or 6"),
    ("ur5", ["coupling", "--sweep"], "--sweep runs on the planar 2R closed form"),
    ("ur5", ["coupling", "--coriolis", "printed"], "the printed C of eq. 40 is a 2-joint matrix"),
    ("ur5", ["coupling", "--nominal", "0", "0"], "nominal configuration must be 6 finite angles"),
    ("ur5", ["coupling", "--amplitude", "7"], "--amplitude 7 rad takes q_d"),
    ("panda", ["coupling", *FINGERS, "--center", "0", "0", "0", "0", "0", "0", "0"],
     "outside the joint limits of panda_joint4"),
    ("ur5", ["coupling", "--bound-samples", "-1"], "--bound-samples must be from 0"),
    ("ur5", ["model", "--states", "200000"], "--states must be at most 111111 for a chain of 6 joints"),
    ("ur5", ["coupling", "--bound-samples", "200000"], "--bound-samples must be at most 111111 for a chain of 6"),
    ("ur5", ["coupling", "--frequency", "600"], "Nyquist"),
]  # fmt: skip


@pytest.mark.parametrize("which,args,needle", CASES, ids=[f"{c[0]}-{'-'.join(c[1])[:40]}" for c in CASES])
def test_refused_with_one_line(files, which, args, needle):
    path = files[which] if which in files else str(example_robot_data_urdf(ERD[which]))
    one_line_exit2(run(args[0], "--urdf", path, *args[1:]), needle)


def test_boundaries_load(files):
    """Next to each refusal: 12 joints load; a lock on the limit and the default clip load."""
    r12 = load_model(files["chain12"], geometry=False, chain=True)
    assert r12.n == 12 and r12.joint_names == tuple(f"j{k}" for k in range(1, 13))
    r = load_model(files["limited"], geometry=False, lock=["j1"], chain=True)
    assert r.locked == (("j1", 0.5),) and r.n == 2, "0 clipped into [0.5, 1] rad"
    r = load_model(files["limited"], geometry=False, lock={"j1": 1.0}, chain=True)
    assert r.locked == (("j1", 1.0),)
    r = load_model(files["branched"], geometry=False, lock=["jb"], chain=True)
    assert r.joint_names == ("j1", "j2", "j3"), "the branch locked: a chain"
    res = run("model", "--urdf", files["chain12"], "--states", "5", "--json")
    assert res.returncode == 0 and res.stderr == "", res.stderr


def test_simulation_commands_refuse_the_panda_with_its_fingers_moving(tmp_path):
    """simulate and scenario serve the chains the model commands serve: the Panda's prismatic
    fingers must be locked, said in one line (exit 2), and no record is written."""
    path = str(example_robot_data_urdf(ERD["panda"]))
    for args in (["simulate", "--duration", "0.01", "--out", str(tmp_path / "r.npz")], ["scenario"]):
        one_line_exit2(run(*args, "--urdf", path), "joint 'panda_finger_joint1' is prismatic")
    assert not (tmp_path / "r.npz").exists()
