"""The compiled serial-chain plant (toolkit.batch._plant_chain) against Pinocchio.

References: Pinocchio's CRBA (M), nonLinearEffects (C v + G), computeGeneralizedGravity (G), aba
(q'') and rnea (M a + C v + G) on the same pin.Model the plant's row is read from. Models: the
five example-robot-data arms the toolkit serves (the Panda with its fingers locked), the bundled
2-DoF Scorbot (unaligned revolute axes), the 12-joint chain of repeated links of
tests/test_hostile_chain.py, and a 12-joint chain built in code with random placements,
inertias and axes of every revolute kind. 32 seeded random states each, the last with joint
velocities up to 50 rad/s. Errors: ||x - x_ref|| / ||x_ref|| per state (Frobenius for M), the
largest over the states.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from toolkit.batch import _plant_chain as plant
from toolkit.errors import InputError
from toolkit.model import load_model
from toolkit.robots import ERD_ARMS, example_robot_data_urdf

TOL_M = 1e-12  # M, relative (Frobenius norm)
TOL_RNEA = 1e-12  # C v + G, G, M a + C v + G, relative
TOL_ABA = 1e-10  # q'', relative
N_STATES = 32
FAST = 50.0  # [rad/s] the largest joint velocity of the last state


def random_chain(n: int, seed: int = 0) -> pin.Model:
    """A serial chain of n revolute joints of every kind (RX, RY, RZ, unaligned) with random
    placements and inertias."""
    rng = np.random.default_rng(seed)
    model = pin.Model()
    kinds = (pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ)
    parent = 0
    for k in range(n):
        if k % 4 == 3:
            axis = rng.normal(size=3)
            joint = pin.JointModelRevoluteUnaligned(*(axis / np.linalg.norm(axis)))
        else:
            joint = kinds[k % 3]()
        R = pin.exp3(rng.normal(size=3))
        parent = model.addJoint(parent, joint, pin.SE3(R, rng.uniform(-0.2, 0.2, 3)), f"j{k + 1}")
        A = rng.normal(size=(3, 3))
        inertia = pin.Inertia(rng.uniform(0.5, 3.0), rng.uniform(-0.1, 0.1, 3), 0.01 * (A @ A.T + np.eye(3)))
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
    return model


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    from test_hostile_chain import chain_urdf

    out = {}
    for name, rel, lock in ERD_ARMS:
        out[name] = load_model(example_robot_data_urdf(rel), geometry=False, lock=list(lock), chain=True).model
    out["scorbot"] = load_model(geometry=False).model
    path = tmp_path_factory.mktemp("chain") / "chain12.urdf"
    path.write_text(chain_urdf(12))
    out["chain12"] = load_model(path, geometry=False, chain=True).model
    out["random12"] = random_chain(12)
    return out


NAMES = [a[0] for a in ERD_ARMS] + ["scorbot", "chain12", "random12"]


def states(n: int, seed: int = 1):
    """(q [rad], v [rad/s], a [rad/s^2]) (N_STATES, n); the last state's v up to FAST."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (N_STATES, n))
    v = rng.uniform(-3.0, 3.0, (N_STATES, n))
    v[-1] = rng.uniform(-FAST, FAST, n)
    a = rng.uniform(-5.0, 5.0, (N_STATES, n))
    return q, v, a


def rel(x, ref) -> float:
    return float(np.linalg.norm(x - ref) / np.linalg.norm(ref))


def errors(model: pin.Model, pm: np.ndarray) -> dict[str, float]:
    """Largest relative error over the states of each quantity against Pinocchio; the compiled
    calls share one workspace, called in turn (none relies on what another left in it)."""
    n = model.nv
    d = model.createData()
    q, v, a = states(n)
    M, nle, G = plant.chain_eval(pm, q, v)
    ws, out = plant.workspace(pm), np.empty(n)
    err = dict.fromkeys(("M", "C v + G", "G", "G (compiled)", "aba", "rnea"), 0.0)
    for s in range(N_STATES):
        M_ref = pin.crba(model, d, q[s])
        M_ref = np.triu(M_ref) + np.triu(M_ref, 1).T
        G_ref = pin.computeGeneralizedGravity(model, d, q[s])
        tau = pin.rnea(model, d, q[s], v[s], a[s])
        got = {"M": (M[s], M_ref), "C v + G": (nle[s], pin.nonLinearEffects(model, d, q[s], v[s])), "G": (G[s], G_ref)}
        plant.aba(pm, ws, q[s], v[s], tau, out)
        got["aba"] = (out.copy(), pin.aba(model, d, q[s], v[s], tau))
        plant.inverse(pm, ws, q[s], v[s], a[s], out)
        got["rnea"] = (out.copy(), tau)
        plant.gravity(pm, ws, q[s], out)
        got["G (compiled)"] = (out.copy(), G_ref)
        for key, (x, ref) in got.items():
            err[key] = max(err[key], rel(x, ref))
    return err


