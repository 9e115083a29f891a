"""The robot of a batch: its planar 2R closed form read off the Pinocchio model and checked against
Pinocchio's M, C v + G and G at random states (:func:`batch_structure`, :func:`check_closed_form`).
Units: SI (kg, m, kg m^2, m/s^2, N m)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..closed_form import Planar2R, planar2r_from_model
from ..errors import InputError, ModelStructureError, ToolkitError
from ..model import RobotModel, load_model
from ._plant_cf import cf_derive, cf_eval

__all__ = [
    "BatchStructure", "batch_structure", "check_closed_form", "check_chain", "CHECK_RTOL", "CHAIN_RTOL",
    "plane_basis", "model_variant",
]  # fmt: skip

CHECK_RTOL = 1e-10  # closed form against Pinocchio, relative to the largest entry


# ------------------------------------------------------------------------------------------------
# structure
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BatchStructure:
    """One robot for a batch. planar: its closed form (None if the model is not a planar 2R: the
    batch then runs through Pinocchio); g_down: world -z projected on the plane [1] (gravity of
    magnitude g is g * g_down); rbf_grid: RBF lattice points per axis (one per batch); check:
    max relative error of the closed form (or, without one, of the compiled serial chain) against
    Pinocchio at the check states (M, C v + G, G);
    reason: why the closed form does not apply (None if it does)."""

    robot: RobotModel
    planar: Planar2R | None
    g_down: np.ndarray | None
    rbf_grid: int = 5
    check: dict = field(default_factory=dict)
    reason: str | None = None


def _cf_array(cf: dict, gravity: float, g_down) -> np.ndarray:
    c1, p, c2 = (np.asarray(cf[k], dtype=float) for k in ("c1", "p", "c2"))
    g = gravity * np.asarray(g_down)
    return cf_derive(
        float(cf["m1"]), float(cf["m2"]), float(cf["I1"]), float(cf["I2"]), c1[0], c1[1], p[0], p[1], c2[0], c2[1],
        float(cf["s2"]), g[0], g[1],
    )  # fmt: skip


def check_closed_form(robot: RobotModel, cf: dict, g_down, gravity: float, states: int = 32, seed: int = 0) -> dict:
    """Compare the kernels' closed form (parameters cf, gravity [m/s^2]) with Pinocchio's CRBA,
    RNEA(q, v, 0) and G of ``robot`` at ``states`` seeded random states (q inside the joint
    limits, |v| <= 3 rad/s). Returns {"M", "nle", "G"}: max |difference| / max |Pinocchio| [1];
    raises ModelStructureError above CHECK_RTOL."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    q = rng.uniform(lo, hi, size=(states, 2))
    v = rng.uniform(-3.0, 3.0, size=(states, 2))
    M, nle, G = cf_eval(_cf_array(cf, gravity, g_down), q, v)
    m = robot.model
    d = m.createData()
    Mp, Np, Gp = np.empty_like(M), np.empty_like(nle), np.empty_like(G)
    for i in range(states):
        A = pin.crba(m, d, q[i]).copy()
        Mp[i] = np.triu(A) + np.triu(A, 1).T
        Np[i] = pin.rnea(m, d, q[i], v[i], np.zeros(2))
        Gp[i] = pin.computeGeneralizedGravity(m, d, q[i])
    out = {}
    for name, a, b in (("M", M, Mp), ("nle", nle, Np), ("G", G, Gp)):
        scale = max(float(np.abs(b).max()), 1e-300)
        out[name] = float(np.abs(a - b).max()) / scale if np.abs(b).max() > 0 else float(np.abs(a).max())
    bad = {k: v for k, v in out.items() if not v <= CHECK_RTOL}
    if bad:
        raise ModelStructureError(
            f"the planar closed form of {robot.urdf_path.name} disagrees with Pinocchio: relative errors "
            + ", ".join(f"{k} {v:.3g}" for k, v in bad.items())
            + f" (limit {CHECK_RTOL:g})"
        )
    return out


CHAIN_RTOL = 1e-12  # the compiled serial chain against Pinocchio, relative to the largest entry


def check_chain(robot: RobotModel, states: int = 32, seed: int = 0) -> dict:
    """Compare the compiled serial-chain plant (toolkit/batch/_plant_chain.py) of ``robot`` with
    Pinocchio's CRBA, C v + G (nonLinearEffects) and G at ``states`` seeded random states (q inside
    the joint limits, |v| <= 3 rad/s). Returns {"M", "nle", "G"}: max |difference| / max
    |Pinocchio| [1]; raises ModelStructureError above CHAIN_RTOL."""
    from ._plant_chain import chain_eval, chain_row

    m = robot.model
    d = m.createData()
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    q = rng.uniform(lo, hi, size=(states, m.nv))
    v = rng.uniform(-3.0, 3.0, size=(states, m.nv))
    M, nle, G = chain_eval(chain_row(m), q, v)
    ref = {"M": np.empty_like(M), "nle": np.empty_like(nle), "G": np.empty_like(G)}
    for i in range(states):
        ref["M"][i] = pin.crba(m, d, q[i])
        ref["M"][i] = np.triu(ref["M"][i]) + np.triu(ref["M"][i], 1).T
        ref["nle"][i] = pin.nonLinearEffects(m, d, q[i], v[i])
        ref["G"][i] = pin.computeGeneralizedGravity(m, d, q[i])
    out = {}
    for k, ours in (("M", M), ("nle", nle), ("G", G)):
        scale = max(float(np.max(np.abs(ref[k]))), 1e-300)
        out[k] = float(np.max(np.abs(ours - ref[k]))) / scale
        if out[k] > CHAIN_RTOL:
            raise ModelStructureError(
                f"{robot.urdf_path.name}: the compiled serial chain differs from Pinocchio's {k} by "
                f"{out[k]:.2e} (relative; tolerance {CHAIN_RTOL:g})"
            )
    return out


