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
from .model import RobotModel, bundled_urdf
from .sampling import random_states

__all__ = ["CheckRow", "ConsistencyReport", "consistency_check", "skew_residual", "closed_form_for"]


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
        return {k: getattr(self, k) for k in ("quantity", "reference", "unit", "max_abs", "max_rel", "expect")}


@dataclass(frozen=True)
class ConsistencyReport:
    """rows: the comparisons; n_states, seed: the sample; closed_form: "eq40" or "general";
    urdf: file checked; skew: {"pinocchio": residual, "printed": residual or None} [kg m^2/s]."""

    rows: tuple[CheckRow, ...]
    n_states: int
    seed: int
    closed_form: str
    urdf: str
    skew: dict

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


def closed_form_for(robot: RobotModel) -> tuple[str, cf.Planar2R]:
    """("eq40", point-mass arm of Table 1) for the bundled Scorbot, else ("general", params
    read off the model)."""
    if robot.urdf_path == bundled_urdf().resolve():
        return "eq40", cf.planar2r_point_masses()
    return "general", cf.planar2r_from_model(robot)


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
    kind, arm = closed_form_for(robot)
    q, dq = random_states(robot, n, seed)
    rng = np.random.default_rng(seed + 1)
    tau = rng.uniform(-20, 20, size=q.shape)

    M, C, tip = dyn.loop_quantities(q, dq, workers=workers)
    G = dyn.gravity(q)
    Cdq = dyn.rnea(q, dq, np.zeros_like(q)) - G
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
    plane = _plane_basis(dyn)
    tip_cf = base + arm.tip_position(q) @ plane
    rows.append(_row("tip position (Pinocchio)", "closed form", "m", tip, tip_cf))
    return ConsistencyReport(tuple(rows), n, seed, kind, str(robot.urdf_path), skew)


def _plane_basis(dyn: Dynamics) -> np.ndarray:
    """(2, 3): the world directions of the closed form's plane axes (as in planar2r_from_model)."""
    import pinocchio as pin

    m, d = dyn.model, dyn.data
    q0 = pin.neutral(m)
    pin.computeJointJacobians(m, d, q0)
    n = d.J[3:, 0] / np.linalg.norm(d.J[3:, 0])
    rel = d.oMi[2].translation - d.oMi[1].translation
    e1 = rel - (rel @ n) * n
    if np.linalg.norm(e1) < 1e-12:
        e1 = np.cross(n, [1.0, 0, 0]) if abs(n[0]) < 0.9 else np.cross(n, [0, 1.0, 0])
    e1 = e1 / np.linalg.norm(e1)
    return np.stack([e1, np.cross(n, e1)])