TOLS = {"M": TOL_M, "C v + G": TOL_RNEA, "G": TOL_RNEA, "G (compiled)": TOL_RNEA, "aba": TOL_ABA, "rnea": TOL_RNEA}


@pytest.mark.parametrize("name", NAMES)
def test_dynamics_match_pinocchio(models, name):
    model = models[name]
    pm = plant.chain_row(model)
    assert len(pm) == plant.row_length(model.nv) and pm[0] == model.nv, "row length and n"
    assert plant.workspace(pm).shape == (plant.NWORK * model.nv,), "workspace size"
    for key, e in errors(model, pm).items():
        assert e < TOLS[key], f"{name}: {key} vs Pinocchio: {e:.3e} relative (tolerance {TOLS[key]:g})"


def test_gravity_written_into_the_row(models):
    """Another gravity vector written into pm[1:4] gives what Pinocchio gives with model.gravity
    changed (G, C v + G, q'', M a + C v + G)."""
    model = pin.Model(models["panda"])
    pm = plant.chain_row(model)
    g = np.array([1.5, -2.0, -3.7])  # [m/s^2]
    pm[1:4] = g
    model.gravity = pin.Motion(np.concatenate((g, np.zeros(3))))
    assert np.array_equal(plant.chain_row(model), pm), "the row of the changed model"
    for key, e in errors(model, pm).items():
        assert e < TOLS[key], f"gravity {g} m/s^2: {key} vs Pinocchio: {e:.3e} relative"
    pm[1:4] = 0.0
    q = states(7)[0]
    assert np.all(plant.chain_eval(pm, q, np.zeros_like(q))[2] == 0.0), "no gravity, G = 0 N m"


def test_armature(models):
    """Pinocchio's model.armature (rotor inertia [kg m^2] on M's diagonal, in CRBA, ABA, RNEA)."""
    model = pin.Model(models["panda"])
    model.armature = np.linspace(0.05, 0.5, 7)
    pm = plant.chain_row(model)
    for key, e in errors(model, pm).items():
        assert e < TOLS[key], f"armature: {key} vs Pinocchio: {e:.3e} relative"
    ws, (q, v, a) = plant.workspace(pm), (x[0] for x in states(7))
    tau = pin.rnea(model, model.createData(), q, v, a)
    for name, call, x in (("inverse", plant.inverse, a), ("accel", plant.aba, tau)):
        out, inout = np.empty(7), x.copy()
        call(pm, ws, q, v, x, out)
        call(pm, ws, q, v, inout, inout)
        assert np.array_equal(out, inout), f"{name} with out the same array as its last input"


def test_padded_row_reads_the_same(models):
    """A row padded to NPM (here with NaN) gives bit for bit what the exact row gives."""
    pm = plant.chain_row(models["scorbot"])
    padded = np.full(plant.NPM, np.nan)
    padded[: len(pm)] = pm
    q, v, a = states(2)
    for x, y in zip(plant.chain_eval(pm, q, v), plant.chain_eval(padded, q, v), strict=True):
        assert np.array_equal(x, y), "chain_eval of the padded row"
    out, out_padded = np.empty(2), np.empty(2)
    for s in range(N_STATES):
        plant.aba(pm, plant.workspace(pm), q[s], v[s], a[s], out)
        plant.aba(padded, plant.workspace(padded), q[s], v[s], a[s], out_padded)
        assert np.array_equal(out, out_padded), f"state {s}: accel of the padded row"


def continuous_urdf(axes) -> str:
    """A serial chain of continuous joints with the given axes, 0.1 m apart, 1 kg links."""
    links, joints = ['<link name="l0"/>'], []
    for k, axis in enumerate(axes, start=1):
        links.append(
            f'<link name="l{k}"><inertial><origin xyz="0.05 0.01 0.02" rpy="0.1 0.2 0.3"/><mass value="{k}"/>'
            '<inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0" izz="0.01"/></inertial></link>'
        )
        joints.append(
            f'<joint name="c{k}" type="continuous"><parent link="l{k - 1}"/><child link="l{k}"/>'
            f'<origin xyz="0.1 0 0.2" rpy="0.3 -0.2 0.1"/><axis xyz="{axis}"/></joint>'
        )
    return '<robot name="continuous">' + "".join(links) + "".join(joints) + "</robot>"


