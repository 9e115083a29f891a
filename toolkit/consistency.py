"""The model-consistency table: Pinocchio against the closed form and against itself.

:func:`consistency_check` evaluates every quantity over seeded random states and returns a
:class:`ConsistencyReport`, one :class:`CheckRow` per comparison. The errors are
``max_abs = max |X - X_ref|`` (element-wise over all states) and
``max_rel = max_abs / max |X_ref|`` (relative to the largest reference entry of the sample,
so that quantities crossing zero, such as G, are not divided by zero).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import closed_form as cf
from .dynamics import Dynamics
from .errors import ModelStructureError
from .model import RobotModel, bundled_urdf, require_planar_2r, require_revolute_2dof, require_serial_chain
from .sampling import random_states

__all__ = [
    "CheckRow",
    "ConsistencyReport",
    "NOT_APPLICABLE",
    "closed_form_at",
    "closed_form_for",
    "consistency_check",
    "skew_residual",
]


@dataclass(frozen=True)
class CheckRow:
    """One comparison. quantity, reference: what is compared with what; unit: SI unit of the
    errors; max_abs [unit]; max_rel [-]; expect: "equal" or "differ"."""

    quantity: str
    reference: str
    unit: str
    max_abs: float
    max_rel: float
    expect: str = "equal"
    per_state: np.ndarray = field(default=None, repr=False, compare=False)  # (n,) max abs error per state

    def as_dict(self) -> dict:
        out = {k: getattr(self, k) for k in ("quantity", "reference", "unit", "max_abs", "max_rel", "expect")}
        if not np.isfinite(out["max_rel"]):  # a reference that is zero everywhere (e.g. G of a horizontal arm)
            out["max_rel"] = None
        return out


@dataclass(frozen=True)
class ConsistencyReport:
    """rows: the comparisons; n_states, seed: the sample; closed_form: "eq40", "general" or
    "not applicable: <reason>" (then only Pinocchio-against-itself rows);
    urdf: file checked; skew: {"pinocchio": residual, "printed": residual or None} [kg m^2/s];
    spd: {"min_eigenvalue": smallest eigenvalue of M over the states [kg m^2] (> 0: positive
    definite), "max_asymmetry": max |M - M^T| [kg m^2]}; n_joints: degrees of freedom."""

    rows: tuple[CheckRow, ...]
    n_states: int
    seed: int
    closed_form: str
    urdf: str
    skew: dict
    spd: dict = field(default_factory=dict)
    n_joints: int = 2

    def row(self, quantity: str, reference: str | None = None) -> CheckRow:
        for r in self.rows:
            if r.quantity == quantity and (reference is None or r.reference == reference):
                return r
        raise KeyError(quantity)

    def as_dict(self) -> dict:
        return {
            "urdf": self.urdf,
            "n_states": self.n_states,
            "seed": self.seed,
            "closed_form": self.closed_form,
            "error_definition": "max_abs = max |X - X_ref| over all states and entries; "
            "max_rel = max_abs / max |X_ref|",
            "skew_residual": self.skew,
            "mass_matrix": self.spd,
            "n_joints": self.n_joints,
            "rows": [r.as_dict() for r in self.rows],
        }


def _row(quantity, reference, unit, x, ref, expect="equal") -> CheckRow:
    diff = np.abs(np.asarray(x) - np.asarray(ref)).reshape(len(x), -1)
    per_state = diff.max(axis=1)
    err = float(per_state.max())
    scale = float(np.max(np.abs(ref)))
    return CheckRow(quantity, reference, unit, err, err / scale if scale > 0 else float("inf"), expect, per_state)


def skew_residual(Mdot: np.ndarray, C: np.ndarray) -> float:
    """max |N + N^T| with N = dM/dt - 2 C, over all states [kg m^2/s] (0 iff N is skew)."""
    N = Mdot - 2.0 * C
    return float(np.max(np.abs(N + np.swapaxes(N, -1, -2))))


NOT_APPLICABLE = "not applicable"


def closed_form_for(robot: RobotModel, required: bool = True) -> tuple[str, cf.Planar2R | None]:
    """("eq40", point-mass arm of Table 1) for the bundled Scorbot; ("general", params read
    off the model) for another planar 2R arm. For a 2-DoF revolute chain whose axes are not
    parallel (the closed form is planar), or for a chain of n != 2 joints:
    :class:`ModelStructureError` if ``required``, else ("not applicable: <reason>", None).
    Raises :class:`ModelStructureError` unless the model is a serial revolute chain."""
    if robot.model.nv != 2:
        require_serial_chain(robot)
        reason = f"a chain of {robot.model.nv} joints; the closed form (eq. 40, planar 2R) has 2"
        if required:
            where = robot.urdf_path.name if robot.urdf_path else "model"
            raise ModelStructureError(f"{where}: {reason}")
        return f"{NOT_APPLICABLE}: {reason}", None
    require_revolute_2dof(robot)
    if robot.urdf_path == bundled_urdf().resolve():
        return "eq40", cf.planar2r_point_masses()
    try:
        require_planar_2r(robot)
    except ModelStructureError as exc:
        if required:
            raise
        return f"{NOT_APPLICABLE}: {exc}", None
    return "general", cf.planar2r_from_model(robot)


def closed_form_at(robot: RobotModel, q, dq) -> dict:
    """The closed form at one state: {"kind", "M", "C", "G", "C_christoffel"} as arrays
    ([kg m^2], [kg m^2/s], [N m]; C is eq. 40's printed C for the Scorbot, else the
    Christoffel C), or {"kind": "not applicable", "reason"} where no closed form applies."""
    kind, arm = closed_form_for(robot, required=False)
    if arm is None:
        return {"kind": NOT_APPLICABLE, "reason": kind.split(": ", 1)[1]}
    if kind == "eq40":
        out = {"kind": "eq40", "M": cf.eq40_mass_matrix(q), "C": cf.eq40_coriolis_printed(q, dq)}
        out["G"] = cf.eq40_gravity(q)
    else:
        out = {"kind": "general planar 2R", "M": arm.mass_matrix(q), "C": arm.coriolis(q, dq), "G": arm.gravity(q)}
    out["C_christoffel"] = arm.coriolis(q, dq)
    return out


def consistency_check(
    robot: RobotModel,
    n: int = 10_000,
    seed: int = 0,
    *,
    mdot: str = "pinocchio",
    dyn: Dynamics | None = None,
    workers: int = 1,
) -> ConsistencyReport:
    """Run every comparison over ``n`` seeded random states inside the joint limits,
    |dq| <= 3 rad/s.

    mdot: "pinocchio" (dM/dt from Pinocchio's RNEA derivatives, an independent algorithm; a
    Python loop) or "closed_form" (dM/dt of the closed form, once shown equal; fast).
    workers: processes for the Python-loop quantities (CRBA, C matrix, tip position).
    """
    dyn = dyn or Dynamics(robot)
    kind, arm = closed_form_for(robot, required=False)
    q, dq = random_states(robot, n, seed)
    rng = np.random.default_rng(seed + 1)
    tau = rng.uniform(-20, 20, size=q.shape)

    M, C, tip = dyn.loop_quantities(q, dq, workers=workers)
    G = dyn.gravity(q)
    Cdq = dyn.rnea(q, dq, np.zeros_like(q)) - G
    spd = _spd(M)
    if arm is None:
        return _pinocchio_only(robot, dyn, kind, n, seed, q, dq, tau, M, C, G, Cdq, spd)
    if kind == "eq40":
        M_ref, G_ref, ref_name = cf.eq40_mass_matrix(q), cf.eq40_gravity(q), "eq. 40 (Table 1)"
    else:
        M_ref, G_ref, ref_name = arm.mass_matrix(q), arm.gravity(q), "general planar 2R"
    C_chr = arm.coriolis(q, dq)
    Md_cf = arm.mass_matrix_dot(q, dq)
    Md = dyn.mass_matrix_dot(q, dq) if mdot == "pinocchio" else Md_cf

    rows = [
        _row("M", ref_name, "kg m^2", M, M_ref),
        _row("G", ref_name, "N m", G, G_ref),
        _row("C (Pinocchio)", "Christoffel C of the closed form", "kg m^2/s", C, C_chr),
        _row("C dq (RNEA)", "Christoffel C dq of the closed form", "N m", Cdq, np.einsum("nij,nj->ni", C_chr, dq)),
        _row("C dq (RNEA)", "C dq from Pinocchio's C matrix", "N m", Cdq, np.einsum("nij,nj->ni", C, dq)),
        _row("dM/dt", "closed form", "kg m^2/s", Md, Md_cf),
        _row("M (CRBA)", "RNEA columns", "kg m^2", M, dyn.mass_matrix_from_rnea(q, G=G)),
    ]
    ddq = dyn.aba(q, dq, tau)
    rows.append(
        _row("ABA", "M^-1 (tau - C dq - G)", "rad/s^2", ddq, np.linalg.solve(M, (tau - Cdq - G)[..., None])[..., 0])
    )
    rows.append(_row("RNEA", "M ddq + C dq + G", "N m", dyn.rnea(q, dq, ddq), tau))
    skew = {"pinocchio": skew_residual(Md, C), "printed": None}
    if kind == "eq40":
        C_pr = cf.eq40_coriolis_printed(q, dq)
        rows.append(_row("C dq (RNEA)", "printed C dq, eq. 40", "N m", Cdq, np.einsum("nij,nj->ni", C_pr, dq)))
        rows.append(_row("C (Pinocchio)", "printed C, eq. 40", "kg m^2/s", C, C_pr, expect="differ"))
        rows.append(
            _row(
                "C_printed - C (Pinocchio)",
                "h [[-dq2, dq1], [0, 0]]",
                "kg m^2/s",
                C_pr - C,
                cf.printed_minus_christoffel(q, dq),
            )
        )
        skew["printed"] = skew_residual(Md, C_pr)
    base = dyn.model.jointPlacements[1].translation
    plane, normal_offset = _plane_basis(dyn)
    tip_cf = base + normal_offset + arm.tip_position(q) @ plane
    rows.append(_row("tip position (Pinocchio)", "closed form", "m", tip, tip_cf))
    return ConsistencyReport(tuple(rows), n, seed, kind, str(robot.urdf_path), skew, spd, robot.model.nv)


def _spd(M: np.ndarray) -> dict:
    """Symmetry and positive definiteness of M (N, n, n) [kg m^2] (the CRBA's upper triangle
    is symmetrised by :meth:`Dynamics.mass_matrix`; the RNEA-columns row checks the lower one)."""
    return {
        "min_eigenvalue": float(np.linalg.eigvalsh(M).min()),
        "max_asymmetry": float(np.abs(M - np.swapaxes(M, -1, -2)).max()),
        "units": "kg m^2",
    }


def _pinocchio_only(robot, dyn, kind, n, seed, q, dq, tau, M, C, G, Cdq, spd) -> ConsistencyReport:
    """The rows that need no closed form: Pinocchio against its own identities (a 2R arm
    whose axes are not parallel, any chain of n != 2 joints): C dq from the C matrix against
    RNEA; M by CRBA against RNEA columns; dM/dt (RNEA derivatives) against C + C^T (with the
    skew residual of dM/dt - 2C); RNEA at a random ddq against M ddq + C dq + G; ABA against
    M^-1 (tau - C dq - G); RNEA of ABA's ddq against tau."""
    Md = dyn.mass_matrix_dot(q, dq)
    rows = [
        _row("C dq (RNEA)", "C dq from Pinocchio's C matrix", "N m", Cdq, np.einsum("nij,nj->ni", C, dq)),
        _row("M (CRBA)", "RNEA columns", "kg m^2", M, dyn.mass_matrix_from_rnea(q, G=G)),
        _row("dM/dt", "C + C^T (Pinocchio)", "kg m^2/s", Md, C + np.swapaxes(C, -1, -2)),
    ]
    ddq = dyn.aba(q, dq, tau)
    rows.append(
        _row("ABA", "M^-1 (tau - C dq - G)", "rad/s^2", ddq, np.linalg.solve(M, (tau - Cdq - G)[..., None])[..., 0])
    )
    rows.append(_row("RNEA", "M ddq + C dq + G", "N m", dyn.rnea(q, dq, ddq), tau))
    if robot.model.nv != 2:  # RNEA at an acceleration ABA did not produce (the 2R table is kept as it was)
        acc = np.random.default_rng(seed + 2).uniform(-10, 10, size=q.shape)
        lin = np.einsum("nij,nj->ni", M, acc) + np.einsum("nij,nj->ni", C, dq) + G
        rows.append(_row("RNEA (random ddq)", "M ddq + C dq + G (CRBA, C matrix)", "N m", dyn.rnea(q, dq, acc), lin))
    skew = {"pinocchio": skew_residual(Md, C), "printed": None}
    return ConsistencyReport(tuple(rows), n, seed, kind, str(robot.urdf_path), skew, spd, robot.model.nv)


def _plane_basis(dyn: Dynamics) -> tuple[np.ndarray, np.ndarray]:
    """((2, 3) world directions of the closed form's plane axes, as in planar2r_from_model;
    (3,) the tip's constant offset from joint 1 along the axis [m]: the closed form's tip
    lives in the plane through joint 1, a rotation about the axis keeps that offset)."""
    import pinocchio as pin

    m, d = dyn.model, dyn.data
    q0 = pin.neutral(m)
    pin.computeJointJacobians(m, d, q0)
    pin.updateFramePlacements(m, d)
    n = d.J[3:, 0] / np.linalg.norm(d.J[3:, 0])
    rel = d.oMi[2].translation - d.oMi[1].translation
    e1 = rel - (rel @ n) * n
    if np.linalg.norm(e1) < 1e-12:
        e1 = np.cross(n, [1.0, 0, 0]) if abs(n[0]) < 0.9 else np.cross(n, [0, 1.0, 0])
    e1 = e1 / np.linalg.norm(e1)
    tip0 = d.oMf[m.getFrameId(dyn.robot.tip_frame)].translation - d.oMi[1].translation
    return np.stack([e1, np.cross(n, e1)]), (tip0 @ n) * n
