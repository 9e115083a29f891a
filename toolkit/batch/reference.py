"""The reference path of the batch engine: each run through the toolkit's own Python objects,
``simulate(Plant(robot, LuGre(...)), controller)`` with Pinocchio's ABA, and the same metrics
computed from the run record with numpy.

Used for models the closed form does not cover (any 2-DoF arm Pinocchio can integrate), and by the
tests and the benchmark as the yardstick of the compiled kernels.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

from ..errors import InputError
from ..friction import LuGre, LuGreParams
from ..funnel import Funnel
from ..model import RobotModel
from ..params import Param
from ..plant import IntegratorSettings, Plant
from ..reference import SineReference
from ..runner import SineDisturbance
from ..spec import joint

__all__ = ["plane_basis", "model_variant", "python_run", "record_metrics", "Disturbance"]

_SRC = "choice: batch parameter"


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


Disturbance = SineDisturbance  # F_d(t) = constant + amplitude sin(2 pi frequency t) [N m], one definition


def _law_params(law, row: dict, grid: int):
    """The law's parameter dataclass with the row's values."""
    from ..rbf import RBFDesign
    from .params import LAW_PARAMS, PARAMS

    obj = law.params()
    changes = {}
    for name in LAW_PARAMS[law.name]:
        if name in ("q_scale", "dq_scale", "omega_n"):
            continue
        unit = PARAMS[name].unit
        v = row[name]
        if law.name == "logblf" and name == "beta":
            changes[name] = Param(float(v[0]), "1/s^2", _SRC)
        else:
            changes[name] = joint(tuple(float(x) for x in v), unit.split(" ")[0], _SRC)
    if law.name == "pd":
        changes["omega_n"] = Param(float(row["omega_n"]), "rad/s", _SRC)
    if "q_scale" in LAW_PARAMS[law.name]:
        changes["rbf"] = RBFDesign(
            q_scale=Param(float(row["q_scale"]), "rad", _SRC),
            dq_scale=Param(float(row["dq_scale"]), "rad/s", _SRC),
            grid=Param(int(grid), "1", _SRC),
        )
    return dataclasses.replace(obj, **changes)


def row_funnel(row: dict) -> Funnel:
    """The funnel (eq. 8) of a batch row: rho_0, rho_ss [rad], alpha [1/s] per joint."""
    return Funnel(*(joint(tuple(float(x) for x in row[k]), u, _SRC) for k, u in (
        ("rho_0", "rad"), ("rho_ss", "rad"), ("alpha", "1/s"))))  # fmt: skip


def row_reference(row: dict) -> SineReference:
    """The reference q_d(t) of a batch row (amplitude [rad], omega [rad/s], offset [rad])."""
    return SineReference(tuple(row["ref_amplitude"]), tuple(row["ref_omega"]), tuple(row["ref_offset"]), source=_SRC)


def python_run(robot: RobotModel, law_name: str, variant, row: dict, grid: int):
    """One run of the batch row ``row`` (name -> value of that run) through the toolkit's Python
    path: the robot (a variant when given closed-form parameters), Plant, LuGre, the registered law.
    Returns the RunRecord."""
    from ..controllers import LAWS
    from ..simulate import simulate

    law = LAWS[law_name]
    friction = None
    if row["friction"] > 0.5:
        friction = LuGre(
            LuGreParams(
                **{
                    k: joint(tuple(float(x) for x in row[k]), u, _SRC)
                    for k, u in (
                        ("Fs", "N m"),
                        ("Fc", "N m"),
                        ("vs", "rad/s"),
                        ("sigma0", "N m/rad"),
                        ("sigma1", "N m s/rad"),
                        ("sigma2", "N m s/rad"),
                    )
                }
            )
        )
    settings = IntegratorSettings(
        substeps=int(row["substeps"]),
        refine=int(row["refine"]),
        v_small=float(row["v_small"]),
        dv_rel=float(row["dv_rel"]),
    )
    plant = Plant(robot, friction, settings=settings, gravity_compensation=bool(row["gravity_compensation"] > 0.5))
    params = _law_params(law, row, grid)
    controller = law.build(robot, params, variant, row_funnel(row))
    reference = row_reference(row)
    dist = None
    if np.any(row["dist_constant"] != 0) or np.any(row["dist_amplitude"] != 0):
        dist = Disturbance(tuple(row["dist_constant"]), tuple(row["dist_amplitude"]), tuple(row["dist_frequency"]))
    try:
        return simulate(
            plant,
            controller,
            duration=float(row["duration"]),
            sample_period=float(row["period"]),
            reference=reference,
            q0=row["q0"],
            dq0=row["dq0"],
            z0=row["z0"],
            disturbance=dist,
        )
    except InputError as exc:
        if "funnel" in str(exc):
            return None  # refused: the initial error is outside the funnel
        raise


def record_metrics(rec, row: dict) -> dict:
    """The batch metrics of one run record (numpy), per joint (2,) each: the reference of the
    kernels' on-the-fly metrics. Keys as :data:`toolkit.batch._kernels.OUT_FIELDS`."""
    r0, rs, al = (np.asarray(row[k], dtype=float) for k in ("rho_0", "rho_ss", "alpha"))
    t = rec.t[:, None]
    ex = np.exp(-al * t)
    rho = (r0 - rs) * ex + rs
    e = rec.q - rec.q_des
    xi = np.abs(e) / rho
    lo, hi = row["rms_window"]
    win = (rec.t >= lo - 1e-12) & (rec.t <= hi + 1e-12)
    u = rec.u
    cut = len(u)
    hw = int(row["hf_window_samples"])
    out = {
        "max_abs_xi": xi.max(axis=0),
        "violation_fraction": (xi >= 1.0).mean(axis=0),
        "first_violation_time": np.array(
            [rec.t[np.argmax(xi[:, i] >= 1.0)] if np.any(xi[:, i] >= 1.0) else np.nan for i in range(2)]
        ),
        "rms_error": np.sqrt(np.mean(e[win] ** 2, axis=0)) if win.any() else np.full(2, np.nan),
        "max_abs_xi_window": xi[win].max(axis=0) if win.any() else np.full(2, np.nan),
        "max_abs_u": np.abs(u).max(axis=0) if cut else np.full(2, np.nan),
        "total_variation_u": np.abs(np.diff(u, axis=0)).sum(axis=0) if cut > 1 else np.zeros(2),
        "du_fraction": (np.abs(np.diff(u, axis=0)) > row["du_threshold"]).mean(axis=0)
        if cut > 1
        else np.full(2, np.nan),
    }
    if cut >= hw:
        win_u = np.lib.stride_tricks.sliding_window_view(u, hw, axis=0)  # (cut - hw + 1, 2, hw)
        dev = u[hw // 2 : cut - hw // 2] - win_u.mean(axis=-1)
        out["hf_rms_u"] = np.sqrt(np.mean(dev**2, axis=0))
    else:
        out["hf_rms_u"] = np.full(2, np.nan)
    W, sg = rec.signals.get("W_norm"), rec.signals.get("sigma_hat")
    out["final_W_norm"] = W[-1].copy() if W is not None and len(W) else np.full(2, np.nan)
    out["final_sigma_hat"] = sg[-1].copy() if sg is not None and len(sg) else np.full(2, np.nan)
    return out