def test_unbounded_joints_take_the_angle():
    """Continuous joints as Pinocchio's own URDF loader makes them (RUBX, RUBY, RUBZ, the
    unbounded unaligned joint: q a (cos, sin) pair): the plant's q is the angle [rad], its
    dynamics Pinocchio's at (cos q, sin q)."""
    model = pin.buildModelFromXML(continuous_urdf(("0 0 1", "1 0 0", "0 1 0", "0 0.6 0.8")))
    kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
    assert kinds == ["JointModelRUBZ", "JointModelRUBX", "JointModelRUBY", "JointModelRevoluteUnboundedUnaligned"]
    assert model.nq == 8 and model.nv == 4
    pm = plant.chain_row(model)
    d = model.createData()
    q, v, a = states(4)
    M, nle, _ = plant.chain_eval(pm, q, v)
    ws, out = plant.workspace(pm), np.empty(4)
    for s in range(N_STATES):
        qp = np.column_stack((np.cos(q[s]), np.sin(q[s]))).ravel()
        assert rel(M[s], pin.crba(model, d, qp)) < TOL_M, f"state {s}: M"
        assert rel(nle[s], pin.nonLinearEffects(model, d, qp, v[s])) < TOL_RNEA, f"state {s}: C v + G"
        tau = pin.rnea(model, d, qp, v[s], a[s])
        plant.aba(pm, ws, q[s], v[s], tau, out)
        assert rel(out, pin.aba(model, d, qp, v[s], tau)) < TOL_ABA, f"state {s}: q''"


def _prismatic():
    model = random_chain(3)
    model.addJoint(3, pin.JointModelPZ(), pin.SE3.Identity(), "slider")
    return model


def _branched():
    model = random_chain(2)
    model.addJoint(1, pin.JointModelRZ(), pin.SE3.Identity(), "branch")
    return model


def _free_flyer():
    model = pin.Model()
    base = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    model.addJoint(base, pin.JointModelRZ(), pin.SE3.Identity(), "j1")
    return model


def _spherical():
    model = random_chain(2)
    model.addJoint(2, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    return model


@pytest.mark.parametrize(
    "build,needle",
    [
        (_prismatic, "joint 'slider' is prismatic"),
        (_branched, "a tree with branches, not a serial chain: joint 'branch' hangs from 'j1'"),
        (_free_flyer, "joint 'base' is a free-flyer"),
        (_spherical, "joint 'ball' is JointModelSpherical (3 DoF)"),
        (lambda: random_chain(13), "a chain of 13 joints"),
        (pin.Model, "a chain of 0 joints"),
    ],
    ids=["prismatic", "branched", "free-flyer", "spherical", "13 joints", "no joint"],
)
def test_refusals(build, needle):
    with pytest.raises(InputError) as info:
        plant.chain_row(build())
    msg = str(info.value)
    assert needle in msg and "\n" not in msg, f"one line naming the reason, got: {msg!r}"


NO_ALLOCATION = """
import numpy as np
from numba import njit
from numba.core.runtime import rtsys
from toolkit.batch import _plant_chain as plant
from test_plant_chain import random_chain

pm = plant.chain_row(random_chain(7))
ws = plant.workspace(pm)
q, v, x, out = np.full(7, 0.3), np.full(7, -0.2), np.ones(7), np.zeros(7)


@njit
def loop(pm, ws, q, v, x, out, calls):
    for _ in range(calls):
        plant.aba(pm, ws, q, v, x, out)
        plant.inverse(pm, ws, q, v, x, out)
        plant.gravity(pm, ws, q, out)


counts = []
for calls in (1, 1000):
    loop(pm, ws, q, v, x, out, calls)
    before = rtsys.get_allocation_stats().alloc
    loop(pm, ws, q, v, x, out, calls)
    counts.append(rtsys.get_allocation_stats().alloc - before)
print(counts[0], counts[1])
"""


def test_hot_functions_allocate_nothing():
    """accel, inverse and gravity, 1000 times each in a compiled loop, make no more NRT
    allocations than once each (numba's allocation statistics, in a subprocess that enables them)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    here = Path(__file__).resolve().parent
    env = {**os.environ, "NUMBA_NRT_STATS": "1", "PYTHONPATH": os.pathsep.join((str(here.parent), str(here)))}
    res = subprocess.run([sys.executable, "-c", NO_ALLOCATION], capture_output=True, text=True, env=env, timeout=300)
    assert res.returncode == 0, res.stderr
    once, many = (int(x) for x in res.stdout.split())
    assert many == once, f"{many} allocations for 1000 calls each, {once} for one"