def batch_structure(robot: RobotModel | None = None, *, rbf_grid: int = 5, check_states: int = 32) -> BatchStructure:
    """The batch structure of ``robot`` (default: the bundled Scorbot). A planar 2R arm gets its
    closed form, read off the model and checked against Pinocchio's M, C v + G and G (raises
    ModelStructureError beyond CHECK_RTOL); any other serial chain of 1-12 revolute joints (one
    coordinate per joint, nq = nv) runs on the compiled serial-chain plant or through Pinocchio."""
    robot = robot or load_model(geometry=False)
    m = robot.model
    if m.nq != m.nv or not 1 <= m.nv <= 12:
        raise InputError(
            f"{robot.urdf_path.name}: a batch needs 1-12 revolute joints with one coordinate each "
            f"(nq = {m.nq}, nv = {m.nv}; a continuous joint has two coordinates: lock it, or give it limits)"
        )
    if not (isinstance(rbf_grid, (int, np.integer)) and 2 <= rbf_grid <= 30):
        raise InputError(f"rbf_grid must be an integer in [2, 30], got {rbf_grid!r}")
    if m.nv != 2:
        reason = f"{m.nv} joints, not a planar 2R"
        return BatchStructure(robot, None, None, int(rbf_grid), check_chain(robot, check_states), reason)
    try:
        planar = planar2r_from_model(robot)
    except ToolkitError as exc:
        return BatchStructure(robot, None, None, int(rbf_grid), check_chain(robot, check_states), str(exc))
    _, e1, e2, _ = plane_basis(robot)
    down = np.array([0.0, 0.0, -1.0])
    g_down = np.array([down @ e1, down @ e2])
    gravity = float(np.linalg.norm(robot.model.gravity.linear))
    check = check_closed_form(robot, _nominal_cf(planar), g_down, gravity, check_states)
    return BatchStructure(robot, planar, g_down, int(rbf_grid), check, None)


def _nominal_cf(planar: Planar2R) -> dict:
    return {
        "m1": planar.m1, "m2": planar.m2, "I1": planar.I1, "I2": planar.I2,
        "c1": np.array(planar.c1), "p": np.array(planar.p), "c2": np.array(planar.c2), "s2": planar.s2,
    }  # fmt: skip


def plane_basis(robot: RobotModel) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(o1, e1, e2, n) [m, 1, 1, 1]: joint 1's origin and the plane's axes at q = 0, the basis of
    :func:`toolkit.closed_form.planar2r_from_model`."""
    m = robot.model
    d = m.createData()
    q0 = pin.neutral(m)
    pin.forwardKinematics(m, d, q0)
    pin.computeJointJacobians(m, d, q0)
    n = d.J[3:, 0] / np.linalg.norm(d.J[3:, 0])
    o1, o2 = d.oMi[1].translation.copy(), d.oMi[2].translation.copy()
    rel = o2 - o1
    e1 = rel - (rel @ n) * n
    if np.linalg.norm(e1) < 1e-12:
        e1 = np.cross(n, [1.0, 0, 0]) if abs(n[0]) < 0.9 else np.cross(n, [0, 1.0, 0])
    e1 = e1 / np.linalg.norm(e1)
    return o1, e1, np.cross(n, e1), n


def model_variant(robot: RobotModel, *, m1, m2, I1, I2, c1, p, c2, gravity) -> RobotModel:
    """A copy of a planar 2R robot whose Pinocchio model has the closed-form parameters given (in
    the plane basis of :func:`plane_basis`): link masses m1, m2 [kg], inertias about the centre of
    mass along the axis I1, I2 [kg m^2], centres of mass c1, c2 [m] and joint 2's position p [m];
    out-of-plane offsets and the other inertia components are kept. gravity [m/s^2] along -z."""
    o1, e1, e2, n = plane_basis(robot)
    m = pin.Model(robot.model)
    d = m.createData()
    pin.forwardKinematics(m, d, pin.neutral(m))
    R1, R2 = d.oMi[1].rotation.copy(), d.oMi[2].rotation.copy()
    o2 = d.oMi[2].translation.copy()
    o2n = o1 + e1 * p[0] + e2 * p[1] + n * ((o2 - o1) @ n)
    jp = m.jointPlacements[2]
    m.jointPlacements[2] = pin.SE3(jp.rotation, R1.T @ (o2n - o1))
    for j, mass, inertia, com, origin_old, origin, R in (
        (1, m1, I1, c1, o1, o1, R1),
        (2, m2, I2, c2, o2, o2n, R2),
    ):
        old = m.inertias[j]
        normal = (d.oMi[j].act(old.lever) - origin_old) @ n
        com_w = origin + e1 * com[0] + e2 * com[1] + n * normal
        nl = R.T @ n
        Ic = np.array(old.inertia)
        Ic = Ic + (float(inertia) - nl @ Ic @ nl) * np.outer(nl, nl)
        m.inertias[j] = pin.Inertia(float(mass), R.T @ (com_w - origin), Ic)
    m.gravity = pin.Motion(np.array([0.0, 0.0, -float(gravity), 0.0, 0.0, 0.0]))
    return dataclasses.replace(robot, model=m)
